"""tbbm.analysis.band: the plane of a point cloud (analytic planes), its spread, and the shape that gathers it."""
import math

import numpy as np
import pytest

from tbbm.analysis import band as B

D, H = 0.1, 0.2  # the paper's specimen (m)


def _inclination(x, y, z):
    return B.band_plane(x, y, z)[0]


@pytest.mark.parametrize("angle", [0.0, 30.0, 55.0, 90.0])
def test_band_inclination_of_a_noisy_plane(angle):
    # points spread 50 mm in the plane and 1 mm across it: the fit must find the plane within 1 degree
    # (the across/in-plane spread ratio 0.02 bounds the error of the smallest principal axis far below that)
    rng = np.random.default_rng(3)
    a = np.radians(angle)
    u = np.array([np.cos(a), 0.0, np.sin(a)])          # in-plane direction tilted by angle
    v = np.array([0.0, 1.0, 0.0])
    n = np.cross(u, v)
    s, t, w = rng.uniform(-0.05, 0.05, 2000), rng.uniform(-0.05, 0.05, 2000), rng.normal(0, 0.001, 2000)
    p = s[:, None] * u + t[:, None] * v + w[:, None] * n
    assert _inclination(p[:, 0], p[:, 1], p[:, 2]) == pytest.approx(angle, abs=1.0)
    assert np.isnan(_inclination(p[:5, 0], p[:5, 1], p[:5, 2]))


def test_band_in_a_tall_cylinder_needs_the_cylinder_metric():
    # uniform points in a 100 x 200 mm cylinder: plain PCA calls the shape itself a vertical band,
    # the cylinder metric sees no band (concentration ~1: 20,000 points give a few % of noise)
    rng = np.random.default_rng(5)
    n = 20000
    rad, phi = 0.05 * np.sqrt(rng.uniform(0, 1, n)), rng.uniform(0, 2 * np.pi, n)
    x, y, z = rad * np.cos(phi), rad * np.sin(phi), rng.uniform(0, 0.2, n)
    cyl = B.cylinder_cov(0.1, 0.2)
    assert _inclination(x, y, z) == pytest.approx(90.0, abs=2.0)
    assert B.band_plane(x, y, z, cyl)[1] == pytest.approx(1.0, abs=0.05)
    # the points within 3 mm of a plane at 50 degrees: found within 2 degrees, concentration << 1
    a = np.radians(50.0)
    normal = np.array([-np.sin(a), 0.0, np.cos(a)])
    keep = np.abs((np.column_stack([x, y, z - 0.1])) @ normal) < 0.003
    ang, conc = B.band_plane(x[keep], y[keep], z[keep], cyl)
    assert ang == pytest.approx(50.0, abs=2.0) and conc < 0.05



def _gathered(mask_of, n=2000, background=0.2, seed=0):
    """n points of which 1 - background lie where mask_of(uniform points) holds, the rest uniform in the specimen."""
    rng = np.random.default_rng(seed)
    u = B.uniform_cylinder_points(D, H, 300_000, seed=3)
    inside = u[mask_of(u)]
    k = int(n * (1 - background))
    return np.vstack([inside[rng.choice(len(inside), k)], u[rng.choice(len(u), n - k)]])


def _near_plane(angle_deg, half_width=0.002):
    a = math.radians(angle_deg)
    normal = np.array([-math.sin(a), 0.0, math.cos(a)])
    return lambda u: np.abs((u - [0.0, 0.0, H / 2]) @ normal) < half_width


@pytest.mark.parametrize("name, mask, shape", [
    ("one plane at 35 degrees", _near_plane(35.0), "plane"),
    ("two bands crossing at +-55 degrees", lambda u: _near_plane(55.0)(u) | _near_plane(-55.0)(u), "crossed"),
    ("a double cone of half-angle 40 degrees, apex at mid-height", lambda u: B.cone_distance(u, H / 2, math.radians(40.0)) < 0.003, "cone"),
    ("no band", lambda u: np.ones(len(u), bool), "diffuse"),
])
def test_band_shape_tells_a_plane_from_crossed_bands_a_cone_and_noise(name, mask, shape):
    # 2,000 points, a fifth of them uniform background; the bands are 4-6 mm thick, about the 5 mm slab.
    # A plane-fit inclination exists for all four; only the shape says which it is.
    s = B.band_shape(_gathered(mask), D, H)
    assert s["shape"] == shape, (name, s)
    if shape == "plane":
        assert s["plane_inclination_deg"] == pytest.approx(35.0, abs=3.0)  # the 3-degree grid of normals
    if shape == "crossed":
        assert s["planes_angle_deg"] == pytest.approx(70.0, abs=6.0)  # two grid steps either side
    if shape == "cone":
        assert s["cone_half_angle_deg"] == pytest.approx(40.0, abs=5.0) and s["cone_apex_z_m"] == pytest.approx(H / 2, abs=0.01)
    if shape == "diffuse":  # the search's best slab in noise is the floor a band must clear
        assert s["plane_enrichment"] < 1.2 * s["uniform_floor"] + 1e-12 or s["plane_enrichment"] < B.ENRICHED


def test_bootstrap_spread_falls_as_one_over_root_n_and_the_flat_range_does_not():
    # sampling noise: 4x the bonds halve the bootstrap sd (ratio 2 +- 35 %: 200 resamples estimate an sd to
    # about 5 %, and the band's own draw adds as much); the fit's flat range is a property of the band's
    # shape, so it stays within a few degrees however many bonds sample it
    ref = B.cylinder_cov(D, H)
    small, large = _gathered(_near_plane(30.0, 0.006), 500, 0.5, seed=4), _gathered(_near_plane(30.0, 0.006), 2000, 0.5, seed=5)
    sd_small = B.bootstrap_inclination(small, ref)["inclination_sd_deg"]
    sd_large = B.bootstrap_inclination(large, ref)["inclination_sd_deg"]
    assert 1.3 < sd_small / sd_large < 2.7, (sd_small, sd_large)
    lo_s, hi_s = B.flat_inclinations(small, ref)
    lo_l, hi_l = B.flat_inclinations(large, ref)
    assert lo_l <= 30.0 <= hi_l and abs((hi_s - lo_s) - (hi_l - lo_l)) <= 8.0


def test_post_peak_band_reads_the_bonds_broken_after_the_peak(tmp_path):
    # 300 bonds on the plane z = H/2 + x tan 40 after the peak strain, 300 uniform before it: only the late ones count
    late = _gathered(_near_plane(40.0, 0.001), 300, 0.0, seed=6)
    early = B.uniform_cylinder_points(D, H, 300, seed=7)
    path = tmp_path / "broken_bonds.csv"
    with open(path, "w") as f:
        f.write("iter,time,strain,x,y,z,mode,mode_name,id1,id2\n")
        for k, (p, e) in enumerate([(p, 0.001) for p in early] + [(p, 0.003) for p in late]):
            f.write(f"{k},0,{e},{p[0]},{p[1]},{p[2]},1,tensile,{k},{k + 1}\n")
    r = B.post_peak_band(path, 0.002, D, H, resamples=50)
    assert r["points"] == 300 and r["shape"] == "plane"
    assert r["inclination_deg"] == pytest.approx(40.0, abs=1.0) and r["inclination_sd_deg"] < 1.0
    assert B.post_peak_band(tmp_path / "missing.csv", 0.002, D, H)["shape"] == "none"
