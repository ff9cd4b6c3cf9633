"""Structures in LIGGGHTS: every structure case of tbbm.cases.structures run by Debian's LIGGGHTS with the
project's fixes (several bond sections through fix bond/timoshenko's sections file, supports as blocked
components of fix tbbm/leapfrog, dead, ramped and follower loads as fix tbbm/load, the static stop on the
structures' unbalanced-load ratio with moments, no contacts inside a member through fix tbbm/contacts's
member_types, hinges as released end moments named in the pairs file), each at its goal; beside the
reference engine on the linear cases and the hinge; on 2 processors bit for bit as on 1 with a follower
pressure; the committed portal deck. Skipped when the launcher is not built.

Tolerance of the cross-engine checks, 1e-9, as for YADE (tests/test_structures_yade.py): the same
leap-frog, damping, bond law (NumPy against the C++ core) and loads, to the same static stop (ratio 1e-13
for the comparison); they differ by round-off (the core's fused multiply-adds, summation order) that the
damping's sign switches turn into slightly different paths to the same fixed point.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tbbm.cases import structures as S
from tbbm.hosts import HostFailed
from tbbm.hosts import liggghts as liggghts_engine
from tbbm.reference import engine as reference
from tbbm.scene import load_scene, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "liggghts_style" / "examples"
SEED = 20140312
CROSS_ENGINE = 1e-9
TIGHT_STATIC = 1e-13
# the plate's small membrane forces end 1.2e-9 of the largest bond load apart (path dependence of the
# incremental law, as on YADE): bond loads to 1e-8
BOND_FORCES = 1e-8
_available, _why = liggghts_engine.launcher_available()
pytestmark = [pytest.mark.liggghts,
              pytest.mark.skipif(not _available, reason=_why or "LIGGGHTS launcher not built (make -C liggghts_style)")]


def check(result):
    assert result["engine"] == "liggghts"
    assert result["rel_error"] <= result["goal"], result


# --- the linear cases: the goal on LIGGGHTS, and LIGGGHTS = reference to 1e-9 ---------------------------------

@pytest.mark.parametrize("name", ["deep-cantilever", "portal", "ring", "plate-square-ss"])
def test_linear_structure_scene_agrees_across_engines(tmp_path, name):
    """The committed scene on LIGGGHTS and on the reference: LIGGGHTS meets the scene's [[expect]] (the
    closed forms), and the final states agree: every position within 1e-9 of the structure's size, every
    reaction record within 1e-9 of its value, every bond's local end loads within BOND_FORCES of the
    largest; member_forces.csv has the reference's columns and rows."""
    scene = load_scene(ROOT / "scenes" / "structures" / f"{name}.toml")
    scene.simulation["static_tolerance"] = TIGHT_STATIC
    g = liggghts_engine.run(scene, out=tmp_path / "liggghts", progress=False)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert g["status"] == r["status"] == "static"
    assert g["expect"] and all(e["ok"] for e in g["expect"]), g["expect"]
    pg = np.array([p["pos"] for p in g["particles"]])
    pr = np.array([p["pos"] for p in r["particles"]])
    size = float(np.max(np.ptp(pr, axis=0)))
    assert np.max(np.abs(pg - pr)) <= CROSS_ENGINE * size, np.max(np.abs(pg - pr)) / size
    fg = np.array([b["force_local"] for b in g["bonds"]])
    fr = np.array([b["force_local"] for b in r["bonds"]])
    assert np.max(np.abs(fg - fr)) <= BOND_FORCES * np.max(np.abs(fr)), np.max(np.abs(fg - fr)) / np.max(np.abs(fr))
    for rec in scene.records:
        if rec["kind"] in ("reaction", "node_rotation"):
            a, b = g["records"][rec["name"]]["final"], r["records"][rec["name"]]["final"]
            assert abs(a - b) <= CROSS_ENGINE * max(abs(b), 1e-300), (rec["name"], a, b)
    lg = (tmp_path / "liggghts" / "member_forces.csv").read_text().splitlines()
    lr = (tmp_path / "reference" / "member_forces.csv").read_text().splitlines()
    assert lg[0] == lr[0] and len(lg) == len(lr)


@pytest.mark.parametrize("slenderness", [1.0, 2.0])
def test_deep_cantilever_on_liggghts(slenderness):
    """Goal 1e-6 (GOALS); the root reaction balances the load."""
    result = S.deep_cantilever(liggghts_engine, slenderness=slenderness)
    check(result)
    assert abs(result["reaction_over_load"] - 1.0) < 1e-9


def test_portal_random_k_two_sections_on_liggghts():
    """Goal 0.5 %; k from [0.1, 10] (log-uniform): the beam's section (line 1 of the sections file)
    differs from the columns'."""
    k = float(10 ** np.random.default_rng(SEED + 7).uniform(-1, 1))
    print(f"seed {SEED + 7}: k = {k:.6g}")
    check(S.portal(liggghts_engine, k=k))


@pytest.mark.parametrize("shape", ["square-ss", "circle-clamped", "circle-ss"])
def test_plates_on_liggghts(shape):
    """Goal 5 % of the plate series; the lattice section derived in closed form (docs/structures.md)."""
    check(S.plate(liggghts_engine, shape=shape))


# --- the large-deflection and dynamic cases ------------------------------------------------------------------------

def test_elastica_random_alpha_on_liggghts():
    """Goal: drop and shortening within 0.005 L, rotation 0.5 %; alpha from [0.5, 20], N = 20, L/d = 40."""
    alpha = float(np.random.default_rng(SEED + 8).uniform(0.5, 20.0))
    print(f"seed {SEED + 8}: alpha = {alpha:.6g}")
    check(S.elastica(liggghts_engine, alpha=alpha))


def test_roll_up_on_liggghts():
    """Goal 1 % of L: 20 bonds close into a circle under a dead tip moment M = 2 pi EI/L (fix tbbm/load)."""
    check(S.roll_up(liggghts_engine))


def test_ring_buckling_follower_line_load_on_liggghts():
    """Goal 2 % of 3 EI/R^3 (Southwell rule of the case): the follower line load as fix tbbm/load."""
    check(S.ring_buckling(liggghts_engine))


def test_membrane_follower_pressure_on_liggghts():
    """Goal 3 % of Hencky's membrane: the follower pressure on the lattice's triangles."""
    check(S.membrane(liggghts_engine))


def test_cantilever_vibration_on_liggghts():
    """Goal 0.5 % of Timoshenko beam theory's first frequency, undamped, L/d = 20."""
    check(S.cantilever_vibration(liggghts_engine, slenderness=20.0))


def test_grains_rest_on_the_beam_on_liggghts():
    """Goal 1 %: balls (a random count in [1, 9]) resting on a clamped-clamped beam: fix tbbm/contacts
    carries their weight into the supports (none among the beam's own particles: member_types), no ball
    goes through."""
    grains = int(np.random.default_rng(SEED + 9).integers(1, 10))
    print(f"seed {SEED + 9}: grains = {grains}")
    result = S.grains_on_beam(liggghts_engine, grains=grains)
    check(result)
    assert result["grains_above_beam"] and result["sag_m"] < 0


# --- processors, the committed deck, bad input -------------------------------------------------------------------

def test_two_processors_give_one_processors_membrane_bit_for_bit(tmp_path):
    """The membrane under its follower pressure (the case's scene, 2 x 1 x 1 processors) ends in the same
    state as on 1 processor, every bit: fix tbbm/load gathers its nodes and every processor computes the
    whole load in the file's order, the bonds are computed identically on both sides of a processor
    boundary, the sums of the ratio come from fixed per-atom orders."""
    one = S.membrane(liggghts_engine.on_ranks(1), out=tmp_path / "np1")
    two = S.membrane(liggghts_engine.on_ranks(2), out=tmp_path / "np2")
    check(one)
    assert one["steps"] == two["steps"] and one["value"] == two["value"]
    s1 = (tmp_path / "np1" / "liggghts" / "state.txt").read_text().splitlines()[1:]
    s2 = (tmp_path / "np2" / "liggghts" / "state.txt").read_text().splitlines()[1:]
    assert s1 == s2
    b1 = (tmp_path / "np1" / "liggghts" / "bonds.txt").read_text()
    b2 = (tmp_path / "np2" / "liggghts" / "bonds.txt").read_text()
    assert b1 == b2


def test_portal_deck_is_the_export_of_its_scene_and_runs_by_hand(tmp_path):
    """liggghts_style/examples/in.portal and its files are byte for byte the export of
    scenes/structures/portal.toml (name "portal"); run by hand in a copy of their folder, the deck stops
    static with the sway of the closed form within 0.5 %."""
    paths = liggghts_engine.export(load_scene(ROOT / "scenes" / "structures" / "portal.toml"), tmp_path / "x",
                                   name="portal")
    names = [p.name for p in paths]
    assert names == ["in.portal", "data.portal", "portal_particles.txt", "portal_pairs.txt", "portal_sections.txt",
                     "portal_load0.txt"]
    for path in paths:
        assert (EXAMPLES / path.name).read_bytes() == path.read_bytes(), (
            f"liggghts_style/examples/{path.name} is stale: regenerate it with tbbm.hosts.liggghts.export("
            "load_scene('scenes/structures/portal.toml'), 'liggghts_style/examples', name='portal')")
    run = tmp_path / "run"
    run.mkdir()
    for name in names:
        shutil.copy(EXAMPLES / name, run / name)
    proc = subprocess.run([str(liggghts_engine.LAUNCHER), "-in", "in.portal"], cwd=run, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:]
    header = (run / "state.txt").read_text().splitlines()[0].split()
    assert header[header.index("status") + 1] == "static"
    state = np.loadtxt(run / "state.txt", comments="#")
    sway = 0.5 * (state[1, 1] + state[2, 1])  # the top corners' mean x displacement (they start at x = 0, 1 m)
    sway -= 0.5 * (0.0 + 1.0)
    assert abs(sway / 5.952380952380953e-07 - 1.0) < 0.005  # portal_sway_ratio(1) H h^3/(E I_c)


def test_bad_sections_and_loads_name_the_keyword(tmp_path):
    """A bad value in fix bond/timoshenko's sections file or in a fix tbbm/load stops LIGGGHTS before the
    first step with one line naming the file, line and keyword (HostFailed carries it)."""
    scene = load_scene(ROOT / "scenes" / "structures" / "portal.toml")
    work = tmp_path / "w"
    liggghts_engine.export(scene, work, name="tbbm")
    sections = work / "tbbm_sections.txt"
    sections.write_text(sections.read_text().replace("radius 0.01", "radius -1", 1))
    with pytest.raises(HostFailed, match=r"sections tbbm_sections.txt line 2: .*radius"):
        liggghts_engine.run_deck(work / "in.tbbm", 1, timeout=120)
    liggghts_engine.export(scene, work, name="tbbm")
    deck = work / "in.tbbm"
    deck.write_text(deck.read_text().replace("tbbm/load dead file tbbm_load0.txt ramp 0",
                                             "tbbm/load dead file tbbm_load0.txt ramp -2"))
    with pytest.raises(HostFailed, match=r"ramp -2 must be >= 0"):
        liggghts_engine.run_deck(deck, 1, timeout=120)
    pairs = work / "tbbm_pairs.txt"
    liggghts_engine.export(scene, work, name="tbbm")
    pairs.write_text(pairs.read_text().replace(" 1\n", " 7\n", 1))
    with pytest.raises(HostFailed, match=r"pairs tbbm_pairs.txt line \d+: section 7 does not exist"):
        liggghts_engine.run_deck(work / "in.tbbm", 1, timeout=120)


@pytest.mark.parametrize("ranks", [1, 2])
def test_hinged_cantilevers_agree_across_engines(tmp_path, ranks):
    """The hinge scene of test_structures (two facing cantilevers joined by a bond whose moment about z is
    released at the pin: its pairs line names the released atom and the axis) on LIGGGHTS, on 1 and 2
    processors, and on the reference, run to an unbalanced ratio of 1e-13: a linear scene, so the final
    states agree within CROSS_ENGINE (1e-9) of the size, of the pin's deflection and of the largest bond load
    (the module's tolerance); the pin carries no moment on LIGGGHTS either (never incremented: exactly 0)."""
    from test_structures import _hinged_beam

    data, *_ = _hinged_beam()
    data["simulation"]["static_tolerance"] = TIGHT_STATIC
    scene = scene_from_dict(data, name="hinged")
    g = liggghts_engine.run(scene, out=tmp_path / "liggghts", progress=False, np=ranks)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert g["status"] == r["status"] == "static"
    pg = np.array([p["pos"] for p in g["particles"]])
    pr = np.array([p["pos"] for p in r["particles"]])
    size = float(np.max(np.ptp(pr, axis=0)))
    assert np.max(np.abs(pg - pr)) <= CROSS_ENGINE * size, np.max(np.abs(pg - pr)) / size
    w_g, w_r = g["records"]["w"]["final"], r["records"]["w"]["final"]
    assert abs(w_g - w_r) <= CROSS_ENGINE * abs(w_r), (w_g, w_r)
    fg = np.array([b["force_local"] for b in g["bonds"]])
    fr = np.array([b["force_local"] for b in r["bonds"]])
    assert np.max(np.abs(fg - fr)) <= CROSS_ENGINE * np.max(np.abs(fr)), np.max(np.abs(fg - fr)) / np.max(np.abs(fr))
    link = g["bonds"][2]
    assert (link["i"], link["j"]) == (2, 3) and link["force_local"][11] == 0.0
    assert "4 0 0 1" in (tmp_path / "liggghts" / "liggghts" / "tbbm_pairs.txt").read_text()


def test_a_hinge_axis_off_the_bending_axes_is_refused(tmp_path):
    """A pairs line whose hinge axis is no bending axis of its bond (here along the bond) stops LIGGGHTS at
    bond creation, naming the bond and the axis."""
    from test_structures import _hinged_beam

    data, *_ = _hinged_beam()
    work = tmp_path / "w"
    liggghts_engine.export(scene_from_dict(data, name="hinged"), work, name="tbbm")
    pairs = work / "tbbm_pairs.txt"
    pairs.write_text(pairs.read_text().replace("4 0 0 1", "4 1 0 0"))
    with pytest.raises(HostFailed, match=r"bond 3 4: .*axis"):
        liggghts_engine.run_deck(work / "in.tbbm", 1, timeout=120)


def test_ramped_follower_line_load_work_balances_on_liggghts(tmp_path):
    """The undamped ring under a ramped follower line load (as on YADE and the reference): the load's work,
    booked by fix tbbm/leapfrog at the mid-step velocities, equals kinetic plus bond energy within 1e-4 of
    the work (leap-frog's own oscillating energy error), and each energy equals the reference's to 1e-9."""
    data = S.ring_data(16, 1.0, 0.1)
    data["simulation"] = {"steps": 6000, "dt_safety": 0.25}
    data["loads"] = [{"node_set": "ring.all", "kind": "line", "value": 2e4, "ramp": 0.01}]
    data["output"] = {"every": 100}
    scene = scene_from_dict(data, name="ramped-ring")
    e = liggghts_engine.run(scene, out=tmp_path / "g", progress=False)["energy"]
    assert e["external_work"] > 0
    assert abs(e["external_work"] - e["kinetic"] - e["bond"] - e["dissipated"]) <= 1e-4 * e["external_work"], e
    ref = reference.run(scene, progress=False)["energy"]
    for key in ("external_work", "kinetic", "bond"):
        assert abs(e[key] - ref[key]) <= CROSS_ENGINE * abs(ref[key]), (key, e[key], ref[key])


def test_ball_on_a_member_of_another_material_agrees_across_engines(tmp_path):
    """A member's own contact material in LIGGGHTS (fix tbbm/contacts's type_material for the member's atom
    type, a core model per pair of types): the ball's static overlap on the rubber pad meets the scene's
    [[expect]] (Hertz's with the mixed E*, within 1e-9 of it; one material would be a third of it) and equals
    the reference's to 1e-9 of the overlap (both static to 1e-12); the stored contact energy is Hertz's
    (8/15) E* sqrt(R*) delta^2.5 to 1e-8 on both."""
    scene = load_scene(ROOT / "scenes" / "structures" / "ball-on-member.toml")
    cf = S.ball_on_member_closed_form(scene)
    g = liggghts_engine.run(scene, out=tmp_path / "liggghts", progress=False)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert g["status"] == r["status"] == "static"
    assert g["expect"] and all(e["ok"] for e in g["expect"]), g["expect"]
    dg, dr = (cf["touch"] - s["records"]["distance"]["final"] for s in (g, r))
    print(f"overlap: liggghts {dg!r}, reference {dr!r}, Hertz {cf['delta']!r}; liggghts/reference - 1 = {dg / dr - 1:.3g}")
    assert abs(dg - dr) <= CROSS_ENGINE * cf["delta"]
    hertz = 8.0 / 15.0 * cf["e_star"] * np.sqrt(cf["r_star"]) * cf["delta"] ** 2.5
    for s in (g, r):
        assert abs(s["energy"]["contact"] / hertz - 1.0) <= 1e-8, (s["engine"], s["energy"]["contact"], hertz)


def test_type_material_errors_name_the_keyword(tmp_path):
    """fix tbbm/contacts refuses a bad type_material naming it: the type, a misplaced or bad value, a value the
    core refuses (its ParameterError text), a type given twice."""
    scene = load_scene(ROOT / "scenes" / "structures" / "ball-on-member.toml")
    deck_dir = tmp_path / "deck"
    liggghts_engine.export(scene, deck_dir)
    deck = (deck_dir / "in.tbbm").read_text()
    line = next(ln for ln in deck.splitlines() if "tbbm/contacts" in ln)
    good = "type_material 2 young 10000000 poisson 0.45000000000000001 friction 0.80000000000000004"
    assert good in line
    cases = {
        "type_material 7 young": "type_material 7 is not an atom type",
        "type_material 2 young 1e7 poisson 0.7 friction": "type_material 2 poisson 0.7 (contact.poisson = 0.7",
        "type_material 2 young 1e7 friction 0.45 poisson": "type_material 2: friction where poisson belongs",
        "type_material 2 young abc poisson": "type_material 2 young abc is not a finite number",
    }
    old = {"type_material 7 young": "type_material 2 young",
           "type_material 2 young 1e7 poisson 0.7 friction": "type_material 2 young 10000000 poisson 0.45000000000000001 friction",
           "type_material 2 young 1e7 friction 0.45 poisson": "type_material 2 young 10000000 poisson 0.45000000000000001 friction",
           "type_material 2 young abc poisson": "type_material 2 young 10000000 poisson"}
    twice = line + " " + line[line.index("type_material"):]
    for bad, why in list(cases.items()) + [(None, "type_material 2 is given twice")]:
        text = deck.replace(line, twice) if bad is None else deck.replace(old[bad], bad, 1)
        if bad is not None:
            assert text != deck
        (deck_dir / "in.bad").write_text(text)
        proc = subprocess.run([str(liggghts_engine.LAUNCHER), "-in", "in.bad"], cwd=deck_dir, capture_output=True,
                              text=True, timeout=120)
        out = proc.stdout + proc.stderr
        assert proc.returncode != 0 and "Illegal fix tbbm/contacts command: " + why in out, (bad, out[-600:])


def test_ball_impact_on_a_member_of_another_material_agrees_across_engines():
    """The ball thrown at the rubber pad (S.ball_on_member_impact_data: sliding, bouncing and spinning, so the
    pair's smaller friction, restitution and rolling friction all act) ends in the reference's state: position,
    velocity and spin within 1e-9 of their scale, the kinetic energy within 1e-9 of itself (no static stop
    here: the two run the same 1000 steps, round-off apart). The dissipated energy is not compared: LIGGGHTS
    books 1.6e-3 more than the reference here and 3.7e-3 more on the same impact with one material, a
    difference of the energy bookkeeping of contacts, not of their law."""
    scene = scene_from_dict(S.ball_on_member_impact_data())
    h = liggghts_engine.run(scene, progress=False)
    r = reference.run(scene, progress=False)
    ph, pr = h["particles"][0], r["particles"][0]
    assert pr["velocity"][2] > 0 and pr["angular_velocity"][1] > 0  # bounced, spun up by the friction
    for key, scale in (("pos", 0.065), ("velocity", 1.5), ("angular_velocity", 1.5 / 0.04)):
        assert np.max(np.abs(np.array(ph[key]) - np.array(pr[key]))) <= CROSS_ENGINE * scale, (key, ph[key], pr[key])
    assert abs(h["energy"]["kinetic"] - r["energy"]["kinetic"]) <= CROSS_ENGINE * r["energy"]["kinetic"]
