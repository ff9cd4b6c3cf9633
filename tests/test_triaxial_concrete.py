"""The triaxial test of the bonded concrete cylinder: its scene (the uniaxial test's bonded specimen inside
the sand's membrane), the comparison with Eurocode 2's and Richart's ratios, the command's errors, and the
isotropic stage's equilibrium on YADE and LIGGGHTS."""
from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from tbbm.analysis import triaxial as A
from tbbm.cases import triaxial as T
from tbbm.cases import uniaxial as U
from tbbm.cli.main import main as tbbm_main
from engines import HOSTS as HOST_NAMES, engine_params
from tbbm.hosts import yade as yade_engine
from tbbm.reference.bond import bond_pairs_by_distance
from tbbm.scene import SceneError, scene_from_dict
from tbbm.studies import triaxial_concrete as TC

HOSTS = engine_params(*HOST_NAMES)


@pytest.fixture(scope="module")
def tiny_concrete():
    data, info = T.concrete_triaxial_data(3e6, size="tiny", max_strain=0.004)
    return data, info, scene_from_dict(copy.deepcopy(data))


def test_concrete_scene_bonds_the_grains_and_keeps_the_membrane_whole(tiny_concrete):
    data, info, scene = tiny_concrete
    grains = info["grains"]
    assert grains == int(np.count_nonzero(scene.member_of < 0))
    # bonds of section 0 (the concrete's, Table 3's E_b and S_T) join grains only; the membrane's join nodes only
    own = scene.bond_section == 0
    assert own.any() and (scene.pairs[own] < grains).all() and (scene.pairs[~own] >= grains).all()
    concrete, membrane, edge = scene.sections
    assert concrete["young"] == U.TABLE3[48]["E_b"] and concrete["tensile_strength"] == U.TABLE3[48]["S_T"]
    # the membrane cannot break: its strengths are infinite, and it stretches as latex (E t = 420 N/m)
    for sec in (membrane, edge):
        assert math.isinf(sec["tensile_strength"]) and math.isinf(sec["shear_strength"])
    assert info["section"]["Et"] == pytest.approx(T.LATEX["young"] * T.LATEX["thickness"], rel=1e-12)
    # the same specimen as the uniaxial test's: its particle count after trimming, the platens' material
    ux = scene_from_dict(tomllib.loads(U.uniaxial_scene_text(48, size="tiny")))
    ux_pairs = bond_pairs_by_distance(ux.pos, ux.radius, U.TABLE2["eta"])
    assert ux.n_particles == grains and np.array_equal(ux_pairs, scene.pairs[own])
    assert np.array_equal(ux.pos, scene.pos[:grains]) and np.array_equal(ux.radius, scene.radius[:grains])
    bottom, top = scene.walls
    assert bottom["friction"] == U.TABLE2["mu_pg"] and top["young"] == U.TABLE2["E_p"]
    assert top["force"] == pytest.approx(3e6 * info["area"], rel=1e-15)
    # the platen's force and the membrane's pressure grow together over a third of the isotropic stage
    assert top["force_ramp"] == scene.loads[0]["ramp"] == pytest.approx(info["isotropic_time"] / 3.0, rel=1e-15)
    # gauge groups of grains only, between 20-30 % and 70-80 % of the height
    for name in ("gauge_low", "gauge_high"):
        idx = scene.groups[name]
        assert len(idx) and max(idx) < grains
    # damping through the whole run, as the uniaxial test's; stop on the bottom platen's peak
    assert data["simulation"]["damping"] == U.LOADING["damping"] and "damping_until" not in data["simulation"]
    assert scene.stop["stress"] == "stress_bottom" and scene.stop["drop"] == U.STOP["drop"]


def test_unconfined_concrete_scene_has_no_pressure():
    data, info = T.concrete_triaxial_data(0.0, size="tiny")
    scene = scene_from_dict(copy.deepcopy(data))
    assert scene.loads == [] and scene.walls[1]["force"] == 0.0 and info["confining"] == 0.0


@pytest.mark.parametrize("kwargs, message", [
    ({"confining": -1.0}, "triaxial.confining = -1.0: must be >= 0"),
    ({"confining": 1e6, "size": "huge"}, "--size 'huge': unknown concrete size"),
])
def test_bad_concrete_parameters_are_named(kwargs, message):
    with pytest.raises(ValueError) as err:
        T.concrete_triaxial_data(**kwargs)
    assert str(err.value).startswith(message)


def test_ratios_against_the_anchors():
    # synthetic results: fc(0) 40 MPa at strain 0.0025; at sigma_2 = 0.05, 0.1 and 0.2 fc(0), strengths of
    # exactly Eurocode's ratio, 12 % above it (Richart's 1.41 is 2.5 % above Eurocode's 1.375: outside both),
    # and between Eurocode (1.625) and Richart (1.82)
    fck = 40e6
    results = [{"confining_pa": 0.0, "fck_c_pa": fck, "axial_strain_at_fck_c": 0.0025},
               {"confining_pa": 0.05 * fck, "fck_c_pa": 1.25 * fck, "axial_strain_at_fck_c": 0.0025 * 1.25 ** 2},
               {"confining_pa": 0.1 * fck, "fck_c_pa": 1.12 * 1.375 * fck, "axial_strain_at_fck_c": 0.005},
               {"confining_pa": 0.2 * fck, "fck_c_pa": 1.75 * fck, "axial_strain_at_fck_c": 0.01}]
    assert TC.compare_with_anchors(results) == fck
    r0, r1, r2, r3 = results
    assert r0["strength_ratio"] == 1.0 and r0["strain_ratio"] == 1.0 and r0["meets_goal"]
    assert r1["eurocode_ratio"] == pytest.approx(1.25, rel=1e-15) and r1["strength_vs_eurocode"] == pytest.approx(0, abs=1e-15)
    assert r1["strain_ratio"] == pytest.approx(r1["eurocode_strain_ratio"], rel=1e-14)
    assert r2["strength_vs_eurocode"] == pytest.approx(0.12, rel=1e-12) and not r2["meets_goal"]
    assert r2["richart_ratio"] == pytest.approx(1.41, rel=1e-15)
    assert r3["eurocode_ratio"] == pytest.approx(1.625, rel=1e-15) and r3["meets_goal"]
    assert r3["strain_ratio"] == pytest.approx(4.0, rel=1e-15)


@pytest.mark.parametrize("argv, message", [
    (["--material", "concrete", "--boundary", "walls"], "--boundary = 'walls': not for --material concrete"),
    (["--material", "concrete", "--confining", "1e6", "--confining-ratio", "0.1"], "--confining-ratio = [0.1]"),
    (["--material", "concrete", "--confining-ratio", "-0.1"], "--confining-ratio -0.1: must be >= 0"),
    (["--material", "sand"], "--confining is required for --material sand"),
    (["--confining", "1e5", "--case", "28"], "--case = 28.0: only for --material concrete"),
    (["--confining", "1e5", "--size", "paper"], "--size = 'paper': the sand sizes are tiny, small, medium"),
])
def test_triaxial_command_names_bad_input(argv, message, capsys):
    assert tbbm_main(["triaxial", *argv, "--engine", "reference"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


@pytest.mark.slow
@pytest.mark.parametrize("host", HOSTS)
@pytest.mark.two_cores
def test_isotropic_stage_of_the_bonded_cylinder(host, tiny_concrete, tmp_path):
    # the tiny cylinder (case 48) under sigma_2 = 3 MPa for the isotropic stage (2 ms, damped) and 0.4 % of
    # shearing on YADE and LIGGGHTS: both platens carry sigma_2 A within 2 % at the end of the stage (measured 0.8 %)
    # and the grains' radial stress on the membrane is sigma_2 less its hoop share, less the end rings'
    # share (held radially, 1/15 of the lattice's pressure here), within 5 % (the equilibrium goals; measured
    # 1.1 %); the isotropic stage breaks only the weakest bonds (the truncated draw at cov 0.8 leaves
    # strengths near 0; measured 2.0 % of them), the shearing then loads the specimen far beyond sigma_2
    from tbbm.cases.structures import scene_text
    from tbbm.scene.schema import load_scene

    data, info, scene = tiny_concrete
    (tmp_path / "scene.toml").write_text(scene_text(data, "tiny concrete triaxial"))
    host.run(load_scene(tmp_path / "scene.toml"), out=tmp_path, progress=False,
             **({"threads": 2} if host is yade_engine else {"np": 2}))
    r = TC.analyse_concrete(tmp_path, info)
    assert r["isotropic_axial_stress_pa"] == pytest.approx(3e6, rel=0.02)
    assert r["isotropic_top_stress_pa"] == pytest.approx(3e6, rel=0.02)
    share = A.supported_pressure_share(scene.pos, scene.loads[0]["triangles"],
                                       np.concatenate([scene.node_sets["membrane.start"], scene.node_sets["membrane.end"]]))
    assert r["ring_pressure_share"] == share and 0.03 < share < 0.1
    assert 0.0 < r["isotropic_hoop_share_pa"] < 0.01 * 3e6
    assert r["isotropic_radial_stress_pa"] == pytest.approx((3e6 - r["isotropic_hoop_share_pa"]) * (1 - share), rel=0.05)
    rows = np.genfromtxt(tmp_path / "records.csv", delimiter=",", names=True)
    start = A.isotropic_state(rows["time"], rows["stress_bottom"], rows["stress_top"], info["isotropic_time"])["row"]
    bonds = int(np.count_nonzero(scene.bond_section == 0))
    assert rows["broken"][start] <= 0.03 * bonds
    assert r["fck_c_pa"] > 1.5 * 3e6 and r["grains_outside_membrane"] == 0


def test_supported_share_of_a_flat_strip():
    # a strip of 4 x 3 nodes (rows y = 0, 1, 2, unit spacing) cut into 12 equal triangles: the two edge rows
    # held; each triangle has one or two held nodes, so the share is (6 x 2 + 6 x 1) / 36 = 1/2
    pos = np.array([[x, y, 0.0] for y in range(3) for x in range(4)], dtype=float)
    tri = []
    for y in range(2):
        for x in range(3):
            a, b, c, d = 4 * y + x, 4 * y + x + 1, 4 * (y + 1) + x, 4 * (y + 1) + x + 1
            tri += [[a, b, c], [b, d, c]]
    held = [0, 1, 2, 3, 8, 9, 10, 11]
    assert A.supported_pressure_share(pos, np.array(tri), held) == pytest.approx(0.5, rel=1e-15)
    assert A.supported_pressure_share(pos, np.array(tri), []) == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("host", engine_params("liggghts"))
@pytest.mark.two_cores
def test_committed_tiny_series_reproduces_its_unconfined_row(host, tmp_path):
    # validation/triaxial/concrete-48-tiny/ was run with `tbbm triaxial --material concrete --size tiny
    # --engine liggghts --threads 2`: its unconfined run again (2 ranks, the same scene) gives the stored
    # fc(0), strain and broken bonds; a run is deterministic for a given build and rank count, so the bound
    # 1e-9 only allows for the JSON's 17 digits (any change of the scene or the law moves fc(0) by far more)
    import json

    from tbbm.cases.structures import scene_text
    from tbbm.scene.schema import load_scene

    stored = json.loads((Path(__file__).resolve().parents[1] / "validation" / "triaxial" / "concrete-48-tiny"
                         / "triaxial.json").read_text())
    row = stored["pressures"][0]
    assert row["confining_pa"] == 0.0
    data, info = T.concrete_triaxial_data(0.0, size="tiny", **{k: v for k, v in stored["stages"].items()})
    (tmp_path / "scene.toml").write_text(scene_text(data, "tiny concrete, unconfined"))
    host.run(load_scene(tmp_path / "scene.toml"), out=tmp_path, progress=False, np=2)
    r = TC.analyse_concrete(tmp_path, info)
    assert r["fck_c_pa"] == pytest.approx(row["fck_c_pa"], rel=1e-9)
    assert r["axial_strain_at_fck_c"] == pytest.approx(row["axial_strain_at_fck_c"], rel=1e-9)
    assert r["broken_at_fck_c"] == row["broken_at_fck_c"] and r["broken_final"] == row["broken_final"]
