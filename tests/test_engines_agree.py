"""Every host engine against the NumPy reference on the verification cases: one test per case,
run per engine (skipped with the reason when an engine is not built)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import tbbm.reference.engine as reference
from tbbm.cases import verify
from tbbm.hosts import EngineUnavailable, get_engine
from tbbm.scene import scene_from_dict

HOSTS = ("yade", "liggghts")
#: a host and the run options that make a variant of it: YADE's two bond routes (TbbmBondEngine, one
#: Law2 interaction per bond); LIGGGHTS bonding by its own eta search (the fix draws the strengths)
VARIANTS = {"yade": ("yade", {}), "yade-law2": ("yade", {"route": "law2"}),
            "liggghts": ("liggghts", {"bond_by": "eta"})}


def host(name: str):
    """The engine module, or skip with why it is not available."""
    try:
        engine = get_engine(name)
    except EngineUnavailable as err:
        pytest.skip(str(err))
    ok, why = engine.plugin_available() if name == "yade" else engine.launcher_available()
    if not ok:
        pytest.skip(why)
    return engine


def chain_data(n=8, steps=400, **sections):
    """An n-particle bonded chain along x (slightly zig-zag so all bond modes act) with initial
    velocities and spins, no damping, no loads; sections: tables merged into the scene's."""
    particles = [{"pos": [0.02 * k, 0.001 * k * k, 0.0005 * k], "radius": 0.01,
                  "velocity": [0.01 * math.sin(k), 0.02 * math.cos(2 * k), -0.015 * k],
                  "angular_velocity": [0.5 * k, -0.3, 0.2 * k * k]} for k in range(n)]
    data = {"simulation": {"steps": steps, "damping": 0.0},
            "bond": {"young": 1e9, "poisson": 0.3, "pairs": [[k, k + 1] for k in range(n - 1)]},
            "particle_material": {"density": 2500.0}, "particles": particles,
            "output": {"every": 50, "track": [0, n - 1]}}
    for name, table in sections.items():
        data[name].update(table)
    return data


def breaking_cluster_data(steps=2000, contacts="auto"):
    """18 touching particles (3x3x2) bonded by eta = 1.1, flying apart and spinning; finite strengths
    with cov 0.8 (tensile, shear): most bonds break, some in the first step (zero strength), the
    rest spread over the run. contacts "auto" (breakage calls for them) or "off" (bonds only)."""
    particles, r = [], 0.01
    for i in range(3):
        for j in range(3):
            for k in range(2):
                c = np.array([i, j, k], dtype=float) - [1.0, 1.0, 0.5]
                particles.append({"pos": (c * 2.02 * r).tolist(), "radius": r, "velocity": (c * 0.3).tolist(),
                                  "angular_velocity": [0.0, 0.0, 5.0 * (i - 1)]})
    return {"simulation": {"steps": steps, "seed": 7, "contacts": contacts},
            "bond": {"young": 5e9, "poisson": 0.2, "contact_radius_multiplier": 1.1, "tensile_strength": 2e6,
                     "compressive_strength": 1e7, "shear_strength": 2e6, "strength_cov": [0.0, 0.8, 0.8]},
            "particle_material": {"density": 2600.0, "young": 5e9, "poisson": 0.2, "restitution": 0.5},
            "particles": particles, "output": {"every": 100, "track": [0]}}


def array_of(summary, part, key):
    """One key of every particle (or bond) of a summary, as an array."""
    return np.array([p[key] for p in summary[part]], dtype=float)


@pytest.mark.parametrize("engine", HOSTS)
@pytest.mark.parametrize("n", [3, 5, 17, 31])
def test_beam_static_reproduces_table_1(engine, n):
    """Table 1 within 1e-4 mm (28.7151 / 28.7144 / 28.7142 / 28.7142), and the reference within
    1e-5 mm: the static run stops at an unbalanced force ratio of 1e-8 (verify.py: within 1e-5 mm of
    converged). The engines do not agree to round-off here: the damped beam amplifies rounding
    differences exponentially (the reference against itself with one centre moved by 1e-15 m
    differs by 2.6e-6 relative after 1000 steps), and the stop step can move by one output row."""
    eng = host(engine)
    result = verify.verify_beam_static(eng, n)
    assert result["engine"] == engine and result["status"] == "static"
    assert result["deflection_mm"] == pytest.approx(verify.PAPER_TABLE1_MM[n], abs=1e-4)
    ref = verify.verify_beam_static(reference, n)
    assert result["deflection_mm"] == pytest.approx(ref["deflection_mm"], abs=1e-5)


@pytest.mark.parametrize("engine", HOSTS)
def test_beam_vibration_frequency(engine):
    """9.392 Hz (eqs 36-37) within 0.2 %; and the reference's value within 1e-6 relative (the free
    phase is undamped and the scheme the reference's leap-frog: measured agreement 2e-15)."""
    result = verify.verify_beam_vibration(host(engine))
    assert result["engine"] == engine
    assert result["frequency_hz"] == pytest.approx(9.392, rel=2e-3)
    assert result["frequency_hz"] == pytest.approx(verify.verify_beam_vibration(reference)["frequency_hz"], rel=1e-6)


@pytest.mark.parametrize("engine", HOSTS)
def test_dynamic_chain_matches_reference(engine):
    """Undamped 8-particle chain, 400 steps: the hosts run the reference's leap-frog (forces from x_n
    and v_{n-1/2}, v then x, rotation q <- dq q; YADE's NewtonIntegrator, LIGGGHTS's fix
    tbbm/leapfrog), so they differ only by the order of floating-point operations: measured 2e-18 of
    the chain's size in positions and ~1e-14 relative elsewhere. Tolerances 1e-12 (positions,
    relative to the extent) and 1e-10 (the rest, relative to the largest component) leave room for
    round-off growth. Also: the same rows and energies (dissipated exactly 0), the same effects."""
    eng = host(engine)
    scene = scene_from_dict(chain_data())
    ref, got = reference.run(scene), eng.run(scene)
    assert got["steps"] == ref["steps"] == 400
    pos_ref = array_of(ref, "particles", "pos")
    extent = np.abs(pos_ref - pos_ref.mean(axis=0)).max()
    assert np.abs(array_of(got, "particles", "pos") - pos_ref).max() <= 1e-12 * extent
    for key in ("velocity", "angular_velocity", "rotation", "force", "moment"):
        a, b = array_of(ref, "particles", key), array_of(got, "particles", key)
        assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max(), key
    f_ref, f_got = array_of(ref, "bonds", "force_local"), array_of(got, "bonds", "force_local")
    assert np.abs(f_got - f_ref).max() <= 1e-10 * np.abs(f_ref).max()
    rows_ref, rows_got = ref["_timeseries"], got["_timeseries"]
    assert rows_got.columns == rows_ref.columns
    assert rows_got.column("step").tolist() == rows_ref.column("step").tolist() == list(range(0, 401, 50))
    for col in ("kinetic_energy", "bond_energy", "unbalanced_force", "x_7", "y_7", "z_7"):
        a, b = rows_ref.column(col)[1:], rows_got.column(col)[1:]
        assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max(), col
    assert got["energy"]["dissipated"] == 0.0 and got["energy"]["external_work"] == 0.0
    assert got["active_effects"] == ref["active_effects"]
    if engine == "yade":  # contacts are off: no collider is built
        assert "InsertionSortCollider" not in got["yade_engines"]
        assert set(ref) <= set(got) and set(got) - set(ref) <= {"yade_engines", "yade_threads", "yade_route",
                                                             "yade_geometry", "yade_time_split", "process_seconds",
                                                             "yade_bond_phases", "yade_critical_time_step"}


@pytest.mark.parametrize("variant", VARIANTS)
def test_single_bonds_match_reference_and_closed_forms(variant):
    """28 directions x 5 load cases + 12 stiffness probes in one step: every bond's 12 local end
    forces and every particle's force and moment equal the reference's within 1e-9 of the largest
    component of that bond (both evaluate the same linear element once: measured ~1e-15), and
    verify_single_bond's closed forms, balance and K symmetry hold to its 1e-9."""
    name, options = VARIANTS[variant]
    eng = host(name)
    options = {k: v for k, v in options.items() if k != "bond_by"}  # explicit pairs here
    scene, cases = verify.single_bond_scene()
    ref = reference.run(scene)
    got = eng.run(scene, **options)
    assert got["engine"] == name and got["status"] == "completed" and got["steps"] == 1
    assert len(got["bonds"]) == len(ref["bonds"]) == len(cases)
    for k, (rb, gb) in enumerate(zip(ref["bonds"], got["bonds"])):
        assert (gb["i"], gb["j"]) == (rb["i"], rb["j"])
        f_ref, f_got = np.array(rb["force_local"]), np.array(gb["force_local"])
        scale = np.abs(f_ref).max()
        assert np.abs(f_got - f_ref).max() <= 1e-9 * scale, (k, cases[k])
        for end in (2 * k, 2 * k + 1):
            for key in ("force", "moment"):
                diff = np.abs(np.array(got["particles"][end][key]) - np.array(ref["particles"][end][key])).max()
                assert diff <= 1e-9 * scale, (k, end, key, cases[k])
    assert set(ref) <= set(got)
    result = verify.verify_single_bond(eng)
    assert result["engine"] == name
    for key in ("max_rel_error_closed_form", "max_rel_net_force", "max_rel_net_moment", "K_asymmetry"):
        assert result[key] < result["tolerance"], (key, result[key])
    assert result["K_zero_eigenvalues"] == 6  # rigid-body modes of a free beam element


@pytest.mark.parametrize("variant", VARIANTS)
def test_truncated_strengths_match_reference(variant):
    """bond.strength_limit = "truncate" (eq 34 as a truncated normal): the host draws the reference's
    strengths (the same hash chain of seed and ids; to 1e-14: numpy's and libm's log/cos may differ in
    the last bit, measured 3e-15), none is 0 nor above the mean's 2x bound, and the same bonds break
    in the same step with the same mode (bonds only: any contact would be round-off dependent)."""
    name, options = VARIANTS[variant]
    eng = host(name)
    data = breaking_cluster_data(steps=600, contacts="off")
    data["bond"]["strength_limit"] = "truncate"
    scene = scene_from_dict(data)
    ref, got = reference.run(scene), eng.run(scene, **options)
    s_ref = array_of(ref, "bonds", "strength")
    np.testing.assert_allclose(array_of(got, "bonds", "strength"), s_ref, rtol=1e-14)
    assert np.all(s_ref[:, [0, 2]] > 0) and np.all(s_ref[:, [0, 2]] < 4e6)
    keys = ("intact", "failure", "failure_time")
    assert [{k: b[k] for k in keys} for b in got["bonds"]] == [{k: b[k] for k in keys} for b in ref["bonds"]]
    assert 0 < sum(not b["intact"] for b in ref["bonds"]) < len(ref["bonds"])


@pytest.mark.parametrize("engine", list(VARIANTS))
def test_snapshots_are_the_reference_positions(engine, tmp_path):
    """output.snapshots: every engine writes every particle's position and every bond's state at the
    step nearest each time (1e-9 s -> step 1, 5e-6 s -> step 8, a time past the end -> the last step)
    in the same files, and their VTK series;
    positions equal the reference's to 1e-12 of the cluster's size (bonds only, as the breakage test;
    measured 1e-17 relative)."""
    from tbbm.harness.output import read_snapshots

    name, options = VARIANTS[engine]
    eng = host(name)
    data = breaking_cluster_data(steps=600, contacts="off")
    data["output"]["snapshots"] = [1e-9, 5e-6, 1.0]
    scene = scene_from_dict(data)
    reference.run(scene, out=tmp_path / "reference")
    eng.run(scene, out=tmp_path / engine, **options)
    ref, got = read_snapshots(tmp_path / "reference"), read_snapshots(tmp_path / engine)
    assert [s for s, _, _ in ref] == [s for s, _, _ in got] == [1, 8, 600]
    extent = np.abs(scene.pos).max()
    for (_, t_ref, p_ref), (_, t_got, p_got) in zip(ref, got):
        assert t_got == t_ref and p_got.shape == (scene.n_particles, 3)
        assert np.abs(p_got - p_ref).max() <= 1e-12 * extent
    # the bonds of each snapshot: the same failures, local forces to 1e-9 of the largest (round-off)
    for s_ref, s_got in zip(ref, got):
        assert s_got.bonds is not None
        for key in ("i", "j", "failure"):
            assert np.array_equal(s_got.bonds[key], s_ref.bonds[key]), key
        scale = np.abs(s_ref.bonds["force_local"]).max()
        assert np.abs(s_got.bonds["force_local"] - s_ref.bonds["force_local"]).max() <= 1e-9 * scale
    assert 0 < np.count_nonzero(got[-1].bonds["failure"]) < len(got[-1].bonds["failure"])
    # and the VTK series of the last snapshot holds them
    import meshio

    bonds_vtk = meshio.read(tmp_path / engine / "vtk" / f"bonds_{got[-1].step:09d}.vtu")
    assert len(bonds_vtk.cells[0].data) == len(got[-1].bonds["failure"])
    assert np.array_equal(np.asarray(bonds_vtk.cell_data["failure"][0]).ravel(), got[-1].bonds["failure"])
