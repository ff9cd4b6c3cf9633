"""Force-driven walls, walls that carry node sets and walls that touch only grains: scenes/triaxial/servo-column.toml
(a bonded column under a 20 N top wall, a chain member carried by both walls) at rest against its closed forms,
and every host against the reference."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from engines import HOSTS, engine_params
from tbbm.hosts import EngineUnavailable
from tbbm.hosts import yade as yade_engine
from tbbm.reference import engine as reference
from tbbm.scene import scene_from_dict
from run_tables import read_table

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "triaxial" / "servo-column.toml"
#: the ramped variant's force_ramp (s): the top wall's 20 N grows over a fifth of the run, past the first rows
RAMP = 0.004


def _scene_data(force_ramp=0.0, **output):
    data = tomllib.loads(SCENE.read_text())
    data["output"].update(output)
    if force_ramp:
        next(w for w in data["walls"] if "force" in w)["force_ramp"] = force_ramp
    return data


def _reference_run(tmp_path_factory, force_ramp: float):
    """The scene (force_ramp on its top wall) with a records row every 200 steps (rows while the top wall is
    still moving fast, where a host's step off in the servo or the carried velocities shows), run on the
    reference: (scene, (columns, rows))."""
    scene = scene_from_dict(_scene_data(force_ramp, record_every=200), source=str(SCENE), name=SCENE.stem)
    out = tmp_path_factory.mktemp("servo-reference")
    reference.run(scene, out=out, progress=False)
    return scene, read_table(out / "records.csv")


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    return _reference_run(tmp_path_factory, 0.0)


@pytest.fixture(scope="module")
def ramped_reference_run(tmp_path_factory):
    return _reference_run(tmp_path_factory, RAMP)


@pytest.mark.slow
@pytest.mark.parametrize("run", ["reference_run", "ramped_reference_run"])
def test_the_reference_comes_to_the_static_state_of_the_closed_forms(run, request):
    # the static state does not depend on how the force came: the same closed forms with the force ramped
    _scene, (columns, rows) = request.getfixturevalue(run)
    end = dict(zip(columns, rows[-1]))
    # damped to rest: the bottom wall carries the 20 N (the chain's ends move with the walls, not against them)
    assert end["bottom_force"] == pytest.approx(20.0, rel=1e-6)
    # the chain is shortened by the top wall's travel: E A / L times it (1e-3: geometric nonlinearity at strain 4e-3)
    travel = 0.03 - end["gap"]
    E, A, L = 1e8, math.pi * 1e-3 ** 2, 0.03
    assert end["tube_force"] == pytest.approx(-(E * A / L) * travel, rel=1e-3)
    assert end["tube_top_z"] == pytest.approx(-travel, abs=1e-12)  # the carried node moves with the wall exactly


def _assert_host_records(scene, columns, expected, got_columns, got):
    """Every row within 1e-9 relative, except those of the approach to rest. The hosts run the same operations
    but sum some in other orders (and YADE's integrator divides by the mass where the reference multiplies by its
    inverse), so the last bits differ from the first steps on; near rest, Cundall's damping turns on the sign of
    forces and velocities that are round-off themselves and the chain's light free nodes amplify those bits
    (a one-ulp change of one node's mass moves the reference's own tube_force by 1e-9 there): 1e-6 for those
    rows. While the wall still moves fast (first 400 steps) and once it has stopped (from force_until on) a
    host's step off in the servo, the carried velocities or the damping shows far above 1e-9 (YADE with the
    carried velocities a step early: 1.3e-3 in tube_force at step 200). Measured, YADE: 2.6e-12 at most in
    those rows; 3.7e-8 (tube_force, step 1000) in the others, 6.5e-11 in the walls' records."""
    assert got_columns == columns and got.shape == expected.shape
    force_until = next(w["force_until"] for w in scene.walls if w["force"] is not None)
    settling = (expected[:, 0] > 400) & (expected[:, 1] < force_until)  # columns step, time
    np.testing.assert_allclose(got[~settling], expected[~settling], rtol=1e-9, atol=0.0)
    np.testing.assert_allclose(got[settling], expected[settling], rtol=1e-6, atol=0.0)


@pytest.mark.slow
@pytest.mark.parametrize("host", engine_params("yade"))
def test_yade_gives_the_reference_records(host, reference_run, tmp_path):
    scene, (columns, expected) = reference_run
    host.run(scene, out=tmp_path, progress=False)
    _assert_host_records(scene, columns, expected, *read_table(tmp_path / "records.csv"))


@pytest.mark.slow
def test_a_ramped_force_reaches_the_wall_by_its_ramp(ramped_reference_run, reference_run):
    # the first row (step 200, t = 1.9e-3 s: 47 % of the ramp): the step-loaded column carries the whole 20 N
    # already (measured 20.2 N, its overshoot), the ramped one less than the ramped force F t / T, which it
    # follows from rest with a lag (measured 8.3 N against 9.4 N); at rest both carry F
    _scene, (columns, ramped) = ramped_reference_run
    _scene, (_columns, step) = reference_run
    k, t = columns.index("bottom_force"), ramped[1, columns.index("time")]
    assert t < RAMP and step[1, k] > 0.99 * 20.0
    assert 0.5 * 20.0 * t / RAMP < ramped[1, k] < 20.0 * t / RAMP
    assert ramped[-1, k] == pytest.approx(step[-1, k], rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("host", engine_params(*HOSTS))
def test_every_host_gives_the_reference_records_with_a_ramped_force(host, ramped_reference_run, tmp_path):
    # force_ramp on each host is the reference's F min(1, t / T) at the step's start (the core's rampFactor)
    scene, (columns, expected) = ramped_reference_run
    host.run(scene, out=tmp_path, progress=False)
    _assert_host_records(scene, columns, expected, *read_table(tmp_path / "records.csv"))


def test_yade_refuses_walls_that_touch_different_particles(tmp_path):
    # TbbmPlaneEngine has one ids list for all walls: touches = "all" beside "grains" is named, nothing written
    data = _scene_data()
    data["walls"][0]["touches"] = "all"
    with pytest.raises(EngineUnavailable, match=r"walls\[1\]\.touches = 'grains'"):
        yade_engine.export(scene_from_dict(data, source=str(SCENE)), tmp_path / "out")
    assert not (tmp_path / "out").exists()
