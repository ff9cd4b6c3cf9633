"""The triaxial test's pieces: its scene (membrane, sealed ends, force-driven platen), the wall keys' bad
input, and the analysis formulas against their closed forms."""
from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest

from tbbm.analysis import triaxial as A
from tbbm.cases import triaxial as T
from tbbm.cli.main import main as tbbm_main
from tbbm.reference import engine as reference
from tbbm.scene import SceneError, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]
PACKING = str(ROOT / "scenes" / "uniaxial" / "packing-tiny.csv")  # 280 spheres, D 22 mm, H 44 mm
R_MIN = 1.15e-3


def _data(**kw):
    return T.triaxial_data(1e5, PACKING, 0.022, 0.044, R_MIN, **kw)


def test_triaxial_scene_seals_the_membrane_and_drives_the_top_platen():
    data, info = _data(isotropic_time=0.01)
    scene = scene_from_dict(copy.deepcopy(data), source=str(ROOT / "scenes" / "uniaxial" / "x.toml"))
    grains = 280
    membrane = scene.node_sets["membrane.all"]
    assert membrane.min() == grains and len(membrane) == scene.n_particles - grains
    bottom, top = scene.walls
    # the platens touch the grains only, carry the end rings, and stand at the grains' extent
    assert np.array_equal(bottom["touching"], np.arange(grains)) and np.array_equal(top["touching"], np.arange(grains))
    assert np.array_equal(bottom["carried"], scene.node_sets["membrane.start"])
    assert np.array_equal(top["carried"], scene.node_sets["membrane.end"])
    assert scene.blocked[top["carried"], 2].all() and not scene.blocked[top["carried"], 0].any()
    assert bottom["point"][2] == 0.0 and top["point"][2] == pytest.approx(0.044, abs=1e-12)
    # the top platen's force is sigma_3 times the specimen's area, its mass the particles' total
    assert top["force"] == pytest.approx(1e5 * math.pi * 0.011 ** 2, rel=1e-15)
    assert top["mass"] == pytest.approx(float(scene.mass.sum()), rel=1e-15)
    assert top["velocity"][2] == pytest.approx(-1.0 * 0.044, rel=1e-15)  # the default strain rate, 1/s
    # the pressure on the lattice at R_m puts 2 pi R sigma_3 per unit height on the specimen
    p = scene.loads[0]["value"]
    assert -p * 2 * math.pi * info["membrane"]["radius"] == pytest.approx(1e5 * 2 * math.pi * 0.011, rel=1e-14)
    # the membrane's E t is latex's, exactly (membrane_section), its contact material its own
    assert info["section"]["Et"] == pytest.approx(T.LATEX["young"] * T.LATEX["thickness"], rel=1e-12)
    assert scene.material_of is not None and scene.material_of[membrane].min() == 1 and scene.material_of[:grains].max() == 0


def _servo_scene(**wall):
    """A bonded pair of spheres between a fixed wall and a force-driven one."""
    top = {"name": "top", "normal": "-z", "force": 10.0, **wall}
    return {"simulation": {"steps": 10}, "bond": {"radius": 0.002, "pairs": [[0, 1]]},
            "particles": [{"pos": [0, 0, 0.005], "radius": 0.005}, {"pos": [0, 0, 0.015], "radius": 0.005}],
            "walls": [{"name": "bottom", "normal": "+z"}, top]}


@pytest.mark.parametrize("key, value, message", [
    ("force", -1.0, "walls[1].force = -1.0: must be >= 0"),
    ("mass", 0.0, "walls[1].mass = 0.0: must be > 0"),
    ("force_until", -1.0, "walls[1].force_until = -1.0: must be >= 0"),
    ("force_ramp", -1.0, "walls[1].force_ramp = -1.0: must be >= 0"),
    ("touches", "members", "walls[1].touches = 'members'"),
])
def test_bad_wall_keys_are_named(key, value, message):
    with pytest.raises(SceneError) as err:
        scene_from_dict(_servo_scene(**{key: value}))
    assert str(err.value).startswith(message)


def test_carries_needs_a_known_node_set_and_one_carrier():
    data, _ = _data()
    bad = copy.deepcopy(data)
    bad["walls"][1]["carries"] = ["membrane.middle"]
    with pytest.raises(SceneError, match=r"walls\[1\]\.carries = 'membrane\.middle': names no node set"):
        scene_from_dict(bad, source=str(ROOT / "scenes" / "uniaxial" / "x.toml"))
    twice = copy.deepcopy(data)
    twice["walls"][1]["carries"] = ["membrane.start"]
    with pytest.raises(SceneError, match=r"walls\[1\]\.carries .*carried by another wall"):
        scene_from_dict(twice, source=str(ROOT / "scenes" / "uniaxial" / "x.toml"))


def test_member_material_beside_walls_touching_all_is_refused():
    data, _ = _data()
    data["walls"][0]["touches"] = "all"
    with pytest.raises(SceneError, match=r"members\[0\]\.contact_young .*touches"):
        scene_from_dict(data, source=str(ROOT / "scenes" / "uniaxial" / "x.toml"))


def test_bad_triaxial_parameters_are_named():
    with pytest.raises(ValueError, match=r"triaxial\.confining = -1.0"):
        T.triaxial_data(-1.0, PACKING, 0.022, 0.044, R_MIN)
    with pytest.raises(ValueError, match=r"membrane\.thickness = 0\.002"):
        T.triaxial_data(1e5, PACKING, 0.022, 0.044, R_MIN, membrane={**T.LATEX, "thickness": 2e-3})
    with pytest.raises(ValueError, match=r"membrane\.node_radius_over_spacing = 0\.4"):
        T.triaxial_data(1e5, PACKING, 0.022, 0.044, R_MIN, node_radius_over_spacing=0.4)


def test_larger_membrane_nodes_close_the_lattice_and_sit_further_out():
    # nodes of radius s/sqrt 3 reach their triangles' centres (no hole at rest); the lattice then stands
    # a node radius off the specimen, and the pressure is scaled by R / R_m to act as sigma_3 on the specimen
    data, info = T.triaxial_data(1e5, PACKING, 0.022, 0.044, R_MIN, node_radius_over_spacing=1 / math.sqrt(3))
    s = info["membrane"]["spacing"]
    assert info["membrane"]["node_radius"] == pytest.approx(s / math.sqrt(3), rel=1e-15)
    assert info["membrane"]["radius"] == pytest.approx(0.011 + s / math.sqrt(3), rel=1e-15)
    assert data["loads"][0]["value"] == pytest.approx(-1e5 * 0.011 / info["membrane"]["radius"], rel=1e-15)


def test_cli_refuses_a_negative_pressure(capsys):
    assert tbbm_main(["triaxial", "--confining", "-50000"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["tbbm: error: --confining = -50000.0: a confining pressure must be > 0 Pa"]


def test_force_driven_wall_follows_newton_from_rest():
    # with no contact the particles' push is 0: the wall accelerates at F/M along its normal, undamped,
    # u_k = k dt F/M exactly as the leap-frog sums it, and from force_until on it takes its prescribed velocity
    wall = {"force": 3.0, "mass": 2.0, "force_until": 4.5e-6, "force_ramp": 0.0, "velocity": [0.0, 0.0, -0.25], "normal": np.array([0, 0, -1.0]),
            "prescribed": np.array([0.0, 0.0, -0.25]), "speed": 0.0}
    dt = 1e-6
    for k in range(1, 6):
        reference.wall_velocity_step(wall, np.zeros(3), (k - 1) * dt, dt, 0.0)
        assert wall["speed"] == pytest.approx(k * dt * 1.5, rel=1e-12)
        assert np.allclose(wall["velocity"], [0, 0, -k * dt * 1.5], rtol=1e-12, atol=0)
    reference.wall_velocity_step(wall, np.zeros(3), 5 * dt, dt, 0.0)
    assert np.array_equal(wall["velocity"], [0.0, 0.0, -0.25])
    # damped: the resultant's power opposes the motion by (1 - alpha) while it accelerates the wall
    damped = dict(wall, speed=0.0)
    reference.wall_velocity_step(damped, np.zeros(3), 0.0, dt, 0.5)
    assert damped["speed"] == pytest.approx(0.5 * dt * 1.5, rel=1e-12)


def test_ramped_force_drives_a_wall_as_the_sum_of_its_ramp():
    # F t / T at each step's start t = (j - 1) dt, no contact, undamped: after k steps the speed is
    # dt / M sum_{j<k} F j dt / T = F dt^2 k (k - 1) / (2 M T) until T, then it gains F dt / M a step; exact
    # sums of at most 12 terms: 1e-12 leaves the round-off room
    F, M, T, dt = 3.0, 2.0, 8e-6, 1e-6
    wall = {"force": F, "mass": M, "force_until": math.inf, "force_ramp": T, "velocity": [0.0, 0.0, 0.0],
            "normal": np.array([0, 0, 1.0]), "prescribed": np.zeros(3), "speed": 0.0}
    for k in range(1, 13):
        reference.wall_velocity_step(wall, np.zeros(3), (k - 1) * dt, dt, 0.0)
        ramped = min(k, 9)  # the steps that started at t <= T
        want = F * dt * dt * ramped * (ramped - 1) / (2 * M * T) + (k - ramped) * F * dt / M
        assert wall["speed"] == pytest.approx(want, rel=1e-12), k


def test_force_ramp_needs_a_force():
    data = {"particles": [{"pos": [0, 0, 0], "radius": 0.01}], "particle_material": {"density": 2500.0},
            "simulation": {"steps": 1}, "walls": [{"name": "w", "normal": "+z", "force_ramp": 0.01}]}
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.key == "walls[0].force_ramp" and "give the wall `force`" in str(err.value)


def test_mohr_coulomb_recovers_its_line():
    phi, c = math.radians(33.0), 12e3
    N = (1 + math.sin(phi)) / (1 - math.sin(phi))
    s3 = np.array([50e3, 100e3, 200e3])
    fit = A.mohr_coulomb(s3, N * s3 + 2 * c * math.sqrt(N))
    assert fit["friction_angle_deg"] == pytest.approx(33.0, rel=1e-10)
    assert fit["cohesion_pa"] == pytest.approx(c, rel=1e-8)


def test_eurocode_confined_ratio_is_continuous_and_richart_steeper_below():
    # EN 1992-1-1 3.1.9: both branches give 1.25 at 0.05; Richart's 4.1 lies between them above it
    at = A.confined_strength_ratio(0.05)
    assert at["eurocode"] == pytest.approx(1.25, rel=1e-15)
    assert A.confined_strength_ratio(0.2)["eurocode"] == pytest.approx(1.625, rel=1e-15)
    assert A.confined_strength_ratio(0.2)["richart"] == pytest.approx(1.82, rel=1e-15)
    assert A.confined_strength_ratio(0.1)["eurocode_strain"] == pytest.approx(1.375 ** 2, rel=1e-15)


def test_shear_curves_area_correction_on_a_synthetic_cylinder():
    # a cylinder shortened by eps_a at constant volume: A_c = A_0/(1 - eps_a), so sigma_1 = F/A_c
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    h0, v0 = 0.1, 1e-4
    eps = np.array([0.0, 0.0, 0.0, 0.05, 0.10])
    gap = h0 * (1 - eps)
    volume = np.full(5, v0)
    stress = np.array([0.0, 100e3, 100e3, 300e3, 400e3])  # F/A_0
    c = A.shear_curves(t, gap, volume, stress, 100e3, isotropic_time=1.2)
    assert np.allclose(c["eps_a"], [0.0, 0.05, 0.10], rtol=0, atol=1e-15)
    assert np.allclose(c["sigma_1"], stress[2:] * (1 - eps[2:]), rtol=1e-14)
    assert np.allclose(c["q"], stress[2:] * (1 - eps[2:]) - 100e3, rtol=1e-14, atol=1e-9)
    assert A.membrane_correction(0.1, 1.4e6, 3e-4, 0.05, 0.0) == pytest.approx(
        4 * 1.4e6 * 3e-4 * 0.1 / (0.05 * math.sqrt(1 / 0.9)), rel=1e-14)


def test_results_files_of_a_report(tmp_path):
    # the results writer on two synthetic pressures: one CSV row each, their curves copied, the plots made
    from tbbm.studies.triaxial import write_results

    pressures = []
    for p in (50e3, 100e3):
        folder = tmp_path / "out" / f"p{p / 1e3:g}kPa"
        folder.mkdir(parents=True)
        eps = np.linspace(0, 0.15, 20)
        q = 2 * p * eps / (0.01 + eps)
        lines = ["time_s,eps_a,eps_v,sigma_1_pa,q_pa,membrane_stress_pa"]
        lines += [f"{k * 1e-3},{e},{-0.5 * e},{p + qq},{qq},0.0" for k, (e, qq) in enumerate(zip(eps, q))]
        (folder / "curves.csv").write_text("\n".join(lines) + "\n")
        pressures.append({"confining_pa": p, "sigma_1_at_peak_pa": p + float(q.max()), "peak_deviator_pa": float(q.max())})
    fit = A.mohr_coulomb([r["confining_pa"] for r in pressures], [r["sigma_1_at_peak_pa"] for r in pressures])
    report = {"pressures": pressures, "friction_angle_deg": fit["friction_angle_deg"], "cohesion_pa": fit["cohesion_pa"]}
    written = write_results(report, tmp_path / "out", tmp_path / "dest")
    names = sorted(w.name for w in written)
    assert names == ["curves_100kPa.csv", "curves_50kPa.csv", "mohr.png", "q_and_eps_v.png", "triaxial.csv", "triaxial.json"]
    rows = (tmp_path / "dest" / "triaxial.csv").read_text().splitlines()
    assert len(rows) == 3 and rows[0].startswith("confining_pa,")


def test_grains_outside_the_membrane_are_counted():
    # nodes on a cylinder of radius 20 mm; grains at 15 mm are inside, one at 25 mm (between nodes) is out
    ang = np.linspace(0, 2 * math.pi, 60, endpoint=False)
    z = np.linspace(0, 0.05, 20)
    a, zz = np.meshgrid(ang, z)
    nodes = np.column_stack([0.02 * np.cos(a.ravel()), 0.02 * np.sin(a.ravel()), zz.ravel()])
    grains = np.array([[0.015, 0.0, 0.02], [0.0, -0.015, 0.03], [0.025 * math.cos(0.05), 0.025 * math.sin(0.05), 0.026]])
    assert A.grains_outside(grains, nodes) == 1
    assert A.grains_outside(grains[:2], nodes) == 0


def _barrel(rings: int, per_ring: int, height: float, radius: float, amplitude: float, centre=(3e-3, -2e-3)):
    """Membrane-like nodes on r(z) = R_m (1 + a sin(pi z/H)): rings evenly spaced from z = 0 to H (the end
    rings on the platens), every other ring turned half a step as in the lattice, the axis at `centre`."""
    z = np.linspace(0.0, height, rings)
    angle = 2 * math.pi * (np.arange(per_ring)[None, :] + 0.5 * (np.arange(rings)[:, None] % 2)) / per_ring
    r = radius * (1 + amplitude * np.sin(math.pi * z / height))[:, None]
    return np.column_stack([(centre[0] + r * np.cos(angle)).ravel(), (centre[1] + r * np.sin(angle)).ravel(),
                            np.repeat(z, per_ring)])


def test_membrane_profile_of_a_barrel():
    R_m, H, a = 0.0185, 0.07, 0.04
    nodes = _barrel(27, 41, H, R_m, a)
    # one bin per ring (ring j at j/26 falls in bin j of 27): the bins' means are the rings' radii, R_m (1 + a)
    # in the middle, R_m at the ends, so both hold to round-off once the shifted centroid line is taken out
    prof = A.membrane_profile(nodes, 0.0, H, bins=27)
    assert np.array_equal(prof["nodes"], np.full(27, 41))
    assert prof["z_fraction"][13] == pytest.approx(0.5, abs=1e-15)
    assert prof["radius_m"][13] == pytest.approx(R_m * (1 + a), rel=1e-12)
    assert A.bulge_ratio(prof["radius_m"]) == pytest.approx(a, rel=1e-10)
    # 9 bins of width w = 1/9: every ring in the middle bin has sin(pi z/H) between cos(pi w/2) and 1, so its
    # mean radius is within R_m a (1 - cos(pi/18)) = 1.5 % of R_m a below R_m (1 + a); the end bins hold
    # rings off the ends, larger than R_m, so the bulge reads less than a
    coarse = A.membrane_profile(nodes, 0.0, H, bins=9)
    assert coarse["nodes"].sum() == len(nodes)
    assert abs(coarse["radius_m"][4] - R_m * (1 + a)) <= R_m * a * (1 - math.cos(math.pi / 18))
    assert 0.0 < A.bulge_ratio(coarse["radius_m"]) < a


def test_a_straight_membrane_does_not_bulge():
    nodes = _barrel(27, 41, 0.07, 0.0185, 0.0)
    nodes[:, 2] += 0.01  # platens at 10 and 80 mm
    prof = A.membrane_profile(nodes, 0.01, 0.08, bins=10)
    assert np.allclose(prof["radius_m"], 0.0185, rtol=1e-12, atol=0)
    assert abs(A.bulge_ratio(prof["radius_m"])) < 1e-12


def _synthetic_run(folder: Path, R_m: float, h0: float, amplitude: float):
    """A run folder: records.csv whose gap is h0 through the isotropic stage (to 0.03 s), then closes at
    1/s times h0, and two snapshots (3 grains, then a 10-ring membrane), a straight one at 0.03 s and a
    barrel of amplitude a at 0.08 s (between two record rows: the gap interpolated, 0.95 h0)."""
    folder.mkdir(parents=True)
    t = np.array([0.0, 0.01, 0.02, 0.029, 0.03, 0.06, 0.1])
    gap = h0 * (1 - np.maximum(t - 0.03, 0.0))
    lines = ["step,time,stress_bottom,stress_top,gap,strain,volume,platen_contacts,membrane_axial"]
    lines += [f"{k * 100},{tk!r},1e5,1e5,{g!r},0,1e-4,10,0" for k, (tk, g) in enumerate(zip(t, gap))]
    (folder / "records.csv").write_text("\n".join(lines) + "\n")
    (folder / "snapshots").mkdir()
    grains = np.array([[0.0, 0.0, 0.01], [0.005, 0.0, 0.03], [0.0, -0.005, 0.05]])
    for step, time_s, height, a in ((3000, 0.03, h0, 0.0), (8000, 0.08, 0.95 * h0, amplitude)):
        positions = np.vstack([grains, _barrel(10, 41, height, R_m, a)])
        body = "\n".join(",".join(f"{v!r}" for v in row) for row in positions)
        (folder / "snapshots" / f"step_{step:09d}.csv").write_text(f"# step {step} time {time_s!r}\nx,y,z\n{body}\n")


def test_bulge_profiles_of_a_synthetic_run(tmp_path):
    from tbbm.studies.triaxial import analyse_bulge, bulge_profiles, write_results

    R_m, h0, a = 0.0185, 0.07, 0.02
    run_dir = tmp_path / "out" / "p100kPa" / "run"
    _synthetic_run(run_dir, R_m, h0, a)
    info = {"grains": 3, "isotropic_time": 0.03, "membrane": {"radius": R_m}}
    first, second = bulge_profiles(run_dir, info)
    assert first["axial_strain"] == pytest.approx(0.0, abs=1e-15)
    assert np.allclose(first["radial_strain"], 0.0, rtol=0, atol=1e-12) and abs(first["bulge"]) < 1e-12
    assert second["axial_strain"] == pytest.approx(0.05, rel=1e-12)
    # ten rings in ten bins: bin j holds ring j, at z/gap = j/9
    sines = np.sin(math.pi * np.arange(10) / 9)
    assert np.allclose(second["radial_strain"], a * sines, rtol=0, atol=1e-12)
    assert second["bulge"] == pytest.approx(a * sines.max(), rel=1e-10)
    assert bulge_profiles(tmp_path, info) == []  # no snapshots folder
    summary = analyse_bulge(run_dir, info)
    assert [b["axial_strain"] for b in summary] == [first["axial_strain"], second["axial_strain"]]
    rows = (run_dir.parent / "bulge.csv").read_text().splitlines()
    assert rows[0] == "axial_strain,z_fraction,radius_m,radial_strain" and len(rows) == 1 + 2 * 10
    # the results: the profile copied per pressure and bulge.png beside the other files
    eps = np.linspace(0, 0.15, 10)
    curve = ["time_s,eps_a,eps_v,sigma_1_pa,q_pa,membrane_stress_pa"]
    curve += [f"{k * 1e-3},{e},0.0,{1e5 + 1e6 * e},{1e6 * e},0.0" for k, e in enumerate(eps)]
    (run_dir.parent / "curves.csv").write_text("\n".join(curve) + "\n")
    report = {"pressures": [{"confining_pa": 1e5, "sigma_1_at_peak_pa": 2.5e5, "bulge": summary}],
              "friction_angle_deg": 30.0, "cohesion_pa": 0.0}
    written = {w.name for w in write_results(report, tmp_path / "out", tmp_path / "dest")}
    assert {"bulge_100kPa.csv", "bulge.png"} <= written
    assert (tmp_path / "dest" / "bulge_100kPa.csv").read_text().splitlines() == rows


def test_collect_names_a_missing_run_folder(tmp_path, capsys):
    missing = tmp_path / "out" / "p50kPa" / "run"
    assert tbbm_main(["triaxial", "--confining", "50000", "--out", str(tmp_path / "out"), "--collect"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tbbm: error: --collect: no finished run in ") and str(missing) in err[0]


def test_membrane_strains_and_hoop_share_of_a_uniform_cylinder():
    # a cylinder whose radius grows by (1 + e) and height by (1 + z): the strains come back exactly (V = A(R) H
    # with A proportional to R^2), and the hoop share is -E t / (1 - nu^2) (e + nu z) / R (round-off bounds)
    e = np.array([0.0, -0.03, 0.01])
    z = np.array([0.0, -0.002, -0.05])
    radius, height = 0.0185, 0.07
    volume = math.pi * (radius * (1 + e)) ** 2 * height * (1 + z)
    eps_theta, eps_z = A.membrane_strains(volume, height * (1 + z))
    assert eps_theta == pytest.approx(e, abs=1e-14) and eps_z == pytest.approx(z, abs=1e-15)
    share = A.membrane_hoop_share(eps_theta, eps_z, 420.0, 0.33, 0.0175)
    assert share == pytest.approx(-420.0 / (1 - 0.33 ** 2) * (e + 0.33 * z) / 0.0175, rel=1e-12, abs=1e-9)
    assert share[1] > 0.0  # shortened hoopwise, the lattice pushes outward itself


def test_radial_contact_stress_is_the_push_over_the_lateral_surface():
    assert A.radial_contact_stress(np.array([770.0]), np.array([0.07]), 0.0175)[0] == pytest.approx(
        770.0 / (2 * math.pi * 0.0175 * 0.07), rel=1e-15)
