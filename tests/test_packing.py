"""Tests of tbbm.scene.packing (dense random cylinder packings).  Whole file: well under a minute.

Sizes: the named 'tiny' specimen (D = 22 mm, H = 44 mm, paper radii 1.15-2.71 mm, ~300
spheres) and a custom short wide cylinder (D = 30 mm, H = 15 mm).  Such small cylinders are
only 3.9-5.7 mean diameters across, so the wall effect (spheres cannot fill the space next to
a wall) keeps their overall porosity well above the paper's 0.37, even though their core is as
dense as the paper's (core porosity ~0.35).  The porosity target is therefore tested at values
these containers can reach (0.45, 0.47), and the "target not reachable" path with 0.37.
"""
import math

import numpy as np
import pytest

from tbbm.scene import packing as P
R_MIN, R_MAX = P.PAPER_RADII
TINY = P.SPECIMEN_SIZES["tiny"]
CUSTOM = (0.030, 0.015)
TOL = P.OVERLAP_TOLERANCE * R_MIN            # largest overlap allowed, m


@pytest.fixture(scope="module")
def tiny():
    D, H = TINY
    pos, radius, meta = P.cylinder_packing(D, H, R_MIN, R_MAX, porosity=0.45, seed=1, return_meta=True)
    return D, H, pos, radius, meta


@pytest.fixture(scope="module")
def custom():
    D, H = CUSTOM
    pos, radius, meta = P.cylinder_packing(D, H, R_MIN, R_MAX, porosity=0.47, seed=3, return_meta=True)
    return D, H, pos, radius, meta


@pytest.fixture(scope="module")
def tiny_paper_target():
    """0.37 is not reachable in the tiny cylinder: spheres are removed until it relaxes."""
    D, H = TINY
    pos, radius, meta = P.cylinder_packing(D, H, R_MIN, R_MAX, porosity=0.37, seed=1, return_meta=True)
    return D, H, pos, radius, meta


@pytest.fixture(params=["tiny", "custom", "tiny_paper_target"])
def any_packing(request):
    return request.getfixturevalue(request.param)


def test_porosity_within_001_of_a_reachable_target(tiny, custom):
    # Tolerance 0.01: the sphere count is chosen so the drawn solid volume is the target to
    # within half a sphere (one 2.71 mm sphere is 0.5 % of the custom cylinder, less of the
    # tiny one), and the clipping integral is exact to < 1e-6, so 0.01 is a generous bound.
    for D, H, pos, radius, meta, target in [(*tiny, 0.45), (*custom, 0.47)]:
        assert meta["spheres_removed"] == 0
        phi = P.packing_porosity(pos, radius, D, H)
        assert abs(phi - target) < 0.01
        assert phi == pytest.approx(meta["porosity_reached"], abs=1e-12)


def test_unreachable_target_is_reported_not_faked(tiny_paper_target):
    # With the paper's 0.37 the tiny cylinder jams; the generator removes random spheres and
    # reports the porosity it reached (> 0.37), measured the same way as packing_porosity.
    D, H, pos, radius, meta = tiny_paper_target
    assert meta["spheres_removed"] > 0
    assert meta["spheres"] == len(radius) == meta["spheres_drawn"] - meta["spheres_removed"]
    phi = P.packing_porosity(pos, radius, D, H)
    assert phi == pytest.approx(meta["porosity_reached"], abs=1e-12)
    assert 0.37 < phi < 0.47
    # the core (2 r_max from the walls) is as dense as random close packing allows (~0.35):
    # evidence that the missing density is a wall effect, not a poorly relaxed packing
    assert P.core_porosity(pos, radius, D, H) < 0.40


def test_no_overlap_above_tolerance(any_packing):
    # Tolerance: OVERLAP_TOLERANCE x r_min = 1e-3 x 1.15 mm = 1.15 um (the generator's stop rule)
    D, H, pos, radius, meta = any_packing
    pairs = P.contact_pairs(pos, radius, gap=0.0)
    worst = P.pair_overlaps(pos, radius, pairs).max(initial=0.0)
    assert worst <= TOL
    assert P.max_overlap(pos, radius, D, H) <= TOL


def test_every_sphere_inside_the_container(any_packing):
    # Spheres are projected exactly inside at the end; 1e-12 m allows for float rounding
    # of hypot/clip on coordinates of ~1e-2 m.
    D, H, pos, radius, meta = any_packing
    assert P.wall_penetration(pos, radius, D, H).max() <= 1e-12
    assert np.all((radius >= R_MIN) & (radius <= R_MAX))


def test_reproducible_for_same_seed_different_for_another(tiny):
    D, H, pos, radius, meta = tiny
    pos2, radius2 = P.cylinder_packing(D, H, R_MIN, R_MAX, porosity=0.45, seed=1)
    assert np.array_equal(pos, pos2) and np.array_equal(radius, radius2)    # bit for bit
    pos3, radius3 = P.cylinder_packing(D, H, R_MIN, R_MAX, porosity=0.45, seed=2)
    assert len(radius3) != len(radius) or not np.array_equal(radius, radius3)
    assert not np.allclose(pos[:10], pos3[:10])


def test_fabric_anisotropy_measure():
    rng = np.random.default_rng(0)
    m = 20000
    v = rng.normal(size=(m + 1, 3))
    pos = np.cumsum(v, axis=0)                       # chain: pair k joins k and k+1
    pairs = np.column_stack([np.arange(m), np.arange(1, m + 1)])
    a = P.fabric_anisotropy(pos, None, pairs)
    # isotropic directions: E[a^2] = 1/m, so a ~ 1/sqrt(m) = 0.007; 3/sqrt(m) bound
    assert a < 3 / math.sqrt(m)
    parallel = np.column_stack([np.zeros(m + 1), np.zeros(m + 1), np.arange(m + 1.0)])
    assert P.fabric_anisotropy(parallel, None, pairs) == pytest.approx(1.0)


@pytest.mark.parametrize("name", ["tiny", "custom"])
def test_packing_fabric_is_isotropic(name, request):
    # Bound 3/sqrt(m), m = number of bond pairs at eta = 1.1.  For m independent isotropic
    # directions a^2 m is chi^2 with 5 degrees of freedom / 5 (99.9 % quantile: a < 2.0/sqrt(m));
    # the extra margin covers correlated neighbour directions and the small systematic
    # layering at the walls.  An ordered or compressed packing gives a of 0.1-1 (>> bound).
    D, H, pos, radius, meta = request.getfixturevalue(name)
    bonds = P.bond_pairs_within(pos, radius, 1.1)
    assert P.fabric_anisotropy(pos, radius, bonds) < 3 / math.sqrt(len(bonds))


def test_save_load_round_trip_exact(tiny, tmp_path):
    D, H, pos, radius, meta = tiny
    path = tmp_path / "p.csv"
    P.save_packing(path, pos, radius, meta)
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# {") and lines[1] == "x,y,z,r" and len(lines) == len(radius) + 2
    pos2, radius2, meta2 = P.load_packing(path)
    assert np.array_equal(pos, pos2) and np.array_equal(radius, radius2)    # repr floats: exact
    assert meta2 == meta


def test_gzipped_packing_loads_the_same_numbers(tiny, tmp_path):
    """The committed paper packing is a .csv.gz: load_packing reads it bit for bit like the CSV."""
    import gzip

    D, H, pos, radius, meta = tiny
    path = tmp_path / "p.csv"
    P.save_packing(path, pos, radius, meta)
    with open(path, "rb") as src, gzip.open(tmp_path / "p.csv.gz", "wb") as dst:
        dst.write(src.read())
    pos2, radius2, meta2 = P.load_packing(tmp_path / "p.csv.gz")
    assert np.array_equal(pos, pos2) and np.array_equal(radius, radius2) and meta2 == meta
    # the meta line alone (run_uniaxial's specimen diameter), from either file
    assert P.packing_meta(path) == P.packing_meta(tmp_path / "p.csv.gz") == meta


def test_cache_hit_returns_same_file_without_regenerating(tmp_path, monkeypatch):
    D, H = TINY
    pos, radius, meta, path = P.cached_cylinder_packing(D, H, R_MIN, R_MAX, 0.45, 1, cache_dir=tmp_path)
    assert not meta["cache_hit"] and path.exists() and path.parent == tmp_path
    assert P.GENERATOR_VERSION in path.name
    mtime = path.stat().st_mtime_ns

    def no_generation(*args, **kwargs):
        raise AssertionError("regenerated although cached")

    monkeypatch.setattr(P, "cylinder_packing", no_generation)
    pos2, radius2, meta2, path2 = P.cached_cylinder_packing(D, H, R_MIN, R_MAX, 0.45, 1, cache_dir=tmp_path)
    assert meta2["cache_hit"] and path2 == path and path.stat().st_mtime_ns == mtime
    assert np.array_equal(pos, pos2) and np.array_equal(radius, radius2)
    # another seed or generator version is another file
    assert P.packing_file_name(D, H, R_MIN, R_MAX, 0.45, 2) != path.name


def test_bonds_per_particle_plausible_for_small_cylinder(tiny):
    # Paper (28,982 spheres, most of them far from walls): 8.22 bonds per particle at eta = 1.1.
    # In the tiny cylinder about half the spheres touch a wall, where half the neighbourhood
    # is missing (~2/3 of the bulk count), so the mean drops to about 8.2 x (1/2 + 1/2 x 2/3)
    # ~ 6.8; range [5, 8.2].  Spheres whose centres are >= 2 r_max from every wall have a
    # full neighbourhood but this packing is looser overall (0.45): range [6, 10].
    D, H, pos, radius, meta = tiny
    bonds = P.bond_pairs_within(pos, radius, 1.1)
    per_particle = 2 * len(bonds) / len(radius)
    assert 5.0 <= per_particle <= 8.22
    counts = np.bincount(bonds.ravel(), minlength=len(radius))
    rho = np.hypot(pos[:, 0], pos[:, 1])
    core = (rho <= D / 2 - 2 * R_MAX) & (pos[:, 2] >= 2 * R_MAX) & (pos[:, 2] <= H - 2 * R_MAX)
    assert core.sum() >= 20
    assert 6.0 <= counts[core].mean() <= 10.0


def test_bond_pairs_within_matches_brute_force(tiny):
    D, H, pos, radius, meta = tiny
    bonds = P.bond_pairs_within(pos, radius, 1.1)
    i, j = np.triu_indices(len(radius), 1)
    dist = np.linalg.norm(pos[j] - pos[i], axis=1)
    sel = dist <= 1.1 * (radius[i] + radius[j])
    assert np.array_equal(bonds, np.column_stack([i[sel], j[sel]]))
    hist = P.coordination_histogram(len(radius), bonds)
    assert hist.sum() == len(radius) and (np.arange(len(hist)) * hist).sum() == 2 * len(bonds)


def test_clipped_sphere_volumes_exact():
    # closed forms: a sphere inside, half a sphere through an end plate, a cap, and a sphere
    # on a very large cylinder's side wall (-> half); quadrature error < 1e-6 relative
    r = 1e-3
    v = 4 / 3 * math.pi * r ** 3
    pos = np.array([[0, 0, 5e-3], [0, 0, 0.0], [0, 0, 10e-3 - 0.5e-3], [1.0, 0, 5e-3]])
    got = P.sphere_volume_in_cylinder(pos, np.full(4, r), 1.0, 0.0, 10e-3)
    h = r - 0.5e-3                                       # cap above z = 10 mm, height h
    cap = math.pi * h ** 2 * (3 * r - h) / 3
    assert got == pytest.approx([v, v / 2, v - cap, v / 2], rel=1e-6)
    # sphere straddling a cylinder of comparable radius: compare with Monte-Carlo (2e6 points)
    rng = np.random.default_rng(5)
    pts = rng.uniform(-r, r, size=(2_000_000, 3))
    pts = pts[np.einsum("ij,ij->i", pts, pts) <= r * r] + np.array([1.5e-3, 0.0, 0.0])
    frac = np.mean(np.hypot(pts[:, 0], pts[:, 1]) <= 2e-3)
    exact = P.sphere_volume_in_cylinder(np.array([[1.5e-3, 0, 0.0]]), np.array([r]), 2e-3, -1, 1)[0]
    assert exact / v == pytest.approx(frac, abs=3e-3)   # MC standard error ~4e-4


def test_scene_from_a_gzipped_packing_file_is_the_generated_cylinder(tmp_path):
    """`tbbm uniaxial --packing F.csv.gz` (make demo, tbbm table4 --run) builds the very specimen of
    `--size`: same positions and radii bit for bit after seating, so its runs are the same runs."""
    import gzip
    import shutil

    from tbbm.cases.uniaxial import get_packing, uniaxial_scene_text
    from tbbm.scene import load_scene

    gz = tmp_path / "tiny.csv.gz"
    with open(get_packing("tiny"), "rb") as src, gzip.open(gz, "wb") as dst:
        shutil.copyfileobj(src, dst)
    scenes = []
    for name, text in (("generated", uniaxial_scene_text(48, "tiny")),
                       ("file", uniaxial_scene_text(48, "custom", packing_file=str(gz), diameter=TINY[0]))):
        (tmp_path / f"{name}.toml").write_text(text)
        scenes.append(load_scene(tmp_path / f"{name}.toml"))
    a, b = scenes
    assert a.n_particles > 200 and np.array_equal(a.pos, b.pos) and np.array_equal(a.radius, b.radius)
