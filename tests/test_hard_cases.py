"""Hard-case stability suite: the same scenes on every engine that is built (reference always;
yade and liggghts skipped with the reason when not built). Scene builders and checks are in
python/tbbm/cases/hard_cases.py; the cases, bounds and measured values are in docs/hard-cases.md.

Run: .venv/bin/python -m pytest tests/test_hard_cases.py -q   (about 1 minute on 2 cores;
-s prints the measured values; -m "not yade and not liggghts" for the reference alone)
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import tbbm.reference.engine as reference
from engines import MODULES, engine_params
from tbbm.cli import main as cli
from tbbm.cases import hard_cases as hc
from tbbm.harness.output import NumericalError
from tbbm.scene import SceneError, scene_from_dict

ENGINES = engine_params(modules=False)
NAMES = {module: name for name, module in MODULES.items()}


@pytest.fixture(params=ENGINES)
def engine(request):
    return MODULES[request.param]


def report(case: str, engine, **values):
    """Measured values, printed with -s (docs/hard-cases.md quotes them)."""
    name = engine if isinstance(engine, str) else NAMES[engine]
    print(f"\nMEASURED {case} [{name}]: " + ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                                                    for k, v in values.items()))


# -------------------------------------------------------------- 1. bonds along +Z, -Z and 1e-9 off

def test_bonds_along_z_match_the_same_bond_along_x(engine):
    """Cantilevers (a blocked, b free, undamped) along +X, +Z, -Z and 1e-9 rad off +-Z, loaded in
    tension, shear and bending by a constant end load given in each bond's creation frame, 400
    steps, turning the bond by ~0.04 rad (geometrically non-linear). Every step of the carried
    frame is rotation-equivariant (no global direction enters after creation), so the local end
    loads must equal the X bond's to round-off: bound 1e-9 of the largest component (measured
    1.5e-11 on all three engines), the end position rotated back to 1e-10 of L (measured 5e-13)."""
    data, cases = hc.axis_bond_data()
    summary = engine.run(hc.scene(data))
    dev = hc.axis_bond_deviation(summary, cases)
    report("1 axis", engine, **dev)
    assert hc.finite_summary(summary)
    assert dev["max_bond_turn_rad"] > 0.02  # the loads do turn the bonds: a non-trivial check
    assert dev["force_local"] <= 1e-9
    assert dev["position"] <= 1e-10


def test_paper_rule_along_z_does_not_match_x():
    """The same scene with bond.frame_rule = "paper" on the reference: a bond along +-Z rebuilds
    its frame from an arbitrary e2 = Z x n each step, so the shear and bending cantilevers go
    wrong (measured: local loads differ from the X bond's by 6.8 relative, end positions by 8 % of
    L; the same on yade and liggghts. The increments are read in the mean of the frames before and
    after the step, and the mean of two frames on either side of a flip has nearly cancelling e2, e3
    rows, so a flipping step mostly loses its transverse increment and the bonds do not run away;
    read in the frame after the step they ran away within the 400 steps, 1e34 and 1e31 m). Bound:
    differs by more than 1 (100 %)."""
    data, cases = hc.axis_bond_data(frame_rule="paper")
    dev = hc.axis_bond_deviation(reference.run(hc.scene(data)), cases)
    report("1 axis paper", "reference", **dev)
    assert dev["force_local"] > 1.0


# ---------------------------------------------- 2. a spinning, vibrating chain sweeping through Z

SPIN = {"spin_fraction": 0.01, "dt_fraction": 0.1, "revolutions": 2.0}


def test_spinning_chain_carried_frame_holds_and_paper_rule_jumps(engine):
    """5-particle chain in rigid rotation about y (W = 0.01 x 2/dt_crit, 2 revolutions, dt = 0.1
    dt_crit, 6283 steps, a row every step) plus a bending vibration in the rotation plane (1e-2 of
    it out of plane, so the axis passes within ~1e-3 rad of +-Z four times) and alternating spins
    (twist); the bonds carry the centripetal tension. Bond force on an end particle from its
    tracked positions (leap-frog: x_{n+1} - 2x_n + x_{n-1} = dt^2 F_n / m exactly).

    Carried rule:
    - no jump: change per row <= 0.15 of the largest force. A smooth force changes per step by at
      most omega_max dt <= 2 dt/dt_crit = 0.2 of its amplitude; measured 0.077 (all engines).
    - energy at whole steps (hard_cases.whole_step_energy: the time series' columns, at one instant,
      from row 1), max |E - E1| / E1 over the 2 revolutions: measured 1.50e-4, bound 2.3e-4 (1.5 x:
      the three engines agree to 4 digits, so round-off does not move it; the old contract,
      increments read in the frame after the step, gave 0.045 by its spurious stretch L (W dt)^2 / 2
      per step). Second order: with dt / 2 (12566 steps) it falls to 3.78e-5, ratio 0.253, bound
      0.2 .. 0.3 (0.25 for a pure dt^2 error; the old contract gave 0.48).
    - the energy as reported, every row from row 0 (the given velocities): measured 1.52e-4, ratio
      0.250 at dt / 2; bound 2.3e-4 (1.5 x). With the kinetic energy of the half-step velocities it
      carried a first-order oscillation m v . a dt / 2 of the vibration (4.25e-3, ratio 0.495).
    Paper rule (bond.frame_rule = "paper"): e2 = Z x n turns by pi within a few steps as the axis
    passes +-Z, reversing the stored shear: largest change per row of the transverse force >= 3x
    the carried rule's (measured 5.4x: 0.404), of the total force >= 2.5x (measured 3.3x: 0.254;
    in the step of the flip the mean of the two frames, in which the increments are read, has
    nearly cancelling e2, e3 rows, which softens the total jump). Its energy is not used to show
    it (whole-step drift 6.95e-4, not asserted: the flips reverse stored shear and bending
    together, leaving U unchanged)."""
    runs = {}
    for rule, dt_fraction in (("carried", 0.1), ("carried dt/2", 0.05), ("paper", 0.1)):
        data = hc.spinning_chain_data(**{**SPIN, "dt_fraction": dt_fraction}, frame_rule=rule.split()[0])
        summary = engine.run(hc.scene(data))
        assert summary["status"] == "completed" and hc.finite_summary(summary)
        sweep = abs(hc.chain_axis_angle(summary)[-1]) / (2.0 * math.pi)
        runs[rule] = {"jumps": hc.end_force_jumps(summary), "whole": hc.whole_step_drift(summary),
                      "reported": hc.energy_drift(summary)["rel_total"], "revolutions": sweep,
                      "dt_ratio": summary["dt"] / summary["critical_time_steps"]["critical"]}
        report(f"2 spinning chain {rule}", engine, revolutions=sweep, **runs[rule]["jumps"],
               energy_drift_whole_step=runs[rule]["whole"], energy_drift_reported=runs[rule]["reported"])
    carried, half, paper = runs["carried"], runs["carried dt/2"], runs["paper"]
    report("2 spinning chain dt/2 over dt", engine, whole_step_ratio=half["whole"] / carried["whole"],
           reported_ratio=half["reported"] / carried["reported"])
    assert min(r["revolutions"] for r in runs.values()) >= 1.9
    assert 0.15 <= 2.0 * carried["dt_ratio"]  # the bound sits below the smooth-motion limit
    assert carried["jumps"]["total"] <= 0.15
    assert carried["jumps"]["transverse"] <= 0.15
    assert carried["whole"] <= 2.3e-4
    assert 0.2 <= half["whole"] / carried["whole"] <= 0.3
    assert carried["reported"] <= 2.3e-4
    assert paper["jumps"]["total"] >= 2.5 * carried["jumps"]["total"]
    assert paper["jumps"]["transverse"] >= 3.0 * carried["jumps"]["transverse"]


# ----------------------------------------------------- 3. rigid rotation of a bonded cluster by 360

def test_cluster_rigid_rotation_and_its_second_order_drift(engine):
    """27 particles (jittered 3x3x3 lattice, eta = 1.2, 54 bonds) in rigid rotation about (1, 2, 3)
    by 360 degrees, v = w x r and spin w for every particle, dt = 0.2 dt_crit (2000 steps), then
    the same w with dt / 2 (4000 steps), a row every step. Bounds and why:
    - bond energy <= 1e-2 of the kinetic energy: the real centripetal strain (bonds start
      unstressed, so the cluster breathes about the stretched state, ~(W/omega)^2); measured
      6.44e-3 at both dt (it does not depend on dt: physical, not spurious);
    - shape: pair distances within 0.75 % (measured 0.487 % at both dt, bound 1.5 x), the same
      within 10 % at dt / 2 (measured ratio 1.001): the centripetal stretch, no longer a spurious
      contraction (the old contract: 1.27 %, 0.58 % at dt / 2);
    - energy at whole steps (hard_cases.whole_step_energy): measured 2.22e-6, bound 3.4e-6
      (1.5 x; the engines agree to 4 digits); second order: ratio 0.250 at dt / 2, bound
      0.2 .. 0.3. Every bond here has part of the spin along it: reading the increments in the
      frame after the step gave a first-order stretch and, with spin along the bond, a
      first-order transverse error (0.0185, ratio 0.493); the mean of the frames before and after
      the step gives neither (docs/bond-algorithm.md step 3);
    - the energy as reported, from row 0: measured 2.22e-6, bound 3.4e-6 (1.5 x), ratio 0.250 (not
      asserted; with the half-step kinetic energy it was first order: 1.49e-4, ratio 0.494)."""
    d1 = hc.rotating_cluster_data(dt_fraction=0.2, every=1)
    d2 = hc.rotating_cluster_data(dt_fraction=0.1, spin=d1["_spin"], every=1)
    initial = hc.cluster_positions()
    s1, s2 = engine.run(hc.scene(d1)), engine.run(hc.scene(d2))
    e1 = {**hc.rigid_rotation_errors(s1, 27, initial), "whole": hc.whole_step_drift(s1)}
    e2 = {**hc.rigid_rotation_errors(s2, 27, initial), "whole": hc.whole_step_drift(s2)}
    report("3 cluster dt", engine, **e1)
    report("3 cluster dt/2", engine, **e2, whole_ratio=e2["whole"] / e1["whole"], energy_ratio=e2["energy"] / e1["energy"],
           shape_ratio=e2["shape"] / e1["shape"])
    for e in (e1, e2):
        assert e["bond_energy_max"] <= 1e-2
        assert e["shape"] <= 0.0075
    assert e1["whole"] <= 3.4e-6
    assert 0.2 <= e2["whole"] / e1["whole"] <= 0.3
    assert e1["energy"] <= 3.4e-6
    assert e2["shape"] / e1["shape"] == pytest.approx(1.0, abs=0.1)
    assert e2["bond_energy_max"] == pytest.approx(e1["bond_energy_max"], rel=0.1)


# ------------------------------------------------------------ 4. dt at 0.9 and 1.1 of the critical

def test_dt_at_0_9_critical_is_stable(engine):
    """3-particle zig-zag chain, every mode excited, undamped, simulation.dt = 0.9 x critical, 3000
    steps. Leap-frog near its limit shows an energy (kinetic at half steps + bond at whole steps)
    that oscillates but does not grow: bound max E <= 2 E0 (measured 1.46) and the last third's
    maximum <= 1.1 x the first third's (measured ~1.0). No NaN."""
    crit = hc.critical_step(hc.small_chain_data())
    summary = engine.run(hc.scene(hc.small_chain_data(steps=3000, dt=0.9 * crit, every=20)))
    assert summary["status"] == "completed" and hc.finite_summary(summary)
    e = hc.total_energy(summary)
    third = len(e) // 3
    report("4 dt 0.9", engine, max_over_e0=e.max() / e[0], growth=e[-third:].max() / e[:third].max())
    assert summary["dt"] == pytest.approx(0.9 * crit, rel=1e-12)
    assert e.max() <= 2.0 * e[0]
    assert e[-third:].max() <= 1.1 * e[:third].max()


def test_dt_at_1_1_critical_is_refused_before_the_run(engine, tmp_path):
    """simulation.dt = 1.1 x critical: SceneError naming simulation.dt from the engine's prepare,
    and from run(out=...) before anything is written (the output folder is not even created)."""
    crit = hc.critical_step(hc.small_chain_data())
    scene = hc.scene(hc.small_chain_data(dt=1.1 * crit))
    with pytest.raises(SceneError, match=r"simulation\.dt") as err:
        engine.prepare(scene)
    assert err.value.key == "simulation.dt"
    with pytest.raises(SceneError, match=r"simulation\.dt"):
        engine.run(scene, out=tmp_path / "out")
    assert not (tmp_path / "out").exists()


def _stable(scene, dt, steps=1000) -> bool:
    """Undamped run at an imposed dt (bypassing the refusal): unstable when a non-finite value
    appears or the energy exceeds 1000 x its initial value. A stable mode's measured energy
    (kinetic at half steps) is at most 1 / (1 - (omega dt / 2)^2) times the true one, so the
    criterion misjudges only within 0.05 % below the limit; above it the energy grows like
    exp(2 sqrt(excess) x step), past 1000 within the 1000 steps from 1e-4 above the limit.
    A fresh prepare each time: reference.run changes the Prepared's bond state in place (see
    test_reference_run_leaves_prepared_unchanged)."""
    prep = dataclasses.replace(reference.prepare(scene), dt=dt, steps=steps)
    try:
        with np.errstate(all="ignore"):
            summary = reference.run(scene, prepared=prep)
    except NumericalError:
        return False
    e = hc.total_energy(summary)
    return bool(np.all(np.isfinite(e)) and e.max() <= 1e3 * e[0])


def test_critical_step_is_honest_reference_bisection():
    """Real stability limit of the 3-particle chain (reference, undamped) by bisection on dt
    between 1 and 4 x dt_crit to 1e-3: dt_real / dt_crit must be >= 1 (the bound is safe) and is
    compared with the linear limit 2 / omega_max of the assembled stiffness (eigenvalues).
    Measured: dt_crit (network bound) = 2.213e-5 s, dt_real / dt_crit = 1.356, linear 1.356:
    the network bound is 26 % conservative here; the paper's per-bond estimate (4.69e-5 s, 2.1 x
    dt_crit) would be unstable."""
    data = hc.small_chain_data(steps=1000, every=10)
    scene = hc.scene(data)
    prep = reference.prepare(scene)
    crit = prep.time_steps["critical"]
    lo, hi = 1.0, 4.0
    assert _stable(scene, lo * crit) and not _stable(scene, hi * crit)
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _stable(scene, mid * crit) else (lo, mid)
    linear = hc.linear_stability_limit(scene) / crit
    report("4 bisection", "reference", dt_crit=crit, dt_real_over_crit=lo, linear_over_crit=linear,
           paper_over_crit=prep.time_steps["paper_bond"] / crit)
    assert lo >= 1.0
    assert lo == pytest.approx(linear, rel=0.02)
    assert prep.time_steps["paper_bond"] > hi * crit  # the per-bond estimate alone is not safe


def test_reference_run_leaves_prepared_unchanged():
    """Found while writing the bisection: reference.run(scene, prepared=prep) used to advance
    prep.bonds in place, so a second run with the same Prepared started from the first run's
    end state. Runs with one Prepared must be independent (as on yade and liggghts)."""
    scene = hc.scene(hc.small_chain_data(steps=50, every=50))
    prep = reference.prepare(scene)
    first = reference.run(scene, prepared=prep)
    second = reference.run(scene, prepared=prep)
    assert first["bonds"][0]["force_local"] == second["bonds"][0]["force_local"]
    assert np.all(prep.bonds.force_local == 0.0)


# ----------------------------------------------------------------- 5. very short and long bonds

def test_extreme_geometries_single_increment_closed_forms(engine):
    """Bonds by eta = 1.5 with lambda = 0.1: short (L / r_b = 0.4, Phi ~ 54, K6 < 0), long at
    eta = 1.49995 (L / r_b = 30), radius ratio 10:1 (L / r_b = 160 and 95, the small particle
    partly inside the large), each along 4 axes (one along Z) and under tension, shear, twist and
    bending by one 1e-9 increment in one step: the local end loads equal the Timoshenko element's
    closed forms (hard_cases.closed_form_increment) to 1e-9 of the largest component (measured
    9.3e-11, the worst for the slender 10:1 bonds: round-off of the axial term K1 / K2 ~ 1e4), and
    the other engines equal the reference to 1e-9 too."""
    data, cases = hc.geometry_increment_data()
    scene = hc.scene(data)
    summary = engine.run(scene)
    prep = reference.prepare(scene)
    slenderness = prep.bonds.length0 / prep.bonds.geometry["r"]
    assert len(summary["bonds"]) == len(cases)
    assert slenderness.min() < 0.5 and slenderness.max() > 20 and (prep.bonds.terms[:, 5] < 0).any()
    errors = hc.geometry_increment_errors(summary, cases, data["_increment"])
    report("5 increment", engine, **errors)
    assert max(errors.values()) <= 1e-9
    if engine is not reference:
        ref = reference.run(scene)
        for b, r in zip(summary["bonds"], ref["bonds"]):
            f, f0 = np.array(b["force_local"]), np.array(r["force_local"])
            assert np.abs(f - f0).max() <= 1e-9 * np.abs(f0).max()


def test_extreme_geometries_are_stable_with_dt_auto(engine):
    """The four geometries as free pairs, each with 1 uJ of random velocities and spins (linear,
    strains ~1e-6), dt auto (0.1 x critical, the network bound), 3000 steps, undamped: the
    total energy stays within 5 % of its initial value (measured +1.3 % / -1.1 %, the leap-frog
    half-step energy error of the fastest pair; growth would be exponential) and no NaN."""
    summary = engine.run(hc.scene(hc.geometry_dynamic_data()))
    assert summary["status"] == "completed" and hc.finite_summary(summary)
    assert len(summary["bonds"]) == len(hc.GEOMETRY_PAIRS)
    e = hc.total_energy(summary)
    report("5 dynamic", engine, energy_max=e.max() / e[0] - 1.0, energy_min=e.min() / e[0] - 1.0)
    assert np.abs(e / e[0] - 1.0).max() <= 0.05


# ------------------------------------------------------------------------ 6. every bond breaks

def test_cascade_every_bond_breaks_and_energy_is_not_created(engine):
    """The 27-particle cluster (54 bonds, strengths 1 MPa) driven inwards at 1 m/s with random
    spins: all bonds break within 10 steps, the particles collide through Hertz-Mindlin
    (restitution 0.5; contacts on: active_effects["contacts"]) and fly apart. Bounds:
    - no NaN; 54 of 54 bonds broken;
    - kinetic + bond + contact <= initial + external work (0 here) + 1e-3 of the initial at every
      row (measured: never above the initial);
    - dissipation: final kinetic energy between 5 % and 50 % of the initial (measured 22 % on every
      engine; LIGGGHTS measured 20 % while its decks used the granular pair style instead of fix
      tbbm/contacts);
    - contact energy seen > 0 (measured 0.064 J on every engine);
    - fragments fly apart: at the end >= 90 % of the particles move away from the centroid and the
      gyration radius grows at >= 5 /s (measured 100 % and 17.7 /s; the run is 3.8 ms long, so
      the radius itself has grown by only 3 %)."""
    data = hc.cascade_data()
    summary = engine.run(hc.scene(data))
    assert summary["status"] == "completed" and hc.finite_summary(summary)
    assert summary["active_effects"]["contacts"] and summary["active_effects"]["breakage"]
    bal = hc.cascade_energy(summary)
    start = hc.gyration_radius([p["pos"] for p in data["particles"]])
    spread = hc.gyration_radius([p["pos"] for p in summary["particles"]]) / start
    moving = hc.expansion(summary)
    report("6 cascade", engine, **bal, spread=spread, **moving)
    assert len(summary["bonds"]) == 54 and not any(b["intact"] for b in summary["bonds"])
    assert bal["broken"] == 54
    assert bal["excess"] <= 1e-3
    assert 0.05 <= bal["final_kinetic"] <= 0.5
    assert bal["contact_energy_max"] > 0.0
    assert spread > 1.0
    assert moving["outward_fraction"] >= 0.9 and moving["spread_rate"] >= 5.0


# ------------------------------------------------------------------------------- 7. bad input

@pytest.mark.parametrize("case", list(hc.bad_inputs()))
def test_bad_input_is_refused_by_name_before_any_run(engine, case, tmp_path, capsys):
    """Each bad scene, as a TOML file through `tbbm run FILE --engine E --out DIR`: exit status 2,
    one line `tbbm: error: KEY = ...` naming the key, nothing written (DIR not created); and
    scene_from_dict raises SceneError with that key (so no engine's prepare ever sees it)."""
    data, key = hc.bad_inputs()[case]
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.key == key
    name = NAMES[engine]
    path = tmp_path / "bad.toml"
    path.write_text(hc.to_toml(data))
    status = cli.main(["run", str(path), "--engine", name, "--out", str(tmp_path / "out")])
    stderr = capsys.readouterr().err
    assert status == 2
    assert f"tbbm: error: {key} = " in stderr
    assert not (tmp_path / "out").exists()


def test_particle_inside_another_is_refused():
    """A 1 mm particle whose centre is 5 mm from a 10 mm particle's lies wholly inside it
    (5 mm < |r_i - r_j| = 9 mm). Decision: this must be an error naming particles[1].pos."""
    with pytest.raises(SceneError) as err:
        scene_from_dict(hc.particle_inside_data())
    assert err.value.key == "particles[1].pos"
