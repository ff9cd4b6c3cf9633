"""Structures in YADE: every structure case of tbbm.cases.structures run by Debian's yade through the
exported script (several bond sections as TimoshenkoBondMat's given to TbbmBondEngine.createBonds,
supports as blockedDOFs, dead, ramped and follower loads as TbbmStructuralLoad engines, hinges as
releaseEndMoment calls, the static stop on the structures' unbalanced-load ratio), each at its goal, and
beside the reference engine on the linear cases. Skipped when the plugin is not built.

Tolerance of the cross-engine checks, 1e-9: both engines run the same leap-frog with the same damping,
bond law (the same formulas, NumPy against the C++ core) and loads, to the same static stop (unbalanced
ratio 1e-13 for the comparison); they differ by round-off (the core's fused multiply-adds, summation order), which the
non-viscous damping's sign switches turn into slightly different paths to the same fixed point, so the
final states differ by what the stop leaves unconverged: well below 1e-9 of the size and loads.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tbbm.cases import structures as S
from tbbm.hosts import yade as yade_engine
from tbbm.reference import engine as reference
from tbbm.scene import load_scene, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]
TBBM = [sys.executable, "-m", "tbbm.cli.main"]
SEED = 20140311
CROSS_ENGINE = 1e-9
_available, _why = yade_engine.plugin_available()
pytestmark = [pytest.mark.yade,
              pytest.mark.skipif(not _available, reason=_why or "YADE plugin not built (make -C yade_plugin)")]


def check(result):
    assert result["engine"] == "yade"
    assert result["rel_error"] <= result["goal"], result


# --- the linear cases: the goal on YADE, and YADE = reference to 1e-9 ------------------------------------------

LINEAR_SCENES = ["deep-cantilever", "portal", "ring", "plate-square-ss"]
# The scenes stop at an unbalanced ratio of 1e-10, where a bond force is converged to about 1e-9 of the
# largest (measured: 2.3e-9 apart on the deep cantilever); the comparison runs both to 1e-13.
TIGHT_STATIC = 1e-13
# The bond law is incremental (forces carried in a turning frame), so its static state depends on the
# path to second order in the rotations; the two damped paths differ, and the plate's small membrane
# forces (1e-6 of its bending shear) end 1.2e-9 of the largest bond load apart: bond loads to 1e-8.
BOND_FORCES = 1e-8


@pytest.mark.parametrize("name", LINEAR_SCENES)
def test_linear_structure_scene_agrees_across_engines(tmp_path, name):
    """The committed scene on YADE and on the reference: YADE meets the scene's [[expect]] (the closed
    forms), and the two final states agree to 1e-9: every position within 1e-9 of the structure's size,
    every reaction record within 1e-9 of its value, every bond's local end loads within 1e-8 of the
    largest (BOND_FORCES). (A displacement record, 1e-7 to 1e-5 of the coordinates it is the difference of, agrees only to
    round-off of the coordinates over the displacement: 1e-13 m here, so it is checked through the
    positions.)"""
    scene = load_scene(ROOT / "scenes" / "structures" / f"{name}.toml")
    scene.simulation["static_tolerance"] = TIGHT_STATIC
    y = yade_engine.run(scene, out=tmp_path / "yade", progress=False)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert y["status"] == r["status"] == "static"
    assert y["expect"] and all(e["ok"] for e in y["expect"]), y["expect"]
    py = np.array([p["pos"] for p in y["particles"]])
    pr = np.array([p["pos"] for p in r["particles"]])
    size = float(np.max(np.ptp(pr, axis=0)))
    assert np.max(np.abs(py - pr)) <= CROSS_ENGINE * size, np.max(np.abs(py - pr)) / size
    fy = np.array([b["force_local"] for b in y["bonds"]])
    fr = np.array([b["force_local"] for b in r["bonds"]])
    assert np.max(np.abs(fy - fr)) <= BOND_FORCES * np.max(np.abs(fr)), np.max(np.abs(fy - fr)) / np.max(np.abs(fr))
    kinds = {rec["name"]: rec["kind"] for rec in scene.records}
    for rec, kind in kinds.items():
        if kind == "reaction":
            a, b = y["records"][rec]["final"], r["records"][rec]["final"]
            assert abs(a - b) <= CROSS_ENGINE * abs(b), (rec, a, b)
    assert (tmp_path / "yade" / "member_forces.csv").read_text().splitlines()[0] == \
        (tmp_path / "reference" / "member_forces.csv").read_text().splitlines()[0]


@pytest.mark.parametrize("slenderness", [1.0, 2.0])
def test_deep_cantilever_on_yade(slenderness):
    """Goal 1e-6 (GOALS); the root reaction balances the load."""
    y = S.deep_cantilever(yade_engine, slenderness=slenderness)
    check(y)
    assert abs(y["reaction_over_load"] - 1.0) < 1e-9


def test_portal_random_k_two_sections_on_yade():
    """Goal 0.5 %; k from [0.1, 10] (log-uniform): the beam's section differs from the columns'."""
    k = float(10 ** np.random.default_rng(SEED + 7).uniform(-1, 1))
    print(f"seed {SEED + 7}: k = {k:.6g}")
    check(S.portal(yade_engine, k=k))


@pytest.mark.parametrize("shape", ["square-ss", "circle-clamped", "circle-ss"])
def test_plates_on_yade(shape):
    """Goal 5 % of the plate series; the lattice section derived in closed form (docs/structures.md)."""
    check(S.plate(yade_engine, shape=shape))


# --- the large-deflection and dynamic cases on YADE -----------------------------------------------------------------

def test_elastica_random_alpha_on_yade():
    """Goal: drop and shortening within 0.005 L, rotation 0.5 %; alpha from [0.5, 20], N = 20, L/d = 40."""
    alpha = float(np.random.default_rng(SEED + 8).uniform(0.5, 20.0))
    print(f"seed {SEED + 8}: alpha = {alpha:.6g}")
    check(S.elastica(yade_engine, alpha=alpha))


def test_roll_up_on_yade():
    """Goal 1 % of L: 20 bonds close into a circle under M = 2 pi EI/L (a dead moment at the tip)."""
    check(S.roll_up(yade_engine))


def test_ring_buckling_follower_load_on_yade():
    """Goal 2 % of 3 EI/R^3 (Southwell rule of the case): the follower line load as TbbmStructuralLoad."""
    check(S.ring_buckling(yade_engine))


def test_membrane_follower_pressure_on_yade():
    """Goal 3 % of Hencky's membrane: the follower pressure on the lattice's triangles."""
    check(S.membrane(yade_engine))


def test_cantilever_vibration_on_yade():
    """Goal 0.5 % of Timoshenko beam theory's first frequency, undamped, L/d = 20."""
    check(S.cantilever_vibration(yade_engine, slenderness=20.0))


def test_grains_rest_on_the_beam_on_yade():
    """Goal 1 %: balls (a random count in [1, 9]) resting on a clamped-clamped beam in YADE: their contacts
    (Hertz-Mindlin through the InteractionLoop; none among the beam's own particles, whose mask bit the
    collider's avoidSelfInteractionMask holds) carry their weight into the supports; no ball goes through."""
    grains = int(np.random.default_rng(SEED + 9).integers(1, 10))
    print(f"seed {SEED + 9}: grains = {grains}")
    result = S.grains_on_beam(yade_engine, grains=grains)
    check(result)
    assert result["grains_above_beam"] and result["sag_m"] < 0


# --- the exported script and bad input ------------------------------------------------------------------

def test_portal_script_is_the_export_of_its_scene(tmp_path):
    """scripts/yade_portal.py is `tbbm export yade scenes/structures/portal.toml --script yade_portal.py`;
    run by yade it meets the scene's expectations (sway within 0.5 %, half the storey shear per base)."""
    proc = subprocess.run(TBBM + ["export", "yade", "scenes/structures/portal.toml", "--out", str(tmp_path),
                                  "--script", "yade_portal.py"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    for path in sorted(tmp_path.iterdir()):
        committed = ROOT / "scripts" / path.name
        assert committed.is_file() and committed.read_text() == path.read_text(), \
            f"{committed} is stale: rewrite it with tbbm export"
    text = (ROOT / "scripts" / "yade_portal.py").read_text()
    assert "createBonds(pairs, materials=" in text and "TbbmStructuralLoad(" in text
    run = tmp_path / "run"
    # the copy just shown equal to the committed script: yade's logs go beside it, not into the checkout
    summary = yade_engine.run_script(tmp_path / "yade_portal.py", run, progress_stream=False)
    assert summary["status"] == "static"
    sway = summary["records"]["sway"]["final"]
    assert abs(sway / 5.952380952380953e-07 - 1.0) < 0.005  # portal_sway_ratio(1) H h^3/(E I_c)
    assert (run / "member_forces.csv").is_file()


def test_ramped_follower_line_load_work_balances_on_yade(tmp_path):
    """The reference's undamped ring under a ramped follower line load (test_structures): the load's work,
    booked by TbbmStructuralLoad at the mid-step velocities, equals kinetic plus bond energy within 1e-4
    of the work (leap-frog's own oscillating energy error, as there), and each energy equals the
    reference's to 1e-9 (the same steps of the same equations)."""
    data = S.ring_data(16, 1.0, 0.1)
    data["simulation"] = {"steps": 6000, "dt_safety": 0.25}
    data["loads"] = [{"node_set": "ring.all", "kind": "line", "value": 2e4, "ramp": 0.01}]
    data["output"] = {"every": 100}
    scene = scene_from_dict(data, name="ramped-ring")
    e = yade_engine.run(scene, out=tmp_path / "y", progress=False)["energy"]
    assert e["external_work"] > 0
    assert abs(e["external_work"] - e["kinetic"] - e["bond"] - e["dissipated"]) <= 1e-4 * e["external_work"], e
    ref = reference.run(scene, progress=False)["energy"]
    for key in ("external_work", "kinetic", "bond"):
        assert abs(e[key] - ref[key]) <= CROSS_ENGINE * abs(ref[key]), (key, e[key], ref[key])


@pytest.mark.parametrize("route", ["engine", "law2"])
def test_hinged_cantilevers_agree_across_engines(tmp_path, route):
    """The hinge scene of test_structures (two facing cantilevers joined by a bond whose moment about z is
    released at the pin) on YADE, on either route (TbbmBondEngine.releaseEndMoment or the Law2's), and on
    the reference, both run to an unbalanced ratio of 1e-13: a linear scene, so the final states agree to
    round-off, within CROSS_ENGINE (1e-9) of the size, of the pin's deflection and of the largest bond load
    (the module's tolerance: the same leap-frog, damping and condensed law, NumPy against the core); the
    pin carries no moment on YADE either."""
    from test_structures import _hinged_beam

    data, *_ = _hinged_beam()
    data["simulation"]["static_tolerance"] = TIGHT_STATIC
    scene = scene_from_dict(data, name="hinged")
    y = yade_engine.run(scene, out=tmp_path / "yade", progress=False, route=route)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert y["status"] == r["status"] == "static"
    py = np.array([p["pos"] for p in y["particles"]])
    pr = np.array([p["pos"] for p in r["particles"]])
    size = float(np.max(np.ptp(pr, axis=0)))
    assert np.max(np.abs(py - pr)) <= CROSS_ENGINE * size, np.max(np.abs(py - pr)) / size
    w_y, w_r = y["records"]["w"]["final"], r["records"]["w"]["final"]
    assert abs(w_y - w_r) <= CROSS_ENGINE * abs(w_r), (w_y, w_r)
    fy = np.array([b["force_local"] for b in y["bonds"]])
    fr = np.array([b["force_local"] for b in r["bonds"]])
    assert np.max(np.abs(fy - fr)) <= CROSS_ENGINE * np.max(np.abs(fr)), np.max(np.abs(fy - fr)) / np.max(np.abs(fr))
    link = y["bonds"][2]
    assert (link["i"], link["j"]) == (2, 3) and link["force_local"][11] == 0.0  # the released moment: never incremented
    assert abs(link["force_local"][5]) > 0.01 * np.max(np.abs(fr))  # the other end carries the link's shear times its length


def test_ball_on_a_member_of_another_material_agrees_across_engines(tmp_path):
    """A member's own contact material in YADE (a TimoshenkoBondMat per member material, the law's model of
    the pair's two materials): the ball's static overlap on the rubber pad meets the scene's [[expect]]
    (Hertz's with the mixed E*, within 1e-9 of it; one material would be a third of it) and equals the
    reference's to 1e-9 of the overlap (both static to 1e-12, which leaves the contact force a few 1e-12 of the
    weight from it); the stored contact energy is Hertz's (8/15) E* sqrt(R*) delta^2.5 to 1e-8 on both."""
    scene = load_scene(ROOT / "scenes" / "structures" / "ball-on-member.toml")
    cf = S.ball_on_member_closed_form(scene)
    y = yade_engine.run(scene, out=tmp_path / "yade", progress=False)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert y["status"] == r["status"] == "static"
    assert y["expect"] and all(e["ok"] for e in y["expect"]), y["expect"]
    dy, dr = (cf["touch"] - s["records"]["distance"]["final"] for s in (y, r))
    print(f"overlap: yade {dy!r}, reference {dr!r}, Hertz {cf['delta']!r}; yade/reference - 1 = {dy / dr - 1:.3g}")
    assert abs(dy - dr) <= CROSS_ENGINE * cf["delta"]
    hertz = 8.0 / 15.0 * cf["e_star"] * np.sqrt(cf["r_star"]) * cf["delta"] ** 2.5
    for s in (y, r):
        assert abs(s["energy"]["contact"] / hertz - 1.0) <= 1e-8, (s["engine"], s["energy"]["contact"], hertz)


def test_ball_impact_on_a_member_of_another_material_agrees_across_engines():
    """The ball thrown at the rubber pad (S.ball_on_member_impact_data: sliding, bouncing and spinning, so the
    pair's smaller friction, restitution and rolling friction all act) ends in the reference's state: position,
    velocity and spin within 1e-9 of their scale, the dissipated energy within 1e-9 of itself (no static stop
    here: the two run the same 1000 steps, round-off apart)."""
    scene = scene_from_dict(S.ball_on_member_impact_data())
    h = yade_engine.run(scene, progress=False)
    r = reference.run(scene, progress=False)
    ph, pr = h["particles"][0], r["particles"][0]
    assert pr["velocity"][2] > 0 and pr["angular_velocity"][1] > 0  # bounced, spun up by the friction
    for key, scale in (("pos", 0.065), ("velocity", 1.5), ("angular_velocity", 1.5 / 0.04)):
        assert np.max(np.abs(np.array(ph[key]) - np.array(pr[key]))) <= CROSS_ENGINE * scale, (key, ph[key], pr[key])
    assert abs(h["energy"]["dissipated"] - r["energy"]["dissipated"]) <= CROSS_ENGINE * r["energy"]["dissipated"]
