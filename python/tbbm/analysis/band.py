"""Where a cylinder broke: the plane of the post-peak broken bonds, its uncertainty, and its shape.

A compression test's broken bonds after the peak gather in a band; a single inclined plane, two
crossed bands and a cone (the hourglass of friction at the platens) all occur in DEM and in the
laboratory. A plane fitted to any of them gives an inclination, so the inclination alone says
little: this module adds the fit's spread under resampling (bootstrap over the broken bonds) and
a shape, from how strongly each candidate surface gathers the bonds compared with points spread
uniformly over the specimen. Coordinates in m, the specimen's axis along z through x = y = 0,
its ends at z = 0 and z = height.
"""
from __future__ import annotations

import math

import numpy as np

#: half-width of the slab around a surface, as a fraction of the diameter (5 mm on the paper's 100 mm
#: specimen: one to two particle diameters either side of the band)
SLAB_FRACTION = 0.05
#: a candidate surface gathers the bonds when they are this many times denser near it than a uniform spread
ENRICHED = 1.5


def cylinder_cov(diameter: float, height: float) -> np.ndarray:
    """Covariance (m^2) of points uniform in a cylinder with axis z: R^2/4, R^2/4, H^2/12."""
    r2 = (0.5 * diameter) ** 2
    return np.diag([r2 / 4.0, r2 / 4.0, height ** 2 / 12.0])


def plane_fit(points: np.ndarray, reference_cov: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """(unit normal, concentration) of the plane best fitting points (n, 3).

    The normal minimises the spread of the points along it relative to reference_cov, the
    covariance of points spread uniformly over the specimen (n^T C n / n^T C_ref n, a generalised
    eigenproblem): without it a tall cylinder's own shape would pass for a vertical band.
    Concentration is that smallest ratio: 1 for points spread like the specimen, near 0 for a thin band."""
    from scipy.linalg import eigh

    cov = np.cov((points - points.mean(axis=0)).T)
    ref = np.eye(3) if reference_cov is None else np.asarray(reference_cov, dtype=float)
    w, v = eigh(cov, ref)
    return v[:, 0] / np.linalg.norm(v[:, 0]), float(w[0])


def inclination_deg(normal: np.ndarray) -> float:
    """Inclination of a plane from the horizontal (degrees): 0 a horizontal band, 90 a vertical split."""
    return float(np.degrees(np.arccos(min(1.0, abs(float(normal[2]) / float(np.linalg.norm(normal)))))))


def band_plane(x, y, z, reference_cov: np.ndarray | None = None) -> tuple[float, float]:
    """(inclination in degrees, concentration) of plane_fit; NaNs for fewer than 10 points."""
    pts = np.column_stack([x, y, z]).astype(float)
    if len(pts) < 10:
        return float("nan"), float("nan")
    normal, conc = plane_fit(pts, reference_cov)
    return inclination_deg(normal), conc


def uniform_cylinder_points(diameter: float, height: float, n: int, seed: int = 11) -> np.ndarray:
    """n points uniform in the specimen (m), for the volume share of a region (Monte Carlo, seeded)."""
    rng = np.random.default_rng(seed)
    rad = 0.5 * diameter * np.sqrt(rng.uniform(0.0, 1.0, n))
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    return np.column_stack([rad * np.cos(phi), rad * np.sin(phi), rng.uniform(0.0, height, n)])


def cone_distance(points: np.ndarray, apex_z: float, half_angle: float) -> np.ndarray:
    """Distance (m) from the two nappes of the cone about the axis with apex (0, 0, apex_z) and that
    half-angle (rad): |r cos a - |z - apex_z| sin a|, exact on the near side of a nappe."""
    r = np.hypot(points[:, 0], points[:, 1])
    return np.abs(r * math.cos(half_angle) - np.abs(points[:, 2] - apex_z) * math.sin(half_angle))


def enrichment(near_points: np.ndarray, near_uniform: np.ndarray) -> float:
    """How many times denser the points are in a region than a uniform spread (share / volume share)."""
    vol = float(np.mean(near_uniform))
    return float(np.mean(near_points)) / vol if vol > 0 else float("nan")


def bootstrap_inclination(points: np.ndarray, reference_cov: np.ndarray, resamples: int = 200,
                          seed: int = 1) -> dict:
    """The plane fit's spread over resamples of the points (with replacement, seeded): the inclination's
    standard deviation and 2.5-97.5 % range (degrees), and the normal's mean angle from the full fit's."""
    rng = np.random.default_rng(seed)
    full, _ = plane_fit(points, reference_cov)
    incl, tilt = np.empty(resamples), np.empty(resamples)
    for k in range(resamples):
        normal, _ = plane_fit(points[rng.integers(0, len(points), len(points))], reference_cov)
        incl[k] = inclination_deg(normal)
        tilt[k] = np.degrees(np.arccos(min(1.0, abs(float(normal @ full)))))  # a normal's sign is no information
    return {"inclination_sd_deg": float(np.std(incl, ddof=1)), "inclination_low_deg": float(np.percentile(incl, 2.5)),
            "inclination_high_deg": float(np.percentile(incl, 97.5)), "normal_spread_deg": float(np.mean(tilt))}


def flat_inclinations(points: np.ndarray, reference_cov: np.ndarray, within: float = 0.05) -> tuple[float, float]:
    """The range of inclinations (degrees) over which the plane fit's ratio n^T C n / n^T C_ref n (the
    concentration, minimised over the azimuth) stays within a fraction of its minimum: the fit's own
    curvature. A thin band gives a narrow range; a thick or diffuse one a wide range however many
    bonds resample it (the bootstrap measures the sampling noise, this the fit's indifference)."""
    cov = np.cov((points - points.mean(axis=0)).T)
    normals = hemisphere_normals(1.0)
    ratio = np.einsum("ki,ij,kj->k", normals, cov, normals) / np.einsum("ki,ij,kj->k", normals, reference_cov, normals)
    incl = np.round(np.degrees(np.arccos(np.clip(np.abs(normals[:, 2]), 0.0, 1.0))))
    ok = incl[ratio <= (1.0 + within) * ratio.min()]
    return float(ok.min()), float(ok.max())


def hemisphere_normals(step_deg: float = 3.0) -> np.ndarray:
    """Unit normals covering all plane orientations once (inclination 0-90, azimuth 0-180 degrees), (k, 3)."""
    out = [[0.0, 0.0, 1.0]]
    for incl in np.radians(np.arange(step_deg, 90.0 + 1e-9, step_deg)):
        for az in np.radians(np.arange(0.0, 180.0, step_deg / max(math.sin(incl), 1e-9))):
            out.append([math.sin(incl) * math.cos(az), math.sin(incl) * math.sin(az), math.cos(incl)])
    return np.array(out)


def _slab_counts(points: np.ndarray, normals: np.ndarray, lo: float, width: float, bins: int) -> np.ndarray:
    """Counts (k, bins - 3) of points in each slab of four consecutive bins of that width along each normal
    (the slab |n . x - o| <= 2 width around bin edges o), from one histogram per normal."""
    out = np.empty((len(normals), bins - 3))
    for start in range(0, len(normals), 256):  # 256 normals at a time keep the projections in a few MB
        chunk = normals[start:start + 256]
        idx = np.clip(((points @ chunk.T - lo) / width).astype(np.int64), 0, bins - 1)
        hist = np.bincount((idx + np.arange(len(chunk)) * bins).ravel(), minlength=len(chunk) * bins)
        c = np.cumsum(hist.reshape(len(chunk), bins), axis=1)
        out[start:start + len(chunk)] = c[:, 3:] - np.concatenate([np.zeros((len(chunk), 1)), c[:, :-4]], axis=1)
    return out


def densest_slab(points: np.ndarray, uniform: np.ndarray, slab: float, normals: np.ndarray,
                 min_volume: float = 0.03) -> tuple[float, np.ndarray, float]:
    """(enrichment, normal, offset) of the slab |n . x - offset| <= slab that gathers the points most
    densely, over the given normals and offsets in steps of slab / 2; slabs holding less than min_volume of
    the specimen are skipped (at the ends a sliver with a few points would pass for a band)."""
    reach = float(np.max(np.linalg.norm(uniform, axis=1))) + slab  # every projection lies within +-reach
    width = 0.5 * slab
    bins = int(math.ceil(2.0 * reach / width)) + 1
    cp = _slab_counts(points, normals, -reach, width, bins)
    cq = _slab_counts(uniform, normals, -reach, width, bins)
    e = np.where(cq >= min_volume * len(uniform), (cp / len(points)) / np.maximum(cq, 1.0) * len(uniform), -np.inf)
    k, j = np.unravel_index(int(np.argmax(e)), e.shape)
    return float(e[k, j]), normals[k], -reach + (j + 2) * width  # the slab's centre: its four bins' middle edge


def band_shape(points: np.ndarray, diameter: float, height: float, slab: float | None = None,
               uniform: int = 20_000) -> dict:
    """The surface that gathers the points best, and how strongly (enrichment: density within slab of it
    over a uniform spread's, 1 for no gathering; the uniform spread by 20,000 seeded points, a few % noise).

    Candidates: the densest plane (densest_slab over normals 3 degrees apart); the densest plane of the
    points left outside its slab, against the specimen left outside (two crossed bands when that one
    reaches ENRICHED and half the first's enrichment and the normals differ by more than 20 degrees);
    the densest cone about the axis (apex height over 21 levels, half-angle 5-85 degrees). shape:
    "diffuse" when nothing reaches ENRICHED or 1.2 x uniform_floor (the densest plane of as many
    uniformly spread points: what the search finds in noise), "cone" when the cone beats the plane by 20 % (a plane is a
    cone of 90 degrees, so it has to win clearly), else "crossed" or "plane"."""
    slab = SLAB_FRACTION * diameter if slab is None else slab
    u = uniform_cylinder_points(diameter, height, uniform)
    normals = hemisphere_normals()
    e1, n1, o1 = densest_slab(points, u, slab, normals)
    near1 = np.abs(points @ n1 - o1) <= slab
    rest, u_rest = points[~near1], u[np.abs(u @ n1 - o1) > slab]
    e2, n2 = float("nan"), None
    if len(rest) >= 10:
        e2, n2, _ = densest_slab(rest, u_rest, slab, normals)
    cone = (float("-inf"), float("nan"), float("nan"))
    for apex in np.linspace(0.0, height, 21):
        for a in np.radians(np.arange(5.0, 86.0, 5.0)):
            e = enrichment(cone_distance(points, apex, a) <= slab, cone_distance(u, apex, a) <= slab)
            if e > cone[0]:
                cone = (e, float(apex), float(np.degrees(a)))
    between = float(np.degrees(np.arccos(min(1.0, abs(float(n1 @ n2)))))) if n2 is not None else float("nan")
    # the best of many slabs gathers even uniform points somewhat: the same search on as many uniform
    # points (another seed) is the floor a band has to clear
    floor = densest_slab(uniform_cylinder_points(diameter, height, len(points), seed=12), u, slab, normals)[0]
    gathers = max(ENRICHED, 1.2 * floor)
    crossed = n2 is not None and e2 >= gathers and e2 >= 0.5 * e1 and between > 20.0
    if max(e1, cone[0]) < gathers:
        shape = "diffuse"
    elif cone[0] > 1.2 * e1:
        shape = "cone"
    else:
        shape = "crossed" if crossed else "plane"
    return {"shape": shape, "plane_enrichment": e1, "plane_inclination_deg": inclination_deg(n1),
            "plane_share": float(np.mean(near1)), "second_plane_enrichment": e2,
            "second_plane_inclination_deg": inclination_deg(n2) if n2 is not None else float("nan"),
            "planes_angle_deg": between, "cone_enrichment": cone[0], "cone_apex_z_m": cone[1],
            "cone_half_angle_deg": cone[2], "uniform_floor": floor, "slab_m": slab}


def post_peak_points(broken_csv, eps_c: float) -> np.ndarray:
    """Positions (m) of the bonds that broke after the peak strain eps_c, from a broken_bonds.csv(.gz)."""
    from pathlib import Path

    if not Path(broken_csv).is_file():
        return np.empty((0, 3))
    d = np.genfromtxt(broken_csv, delimiter=",", names=True, dtype=None, encoding="utf-8")
    d = np.atleast_1d(d)
    late = d["strain"] > eps_c
    return np.column_stack([d["x"][late], d["y"][late], d["z"][late]]).astype(float)


def post_peak_band(broken_csv, eps_c: float, diameter: float, height: float, resamples: int = 200) -> dict:
    """The band of the bonds broken after the peak: inclination and concentration (plane_fit, cylinder
    metric), the bootstrap's spread and the shape; NaNs (shape "none") for fewer than 10 bonds."""
    pts = post_peak_points(broken_csv, eps_c)
    if len(pts) < 10:
        return {"inclination_deg": float("nan"), "concentration": float("nan"), "inclination_sd_deg": float("nan"),
                "shape": "none", "points": len(pts)}
    ref = cylinder_cov(diameter, height)
    normal, conc = plane_fit(pts, ref)
    out = {"inclination_deg": inclination_deg(normal), "concentration": conc, "points": len(pts)}
    out.update(bootstrap_inclination(pts, ref, resamples))
    out["inclination_flat_low_deg"], out["inclination_flat_high_deg"] = flat_inclinations(pts, ref)
    out.update(band_shape(pts, diameter, height))
    return out
