"""The triaxial test of the tiny sand specimen (2,637 grains, 1,120 membrane nodes) on the engines: the
isotropic stage's equilibrium and the membrane holding every grain on YADE and LIGGGHTS, and the first
steps of all three engines alike."""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from tbbm.cases.structures import scene_text
from tbbm.cases.triaxial import SAND_RADII, SAND_SIZES, triaxial_data
from engines import HOSTS as HOST_NAMES, engine_params
from tbbm.hosts import yade as yade_engine
from tbbm.reference import engine as reference
from tbbm.scene.schema import load_scene
from tbbm.studies import triaxial as study

HOSTS = engine_params(*HOST_NAMES)
SIGMA_3 = 1e5


def _two_cores(host) -> dict:
    """The longer runs on two threads or ranks (about 12,000 steps of 3,757 bodies)."""
    return {"threads": 2} if host is yade_engine else {"np": 2}


@pytest.fixture(scope="module")
def tiny_sand():
    """The tiny sand specimen's scene data at 100 kPa: the isotropic stage (0.03 s) and 0.2 % of shearing."""
    path, meta = study.sand_packing("tiny")  # cached under ~/.cache/tbbm/packings (about 2 min to make)
    d, h = SAND_SIZES["tiny"]
    data, info = triaxial_data(SIGMA_3, str(path), d, h, SAND_RADII[0], max_strain=0.002)
    info["grains"] = int(meta["spheres"])
    return data, info


def _scene(data, folder: Path, **simulation):
    data = copy.deepcopy(data)
    data["simulation"].update(simulation)
    if "steps" in simulation:
        data["simulation"].pop("duration")
        data["output"] = {"every": 500, "record_every": 100}
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "scene.toml").write_text(scene_text(data, "tiny sand triaxial"))
    return load_scene(folder / "scene.toml")


@pytest.mark.slow
@pytest.mark.parametrize("host", HOSTS)
@pytest.mark.two_cores
def test_isotropic_stage_balances_the_confining_pressure(host, tiny_sand, tmp_path):
    # at the end of the isotropic stage (0.03 s, damped) both platens carry sigma_3 A within 2 % (the issue's
    # goal; measured 0.3 % on the fixed platen): the force-driven top one by its own law, the fixed bottom one
    # through the specimen, which the membrane's follower pressure holds laterally; no grain leaves the membrane
    data, info = tiny_sand
    scene = _scene(data, tmp_path / "run")
    host.run(scene, out=tmp_path / "run", progress=False, **_two_cores(host))
    r = study.analyse(tmp_path / "run", info)
    assert r["isotropic_axial_stress_pa"] == pytest.approx(SIGMA_3, rel=0.02)
    assert r["isotropic_top_stress_pa"] == pytest.approx(SIGMA_3, rel=0.02)
    assert r["grains_outside_membrane"] == 0
    # the grains' mean radial contact stress on the membrane is sigma_3 less the membrane's own hoop share
    # (its lattice shortened hoopwise pushes outward itself), within 5 % (the goal)
    assert r["isotropic_radial_stress_pa"] == pytest.approx(SIGMA_3 - r["isotropic_hoop_share_pa"], rel=0.05)
    # latex's E t = 420 N/m shortened about 3 % hoopwise: a small share (measured 1.05 kPa on YADE)
    assert 0.0 < r["isotropic_hoop_share_pa"] < 0.02 * SIGMA_3, r
    # the shearing has begun: the deviator grows, the membrane's own share stays near ASTM's 4 E t eps_a / D
    assert r["peak_deviator_pa"] > 0.2 * SIGMA_3
    assert abs(r["membrane_share_pa"]) < 5.0 * r["membrane_share_astm_pa"] + 0.002 * SIGMA_3


@pytest.mark.slow
@pytest.mark.parametrize("host", HOSTS)
def test_first_steps_agree_with_the_reference(host, tiny_sand, tmp_path):
    # 1,500 steps of the isotropic stage (the top platen under way, the pressure ramping, the membrane meeting
    # the grains): every record within 1e-7 of the reference (the hosts sum forces in another order; contact
    # onsets amplify the last bits; measured 4e-11 on LIGGGHTS)
    data, _info = tiny_sand
    ref_scene = _scene(data, tmp_path / "ref", steps=1500)
    reference.run(ref_scene, out=tmp_path / "ref", progress=False)
    scene = _scene(data, tmp_path / "host", steps=1500)
    host.run(scene, out=tmp_path / "host", progress=False)
    got = np.genfromtxt(tmp_path / "host" / "records.csv", delimiter=",", names=True)
    want = np.genfromtxt(tmp_path / "ref" / "records.csv", delimiter=",", names=True)
    assert np.array_equal(got["step"], want["step"])
    for name in want.dtype.names[2:]:
        scale = max(float(np.max(np.abs(want[name]))), 1e-300)
        assert np.max(np.abs(got[name] - want[name])) <= 1e-7 * scale, name
