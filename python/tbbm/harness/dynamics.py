"""The NumPy harness around the laws: non-viscous damping, the orientation update, kinetic energy (at the
whole steps: whole_step_kinetic_energy), the unbalanced-force ratio and the energy balance (docs/bond-algorithm.md section 4).

Written once for the two Python engines: the reference integrates with it, and the YADE host's recorder (yade_plugin/py/tbbm_recorder.py)
(which has YADE's NewtonIntegrator) takes its energies and force ratio from it. Its C++ twin, for the
LIGGGHTS fixes, is core/include/tbbm/harness.hpp; the two are written apart and compared by the
cross-engine tests. Arrays are (n, 3) row-major per particle; SI units.
"""
from __future__ import annotations

import numpy as np


def row_dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (n, 3) arrays, summed x + y + z in that order."""
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1] + u[..., 2] * v[..., 2]


def row_cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross costs ten times more on small arrays)."""
    return np.stack([u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1],
                     u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
                     u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]], axis=-1)


def nonviscous_damping(force: np.ndarray, vel: np.ndarray, inv_mass: np.ndarray, dt: float, alpha: float) -> np.ndarray:
    """Cundall's non-viscous damping per component, f (1 - alpha sign(f v')) [N or N m], with v' = v +
    dt f / (2 m) the mid-step velocity the undamped load would give (YADE's form). inv_mass: 1/m or 1/I."""
    predicted = vel + 0.5 * dt * force * inv_mass[:, None]
    return force * (1.0 - alpha * np.sign(force * predicted))


def turn_orientation(quat: np.ndarray, angvel: np.ndarray, dt: float) -> np.ndarray:
    """Leap-frog orientation update q <- quat(angle |w| dt about w) q, renormalised (quat: w, x, y, z)."""
    angle = np.linalg.norm(angvel, axis=1) * dt
    with np.errstate(invalid="ignore", divide="ignore"):
        axis = np.where(angle[:, None] > 0, angvel * dt / np.where(angle > 0, angle, 1.0)[:, None], 0.0)
    dw, dv = np.cos(0.5 * angle), axis * np.sin(0.5 * angle)[:, None]
    w, v = quat[:, :1], quat[:, 1:]
    new = np.concatenate([dw[:, None] * w - row_dot(dv, v)[:, None], dw[:, None] * v + w * dv + row_cross(dv, v)],
                         axis=1)
    return new / np.linalg.norm(new, axis=1, keepdims=True)


def kinetic_energy(mass: np.ndarray, inertia: np.ndarray, vel: np.ndarray, angvel: np.ndarray) -> float:
    """Translational plus rotational kinetic energy (m |v|^2 + I |w|^2) / 2 of all particles [J]."""
    return 0.5 * float(np.sum(mass * row_dot(vel, vel)) + np.sum(inertia * row_dot(angvel, angvel)))


def whole_step_velocity(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """The velocity at the instant of a leap-frog step's forces, (v(n-1/2) + v(n+1/2)) / 2 = v(n-1/2) + dt a(n) / 2
    with a(n) the damped acceleration the step used [m/s or rad/s]: before and after are the velocities the
    step starts and ends with."""
    return 0.5 * (before + after)


def whole_step_kinetic_energy(mass: np.ndarray, inertia: np.ndarray, vel_before: np.ndarray, vel_after: np.ndarray,
                              angvel_before: np.ndarray, angvel_after: np.ndarray) -> float:
    """Kinetic energy at the instant of a leap-frog step's forces [J] (the time series' kinetic_energy): that of the
    whole-step velocities (whole_step_velocity), the instant of the bond and contact energies of the same step, so
    that their sum errs by O(dt^2) and not by the first-order m v . a dt / 2 of the half-step velocities."""
    return kinetic_energy(mass, inertia, whole_step_velocity(vel_before, vel_after),
                          whole_step_velocity(angvel_before, angvel_after))


def unbalanced_force_ratio(net: np.ndarray, free: np.ndarray, scale_sum: float, scale_count: int) -> float:
    """YADE's unbalanced-force ratio (the static criterion): mean |net force| over the movable particles
    (some translation free) / mean interaction force magnitude scale_sum / scale_count [-]; 0 when
    nothing moves or nothing pushes. net: force + m g [N]; free: 1 where a translation is free."""
    movable = free.any(axis=1)
    if scale_count == 0 or not movable.any():
        return 0.0
    residual = net * free
    mean_net = float(np.mean(np.sqrt(row_dot(residual, residual))[movable]))
    return mean_net / max(scale_sum / scale_count, 1e-300)


def leapfrog_work(load: np.ndarray, dx: np.ndarray, dv: np.ndarray, dt: float) -> float:
    """Work of constant loads over leap-frog steps from the end states alone [J]: the sum over steps of
    v_mid dt is dx - dt dv / 2, so W = sum load . (dx - dt dv / 2). Exact for forces and gravity; for a
    moment pass the rotation vector as dx (exact about a fixed axis). For hosts that do not see each
    step's mid-step velocities (YADE). It counts every step whole; less step_work_ahead of the last
    step it is the work up to the instant of the energy columns."""
    return float(np.sum(load * (dx - 0.5 * dt * dv)))


def step_work_ahead(load: np.ndarray, vel_after: np.ndarray, dt: float) -> float:
    """The part of a step's work that lies after the instant of its forces [J]: load . v(n+1/2) dt / 2.

    A power booked over a step as P(v_mid) dt is half P(v(n-1/2)) dt / 2 before that instant and half
    P(v(n+1/2)) dt / 2 after it; the energy columns of a row are at the instant of the last step's forces,
    so the running sums of work and dissipation, less this part of the last step, are theirs (a trapezoid
    rule over the whole steps, which keeps the balance second order in dt). For a power affine in the
    velocity, P(v) = load . v + c, pass the constant part's half too (the caller's load . v_wall)."""
    return 0.5 * dt * float(np.sum(load * vel_after))


def dissipated_remainder(external_work: float, kinetic0: float, kinetic: float, bond_energy: float,
                         contact_energy: float) -> float:
    """The dissipated energy as the balance's remainder W_ext + K_0 - K - U_bond - U_contact [J], for a host
    that cannot measure its damping and contact losses step by step; it also holds the integrator's
    energy error."""
    return external_work + kinetic0 - kinetic - bond_energy - contact_energy


def unbalanced_load_ratio(net_force: np.ndarray, net_moment: np.ndarray, free_t: np.ndarray, free_r: np.ndarray,
                          scale_sum: float, moment_scale_sum: float, scale_count: int, length: float) -> float:
    """The unbalanced-force ratio of structures [-]: forces and moments together, moments over a length.

    mean over particles with a free component of (|net force| + |net moment| / length) on the free
    components, over (scale_sum + moment_scale_sum / length) / scale_count, the mean interaction load.
    A member bent by end moments alone carries almost no bond force, so the force ratio alone reads
    round-off over round-off there; with the moments both the roll-up and the loaded frames settle.
    net_force: force + m g [N]; net_moment [N m]; free_t, free_r: (n, 3) 1 where free; length [m]: the
    mean bond length; moment_scale_sum [N m]: sum of |end moment| of the bonds and external moments.
    """
    movable = free_t.any(axis=1) | free_r.any(axis=1)
    if scale_count == 0 or not movable.any():
        return 0.0
    f, m = net_force * free_t, net_moment * free_r
    residual = np.sqrt(row_dot(f, f)) + np.sqrt(row_dot(m, m)) / length
    scale = (scale_sum + moment_scale_sum / length) / scale_count
    return float(np.mean(residual[movable])) / max(scale, 1e-300)
