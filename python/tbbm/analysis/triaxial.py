"""The triaxial test's results from a run folder of a scene of :func:`tbbm.cases.triaxial.triaxial_data`.

Pure functions on the records' columns (arrays); the stage split by the scene's isotropic time:

* :func:`isotropic_state` -- the platens' stresses at the end of the isotropic stage;
* :func:`shear_curves` -- axial strain (platen gap, from the start of shearing), volumetric strain
  (the membrane's enclosed volume), the area-corrected axial stress and the deviator q;
* :func:`membrane_correction` -- ASTM D4767's membrane share, 4 E_m t_m eps_a / D_c;
* :func:`radial_contact_stress`, :func:`membrane_hoop_share` -- the grains' mean radial stress on the
  membrane, and the part of the confining pressure the membrane's own hoop force carries;
  :func:`supported_pressure_share` -- the part its held end rings pass to their supports;
* :func:`box_curves`, :func:`value_at_strain` -- the same curves between rigid lateral walls, and a
  curve's value at a given axial strain;
* :func:`mohr_coulomb` -- friction angle and cohesion from the peak states of several pressures;
* :func:`confined_strength_ratio` -- Eurocode 2's f_ck,c / f_ck and Richart's f_cc / f_c.
* :func:`membrane_profile`, :func:`bulge_ratio` -- the membrane's mean radius per height bin and how much
  it bulges (from the snapshots' node positions).
"""
from __future__ import annotations

import math

import numpy as np


def isotropic_state(time: np.ndarray, stress_bottom: np.ndarray, stress_top: np.ndarray, isotropic_time: float) -> dict:
    """The last record row before the shearing starts: the fixed (bottom) and the force-driven (top)
    platen's stresses (Pa, compression positive, over the specimen's initial area)."""
    before = np.flatnonzero(time < isotropic_time)
    if len(before) == 0:
        raise ValueError("triaxial: no record row in the isotropic stage")
    k = int(before[-1])
    return {"row": k, "time": float(time[k]), "axial_stress_bottom": float(stress_bottom[k]),
            "axial_stress_top": float(stress_top[k])}


def shear_curves(time: np.ndarray, gap: np.ndarray, volume: np.ndarray, stress_bottom: np.ndarray,
                 confining: float, isotropic_time: float) -> dict:
    """Curves of the shearing stage (rows from the last isotropic row on): eps_a = (h_0 - h)/h_0 from the
    platen gap h (-), eps_v = (V_0 - V)/V_0 from the membrane's enclosed volume (-, compression
    positive), the current area A_c = A_0 (1 - eps_v)/(1 - eps_a) (ASTM D4767's correction, as a
    factor on the stress over A_0), sigma_1 = stress_bottom A_0/A_c (Pa) and q = sigma_1 - sigma_3 (Pa)."""
    start = isotropic_state(time, stress_bottom, stress_bottom, isotropic_time)["row"]
    h0, v0 = float(gap[start]), float(volume[start])
    eps_a = (h0 - gap[start:]) / h0
    eps_v = (v0 - volume[start:]) / v0
    area_factor = (1.0 - eps_v) / (1.0 - eps_a)
    sigma_1 = stress_bottom[start:] / area_factor
    return {"time": time[start:], "eps_a": eps_a, "eps_v": eps_v, "area_factor": area_factor,
            "sigma_1": sigma_1, "q": sigma_1 - confining}


def membrane_correction(eps_a: float, young: float, thickness: float, diameter: float, eps_v: float) -> float:
    """ASTM D4767's axial stress (Pa) a membrane of modulus E_m (Pa) and thickness t_m (m) carries at
    axial strain eps_a: 4 E_m t_m eps_a / D_c, D_c = D_0 sqrt((1 - eps_v)/(1 - eps_a)) the current diameter."""
    d_c = diameter * math.sqrt((1.0 - eps_v) / (1.0 - eps_a))
    return 4.0 * young * thickness * eps_a / d_c


def radial_contact_stress(push: np.ndarray, gap: np.ndarray, radius) -> np.ndarray:
    """Pa: the grains' mean radial contact stress on the membrane, their outward push on its nodes (N, the
    radial_contact_force record) over the specimen's lateral surface 2 pi R H, R its radius and H the platen
    gap (m)."""
    return np.asarray(push, dtype=float) / (2.0 * math.pi * np.asarray(radius, dtype=float) * np.asarray(gap, dtype=float))


def membrane_strains(volume: np.ndarray, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The membrane's hoop and axial strains (-) from row 0 (the unloaded membrane): eps_z = H/H_0 - 1 from
    the platen gap (its end rings ride on the platens), eps_theta = sqrt((V/V_0)/(H/H_0)) - 1 from its
    enclosed volume V = A(R_m) H (a uniform radius R_m)."""
    h_ratio = np.asarray(gap, dtype=float) / float(gap[0])
    eps_theta = np.sqrt(np.asarray(volume, dtype=float) / float(volume[0]) / h_ratio) - 1.0
    return eps_theta, h_ratio - 1.0


def supported_pressure_share(positions: np.ndarray, triangles: np.ndarray, supported: np.ndarray) -> float:
    """The share (-) of a follower pressure's total force on a lattice that its supported nodes take: each
    triangle (rows of particle indices into positions (n, 3) m) gives a third of p times its area to each of
    its nodes, so the share is sum_t A_t k_t / 3 over sum_t A_t, k_t the triangle's supported nodes. The
    grains then carry the pressure on the rest: a membrane whose end rings are held radially passes this
    share to their supports."""
    tri = np.asarray(triangles, dtype=np.int64)
    p = np.asarray(positions, dtype=float)
    area = 0.5 * np.linalg.norm(np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]), axis=1)
    held = np.isin(tri, np.asarray(supported, dtype=np.int64)).sum(axis=1)
    return float(np.sum(area * held) / (3.0 * np.sum(area)))


def membrane_hoop_share(eps_theta, eps_z, young_thickness: float, poisson: float, radius) -> np.ndarray:
    """Pa: the part of the confining pressure the membrane carries itself, -T / R, so that the grains feel
    sigma_3 minus it: its hoop force per unit length T = E t / (1 - nu^2) (eps_theta + nu eps_z) (N/m, E t
    and nu the lattice's) round a specimen of radius R (m). Positive when the lattice is shortened
    hoopwise (it then pushes outward itself); negative when stretched (it confines the grains more)."""
    hoop_force = young_thickness / (1.0 - poisson ** 2) * (np.asarray(eps_theta) + poisson * np.asarray(eps_z))
    return -hoop_force / np.asarray(radius, dtype=float)


def box_curves(time: np.ndarray, gap: np.ndarray, gap_x: np.ndarray, gap_y: np.ndarray, force_bottom: np.ndarray,
               force_x: np.ndarray, force_y: np.ndarray, isotropic_time: float) -> dict:
    """shear_curves of the rigid-wall prism (rows from the last isotropic row on): eps_a from the platen gap
    h, eps_v = (V_0 - V)/V_0 with V = h g_x g_y the walls' box (-, compression positive), sigma_1 the bottom
    platen's force over the current area g_x g_y, the lateral stress the walls hold, sigma_lat = the mean of
    F_x / (g_y h) and F_y / (g_x h) (Pa), and q = sigma_1 - sigma_lat (Pa); forces in N, gaps in m."""
    start = isotropic_state(time, force_bottom, force_bottom, isotropic_time)["row"]
    h, gx, gy = (np.asarray(a, dtype=float)[start:] for a in (gap, gap_x, gap_y))
    volume = h * gx * gy
    sigma_1 = np.asarray(force_bottom, dtype=float)[start:] / (gx * gy)
    sigma_lat = 0.5 * (np.asarray(force_x, dtype=float)[start:] / (gy * h) + np.asarray(force_y, dtype=float)[start:] / (gx * h))
    return {"row": start, "time": np.asarray(time)[start:], "eps_a": (h[0] - h) / h[0],
            "eps_v": (volume[0] - volume) / volume[0], "sigma_1": sigma_1, "sigma_lat": sigma_lat,
            "q": sigma_1 - sigma_lat}


def value_at_strain(eps_a: np.ndarray, values: np.ndarray, strain: float) -> float:
    """values at axial strain `strain` (-), linear between the rows around its first crossing; NaN if the
    curve never reaches it."""
    eps_a, values = np.asarray(eps_a, dtype=float), np.asarray(values, dtype=float)
    above = np.flatnonzero(eps_a >= strain)
    if len(above) == 0:
        return math.nan
    k = int(above[0])
    if k == 0:
        return float(values[0])
    w = (strain - eps_a[k - 1]) / (eps_a[k] - eps_a[k - 1])
    return float(values[k - 1] + w * (values[k] - values[k - 1]))


def peak_state(curves: dict) -> dict:
    """The row of the largest deviator: q (Pa), eps_a, eps_v (-)."""
    k = int(np.argmax(curves["q"]))
    return {"q": float(curves["q"][k]), "eps_a": float(curves["eps_a"][k]), "eps_v": float(curves["eps_v"][k]),
            "sigma_1": float(curves["sigma_1"][k])}


def mohr_coulomb(sigma_3: np.ndarray, sigma_1: np.ndarray) -> dict:
    """Friction angle (deg) and cohesion (Pa) of the line sigma_1 = N sigma_3 + 2 c sqrt(N) through the
    peak states (least squares), N = (1 + sin phi)/(1 - sin phi). One pressure: c = 0 assumed."""
    s3, s1 = np.asarray(sigma_3, dtype=float), np.asarray(sigma_1, dtype=float)
    if len(s3) == 1:
        N, b = float(s1[0] / s3[0]), 0.0
    else:
        N, b = (float(v) for v in np.polyfit(s3, s1, 1))
    sin_phi = (N - 1.0) / (N + 1.0)
    if not (N > 0 and -1.0 <= sin_phi <= 1.0):  # peaks no Mohr-Coulomb line fits (sigma_1 falling with sigma_3)
        return {"friction_angle_deg": math.nan, "cohesion_pa": math.nan, "N": N}
    return {"friction_angle_deg": math.degrees(math.asin(sin_phi)), "cohesion_pa": b / (2.0 * math.sqrt(N)),
            "N": N}


def confined_strength_ratio(sigma_2_over_fc: float) -> dict:
    """Confined over unconfined strength at sigma_2/f: Eurocode 2 (EN 1992-1-1, 3.1.9), 1 + 5 s for
    s <= 0.05, else 1.125 + 2.5 s; Richart, Brandtzaeg & Brown (1928), 1 + 4.1 s; and Eurocode's strain
    ratio eps_c2,c / eps_c2 = (f_ck,c / f_ck)^2."""
    s = float(sigma_2_over_fc)
    ec2 = 1.0 + 5.0 * s if s <= 0.05 else 1.125 + 2.5 * s
    return {"eurocode": ec2, "richart": 1.0 + 4.1 * s, "eurocode_strain": ec2 ** 2}


def inertial_number(strain_rate: float, mean_diameter: float, density: float, pressure: float) -> float:
    """I = eps_dot d sqrt(rho / p) (-): shearing is quasi-static below about 1e-3 (GDR MiDi 2004)."""
    return strain_rate * mean_diameter * math.sqrt(density / pressure)


def grains_outside(grains: np.ndarray, membrane: np.ndarray) -> int:
    """Grains (centres (n, 3) m) farther from the z axis than the mean of their three nearest membrane nodes
    (k, 3): the grains that went through the membrane (an inside grain's centre lies a grain radius plus a
    node radius inside the membrane's nodes)."""
    from scipy.spatial import cKDTree

    _, near = cKDTree(membrane).query(grains, k=3)
    rho_nodes = np.hypot(membrane[:, 0], membrane[:, 1])[near].mean(axis=1)
    return int(np.count_nonzero(np.hypot(grains[:, 0], grains[:, 1]) > rho_nodes))


def membrane_profile(nodes: np.ndarray, bottom_z: float, top_z: float, bins: int = 10) -> dict:
    """The membrane's radial profile: its nodes (k, 3) m binned by height between the platens at bottom_z and
    top_z (m), `bins` equal bins of the current gap. Per bin: z_fraction, the bin's centre as a fraction of
    the gap from the bottom platen (-); radius_m, the nodes' mean distance (m) from their own centroid line
    (parallel to z through their mean x, y, so a specimen that drifts sideways does not read as a bulge);
    nodes, how many nodes it holds (an empty bin's radius is NaN). The end rings, at the platens, fall in
    the end bins."""
    nodes = np.asarray(nodes, dtype=float)
    fraction = (nodes[:, 2] - bottom_z) / (top_z - bottom_z)
    which = np.clip(np.floor(fraction * bins).astype(int), 0, bins - 1)
    distance = np.hypot(nodes[:, 0] - nodes[:, 0].mean(), nodes[:, 1] - nodes[:, 1].mean())
    count = np.bincount(which, minlength=bins)
    total = np.bincount(which, weights=distance, minlength=bins)
    with np.errstate(invalid="ignore"):
        radius = total / count
    return {"z_fraction": (np.arange(bins) + 0.5) / bins, "radius_m": radius, "nodes": count}


def bulge_ratio(radius: np.ndarray) -> float:
    """How much a radial profile (mean radius per height bin, m, bottom to top) bulges: the largest bin's
    radius over the mean of the two end bins' radii, minus 1 (-); 0 for a straight cylinder. The end bins
    hold the end rings, which the platens carry, so they stand for the specimen's ends."""
    radius = np.asarray(radius, dtype=float)
    return float(np.nanmax(radius) / (0.5 * (radius[0] + radius[-1])) - 1.0)
