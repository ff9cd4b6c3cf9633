"""Force-driven walls, walls that carry node sets and walls that touch only grains: scenes/triaxial/servo-column.toml
(a bonded column under a 20 N top wall, a chain member carried by both walls) at rest against its closed forms,
and every host against the reference."""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from tbbm.hosts import EngineUnavailable
from tbbm.hosts import yade as yade_engine
from tbbm.reference import engine as reference
from tbbm.scene import scene_from_dict
from run_tables import read_table

SCENE = Path(__file__).resolve().parents[1] / "scenes" / "triaxial" / "servo-column.toml"
_yade, _yade_why = yade_engine.plugin_available()


def _scene_data(**output):
    data = tomllib.loads(SCENE.read_text())
    data["output"].update(output)
    return data


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    """The scene with a records row every 200 steps (rows while the top wall is still moving fast, where a
    host's step off in the servo or the carried velocities shows), run on the reference."""
    scene = scene_from_dict(_scene_data(record_every=200), source=str(SCENE), name=SCENE.stem)
    out = tmp_path_factory.mktemp("servo-reference")
    reference.run(scene, out=out, progress=False)
    return scene, read_table(out / "records.csv")


@pytest.mark.slow
def test_the_reference_comes_to_the_static_state_of_the_closed_forms(reference_run):
    _scene, (columns, rows) = reference_run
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
@pytest.mark.yade
@pytest.mark.skipif(not _yade, reason=_yade_why or "YADE plugin not built (make -C yade_plugin)")
def test_yade_gives_the_reference_records(reference_run, tmp_path):
    scene, (columns, expected) = reference_run
    yade_engine.run(scene, out=tmp_path, progress=False)
    _assert_host_records(scene, columns, expected, *read_table(tmp_path / "records.csv"))


def test_yade_refuses_walls_that_touch_different_particles(tmp_path):
    # TbbmPlaneEngine has one ids list for all walls: touches = "all" beside "grains" is named, nothing written
    data = _scene_data()
    data["walls"][0]["touches"] = "all"
    with pytest.raises(EngineUnavailable, match=r"walls\[1\]\.touches = 'grains'"):
        yade_engine.export(scene_from_dict(data, source=str(SCENE)), tmp_path / "out")
    assert not (tmp_path / "out").exists()
