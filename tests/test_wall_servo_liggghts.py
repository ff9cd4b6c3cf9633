"""Force-driven walls, walls that carry node sets and walls that touch only grains on the LIGGGHTS host
(fix tbbm/plane's force, carry and group; tbbm.hosts.liggghts writes them from the resolved [[walls]]):
scenes/triaxial/servo-column.toml against the reference engine on 1 and 2 ranks, restarts in the middle
of the drive and after it, restart files written before the drive, the fix's keyword errors. The LIGGGHTS
runs are skipped when the launcher is not built (make -C liggghts_style); the deck check needs none.

Measured (servo-column: 7 particles, 5 bonds, 2123 steps of 9.42e-6 s, record rows 0, 1000, 2000, 2123):
- the walls' and grains' records (bottom_force, top_force, gap, tube_top_z) equal the reference's bit for
  bit up to step 1000 and to 2.5e-12 at the static end (the plane force is Hertz on a 1e-16 m round-off
  of the gap where the driven wall stopped);
- tube_force (the chain's axial reaction at its carried end): 3.7e-8 at step 1000, 1.9e-12 at the end.
  At step 1000 the chain's two free nodes still chatter under the non-viscous damping (alpha 0.7, its
  sign switching on round-off): the C++ core's bond forces differ from NumPy's by an ulp from step 2
  on, and the difference grows about tenfold per 100 steps until the wall stops; moving the initial z of
  a free chain node by one ulp moves the reference's own tube_force at step 1000 by 1.8e-9;
- 2 ranks (1 x 1 x 2: the top wall's particle and carried node on rank 1, the rows written by rank 0)
  give the 1-rank records bit for bit;
- energies (time series, both rank counts): every column within 2.7e-12 of the external work (1.8e-3 J).
"""
from __future__ import annotations

import math
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest

import tbbm.reference.engine as reference
from tbbm.hosts import liggghts as liggghts_engine
from tbbm.scene import load_scene
from run_tables import read_table, relative_difference

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenes" / "triaxial" / "servo-column.toml"

_available, _why = liggghts_engine.launcher_available()
# the module's runs include one on 2 ranks: the file runs in the two-core pass of make test
pytestmark = pytest.mark.two_cores


def needs_liggghts(test):
    """Marks a test that runs LIGGGHTS: marker liggghts, skipped without the launcher."""
    skip = pytest.mark.skipif(not _available, reason=_why or "LIGGGHTS launcher not built (make -C liggghts_style)")
    return pytest.mark.liggghts(skip(test))


#: the hosts' agreement with the reference: the same leap-frog, bond, plane and wall-drive arithmetic, only
#: the order of the force sums (and the C++ core's against NumPy's roundings) differ: round-off, amplified
#: by the contact stiffness at the static end to 2.5e-12 (measured); 1e-9 leaves 400 times that
TOL = 1e-9
#: tube_force while the top wall is driven: the chain's free nodes chatter under the damping, where the
#: reference's own result moves by 1.8e-9 for a one-ulp change of one initial coordinate (measured: 3.7e-8)
CHATTER_TOL = 1e-6


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The scene on the reference and on LIGGGHTS with 1 and 2 ranks (OUT folders by name)."""
    if not _available:
        pytest.skip(_why)
    base = tmp_path_factory.mktemp("servo")
    scene = load_scene(SCENE)
    summaries = {"ref": reference.run(scene, out=base / "ref", progress=False)}
    summaries["np1"] = liggghts_engine.run(scene, out=base / "np1", np=1, progress=False)
    summaries["np2"] = liggghts_engine.run(scene, out=base / "np2", np=2, processors="1 1 2", progress=False)
    return scene, base, summaries


# --------------------------------------------------------------------------------- the deck (no LIGGGHTS)

def test_deck_gives_the_walls_their_groups_force_and_carried_nodes(tmp_path):
    """Both walls touch the grains only (a group of atoms 1-3 they share), each carries its end of the
    chain (atom 4 the bottom, 7 the top); the top one is driven by 20 N with the particles' total mass,
    until 0.015 s, damped as the particles; the bottom one keeps its prescribed velocity."""
    scene = load_scene(SCENE)
    deck = liggghts_engine.export(scene, tmp_path)[0].read_text().splitlines()
    assert "group touch0 id 1 2 3" in deck
    assert "group carry0 id 4" in deck and "group carry1 id 7" in deck
    w0 = next(line for line in deck if line.startswith("fix w0 "))
    w1 = next(line for line in deck if line.startswith("fix w1 "))
    assert w0.startswith("fix w0 touch0 tbbm/plane ") and w1.startswith("fix w1 touch0 tbbm/plane ")
    bottom, top = w0.split(), w1.split()
    assert bottom[bottom.index("carry") + 1] == "carry0" and "force" not in bottom

    def value(key):
        return top[top.index(key) + 1]
    assert float(value("force")) == 20.0 and float(value("mass")) == float(np.sum(scene.mass))
    assert float(value("force_until")) == 0.015 and float(value("damping")) == 0.7
    assert value("damping_until") == "inf" and value("carry") == "carry1"
    # walls that may touch every particle keep the group all (the committed example decks are unchanged)
    assert all(" all tbbm/plane " in line
               for line in liggghts_engine.export(load_scene(ROOT / "scenes" / "uniaxial" / "case48-tiny.toml"),
                                                  tmp_path / "u")[0].read_text().splitlines()
               if line.startswith("fix w"))


# ------------------------------------------------------------------------- against the reference engine

@pytest.mark.parametrize("ranks", ["np1", "np2"])
@needs_liggghts
def test_records_equal_the_reference(runs, ranks):
    """records.csv of LIGGGHTS equals the reference's at every row within TOL (tube_force within
    CHATTER_TOL while the top wall is driven, see the module's measurements), and the reference ends
    where the column carries the 20 N and the chain is shortened by the top wall's travel."""
    scene, base, _ = runs
    cols, ref = read_table(base / "ref" / "records.csv")
    got_cols, got = read_table(base / ranks / "records.csv")
    assert got_cols == cols and got.shape == ref.shape
    assert got[:, 0].tolist() == ref[:, 0].tolist() == [0, 1000, 2000, 2123]
    driven_until = next(w["force_until"] for w in scene.walls if w["force"] is not None)
    for c, name in enumerate(cols):
        for r in range(len(ref)):
            tol = CHATTER_TOL if name == "tube_force" and ref[r, 1] < driven_until else TOL
            assert relative_difference(ref[r, c], got[r, c]) <= tol, (name, int(ref[r, 0]), ref[r, c], got[r, c])
    last = dict(zip(cols, ref[-1]))
    assert last["bottom_force"] == pytest.approx(20.0, rel=1e-9)
    assert last["gap"] == pytest.approx(0.029873585227519577, rel=1e-12)
    assert last["tube_top_z"] == pytest.approx(-1.2641477248e-4, rel=1e-9)
    assert last["tube_force"] == pytest.approx(-1.3238124017660389, rel=1e-9)


@needs_liggghts
def test_two_ranks_give_one_ranks_records_and_split_the_walls(runs):
    """1 x 1 x 2 ranks: the top wall's particle and its carried node live on rank 1 while rank 0 writes the
    wall's rows, so the drive needs the push of every rank; the records are the 1-rank run's bit for bit
    (one particle touches each wall: the rank sums add zeros)."""
    _, base, _ = runs
    stdout = (base / "np2" / "liggghts" / "liggghts_stdout.txt").read_text()
    assert "1 by 1 by 2 MPI processor grid" in stdout
    assert np.array_equal(read_table(base / "np1" / "records.csv")[1], read_table(base / "np2" / "records.csv")[1])


@needs_liggghts
def test_energies_equal_the_reference(runs):
    """The driven wall's push at the velocity it moves with (external work) and the dissipation (no damping
    loss on the carried nodes' blocked components), at every time-series row, to TOL of the external work."""
    _, base, summaries = runs
    scale = abs(summaries["ref"]["energy"]["external_work"])
    assert scale > 1e-3
    ref = np.array(summaries["ref"]["_timeseries"].rows, float)
    for ranks in ("np1", "np2"):
        got = np.array(summaries[ranks]["_timeseries"].rows, float)
        assert got.shape == ref.shape
        for c in range(2, 7):  # kinetic, bond, contact, dissipated, external work
            assert np.abs(got[:, c] - ref[:, c]).max() <= TOL * scale, (ranks, c)
        for key in ("dissipated", "external_work", "bond", "contact"):
            assert summaries[ranks]["energy"][key] == pytest.approx(summaries["ref"]["energy"][key], abs=TOL * scale)


# ------------------------------------------------------------------------------------------- restarts

def _plane_record(fix_id: str) -> bytes:
    """The head of fix tbbm/plane's global record in a restart file: ID, style, size of this layout."""
    def text(s: str) -> bytes:
        return struct.pack("<i", len(s) + 1) + s.encode() + b"\0"
    return text(fix_id) + text("tbbm/plane") + struct.pack("<i", 72)


def _as_before_the_drive(data: bytes, fix_id: str) -> bytes:
    """The restart file with fix_id's global record as written before the drive: the point only."""
    head = _plane_record(fix_id)
    assert data.count(head) == 1
    k = data.index(head) + len(head)
    values = struct.unpack("<9d", data[k:k + 72])
    assert math.isnan(values[0]) and values[1] == 2.0  # this build's layout
    return data[:k - 4] + struct.pack("<i", 24) + struct.pack("<3d", *values[2:5]) + data[k + 72:]


@needs_liggghts
def test_restart_during_and_after_the_drive_equals_the_straight_run(runs, tmp_path):
    """write_restart / `clear` / read_restart while the top wall is driven (step 300, moving) and after
    force_until (step 1700): the straight run's records bit for bit, serially and continued on 2 ranks.
    A restart file whose planes' records hold the point only (written before the drive): the prescribed
    bottom wall continues from it exactly, the driven top wall refuses it."""
    scene, base, summaries = runs
    straight = np.array(summaries["np1"]["_records"])
    for at in (300, 1700):
        for np_ in (1, 2):
            again = liggghts_engine.run(scene, out=tmp_path / f"at{at}_np{np_}", restart_at=at, np=np_, progress=False)
            assert np.array_equal(np.array(again["_records"]), straight), (at, np_)
    work = tmp_path / "at300_np1" / "liggghts"
    deck = work.joinpath("in.tbbm").read_text().splitlines()
    k = deck.index("write_restart restart.tbbm")
    final = (base / "np1" / "liggghts" / "state.txt").read_text().splitlines()
    for fix_id, refused in (("w0", False), ("w1", True)):
        old = tmp_path / f"old_{fix_id}"
        shutil.copytree(work, old)
        for name in ("state.txt", "bonds.txt", "wall0.txt", "wall1.txt", "positions.dump"):
            (old / name).unlink()
        (old / "restart.tbbm").write_bytes(_as_before_the_drive((work / "restart.tbbm").read_bytes(), fix_id))
        (old / "in.tbbm").write_text("\n".join(deck[k + 2:]) + "\n")  # from `clear` on: read it, continue
        if refused:
            with pytest.raises(RuntimeError) as err:
                liggghts_engine.run_deck(old / "in.tbbm")
            assert "restart file written before force-driven planes" in str(err.value)
        else:
            liggghts_engine.run_deck(old / "in.tbbm")
            assert (old / "state.txt").read_text().splitlines()[1:] == final[1:]


# ----------------------------------------------------------------------------------------- bad input

def _plane_deck(tmp_path: Path, plane: str) -> Path:
    deck = tmp_path / "in.bad"
    deck.write_text("\n".join([
        "atom_style sphere", "atom_modify map array sort 0 0.0", "communicate single vel yes", "newton off",
        "boundary m m m", "region box block -1 3 -1 1 -1 1", "create_box 1 box",
        "create_atoms 1 single 0 0 0", "create_atoms 1 single 1 0 0", "set atom * diameter 1.0 density 1000",
        "group end id 2", "pair_style none", "fix lf all tbbm/leapfrog", f"fix p all tbbm/plane {plane}",
        "run 1"]) + "\n")
    return deck


_PLANE = "point 0 0 -1 normal 0 0 1 young 1e9 poisson 0.3 particle_young 1e9 particle_poisson 0.3 friction 1"


@needs_liggghts
@pytest.mark.parametrize("extra, message", [
    ("force", "force needs 1 value"),
    ("force -1 mass 1", "force -1 must be >= 0 (N)"),
    ("force abc mass 1", "force abc is not a finite number"),
    ("force 20", "force needs mass"),
    ("force 20 mass 0", "mass 0 must be > 0 (kg)"),
    ("force 20 mass 1 force_until -1", "force_until -1 must be >= 0 (s)"),
    ("force 20 mass 1 force_until soon", "force_until soon is not a number"),
    ("force 20 mass 1 damping 1", "damping 1 must be in [0, 1)"),
    ("force 20 mass 1 damping_until -2", "damping_until -2 must be >= 0 (s)"),
    ("mass 1", "mass needs force"),
    ("damping 0.5", "damping needs force"),
    ("carry nowhere", "carry nowhere is not a group ID"),
])
def test_bad_drive_and_carry_values_name_the_keyword(tmp_path, extra, message):
    """fix tbbm/plane's drive and carry keywords: a bad value stops LIGGGHTS naming the keyword."""
    with pytest.raises(RuntimeError) as err:
        liggghts_engine.run_deck(_plane_deck(tmp_path, f"{_PLANE} {extra}"))
    assert "Illegal fix tbbm/plane command: " + message in str(err.value)


@needs_liggghts
def test_carry_needs_a_plane_along_an_axis(tmp_path):
    """A carried atom gets one velocity component, the plane's along its axis: an oblique plane is refused."""
    with pytest.raises(RuntimeError) as err:
        liggghts_engine.run_deck(_plane_deck(tmp_path, _PLANE.replace("normal 0 0 1", "normal 0 1 1") + " carry end"))
    assert "Illegal fix tbbm/plane command: carry end needs a normal along x, y or z" in str(err.value)
