"""The NumPy bond law on its own: stiffness, frames, failure, energy, strengths, time steps."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tbbm.reference import bond as B
from tbbm.reference.strengths import (bond_standard_normal, bond_strengths, nominal_cov_for_realised, realised_cov,
                                     splitmix64, truncation_bound)
from tbbm.reference.timestep import network_bond_time_step, paper_bond_time_step, rayleigh_time_step

E, NU, FS = 200e9, 0.3, 10.0 / 9.0


def terms(r=0.1, L=1.0):
    return B.bond_stiffness_terms(E, NU, FS, np.array([r]), np.array([L]))


def test_stiffness_matrix_is_symmetric_with_six_rigid_body_modes():
    # rotations scaled by L to one unit; zero means below 1e-10 of the largest eigenvalue (round-off)
    K = B.bond_stiffness_local(terms())[0]
    assert np.abs(K - K.T).max() == 0.0
    S = np.diag([1, 1, 1, 1.0, 1.0, 1.0] * 2)
    eig = np.linalg.eigvalsh(S @ K @ S)
    assert np.sum(np.abs(eig) < 1e-10 * eig.max()) == 6
    assert np.all(eig > -1e-10 * eig.max())


def test_rigid_translation_and_small_rotation_give_no_force():
    K = B.bond_stiffness_local(terms(L=2.0))[0]
    translation = np.array([1.0, 2.0, 3.0, 0, 0, 0, 1.0, 2.0, 3.0, 0, 0, 0])
    rotation_z = np.array([0, -1.0, 0, 0, 0, 1.0, 0, 1.0, 0, 0, 0, 1.0])  # theta=1 about z, ends at -+L/2
    assert np.abs(K @ translation).max() == pytest.approx(0.0, abs=1e-6)
    assert np.abs(K @ rotation_z).max() <= 1e-12 * np.abs(K).max()


def test_phi_matches_the_closed_form_for_a_circle():
    # (20/3)(1+nu) r^2 / L^2 for f_s = 10/9 (tbbm-equations.md)
    phi = B.timoshenko_shear_coefficient(E, NU, FS, 0.1, 0.5)
    assert phi == pytest.approx(20.0 / 3.0 * 1.3 * 0.01 / 0.25, rel=1e-14)


def test_frame_rule_paper_jumps_through_z_and_carried_does_not():
    """A bond turning through +Z in small steps: the paper's frame (eqs 21-22) flips e2 by 180
    degrees between two steps; the carried frame changes by no more than the step angle."""
    angles = np.linspace(-0.01, 0.01, 201)
    axes = np.stack([np.sin(angles), np.zeros_like(angles), np.cos(angles)], axis=1)
    paper = B.paper_frame(axes)
    jumps_paper = np.linalg.norm(np.diff(paper[:, 1], axis=0), axis=1).max()
    frame = B.paper_frame(axes[:1])
    jumps = []
    for a in axes[1:]:
        new = B.carried_frame(frame, a[None], np.zeros(1))
        jumps.append(np.linalg.norm(new[0, 1] - frame[0, 1]))
        frame = new
    step = angles[1] - angles[0]
    assert jumps_paper > 1.9
    assert max(jumps) <= 1.01 * step


def test_carried_frame_stays_orthonormal():
    rng = np.random.default_rng(3)
    frame = B.paper_frame(np.array([[0.0, 0.6, 0.8]]))
    for _ in range(2000):
        axis = frame[0, 0] + 0.01 * rng.normal(size=3)
        frame = B.carried_frame(frame, (axis / np.linalg.norm(axis))[None], rng.normal(size=1) * 0.01)
    assert np.abs(frame[0] @ frame[0].T - np.eye(3)).max() < 1e-14
    assert np.linalg.det(frame[0]) == pytest.approx(1.0, abs=1e-14)


def test_energy_is_half_u_K_u_for_a_single_increment():
    # exact for the linear element: round-off tolerance 1e-12
    rng = np.random.default_rng(1)
    t = terms(r=0.05, L=0.3)
    K = B.bond_stiffness_local(t)[0]
    for _ in range(20):
        u = rng.normal(size=12) * 1e-5
        F = K @ u
        assert B.bond_energy_modes(F[None], t).sum() == pytest.approx(0.5 * u @ K @ u, rel=1e-9)


def test_stresses_follow_eqs_26_30():
    sec = B.section_properties(np.array([0.1]))
    F = np.zeros((1, 12))
    F[0, 6], F[0, 0] = 1000.0, -1000.0   # tension
    F[0, 11] = 50.0                        # bending at end b
    F[0, 9], F[0, 3] = 20.0, -20.0        # twist
    F[0, 7], F[0, 1] = 30.0, -30.0        # shear
    st = B.bond_stresses(F, sec)[0]
    A, I, J, r = sec["A"][0], sec["I"][0], sec["J"][0], 0.1
    assert st[0] == pytest.approx(1000 / A + r * 50 / I)
    assert st[1] == pytest.approx(-1000 / A + r * 50 / I)
    assert st[2] == pytest.approx(20 * r / J + 4.0 / 3.0 * 30 / A)


def test_failure_mode_is_the_largest_ratio_and_zero_strength_fails_at_once():
    stress = np.array([[1.0, -1.0, 0.5], [1.0, 3.0, 0.5], [0.0, 0.0, 0.0], [0.5, 0.1, 0.1]])
    strength = np.array([[0.9, 5.0, 0.4], [1.0, 2.0, 9.0], [0.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    assert list(B.failure_mode(stress, strength)) == [3, 2, 1, 0]


def test_splitmix64_published_value_and_strength_draws():
    assert int(splitmix64(np.uint64(0))) == 0xE220A8397B1DCDAF
    n = bond_standard_normal(1, np.arange(20000), np.arange(20000) + 1)
    assert abs(n.mean()) < 0.03 and abs(n.std() - 1.0) < 0.03  # 20000 draws: 4 sigma ~ 0.03
    assert np.array_equal(bond_standard_normal(5, [3, 9], [9, 3]), bond_standard_normal(5, [9, 3], [3, 9]))
    s = bond_strengths([2e6, math.inf, 1e6], [0.8, 0.0, 0.8], n[:1000])
    assert s[:, 0].min() >= 0.0 and s[:, 0].max() <= 4e6 and np.isinf(s[:, 1]).all()
    assert (s[:, 0] == 0).mean() == pytest.approx(0.106, abs=0.03)  # P(N < -1.25) = 0.106


def test_truncated_draws_are_a_truncated_normal():
    # 20000 bonds, bound 1.25 (cov 0.8): |N| <= bound, in-range first draws kept, the truncated
    # normal's variance 1 - 2 c phi(c) / (2 Phi(c) - 1) = 0.4210 (standard error 0.0023; tolerance 5 of them)
    i = np.arange(20000)
    first = bond_standard_normal(1, i, i + 1)
    n = bond_standard_normal(1, i, i + 1, bound=1.25)
    inside = np.abs(first) <= 1.25
    assert np.abs(n).max() <= 1.25 and np.array_equal(n[inside], first[inside])
    assert (~inside).mean() == pytest.approx(0.2113, abs=0.015)  # 2 (1 - Phi(1.25)); 5 sigma
    assert n.var() == pytest.approx(0.4210, abs=0.012) and abs(n.mean()) < 0.025
    s = bond_strengths([2e6, math.inf, 1e6], [0.8, 0.0, 0.8], n)
    assert s[:, 0].min() > 0.0 and s[:, 0].max() < 4e6  # no zero strength left


def _sample_cov(cov, limit, n=200_000, seed=7):
    """Covs of n drawn strengths (unit means) in the scene's order [compressive, tensile, shear]."""
    i = np.arange(n)
    bound = truncation_bound([1.0, 1.0, 1.0], cov) if limit == "truncate" else np.inf
    s = bond_strengths([1.0, 1.0, 1.0], cov, bond_standard_normal(seed, i, i + n, bound))
    return s.std(axis=0) / s.mean(axis=0)


@pytest.mark.parametrize("limit, expected", [("truncate", 0.519), ("clip", 0.651)])
def test_realised_cov_of_the_limited_draw(limit, expected):
    # Table 3's nominal 0.8: the closed form (a truncated normal at |N| <= 1.25, or the clipped one)
    # against 200,000 draws; a sample cov's standard error is about cov / sqrt(2 n) = 0.0008 here, so
    # 0.004 is five of them. The 3-digit value is the formula's, rounded (docs/bond-algorithm.md section 5).
    cov = [0.0, 0.8, 0.8]
    got = realised_cov(cov, limit)
    assert got[0] == 0.0 and abs(got[1] - expected) < 5e-4 and got[1] == got[2]
    assert np.all(np.abs(_sample_cov(cov, limit)[1:] - got[1:]) < 0.004)


@pytest.mark.parametrize("limit", ["truncate", "clip"])
def test_nominal_cov_draws_the_realised_target(limit):
    # the inverse: a realised target per mode gives nominal covs whose draw has it (to the bisection's
    # 1e-12, checked at 1e-9 of the formula; the sample within the 5 standard errors above)
    target = [0.2, 0.5, 0.45]
    nominal = nominal_cov_for_realised(target, limit)
    assert np.all(nominal >= np.array(target))  # the limits only ever narrow the spread
    assert np.allclose(realised_cov(nominal, limit), target, rtol=1e-9, atol=0)
    assert np.all(np.abs(_sample_cov(nominal, limit) - target) < 0.004)


def test_a_realised_cov_beyond_the_reading_is_refused():
    # the truncated normal on [0, 2 S_mean] tends to a uniform as cov grows: its cov never reaches 1/sqrt(3)
    assert realised_cov([0.0, 1e6, 0.0], "truncate")[1] < 1.0 / math.sqrt(3.0)
    with pytest.raises(ValueError, match="cannot be drawn"):
        nominal_cov_for_realised([0.0, 0.8, 0.8], "truncate")
    with pytest.raises(ValueError, match="cannot be drawn"):
        nominal_cov_for_realised([0.0, 1.0, 0.0], "clip")


def test_time_steps_for_two_particles():
    t = terms(r=0.01, L=0.02)
    m, I = np.array([1.0, 1.0]), np.array([1e-4, 1e-4])
    a, b = np.array([0]), np.array([1])
    K1 = t[0, 0]
    assert paper_bond_time_step(a, b, t, m, I) <= 2 * math.sqrt(1.0 / K1)
    dt_net = network_bond_time_step(a, b, t, m, I, np.zeros((2, 6), bool))
    # the exact limit of the free 2-body axial mode is 2 / sqrt(2 K1 / m): the bound is below it
    assert dt_net <= 2.0 / math.sqrt(2.0 * K1 / 1.0)
    assert rayleigh_time_step(1e-3, 2500.0, 30e9, 0.2) == pytest.approx(
        math.pi * 1e-3 * math.sqrt(2500.0 / (30e9 / 2.4)) / (0.1631 * 0.2 + 0.8766))


def test_network_bound_is_below_the_true_critical_step_of_a_chain():
    """Largest eigenvalue of a 10-particle bonded chain (assembled from K) against the bound."""
    n = 10
    t = terms(r=0.5e-3, L=1e-3)
    K = B.bond_stiffness_local(t)[0]
    G = np.zeros((6 * n, 6 * n))
    for e in range(n - 1):
        idx = list(range(6 * e, 6 * e + 12))
        G[np.ix_(idx, idx)] += K
    m = np.full(n, 4e-6)
    I = 0.4 * m * (0.5e-3) ** 2
    diag = np.concatenate([[m[k]] * 3 + [I[k]] * 3 for k in range(n)])
    omega_max = math.sqrt(np.linalg.eigvalsh(G / np.sqrt(np.outer(diag, diag))).max())
    a, b = np.arange(n - 1), np.arange(1, n)
    dt = network_bond_time_step(a, b, np.repeat(t, n - 1, axis=0), m, I, np.zeros((n, 6), bool))
    assert dt <= 2.0 / omega_max
    assert dt >= 0.25 * 2.0 / omega_max  # and not uselessly small
