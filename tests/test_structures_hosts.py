"""Structures on the two host codes: every structure case of tbbm.cases.structures run by Debian's yade (the
exported script: TimoshenkoBondMat sections, blockedDOFs, TbbmStructuralLoad, the static stop on the
structures' unbalanced-load ratio) and by Debian's LIGGGHTS (the deck: the sections file, fix tbbm/load,
fix tbbm/leapfrog's moment_length, member atom types), each at its goal, and beside the reference engine.
What only one host has (the YADE script, the LIGGGHTS deck, processors, error texts) is in
test_structures_yade.py and test_structures_liggghts.py. A host that is not built is skipped.

Tolerance of the cross-engine checks, 1e-9: the hosts and the reference run the same leap-frog with the same
damping, bond law (the same formulas, NumPy against the C++ core) and loads, to the same static stop
(unbalanced ratio 1e-13 for the comparison); they differ by round-off (the core's fused multiply-adds,
summation order), which the non-viscous damping's sign switches turn into slightly different paths to the
same fixed point, so the final states differ by what the stop leaves unconverged: well below 1e-9 of the
size and loads.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tbbm.cases import structures as S
from engines import HOSTS as HOST_NAMES, engine_marks, engine_params
from tbbm.hosts import liggghts as liggghts_engine
from tbbm.hosts import yade as yade_engine
from tbbm.reference import engine as reference
from tbbm.scene import load_scene, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]
CROSS_ENGINE = 1e-9
# The scenes stop at an unbalanced ratio of 1e-10, where a bond force is converged to about 1e-9 of the
# largest (measured: 2.3e-9 apart on the deep cantilever); the comparison runs both to 1e-13.
TIGHT_STATIC = 1e-13
# The bond law is incremental (forces carried in a turning frame), so its static state depends on the
# path to second order in the rotations; the two damped paths differ, and the plate's small membrane
# forces (1e-6 of its bending shear) end 1.2e-9 of the largest bond load apart: bond loads to 1e-8.
BOND_FORCES = 1e-8
#: host -> (engine module, the seed of its random parameters: each host draws its own values)
HOSTS = {"yade": (yade_engine, 20140311), "liggghts": (liggghts_engine, 20140312)}
host_param = pytest.mark.parametrize("host", engine_params(*HOST_NAMES, modules=False))


def check(result, host):
    assert result["engine"] == host
    assert result["rel_error"] <= result["goal"], result


def engine_of(host):
    return HOSTS[host][0]


def drawn(host, offset):
    """A generator of this host's random parameters (the seed printed with each draw)."""
    seed = HOSTS[host][1] + offset
    return seed, np.random.default_rng(seed)


# --- the linear cases: the goal on each host, and host = reference to 1e-9 --------------------------------------

@host_param
@pytest.mark.parametrize("name", ["deep-cantilever", "portal", "ring", "plate-square-ss"])
def test_linear_structure_scene_agrees_across_engines(tmp_path, host, name):
    """The committed scene on the host and on the reference: the host meets the scene's [[expect]] (the
    closed forms), and the two final states agree: every position within 1e-9 of the structure's size,
    every reaction record within 1e-9 of its value, every bond's local end loads within BOND_FORCES of the
    largest; member_forces.csv has the reference's columns and rows. (A displacement record, 1e-7 to 1e-5
    of the coordinates it is the difference of, agrees only to round-off of the coordinates over the
    displacement: 1e-13 m here, so it is checked through the positions.)"""
    scene = load_scene(ROOT / "scenes" / "structures" / f"{name}.toml")
    scene.simulation["static_tolerance"] = TIGHT_STATIC
    h = engine_of(host).run(scene, out=tmp_path / host, progress=False)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert h["status"] == r["status"] == "static"
    assert h["expect"] and all(e["ok"] for e in h["expect"]), h["expect"]
    ph = np.array([p["pos"] for p in h["particles"]])
    pr = np.array([p["pos"] for p in r["particles"]])
    size = float(np.max(np.ptp(pr, axis=0)))
    assert np.max(np.abs(ph - pr)) <= CROSS_ENGINE * size, np.max(np.abs(ph - pr)) / size
    fh = np.array([b["force_local"] for b in h["bonds"]])
    fr = np.array([b["force_local"] for b in r["bonds"]])
    assert np.max(np.abs(fh - fr)) <= BOND_FORCES * np.max(np.abs(fr)), np.max(np.abs(fh - fr)) / np.max(np.abs(fr))
    for rec in scene.records:
        if rec["kind"] == "reaction":
            a, b = h["records"][rec["name"]]["final"], r["records"][rec["name"]]["final"]
            assert abs(a - b) <= CROSS_ENGINE * abs(b), (rec["name"], a, b)
    lh = (tmp_path / host / "member_forces.csv").read_text().splitlines()
    lr = (tmp_path / "reference" / "member_forces.csv").read_text().splitlines()
    assert lh[0] == lr[0] and len(lh) == len(lr)


@host_param
@pytest.mark.parametrize("slenderness", [1.0, 2.0])
def test_deep_cantilever(host, slenderness):
    """Goal 1e-6 (GOALS); the root reaction balances the load."""
    result = S.deep_cantilever(engine_of(host), slenderness=slenderness)
    check(result, host)
    assert abs(result["reaction_over_load"] - 1.0) < 1e-9


@host_param
def test_portal_random_k_two_sections(host):
    """Goal 0.5 %; k from [0.1, 10] (log-uniform): the beam's section differs from the columns'."""
    seed, rng = drawn(host, 7)
    k = float(10 ** rng.uniform(-1, 1))
    print(f"seed {seed}: k = {k:.6g}")
    check(S.portal(engine_of(host), k=k), host)


@host_param
@pytest.mark.parametrize("shape", ["square-ss", "circle-clamped", "circle-ss"])
def test_plates(host, shape):
    """Goal 5 % of the plate series; the lattice section derived in closed form (docs/structures.md)."""
    check(S.plate(engine_of(host), shape=shape), host)


# --- the large-deflection and dynamic cases -----------------------------------------------------------------------

@host_param
def test_elastica_random_alpha(host):
    """Goal: drop and shortening within 0.005 L, rotation 0.5 %; alpha from [0.5, 20], N = 20, L/d = 40."""
    seed, rng = drawn(host, 8)
    alpha = float(rng.uniform(0.5, 20.0))
    print(f"seed {seed}: alpha = {alpha:.6g}")
    check(S.elastica(engine_of(host), alpha=alpha), host)


@host_param
def test_roll_up(host):
    """Goal 1 % of L: 20 bonds close into a circle under M = 2 pi EI/L (a dead moment at the tip)."""
    check(S.roll_up(engine_of(host)), host)


@host_param
def test_ring_buckling_follower_line_load(host):
    """Goal 2 % of 3 EI/R^3 (Southwell rule of the case): the follower line load (TbbmStructuralLoad, fix
    tbbm/load)."""
    check(S.ring_buckling(engine_of(host)), host)


@host_param
def test_membrane_follower_pressure(host):
    """Goal 3 % of Hencky's membrane: the follower pressure on the lattice's triangles."""
    check(S.membrane(engine_of(host)), host)


@host_param
def test_cantilever_vibration(host):
    """Goal 0.5 % of Timoshenko beam theory's first frequency, undamped, L/d = 20."""
    check(S.cantilever_vibration(engine_of(host), slenderness=20.0), host)


@host_param
def test_grains_rest_on_the_beam(host):
    """Goal 1 %: balls (a random count in [1, 9]) resting on a clamped-clamped beam: their contacts carry
    their weight into the supports (none among the beam's own particles: YADE's mask bits, LIGGGHTS's
    member_types), no ball goes through."""
    seed, rng = drawn(host, 9)
    grains = int(rng.integers(1, 10))
    print(f"seed {seed}: grains = {grains}")
    result = S.grains_on_beam(engine_of(host), grains=grains)
    check(result, host)
    assert result["grains_above_beam"] and result["sag_m"] < 0


@host_param
def test_ramped_follower_line_load_work_balances(tmp_path, host):
    """The undamped ring under a ramped follower line load: the load's work, booked at the mid-step
    velocities, equals kinetic plus bond energy within 1e-4 of the work (leap-frog's own oscillating energy
    error), and each energy equals the reference's to 1e-9 (the same steps of the same equations)."""
    data = S.ring_data(16, 1.0, 0.1)
    data["simulation"] = {"steps": 6000, "dt_safety": 0.25}
    data["loads"] = [{"node_set": "ring.all", "kind": "line", "value": 2e4, "ramp": 0.01}]
    data["output"] = {"every": 100}
    scene = scene_from_dict(data, name="ramped-ring")
    e = engine_of(host).run(scene, out=tmp_path / host, progress=False)["energy"]
    assert e["external_work"] > 0
    assert abs(e["external_work"] - e["kinetic"] - e["bond"] - e["dissipated"]) <= 1e-4 * e["external_work"], e
    ref = reference.run(scene, progress=False)["energy"]
    for key in ("external_work", "kinetic", "bond"):
        assert abs(e[key] - ref[key]) <= CROSS_ENGINE * abs(ref[key]), (key, e[key], ref[key])


# --- hinges ---------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("host,options", [
    pytest.param("yade", {"route": "engine"}, marks=engine_marks("yade")),
    pytest.param("yade", {"route": "law2"}, marks=engine_marks("yade")),
    pytest.param("liggghts", {"np": 1}, marks=engine_marks("liggghts")),
    pytest.param("liggghts", {"np": 2}, marks=[*engine_marks("liggghts"), pytest.mark.two_cores]),
])
def test_hinged_cantilevers_agree_across_engines(tmp_path, host, options):
    """The hinge scene of test_structures (two facing cantilevers joined by a bond whose moment about z is
    released at the pin: YADE's releaseEndMoment on either of its routes, the engine or the Law2; the hinge
    columns of LIGGGHTS's pairs file, on 1 and 2 processors) and the reference, run to an unbalanced ratio of
    1e-13: a linear scene, so the final states agree within CROSS_ENGINE (1e-9) of the size, of the pin's
    deflection and of the largest bond load; the pin carries no moment on the host either (never
    incremented: exactly 0), the bond's other end does (its shear times its length)."""
    from test_structures import _hinged_beam

    data, *_ = _hinged_beam()
    data["simulation"]["static_tolerance"] = TIGHT_STATIC
    scene = scene_from_dict(data, name="hinged")
    h = engine_of(host).run(scene, out=tmp_path / host, progress=False, **options)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert h["status"] == r["status"] == "static"
    ph = np.array([p["pos"] for p in h["particles"]])
    pr = np.array([p["pos"] for p in r["particles"]])
    size = float(np.max(np.ptp(pr, axis=0)))
    assert np.max(np.abs(ph - pr)) <= CROSS_ENGINE * size, np.max(np.abs(ph - pr)) / size
    w_h, w_r = h["records"]["w"]["final"], r["records"]["w"]["final"]
    assert abs(w_h - w_r) <= CROSS_ENGINE * abs(w_r), (w_h, w_r)
    fh = np.array([b["force_local"] for b in h["bonds"]])
    fr = np.array([b["force_local"] for b in r["bonds"]])
    assert np.max(np.abs(fh - fr)) <= CROSS_ENGINE * np.max(np.abs(fr)), np.max(np.abs(fh - fr)) / np.max(np.abs(fr))
    link = h["bonds"][2]
    assert (link["i"], link["j"]) == (2, 3) and link["force_local"][11] == 0.0
    assert abs(link["force_local"][5]) > 0.01 * np.max(np.abs(fr))


# --- a member's own contact material ------------------------------------------------------------------------------

@host_param
def test_ball_on_a_member_of_another_material_agrees_across_engines(tmp_path, host):
    """A member's own contact material (YADE: a TimoshenkoBondMat per member material and the law's model of
    the pair; LIGGGHTS: fix tbbm/contacts's type_material for the member's atom type): the ball's static
    overlap on the rubber pad meets the scene's [[expect]] (Hertz's with the mixed E*, within 1e-9 of it; one
    material would be a third of it) and equals the reference's to 1e-9 of the overlap (both static to 1e-12,
    which leaves the contact force a few 1e-12 of the weight from it); the stored contact energy is Hertz's
    (8/15) E* sqrt(R*) delta^2.5 to 1e-8 on both."""
    scene = load_scene(ROOT / "scenes" / "structures" / "ball-on-member.toml")
    cf = S.ball_on_member_closed_form(scene)
    h = engine_of(host).run(scene, out=tmp_path / host, progress=False)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert h["status"] == r["status"] == "static"
    assert h["expect"] and all(e["ok"] for e in h["expect"]), h["expect"]
    dh, dr = (cf["touch"] - s["records"]["distance"]["final"] for s in (h, r))
    print(f"overlap: {host} {dh!r}, reference {dr!r}, Hertz {cf['delta']!r}; {host}/reference - 1 = {dh / dr - 1:.3g}")
    assert abs(dh - dr) <= CROSS_ENGINE * cf["delta"]
    hertz = 8.0 / 15.0 * cf["e_star"] * np.sqrt(cf["r_star"]) * cf["delta"] ** 2.5
    for s in (h, r):
        assert abs(s["energy"]["contact"] / hertz - 1.0) <= 1e-8, (s["engine"], s["energy"]["contact"], hertz)


@host_param
def test_ball_impact_on_a_member_of_another_material_agrees_across_engines(host):
    """The ball thrown at the rubber pad (S.ball_on_member_impact_data: sliding, bouncing and spinning, so the
    pair's smaller friction, restitution and rolling friction all act) ends in the reference's state:
    position, velocity and spin within 1e-9 of their scale, the kinetic energy within 1e-9 of itself (no
    static stop here: the two run the same 1000 steps, round-off apart). The dissipated energy: on YADE
    within 1e-9 of the reference's; LIGGGHTS books 1.6e-3 more than the reference here and 3.7e-3 more on
    the same impact with one material, a difference of its contacts' energy bookkeeping, not of their law,
    so it is not compared there."""
    scene = scene_from_dict(S.ball_on_member_impact_data())
    h = engine_of(host).run(scene, progress=False)
    r = reference.run(scene, progress=False)
    ph, pr = h["particles"][0], r["particles"][0]
    assert pr["velocity"][2] > 0 and pr["angular_velocity"][1] > 0  # bounced, spun up by the friction
    for key, scale in (("pos", 0.065), ("velocity", 1.5), ("angular_velocity", 1.5 / 0.04)):
        assert np.max(np.abs(np.array(ph[key]) - np.array(pr[key]))) <= CROSS_ENGINE * scale, (key, ph[key], pr[key])
    assert abs(h["energy"]["kinetic"] - r["energy"]["kinetic"]) <= CROSS_ENGINE * r["energy"]["kinetic"]
    if host == "yade":
        assert abs(h["energy"]["dissipated"] - r["energy"]["dissipated"]) <= CROSS_ENGINE * r["energy"]["dissipated"]
