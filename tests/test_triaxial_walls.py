"""The triaxial test between rigid frictionless lateral walls: the prism's packing, its scene (six walls, the
lateral ones force-driven by sigma_3 on their faces), the curves' formulas against closed forms, an
isotropic state on the reference engine, and the command's errors."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tbbm.analysis import triaxial as A
from tbbm.cases import triaxial as T
from tbbm.cli.main import main as tbbm_main
from tbbm.reference import engine as reference
from tbbm.scene import scene_from_dict
from tbbm.scene import packing as P
from tbbm.scene.packing import save_packing
from tbbm.studies.triaxial import run_scene


def test_the_prism_has_the_cylinder_area():
    d = 0.035
    assert T.box_side(d) ** 2 == pytest.approx(math.pi * d * d / 4.0, rel=1e-15)


def test_box_packing_is_dense_inside_its_prism_and_reproducible():
    # the generator's guarantees in the prism: every sphere inside, no overlap above the tolerance, the
    # porosity over the prism's volume; the same seed gives the same bits (about 2 s for 30 spheres)
    pos, r, meta = P.box_packing(0.010, 0.010, 1e-3, 2e-3, 0.37, 3, return_meta=True)
    assert np.all(np.abs(pos[:, :2]) + r[:, None] <= 0.005 + 1e-15) and np.all(pos[:, 2] - r >= 0.0)
    assert np.all(pos[:, 2] + r <= 0.010 + 1e-15)
    assert meta["max_overlap_over_r_min"] <= P.OVERLAP_TOLERANCE
    assert meta["porosity_reached"] == pytest.approx(1.0 - np.sum(4.0 / 3.0 * math.pi * r ** 3) / 1e-6, rel=1e-12)
    again = P.box_packing(0.010, 0.010, 1e-3, 2e-3, 0.37, 3)
    assert again[0].tobytes() == pos.tobytes() and again[1].tobytes() == r.tobytes()


def test_box_curves_on_a_synthetic_prism():
    # a prism h x gx x gy under known wall forces: sigma_1 = F_b / (gx gy), sigma_lat = mean(F_x / (gy h),
    # F_y / (gx h)), eps_v from the box volume, all from the last isotropic row on (exact but round-off)
    t = np.array([0.0, 0.01, 0.02, 0.03, 0.04])
    h = np.array([0.07, 0.0699, 0.0698, 0.0693, 0.0686])
    gx = np.array([0.031, 0.0309, 0.0309, 0.0310, 0.0311])
    gy = gx * 1.01
    fb = np.array([0.0, 90.0, 96.0, 200.0, 230.0])
    fx, fy = 1e5 * gy * h * 1.02, 1e5 * gx * h * 0.98
    c = A.box_curves(t, h, gx, gy, fb, fx, fy, isotropic_time=0.025)
    assert c["row"] == 2
    assert c["eps_a"] == pytest.approx((0.0698 - h[2:]) / 0.0698, abs=1e-15)
    v = h * gx * gy
    assert c["eps_v"] == pytest.approx((v[2] - v[2:]) / v[2], abs=1e-15)
    assert c["sigma_1"] == pytest.approx(fb[2:] / (gx[2:] * gy[2:]), rel=1e-14)
    assert c["sigma_lat"] == pytest.approx(np.full(3, 1e5), rel=1e-14)
    assert c["q"] == pytest.approx(c["sigma_1"] - 1e5, rel=1e-14)


def test_value_at_strain_interpolates_and_says_when_not_reached():
    eps = np.array([0.0, 0.004, 0.012, 0.02])
    q = np.array([0.0, 40.0, 120.0, 150.0])
    assert A.value_at_strain(eps, q, 0.01) == pytest.approx(100.0, rel=1e-14)
    assert A.value_at_strain(eps, q, 0.0) == 0.0
    assert math.isnan(A.value_at_strain(eps, q, 0.05))


def _cube_packing(tmp_path, r=1e-3):
    """Eight spheres of radius r in a simple cubic 2 x 2 x 2 block, side 4 r, base z = 0."""
    g = np.array([r, 3 * r])
    pos = np.array([[x - 2 * r, y - 2 * r, z] for x in g for y in g for z in g])
    path = tmp_path / "cube.csv"
    save_packing(path, pos, np.full(8, r), {"generator": "test", "spheres": 8})
    return path, 4 * r


def test_box_scene_has_six_walls_the_lateral_frictionless_and_force_driven(tmp_path):
    path, side = _cube_packing(tmp_path)
    data, info = T.box_triaxial_data(1e5, str(path), side, side)
    scene = scene_from_dict(data, source=str(tmp_path / "x.toml"))
    walls = {w["name"]: w for w in scene.walls}
    assert sorted(walls) == ["bottom", "top", "xhi", "xlo", "yhi", "ylo"]
    for name in ("xlo", "xhi", "ylo", "yhi"):
        assert walls[name]["friction"] == 0.0 and walls[name]["force"] == pytest.approx(1e5 * side * side, rel=1e-15)
        assert math.isinf(walls[name]["force_until"])
    assert walls["top"]["force"] == pytest.approx(1e5 * side * side, rel=1e-15)
    assert walls["top"]["force_until"] == info["isotropic_time"]
    # the walls touch the block: x and y planes at -+2 r, the top at 4 r
    assert walls["xlo"]["point"][0] == pytest.approx(-2e-3, abs=1e-15)
    assert walls["yhi"]["point"][1] == pytest.approx(2e-3, abs=1e-15)
    assert walls["top"]["point"][2] == pytest.approx(4e-3, abs=1e-15)


def test_bad_box_parameters_are_named(tmp_path):
    path, side = _cube_packing(tmp_path)
    with pytest.raises(ValueError, match=r"triaxial.confining = -1.0"):
        T.box_triaxial_data(-1.0, str(path), side, side)
    with pytest.raises(ValueError, match=r"triaxial.side = 0.0"):
        T.box_triaxial_data(1e5, str(path), 0.0, side)


def test_cube_between_force_driven_walls_holds_sigma_3_at_rest(tmp_path):
    # the eight-sphere block, damped to rest in the isotropic stage (0.01 s, about 2,900 steps): each wall
    # carries its driving force within 1e-3 (a damped oscillation's remainder would show; measured 2e-16), so
    # the axial and lateral stresses on the current faces are sigma_3 B^2 / (g_x g_y) and sigma_3 B H /
    # (g_y h): sigma_3 over a face shrunk by the Hertz overlaps (0.55 % here)
    path, side = _cube_packing(tmp_path)
    data, info = T.box_triaxial_data(1e5, str(path), side, side, isotropic_time=0.01, max_strain=0.0005)
    # through the studies' run_scene (the scene file written into the run folder, then run), as tbbm triaxial does
    summary, _ = run_scene(reference, "reference", 1, data, tmp_path / "run" / "cube.toml", "eight spheres between walls")
    assert summary["steps"] * summary["dt"] >= data["simulation"]["duration"] - summary["dt"]
    assert (tmp_path / "run" / "cube.toml").is_file()
    rows = np.genfromtxt(tmp_path / "run" / "records.csv", delimiter=",", names=True)
    c = A.box_curves(rows["time"], rows["gap"], rows["gap_x"], rows["gap_y"], rows["stress_bottom"] * info["area"],
                     rows["force_x"], rows["force_y"], info["isotropic_time"])
    k = c["row"]
    force = 1e5 * side * side
    assert rows["stress_bottom"][k] * info["area"] == pytest.approx(force, rel=1e-3)
    assert rows["force_x"][k] == pytest.approx(force, rel=1e-3) and rows["force_y"][k] == pytest.approx(force, rel=1e-3)
    shrink = rows["gap_x"][k] / side
    assert 0.99 < shrink < 1.0
    assert c["sigma_lat"][0] == pytest.approx(1e5 * side * side / (rows["gap_y"][k] * rows["gap"][k]), rel=1e-3)


def test_compare_needs_the_walls_and_a_destination(capsys):
    assert tbbm_main(["triaxial", "--confining", "50000", "--compare", "validation/triaxial/sand-tiny"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tbbm: error: --compare = ")


def test_walls_collect_names_a_missing_run_folder(tmp_path, capsys):
    assert tbbm_main(["triaxial", "--boundary", "walls", "--confining", "50000", "--out", str(tmp_path / "w"),
                      "--collect"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--collect: no finished run in" in err[0] and str(tmp_path / "w" / "p50kPa") in err[0]
