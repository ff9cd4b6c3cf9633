"""Hertz-Mindlin no-slip contacts with an elastic-plastic rolling spring on the pair's relative rolling
(Ai et al. 2011 type C; docs/bond-algorithm.md section 6).

Vectorised over contacts; the tangential and rolling history (shear displacement, rolling moment) is
carried from step to step by pair key i * n + j.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tbbm.harness.dynamics import row_cross as cross, row_dot as dot
from tbbm.reference.bond import scatter_add


def effective_moduli(young: float, poisson: float) -> tuple[float, float]:
    """E* and G* (Pa) for two particles of one material."""
    e_star = 1.0 / (2.0 * (1.0 - poisson ** 2) / young)
    g_star = 1.0 / (2.0 * 2.0 * (2.0 - poisson) * (1.0 + poisson) / young)
    return e_star, g_star


def effective_moduli_pair(young_i: float, poisson_i: float, young_j: float, poisson_j: float) -> tuple[float, float]:
    """E* and G* (Pa) of two particles of two materials: the two compliances add (EDEM's form,
    docs/bond-algorithm.md section 6)."""
    e_star = 1.0 / ((1.0 - poisson_i ** 2) / young_i + (1.0 - poisson_j ** 2) / young_j)
    g_star = 1.0 / (2.0 * (2.0 - poisson_i) * (1.0 + poisson_i) / young_i
                    + 2.0 * (2.0 - poisson_j) * (1.0 + poisson_j) / young_j)
    return e_star, g_star


def pair_material_table(materials: list) -> dict:
    """(K, K) arrays of the contact of material k with material l (scene.contact_materials): e_star,
    g_star (Pa), beta, friction, rolling_friction. k == l: the one-material values; k != l: the summed
    compliances and the smaller friction, rolling friction and restitution (YADE's rule for the friction
    angle)."""
    K = len(materials)
    table = {name: np.zeros((K, K)) for name in ("e_star", "g_star", "beta", "friction", "rolling_friction")}
    for k, a in enumerate(materials):
        for m, b in enumerate(materials):
            if k == m:
                e_star, g_star = effective_moduli(a["young"], a["poisson"])
            else:
                e_star, g_star = effective_moduli_pair(a["young"], a["poisson"], b["young"], b["poisson"])
            table["e_star"][k, m], table["g_star"][k, m] = e_star, g_star
            table["beta"][k, m] = restitution_beta(min(a["restitution"], b["restitution"]))
            table["friction"][k, m] = min(a["friction"], b["friction"])
            table["rolling_friction"][k, m] = min(a["rolling_friction"], b["rolling_friction"])
    return table


def rolling_stiffness(e_star, r_star, delta, rolling_friction):
    """k_r = 2.25 S_n mu_r^2 R*^2 (N m/rad) with the Hertz normal stiffness S_n = 2 E* sqrt(R* delta):
    Wensrich & Katterfeld (2012), the rolling spring of LIGGGHTS's epsd2."""
    return 2.25 * (2.0 * e_star * np.sqrt(r_star * delta)) * rolling_friction ** 2 * r_star ** 2


def hertz_mindlin_energy(e_star: float, g_star: float, r_star, delta, shear, rolling_moment=None,
                         rolling_friction=0.0) -> float:
    """Elastic energy (J) stored in particle-particle contacts: Hertz's (8/15) E* sqrt(R*) delta^2.5
    plus the tangential spring's k_t |s|^2 / 2 with k_t = 8 G* sqrt(R* delta) (s: the shear
    displacement, (k, 3) m; delta: the overlap, m), plus the rolling spring's |M_r|^2 / (2 k_r)
    (rolling_moment (k, 3) N m; rolling_friction mu_r, scalar or (k,); k_r of rolling_stiffness)."""
    s_t = 8.0 * g_star * np.sqrt(r_star * delta)
    total = np.sum((8.0 / 15.0) * e_star * np.sqrt(r_star) * delta ** 2.5 + 0.5 * s_t * dot(shear, shear))
    if rolling_moment is not None and np.any(np.asarray(rolling_friction) > 0):
        k_r = np.broadcast_to(rolling_stiffness(e_star, r_star, delta, rolling_friction), np.shape(delta))
        m2 = dot(rolling_moment, rolling_moment)
        total += np.sum(np.where(k_r > 0, m2 / (2.0 * np.where(k_r > 0, k_r, 1.0)), 0.0))
    return float(total)


def restitution_beta(restitution: float) -> float:
    """beta = ln e / sqrt(ln^2 e + pi^2) (<= 0), the damping ratio term of EDEM's Hertz-Mindlin."""
    log_e = np.log(restitution)
    return float(log_e / np.sqrt(log_e ** 2 + np.pi ** 2))


@dataclass
class ContactState:
    keys: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    shear: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # m
    rolling: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # N m, elastic rolling moment on i
    energy: float = 0.0  # elastic energy stored in the contacts now, J


def candidate_pairs(pos: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """All pairs (i < j) whose spheres overlap or touch, (nc, 2)."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(pos).query_pairs(2.0 * float(radius.max()), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = np.sort(pairs, axis=1)
    d = np.linalg.norm(pos[pairs[:, 1]] - pos[pairs[:, 0]], axis=1)
    return pairs[d < radius[pairs[:, 0]] + radius[pairs[:, 1]]]


def contact_step(state: ContactState, pairs: np.ndarray, overlap0: np.ndarray, pos, vel, angvel, radius,
                 mass, material: dict, dt: float, rolling: bool, table: dict | None = None, material_of=None):
    """Forces of all touching non-bonded pairs; returns (force, moment, sum of |force|, count). The
    engine takes the energy the particles give the contacts from these loads at mid-step velocities.
    Every pair has `material`, or with `table` (pair_material_table) and `material_of` (n,) int the pair
    of its two particles' materials."""
    n = len(pos)
    force = np.zeros((n, 3))
    moment = np.zeros((n, 3))
    i, j = pairs[:, 0], pairs[:, 1]
    chord = pos[j] - pos[i]
    d = np.linalg.norm(chord, axis=1)
    delta = radius[i] + radius[j] - d - overlap0
    touch = delta > 0
    keys = i[touch] * n + j[touch]
    order = np.argsort(keys)  # sorted keys let the next step find each pair's history
    sel = np.flatnonzero(touch)[order]
    i, j, chord, d, delta, keys = i[sel], j[sel], chord[sel], d[sel], delta[sel], keys[order]
    shear = np.zeros((len(keys), 3))
    held = np.zeros((len(keys), 3))
    if len(state.keys) and len(keys):
        where = np.searchsorted(state.keys, keys)
        where = np.minimum(where, len(state.keys) - 1)
        found = state.keys[where] == keys
        shear[found] = state.shear[where[found]]
        if len(state.rolling) == len(state.keys):
            held[found] = state.rolling[where[found]]
    if len(keys) == 0:
        state.keys, state.shear, state.rolling, state.energy = keys, shear, held, 0.0
        return force, moment, 0.0, 0
    nrm = chord / d[:, None]
    if table is None:
        e_star, g_star = effective_moduli(material["young"], material["poisson"])
        beta = restitution_beta(material["restitution"])
        friction, rolling_friction = material["friction"], material["rolling_friction"]
    else:  # per pair: the same arithmetic on arrays
        ki, kj = material_of[i], material_of[j]
        e_star, g_star, beta = table["e_star"][ki, kj], table["g_star"][ki, kj], table["beta"][ki, kj]
        friction, rolling_friction = table["friction"][ki, kj], table["rolling_friction"][ki, kj]
    r_star = radius[i] * radius[j] / (radius[i] + radius[j])
    m_star = mass[i] * mass[j] / (mass[i] + mass[j])
    s_n = 2.0 * e_star * np.sqrt(r_star * delta)
    s_t = 8.0 * g_star * np.sqrt(r_star * delta)
    c_n = -2.0 * np.sqrt(5.0 / 6.0) * beta * np.sqrt(s_n * m_star)
    c_t = -2.0 * np.sqrt(5.0 / 6.0) * beta * np.sqrt(s_t * m_star)
    lever_i = radius[i] - 0.5 * delta
    lever_j = radius[j] - 0.5 * delta
    u = (vel[j] - lever_j[:, None] * cross(angvel[j], nrm)) - (vel[i] + lever_i[:, None] * cross(angvel[i], nrm))
    u_n = dot(u, nrm)
    u_t = u - u_n[:, None] * nrm
    f_n = np.maximum(0.0, (4.0 / 3.0) * e_star * np.sqrt(r_star) * delta ** 1.5 - c_n * u_n)
    # the pair's turn about n in this step: the two spins' mean about n, times dt (YADE ScGeom's twist)
    turn = 0.5 * dot(angvel[i] + angvel[j], nrm) * dt
    cos_t, sin_t = np.cos(turn)[:, None], np.sin(turn)[:, None]

    def carried(vec):
        """Stored tangent vectors into the new tangent plane at their length, then turned about n."""
        length = np.linalg.norm(vec, axis=1)
        flat = vec - dot(vec, nrm)[:, None] * nrm
        flat_len = np.linalg.norm(flat, axis=1)
        flat = np.where(flat_len[:, None] > 0, flat * (length / np.where(flat_len > 0, flat_len, 1.0))[:, None], 0.0)
        return cos_t * flat + sin_t * cross(nrm, flat)

    shear = carried(shear) + u_t * dt
    f_t = -s_t[:, None] * shear - c_t[:, None] * u_t
    f_t_len = np.linalg.norm(f_t, axis=1)
    limit = friction * f_n
    slide = f_t_len > limit
    if slide.any():
        scale = limit[slide] / f_t_len[slide]
        f_t[slide] *= scale[:, None]
        shear[slide] = -f_t[slide] / s_t[slide, None]
    f_j = f_n[:, None] * nrm + f_t
    scatter_add(force, j, f_j)
    scatter_add(force, i, -f_j)
    scatter_add(moment, i, cross(lever_i[:, None] * nrm, -f_t))
    scatter_add(moment, j, cross(-lever_j[:, None] * nrm, f_t))
    held_now = np.zeros_like(held)
    mu_r = np.broadcast_to(np.asarray(rolling_friction, dtype=float), f_n.shape)
    if rolling and np.any(mu_r > 0):
        # Ai et al. (2011) type C: spring on the relative rolling (w_i - w_j without its part along n), a
        # dashpot at the damping ratio of the other two, their sum capped at mu_r R* F_n
        w_rel = angvel[i] - angvel[j]
        w_roll = w_rel - dot(w_rel, nrm)[:, None] * nrm
        k_r = rolling_stiffness(e_star, r_star, delta, mu_r)
        inertia_i = 1.4 * mass[i] * radius[i] ** 2  # I + m r^2 of a solid sphere about the contact point
        inertia_j = 1.4 * mass[j] * radius[j] ** 2
        inertia_r = inertia_i * inertia_j / (inertia_i + inertia_j)
        c_r = -2.0 * np.sqrt(5.0 / 6.0) * beta * np.sqrt(k_r * inertia_r)
        spring = carried(held) - (k_r * dt)[:, None] * w_roll
        damper = -c_r[:, None] * w_roll
        total = spring + damper
        total_len = np.linalg.norm(total, axis=1)
        cap = mu_r * r_star * f_n
        full = total_len > cap
        spring[full] = total[full] * (cap[full] / total_len[full])[:, None]
        damper[full] = 0.0
        spring[mu_r == 0] = 0.0
        damper[mu_r == 0] = 0.0
        held_now = spring
        scatter_add(moment, i, spring + damper)
        scatter_add(moment, j, -(spring + damper))
    state.keys, state.shear, state.rolling = keys, shear, held_now
    state.energy = hertz_mindlin_energy(e_star, g_star, r_star, delta, shear, held_now, mu_r)
    return force, moment, float(np.sum(np.sqrt(dot(f_j, f_j)))), len(keys)


# --------------------------------------------------------------------- particle-plane (platen) contacts

@dataclass
class PlaneState:
    """Elastic tangential force (N, global) of every particle against one plane; zero apart."""
    shear_force: np.ndarray
    energy: float = 0.0  # J stored in the contacts now
    contacts: int = 0


def plane_moduli(particle_young, particle_poisson, wall_young, wall_poisson) -> tuple[float, float]:
    """E* (Pa) of a sphere on a plane of another material, and the shear coefficient 4 G/(2 - nu) (Pa)
    with G and nu the two materials' means (docs/bond-algorithm.md section 7)."""
    e_star = 1.0 / ((1.0 - particle_poisson ** 2) / particle_young + (1.0 - wall_poisson ** 2) / wall_young)
    g_mean = 0.5 * (particle_young / (2.0 * (1.0 + particle_poisson)) + wall_young / (2.0 * (1.0 + wall_poisson)))
    return e_star, 4.0 * g_mean / (2.0 - 0.5 * (particle_poisson + wall_poisson))


def plane_contact_step(state: PlaneState, wall: dict, pos, vel, angvel, radius, mass, material: dict, dt: float):
    """Hertz-Mindlin of every particle against one moving plane, incremental tangential force.

    wall: point (3,) m at this step, normal (3,) towards the particles, velocity (3,) m/s, young, poisson,
    friction, restitution; optionally touch_mask (n,) bool, the particles it may touch. Returns (force (n,3), moment (n,3), force on the wall (3,))."""
    n = len(radius)
    force = np.zeros((n, 3))
    moment = np.zeros((n, 3))
    nrm = np.asarray(wall["normal"], dtype=float)
    h = (pos - np.asarray(wall["point"])) @ nrm
    delta = radius - h
    touch = delta > 0
    if wall.get("touch_mask") is not None:  # touches = "grains", carried particles: never in contact
        touch &= wall["touch_mask"]
    state.shear_force[~touch] = 0.0  # the tangential history ends with the contact
    state.contacts = int(np.count_nonzero(touch))
    if not touch.any():
        state.energy = 0.0
        return force, moment, np.zeros(3)
    idx = np.flatnonzero(touch)
    r, d, m, hk = radius[idx], delta[idx], mass[idx], h[idx]
    e_star, shear_coef = plane_moduli(material["young"], material["poisson"], wall["young"], wall["poisson"])
    zeta = -np.sqrt(5.0 / 6.0) * restitution_beta(wall["restitution"])
    root = np.sqrt(r * d)
    f_hertz = (4.0 / 3.0) * e_star * root * d
    k_n, k_s = 2.0 * e_star * root, shear_coef * root
    c_n, c_s = 2.0 * zeta * np.sqrt(m * k_n), 2.0 * zeta * np.sqrt(m * k_s)
    w = angvel[idx]
    v_rel = vel[idx] - np.asarray(wall["velocity"])
    u_n = v_rel @ nrm
    slip = v_rel - r[:, None] * cross(w, np.broadcast_to(nrm, w.shape))
    u_t = slip - (slip @ nrm)[:, None] * nrm
    f_s = state.shear_force[idx]
    twist = (0.5 * dt * (w @ nrm))[:, None] * nrm  # half a step of the spin about n turns the stored force
    f_s = f_s - cross(f_s, twist)
    f_s = f_s - (k_s * dt)[:, None] * u_t
    f_n = np.maximum(0.0, f_hertz - c_n * u_n)
    limit = wall["friction"] * f_n
    f_len = np.sqrt(dot(f_s, f_s))
    sliding = f_len > limit
    f_s[sliding] *= (limit[sliding] / f_len[sliding])[:, None]
    f_t = np.where(sliding[:, None], f_s, f_s - c_s[:, None] * u_t)
    state.shear_force[idx] = f_s
    total = f_n[:, None] * nrm + f_t
    force[idx] = total
    moment[idx] = cross(-hk[:, None] * nrm, f_t)
    state.energy = float(np.sum((8.0 / 15.0) * e_star * np.sqrt(r) * d ** 2.5 + dot(f_s, f_s) / (2.0 * k_s)))
    return force, moment, -total.sum(axis=0)
