"""Critical time steps (eqs 38-40 and the network bound of docs/bond-algorithm.md section 3)."""
from __future__ import annotations

import math

import numpy as np

from tbbm.scene import SceneError


def rayleigh_time_step(radius_min: float, density: float, young: float, poisson: float) -> float:
    """Rayleigh step (s) of the smallest particle (eq 38)."""
    shear_modulus = young / (2.0 * (1.0 + poisson))
    return float(np.pi * radius_min * np.sqrt(density / shear_modulus) / (0.1631 * poisson + 0.8766))


def paper_bond_time_step(a, b, terms, mass, inertia) -> float:
    """The paper's per-bond estimate 2 sqrt(m_min / K_max), rotational analogue included (eq 39), s."""
    if len(a) == 0:
        return np.inf
    m_min = np.minimum(mass[a], mass[b])
    i_min = np.minimum(inertia[a], inertia[b])
    k_trans = np.maximum(terms[:, 0], terms[:, 1])
    k_rot = np.maximum(terms[:, 3], terms[:, 4])
    return float(min(np.min(2.0 * np.sqrt(m_min / k_trans)), np.min(2.0 * np.sqrt(i_min / k_rot))))


def network_bond_time_step(a, b, terms, mass, inertia, blocked) -> float:
    """Block-Gershgorin bound on the stable leap-frog step of the bonded network (s).

    omega_max^2 <= max over particles and DOF groups of the row sums of block norms of
    M^-1/2 K M^-1/2; a particle with many bonds sees them all, unlike the per-bond estimate.
    `blocked` is (n, 6) over x y z X Y Z; a fully blocked group has no row.
    """
    if len(a) == 0:
        return np.inf
    n = len(mass)
    K1, K2, K3, K4, K5, K6 = terms.T
    kt, kr, krc = np.maximum(K1, K2), np.maximum(K4, K5), np.maximum(K4, np.abs(K6))
    m, I = mass, inertia
    trans = np.zeros(n)
    rot = np.zeros(n)
    for i, j in ((a, b), (b, a)):
        np.add.at(trans, i, kt / m[i] + kt / np.sqrt(m[i] * m[j]) + K3 / np.sqrt(m[i] * I[i])
                  + K3 / np.sqrt(m[i] * I[j]))
        np.add.at(rot, i, K3 / np.sqrt(I[i] * m[i]) + K3 / np.sqrt(I[i] * m[j]) + kr / I[i]
                  + krc / np.sqrt(I[i] * I[j]))
    rows = np.concatenate([trans[~blocked[:, :3].all(axis=1)], rot[~blocked[:, 3:].all(axis=1)]])
    if len(rows) == 0 or rows.max() <= 0:
        return np.inf
    return float(2.0 / np.sqrt(rows.max()))


def damping_time_step_factor(alpha: float) -> float:
    """1 / sqrt(1 + alpha) (-): Cundall's non-viscous damping scales a force by up to (1 + alpha), and a
    leap-frog oscillator with it grows just above dt = 2 / (omega sqrt(1 + alpha)) (measured in
    tests/test_time_step_damping.py; docs/bond-algorithm.md section 3)."""
    if not 0.0 <= alpha < 1.0:
        raise SceneError("simulation.damping", alpha, "must be in [0, 1)")
    return 1.0 / math.sqrt(1.0 + alpha)


def critical_time_step(dt_bond: float, dt_network: float, dt_rayleigh: float, contacts: bool, damping: float) -> float:
    """The one critical step (s): min(per-bond, network, Rayleigh if contacts) x the damping factor."""
    dt = min(dt_bond, dt_network, dt_rayleigh) if contacts else min(dt_bond, dt_network)
    return dt * damping_time_step_factor(damping)
