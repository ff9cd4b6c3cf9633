"""Every host engine against the NumPy reference on the verification cases: one test per case,
run per engine (skipped with the reason when an engine is not built)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import tbbm.reference.engine as reference
from tbbm import verify
from tbbm.engines import EngineUnavailable, get_engine
from tbbm.scene import scene_from_dict

HOSTS = ("yade", "liggghts")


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


def chain_data(n=8, steps=400):
    """An n-particle bonded chain along x (slightly zig-zag so all bond modes act) with initial
    velocities and spins, no damping, no loads."""
    particles = [{"pos": [0.02 * k, 0.001 * k * k, 0.0005 * k], "radius": 0.01,
                  "velocity": [0.01 * math.sin(k), 0.02 * math.cos(2 * k), -0.015 * k],
                  "angular_velocity": [0.5 * k, -0.3, 0.2 * k * k]} for k in range(n)]
    return {"simulation": {"steps": steps, "damping": 0.0},
            "bond": {"young": 1e9, "poisson": 0.3, "pairs": [[k, k + 1] for k in range(n - 1)]},
            "particle_material": {"density": 2500.0}, "particles": particles,
            "output": {"every": 50, "track": [0, n - 1]}}


def _array(summary, part, key):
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
    pos_ref = _array(ref, "particles", "pos")
    extent = np.abs(pos_ref - pos_ref.mean(axis=0)).max()
    assert np.abs(_array(got, "particles", "pos") - pos_ref).max() <= 1e-12 * extent
    for key in ("velocity", "angular_velocity", "rotation", "force", "moment"):
        a, b = _array(ref, "particles", key), _array(got, "particles", key)
        assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max(), key
    f_ref, f_got = _array(ref, "bonds", "force_local"), _array(got, "bonds", "force_local")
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
                                                             "yade_critical_time_step"}
