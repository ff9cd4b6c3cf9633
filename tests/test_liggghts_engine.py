"""What only the LIGGGHTS engine has (tbbm.hosts.liggghts + liggghts_style/: fix bond/timoshenko on
the C++ core, fix tbbm/leapfrog, the contact and plane fixes, launcher liggghts-tbbm): MPI ranks,
restarts, the fixes' keyword errors, the preload library. The checks every engine shares are per case
in test_engines_agree.py and test_cases.py. Skipped when the launcher is not built.

Run: /usr/bin/python3 -m pytest tests/test_liggghts_engine.py -q   (about 1 minute on 2 cores)
"""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

import tbbm.reference.engine as reference
from tbbm.hosts import liggghts as liggghts_engine
from tbbm.scene import SceneError, scene_from_dict
from test_engines_agree import array_of, breaking_cluster_data, chain_data  # the shared engine tests' scenes

_available, _why = liggghts_engine.launcher_available()
pytestmark = [pytest.mark.liggghts,
              pytest.mark.skipif(not _available, reason=_why or "LIGGGHTS launcher not built (make -C liggghts_style)")]


# ------------------------------------------------------------------------------------------ scenes

def _assert_same_state(a, b, atol=0.0):
    for key in ("pos", "velocity", "angular_velocity", "rotation", "force", "moment"):
        assert np.abs(array_of(a, "particles", key) - array_of(b, "particles", key)).max() <= atol, key
    fa, fb = array_of(a, "bonds", "force_local"), array_of(b, "bonds", "force_local")
    assert np.abs(fa - fb).max() <= atol
    assert [x["intact"] for x in a["bonds"]] == [x["intact"] for x in b["bonds"]]


# ------------------------------------------------------------------------------------------ tests

@pytest.mark.two_cores
def test_mpi_two_ranks_equal_serial(tmp_path):
    """np=2 with the chain split along x (processors 2 1 1): bonds cross the processor boundary
    (the fix reports how many) and the result is bit-identical to the serial run."""
    scene = scene_from_dict(chain_data())
    serial = liggghts_engine.run(scene)
    parallel = liggghts_engine.run(scene, out=tmp_path, np=2, processors="2 1 1")
    log = (tmp_path / "liggghts" / "log.liggghts").read_text(errors="replace")
    assert "2 by 1 by 1 MPI processor grid" in log
    crossing = int(log.split("bonds created")[1].split("),")[1].split()[0])
    assert crossing >= 1
    _assert_same_state(serial, parallel)
    assert parallel["liggghts_np"] == 2


@pytest.mark.two_cores
def test_breakage_matches_reference_and_mpi():
    """Bonds by eta (the fix's own search, bond_by="eta"), strengths drawn from (seed, ids) as the
    reference does (id_offset -1), bonds breaking over the run: the same bonds break in the same
    step with the same mode, serially and on 2 ranks."""
    scene = scene_from_dict(breaking_cluster_data(steps=600, contacts="off"))
    ref = reference.run(scene)
    lig = liggghts_engine.run(scene, bond_by="eta")
    par = liggghts_engine.run(scene, np=2, bond_by="eta")
    assert [(b["i"], b["j"]) for b in lig["bonds"]] == [(b["i"], b["j"]) for b in ref["bonds"]]
    keys = ("intact", "failure", "failure_time")
    assert [{k: b[k] for k in keys} for b in lig["bonds"]] == [{k: b[k] for k in keys} for b in ref["bonds"]]
    assert np.allclose(array_of(lig, "bonds", "strength"), array_of(ref, "bonds", "strength"), rtol=1e-15)
    broken = sum(not b["intact"] for b in ref["bonds"])
    assert 0 < broken < len(ref["bonds"])
    assert lig["_timeseries"].column("broken_bonds")[-1] == broken
    _assert_same_state(lig, par)
    pos_ref = array_of(ref, "particles", "pos")
    assert np.abs(array_of(lig, "particles", "pos") - pos_ref).max() <= 1e-12 * np.abs(pos_ref).max()


@pytest.mark.two_cores
def test_restart_round_trip_equals_uninterrupted_run():
    """write_restart at step 200, `clear`, read_restart, re-defined fixes (same IDs), continue to
    400: bond tables (per-atom restart data), the integrator's quaternions, masses and energy
    tallies come back; the state equals the uninterrupted run bit for bit, serially and when the
    restarted part runs on 2 ranks."""
    scene = scene_from_dict(chain_data())
    straight = liggghts_engine.run(scene)
    restarted = liggghts_engine.run(scene, restart_at=200)
    _assert_same_state(straight, restarted)
    assert restarted["_timeseries"].column("step").tolist() == straight["_timeseries"].column("step").tolist()
    assert np.array_equal(np.array(restarted["_timeseries"].rows, dtype=float),
                          np.array(straight["_timeseries"].rows, dtype=float), equal_nan=True)
    parallel = liggghts_engine.run(scene, restart_at=200, np=2, processors="2 1 1")
    _assert_same_state(straight, parallel)


def _deck(tmp_path, fix_args):
    deck = tmp_path / "in.bad"
    deck.write_text("\n".join([
        "atom_style sphere", "atom_modify map array sort 0 0.0", "communicate single vel yes", "newton off",
        "boundary m m m", "region box block -1 3 -1 1 -1 1", "create_box 1 box",
        "create_atoms 1 single 0 0 0", "create_atoms 1 single 1 0 0", "set atom * diameter 1.0 density 1000",
        "pair_style none", f"fix b all bond/timoshenko {fix_args}", "run 1"]) + "\n")
    return deck


@pytest.mark.parametrize("args, message", [
    ("young 1e9 poisson 0.3 bogus 3", "Illegal fix bond/timoshenko command: unknown keyword bogus"),
    ("young 1e9 poisson 0.3 radius abc", "Illegal fix bond/timoshenko command: radius abc is not a finite number"),
    ("young 1e9", "Illegal fix bond/timoshenko command: poisson is required"),
    ("young 1e9 poisson 0.7", "Illegal fix bond/timoshenko command: poisson 0.7 (bond.poisson = 0.7: must be in [0, 0.5))"),
    ("young -1 poisson 0.3", "Illegal fix bond/timoshenko command: young -1 (bond.young = -1: must be > 0 and finite)"),
    ("young 1e9 poisson 0.3 cov 0 -1 0", "Illegal fix bond/timoshenko command: cov -1"),
    ("young 1e9 poisson 0.3 frame twisted", "Illegal fix bond/timoshenko command: frame twisted must be carried or paper"),
    ("young 1e9 poisson 0.3 strength_limit floor",
     "Illegal fix bond/timoshenko command: strength_limit floor must be clip or truncate"),
    ("young 1e9 poisson 0.3 local_every -5",
     "Illegal fix bond/timoshenko command: local_every -5 must be a whole number >= 0"),
])
def test_bad_keyword_stops_with_an_error_naming_it(tmp_path, args, message):
    """A bad keyword or value stops LIGGGHTS with "Illegal fix bond/timoshenko command: ..." naming
    it; values the core refuses carry the core's ParameterError text."""
    with pytest.raises(RuntimeError) as err:
        liggghts_engine.run_deck(_deck(tmp_path, args))
    assert message in str(err.value)


def _contact_deck(tmp_path, fix_line):
    deck = tmp_path / "in.bad"
    deck.write_text("\n".join([
        "atom_style sphere", "atom_modify map array sort 0 0.0", "communicate single vel yes", "newton off",
        "boundary m m m", "region box block -1 3 -1 1 -1 1", "create_box 1 box",
        "create_atoms 1 single 0 0 0", "create_atoms 1 single 1 0 0", "set atom * diameter 1.0 density 1000",
        "pair_style none", "fix lf all tbbm/leapfrog", fix_line, "run 1"]) + "\n")
    return deck


_PLANE = "point 0 0 0 normal 0 0 1 young 1e9 poisson 0.3 particle_young 1e9 particle_poisson 0.3 friction 1"


@pytest.mark.parametrize("fix_line, message", [
    ("fix c all tbbm/contacts young 1e9 poisson 0.3 friction 0.5 bogus 3",
     "Illegal fix tbbm/contacts command: unknown keyword bogus"),
    ("fix c all tbbm/contacts young 1e9 poisson 0.3 friction abc", "Illegal fix tbbm/contacts command: friction abc is not a finite number"),
    ("fix c all tbbm/contacts poisson 0.3 friction 0.5", "Illegal fix tbbm/contacts command: young is required"),
    ("fix c all tbbm/contacts young 1e9 poisson 0.7 friction 0.5",
     "Illegal fix tbbm/contacts command: poisson 0.7 (contact.poisson = 0.7: must be in [0, 0.5))"),
    ("fix c all tbbm/contacts young 1e9 poisson 0.3 friction 0.5 max_contacts 0",
     "Illegal fix tbbm/contacts command: max_contacts 0 must be a whole number in [1, 64]"),
    ("fix c all tbbm/contacts young 1e9 poisson 0.3 friction 0.5 bonds lf",
     "Illegal fix tbbm/contacts command: bonds lf is a fix tbbm/leapfrog, not bond/timoshenko"),
    (f"fix p all tbbm/plane {_PLANE} bogus 1", "Illegal fix tbbm/plane command: unknown keyword bogus"),
    ("fix p all tbbm/plane point 0 0 0 normal 0 0", "Illegal fix tbbm/plane command: normal needs 3 values"),
    (f"fix p all tbbm/plane {_PLANE.replace('point 0 0 0 ', '')}", "Illegal fix tbbm/plane command: point is required"),
    (f"fix p all tbbm/plane {_PLANE.replace('normal 0 0 1', 'normal 0 0 0')}", "Illegal fix tbbm/plane command: normal 0 0 0 has no direction"),
    (f"fix p all tbbm/plane {_PLANE} force 1 mass 1 force_ramp -1", "Illegal fix tbbm/plane command: force_ramp -1 must be >= 0 (s)"),
    (f"fix p all tbbm/plane {_PLANE} force_ramp 0.01", "Illegal fix tbbm/plane command: force_ramp needs force"),
    (f"fix p all tbbm/plane {_PLANE} restitution 0",
     "Illegal fix tbbm/plane command: restitution 0 (plane.restitution = 0: must be in (0, 1])"),
    (f"fix p all tbbm/plane {_PLANE.replace('poisson 0.3 particle', 'poisson 0.5 particle')}",
     "Illegal fix tbbm/plane command: poisson 0.5 (plane.plane_poisson = 0.5: must be in [0, 0.5))"),
])
def test_contact_styles_stop_with_an_error_naming_the_keyword(tmp_path, fix_line, message):
    """fix tbbm/contacts and fix tbbm/plane: a bad keyword or value stops LIGGGHTS naming it; values the
    core refuses carry the core's ParameterError text."""
    with pytest.raises(RuntimeError) as err:
        liggghts_engine.run_deck(_contact_deck(tmp_path, fix_line))
    assert message in str(err.value)


def _press_deck(work, restart_at=None, steps=6000, processors=None):
    """Five spheres between two platens (fix tbbm/plane, the top one also sliding along x), contacts by fix
    tbbm/contacts, two bonds (one between overlapping particles) that break in compression half-way: contacts
    of never-bonded pairs, of broken bonds and skipped intact overlapping bonds, sliding, spin (rolling
    friction), all within 6000 steps. restart_at: write_restart, `clear`, read_restart there."""
    work.mkdir(parents=True, exist_ok=True)
    atoms = [(1, 1.0e-3, 0.0, 0.0, 1.0e-3), (2, 1.0e-3, 0.25e-3, 0.1e-3, 2.98e-3), (3, 0.9e-3, -0.2e-3, 0.3e-3, 4.9e-3),
             (4, 1.0e-3, 0.1e-3, -0.2e-3, 6.70e-3), (5, 0.8e-3, 1.82e-3, 0.0, 0.85e-3)]
    vel = {1: (0, 0, 0, 5, -3, 2), 2: (0.001, 0, 0, 0, 8, 0), 3: (0, -0.002, 0, -4, 0, 6), 4: (0, 0, -0.001, 1, 1, 1),
           5: (0, 0, 0, 0, 0, -7)}
    lines = ["press", "", "5 atoms", "1 atom types", "-0.005 0.005 xlo xhi", "-0.005 0.005 ylo yhi",
             "-0.002 0.010 zlo zhi", "", "Atoms", ""]
    lines += [f"{t} 1 {2 * r!r} 2500 {x!r} {y!r} {z!r}" for t, r, x, y, z in atoms]
    lines += ["", "Velocities", ""] + [f"{t} " + " ".join(repr(float(c)) for c in vel[t]) for t, *_ in atoms]
    (work / "data.press").write_text("\n".join(lines) + "\n")
    (work / "pairs.txt").write_text("2 3\n3 4\n")
    material = "particle_young 1e8 particle_poisson 0.25 friction 0.8 restitution 1e-4 young 2e8 poisson 0.3"
    fixes = ["pair_style none", "timestep 1e-6",
             "fix c all tbbm/contacts young 1e8 poisson 0.25 friction 0.5 rolling_friction 0.3 restitution 0.5 bonds b",
             f"fix bot all tbbm/plane point 0 0 0 normal 0 0 1 velocity 0 0 0.02 {material}",
             f"fix top all tbbm/plane point 0 0 7.75e-3 normal 0 0 -1 velocity 0.005 0 -0.02 {material}",
             "fix b all bond/timoshenko young 1e8 poisson 0.25 pairs pairs.txt compressive_strength 2e4 id_offset -1 "
             "local_every 0",
             "fix lf all tbbm/leapfrog damping 0 bonds b every 1000",
             "thermo_style custom step f_c[1] f_c[2] f_c[3] f_c[4] f_b[3] f_bot[3] f_top[3]", "thermo 500"]
    head = ["units si", "atom_style sphere", "atom_modify map array sort 0 0.0"]
    comm = ["communicate single cutoff 0.006 vel yes", "newton off", ]
    neigh = ["neighbor 1e-4 bin", "neigh_modify delay 0"]
    d = head + comm + ["boundary f f f"] + ([f"processors {processors}"] if processors else []) + ["read_data data.press"]
    d += neigh + fixes
    if restart_at is None:
        d += [f"run {steps}"]
    else:
        d += [f"run {restart_at}", "write_restart press.restart", "clear"] + head + ["read_restart press.restart"]
        d += comm + neigh + fixes + [f"run {steps - restart_at}"]
    d += ["fix_modify lf write state.txt", "fix_modify b write bonds.txt"]
    (work / "in.press").write_text("\n".join(d) + "\n")
    return work / "in.press"


def _thermo(work):
    text = (work / "log.liggghts").read_text(errors="replace").splitlines()
    k = next(i for i, line in enumerate(text) if line.split()[:1] == ["Step"])
    rows = []
    for line in text[k + 1:]:
        w = line.split()
        if not w or not w[0].isdigit():
            break
        rows.append([float(x) for x in w])
    return np.array(rows)


def test_contacts_and_platens_restart_and_mpi_equal_the_straight_run(tmp_path):
    """fix tbbm/contacts and fix tbbm/plane (with the bonds and the integrator): a run with write_restart /
    `clear` / read_restart at step 2500 (a broken bond's contact, sliding, in progress), serially and with
    the continuation and the first part on 2 ranks (1 x 1 x 2: the column crosses the processor boundary),
    ends in the uninterrupted serial run's state bit for bit. The run does what it is meant to exercise."""
    straight = _press_deck(tmp_path / "straight")
    liggghts_engine.run_deck(straight)
    th = _thermo(straight.parent)  # step contacts broken_bond_contacts skipped_intact sliding broken f_bot f_top
    assert th[0, 3] == 1            # the overlapping intact bond: no contact force
    assert th[:, 1].max() >= 3 and th[:, 2].max() >= 2 and th[:, 4].max() >= 1 and th[-1, 5] == 2
    assert th[-1, 6] < 0 < th[-1, 7]  # the platens are pushed apart
    ref_state = (straight.parent / "state.txt").read_text().splitlines()[1:]
    ref_bonds = (straight.parent / "bonds.txt").read_text().splitlines()[1:]
    for name, np_, procs in (("restart", 1, None), ("restart_mpi", 2, "1 1 2")):
        deck = _press_deck(tmp_path / name, restart_at=2500, processors=procs)
        proc = liggghts_engine.run_deck(deck, np_=np_)
        if np_ == 2:
            assert "1 by 1 by 2 MPI processor grid" in proc.stdout and "1 across processors" in proc.stdout
        assert (deck.parent / "state.txt").read_text().splitlines()[1:] == ref_state, name
        assert (deck.parent / "bonds.txt").read_text().splitlines()[1:] == ref_bonds, name


def test_a_restart_of_the_contacts_before_the_rolling_moment_is_refused(tmp_path):
    """A restart file whose fix tbbm/contacts records have the layout before the rolling moment (partner tag and
    4 properties: 5 values per contact) stops read_restart's run with a message saying so, rather than reading
    shifted records; another unknown size is refused naming both sizes. The old file is made from a new one by
    setting the record size its global restart data states (max_contacts 16, record size 8)."""
    import struct

    first = _press_deck(tmp_path / "write", restart_at=None, steps=2500)
    text = first.read_text().replace("fix_modify lf write state.txt", "write_restart press.restart")
    first.write_text(text)
    liggghts_engine.run_deck(first)
    data = (first.parent / "press.restart").read_bytes()
    layout = struct.pack("<dd", 16.0, 8.0)
    assert data.count(layout) == 1
    for size, message in ((5.0, "restart file written before the contacts' rolling moment"),
                          (6.0, "another contact record layout (6 values per contact, this build's are 8)")):
        work = tmp_path / f"read{int(size)}"
        deck = _press_deck(work, restart_at=10, steps=20)
        lines = deck.read_text().splitlines()
        k = lines.index("write_restart press.restart")
        deck.write_text("\n".join(lines[k + 2:]) + "\n")  # from `clear` on: read the edited file, continue
        (work / "press.restart").write_bytes(data.replace(layout, struct.pack("<dd", 16.0, size)))
        with pytest.raises(RuntimeError) as err:
            liggghts_engine.run_deck(deck)
        assert message in str(err.value)


def test_stock_liggghts_with_preload_library(tmp_path):
    """The LD_PRELOAD variant: Debian's unmodified /usr/bin/liggghts knows the style."""
    if not liggghts_engine.PRELOAD.exists():
        pytest.skip("preload library not built")
    deck = _deck(tmp_path, "young 1e9 poisson 0.3 radius 0.2")
    proc = subprocess.run(["/usr/bin/liggghts", "-in", deck.name], cwd=tmp_path, capture_output=True, text=True,
                          errors="replace", env={"LD_PRELOAD": str(liggghts_engine.PRELOAD), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stdout[-2000:]
    assert "1 bonds created" in proc.stdout


def test_bonded_pairs_get_no_contact():
    """Contacts on: the deck uses fix tbbm/contacts (the core's Hertz-Mindlin, none on intact bonded
    pairs), not LIGGGHTS's granular pair style. Two bonded particles with a gap, and two that overlap
    by 0.1 mm: the bond carries the pair alone in both, so LIGGGHTS equals the reference (before, with
    `pair gran model hertz`, the overlapping pair also got the pair style's Hertz force: 5.50 N
    against the bond's 0.62 N)."""
    def two(gap):
        return scene_from_dict({
            "simulation": {"steps": 200, "dt": 1e-7, "contacts": "on"},
            "bond": {"young": 1e8, "poisson": 0.3, "pairs": [[0, 1]]},
            "particle_material": {"density": 2500.0, "young": 1e8, "poisson": 0.3, "restitution": 0.9},
            "particles": [{"pos": [0, 0, 0], "radius": 0.01, "velocity": [0.01, 0, 0]},
                          {"pos": [0.02 + gap, 0, 0], "radius": 0.01, "velocity": [-0.01, 0, 0]}],
            "output": {"every": 50}})
    for gap in (1e-4, -1e-4):
        scene = two(gap)
        ref, lig = reference.run(scene), liggghts_engine.run(scene)
        assert lig["particles"][0]["force"] == pytest.approx(ref["particles"][0]["force"], rel=1e-12, abs=1e-12), gap
        assert abs(ref["particles"][0]["force"][0]) > 0.1
        assert lig["energy"]["contact"] == ref["energy"]["contact"] == 0.0


def test_prepare_raises_the_reference_scene_errors():
    data = chain_data()
    data["bond"]["poisson"] = 0.7
    with pytest.raises(SceneError, match="bond.poisson"):
        liggghts_engine.prepare(scene_from_dict(data))


def _flyers_deck(work, skin=None, neigh_every=1, processors=None, steps=2000):
    """400 spheres flying at a rising floor and at a falling tilted plane from up to 12 radii away, most
    of them outside the first candidate lists, fast sideways (they cross the middle of the box: atoms
    migrate between 2 ranks), no gravity, nothing but the planes (fix nve/sphere moves them).
    skin: the planes' skin keyword (None: the default); neigh_every: neigh_modify every (2: the
    displacement is measured instead of bounded by LIGGGHTS's own check)."""
    work.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(23)
    n_hat = np.array([0.3, 0.0, -0.95])
    n_hat /= np.linalg.norm(n_hat)
    top = np.array([0.0, 0.0, 0.06])
    atoms, vel = [], []
    for i in range(20):
        for j in range(20):
            t = len(atoms) + 1
            r = 1e-3 * (1 + 0.3 * rng.uniform(-1, 1))
            x, y = -0.038 + 0.004 * i, -0.038 + 0.004 * j
            h = r * rng.uniform(0.999, 12)  # centre height above the plane it flies at
            side = rng.uniform(-3, 3, 2)
            if (i + j) % 2:
                atoms.append((t, r, x, y, h))
                v = (side[0], side[1], -rng.uniform(0, 4))
            else:  # (p - top) . n = h with p = (x, y, z)
                z = top[2] + (h - n_hat[0] * x - n_hat[1] * y) / n_hat[2]
                atoms.append((t, r, x, y, z))
                v = tuple(np.array([side[0], side[1], 0.0]) - rng.uniform(0, 4) * n_hat)
            vel.append((t, *v, *rng.uniform(-50, 50, 3)))
    lines = ["flyers", "", f"{len(atoms)} atoms", "1 atom types", "-0.05 0.05 xlo xhi", "-0.05 0.05 ylo yhi",
             "-0.02 0.09 zlo zhi", "", "Atoms", ""]
    lines += [f"{t} 1 {2 * r!r} 2700 {x!r} {y!r} {z!r}" for t, r, x, y, z in atoms]
    lines += ["", "Velocities", ""] + [" ".join([str(t)] + [repr(float(c)) for c in rest]) for t, *rest in vel]
    (work / "data.flyers").write_text("\n".join(lines) + "\n")
    material = "young 2e11 poisson 0.3 particle_young 7e10 particle_poisson 0.25 friction 0.4 restitution 0.6"
    extra = "" if skin is None else f" skin {skin!r}"
    d = ["units si", "atom_style sphere", "atom_modify map array sort 0 0.0",
         "communicate single cutoff 0.004 vel yes", "newton off", "boundary f f f"]
    d += [f"processors {processors}"] if processors else []
    d += ["read_data data.flyers", "neighbor 2e-4 nsq", f"neigh_modify every {neigh_every} delay 0 check yes",
          "pair_style none", "timestep 5e-7",
          f"fix bot all tbbm/plane point 0 0 0 normal 0 0 1 velocity 0.02 0 0.5 {material} file bot.txt every 1{extra}",
          f"fix top all tbbm/plane point {top[0]!r} {top[1]!r} {top[2]!r} normal {n_hat[0]!r} {n_hat[1]!r} {n_hat[2]!r} "
          f"velocity 0 0.01 -0.5 {material} file top.txt every 1{extra}",
          "fix lf all tbbm/leapfrog damping 0 every 1000",
          "thermo_style custom step f_bot[4] f_top[4] f_bot[11] f_top[11]", "thermo 100",
          f"run {steps}", "fix_modify lf write state.txt"]
    (work / "in.flyers").write_text("\n".join(d) + "\n")
    return work / "in.flyers", atoms, vel


def test_plane_candidate_list_changes_no_bit(tmp_path):
    """fix tbbm/plane's candidate list (keyword skin): spheres flying at a floor and at a tilted plane
    from outside the first lists touch them, and the default skin, skins of 1e-5 m and 1.5e-4 m
    (around half the neighbor skin) and the default with the displacement measured (neigh_modify
    every 2) give the rows
    (force on each plane, contacts, each step) and the final state of skin 0 (every atom every step)
    bit for bit; on 2 ranks (atoms migrating) the final state too. The lists are rebuilt."""
    def run(name, np_=1, **kw):
        deck, atoms, vel = _flyers_deck(tmp_path / name, **kw)
        liggghts_engine.run_deck(deck, np_=np_)
        th = _thermo(deck.parent)
        rows = [(deck.parent / f).read_text().splitlines()[1:] for f in ("bot.txt", "top.txt")]
        return (deck.parent / "state.txt").read_text().splitlines()[1:], rows, th, atoms, vel

    every, every_rows, th0, atoms, vel = run("skin0", skin=0.0)
    assert th0[-1, 3] == 0 and th0[-1, 4] == 0  # no list, no rebuild
    # spheres that started more than 2 r_min from the floor (outside any default list) and bounced off it
    state = {int(w[0]): [float(c) for c in w[1:]] for w in (line.split() for line in every if line[:1] != "#")}
    r_min = min(a[1] for a in atoms)
    far_bounced = [a[0] for a, v in zip(atoms, vel) if v[3] < 0 and a[4] - a[1] > 2 * r_min and state[a[0]][5] > 0]
    assert len(far_bounced) > 20, len(far_bounced)
    for rows in every_rows:  # both planes touched, by many atoms in the run
        assert sum(int(line.split()[4]) for line in rows) > 200
    # 1e-5 m: below half the neighbor skin, rebuilt every step; 1.5e-4 m: just above it, rebuilt at
    # neighbor builds and after the planes' travel used up the rest
    for name, kw in (("default", {}), ("tiny", dict(skin=1e-5)), ("near", dict(skin=1.5e-4)), ("measured", dict(neigh_every=2))):
        mine, rows, th, _, _ = run(name, **kw)
        assert mine == every, name
        assert rows == every_rows, name
        assert th[-1, 3] > 1 and th[-1, 4] > 1, (name, th[-1])
    mine, _, th, _, _ = run("mpi", np_=2, processors="2 1 1")
    assert mine == every
    assert th[-1, 3] > 2  # both ranks' lists rebuilt
