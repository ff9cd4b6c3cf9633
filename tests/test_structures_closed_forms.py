"""Continuum closed forms of tbbm.analysis.structures against tabled values and against independent
numerical solutions written here (shooting, direct stiffness, energy quadrature, finite elements).

Each test states its tolerance and why. Random parameters use a fixed seed, printed (pytest -s)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, linalg, optimize

from tbbm.analysis import structures as st

SEED = 20240611


def _rng(name: str) -> np.random.Generator:
    print(f"{name}: numpy seed {SEED}")
    return np.random.default_rng(SEED)


# --- 1. elastica --------------------------------------------------------------------------------

#: alpha = P L^2/(E I): tip drop / L, shortening / L, tip rotation (rad), to 5 digits
ELASTICA_TABLE = {
    1.0: (0.30172, 0.05643, 0.46135),
    2.0: (0.49346, 0.16064, 0.78175),
    10.0: (0.81061, 0.55500, 1.43029),
    20.0: (0.86870, 0.68389, 1.53293),
}


@pytest.mark.parametrize("alpha", sorted(ELASTICA_TABLE))
@pytest.mark.parametrize("method", [st.elastica_tip, st.elastica_tip_shooting])
def test_elastica_reproduces_the_tabled_five_digits(alpha, method):
    # 5 digits given: half a unit of the last digit is the rounding allowance
    got = method(alpha)
    for value, tabled in zip(got, ELASTICA_TABLE[alpha]):
        assert abs(value - tabled) <= 5e-6, (alpha, got)


def test_elastica_elliptic_and_shooting_agree():
    # two independent methods, each converged to ~1e-13: 1e-8 leaves room for the ODE's tolerance
    for alpha in np.concatenate([np.linspace(0.5, 20.0, 9), [0.7, 3.3, 14.2]]):
        elliptic = st.elastica_tip(alpha)
        shooting = st.elastica_tip_shooting(alpha)
        assert np.max(np.abs(np.subtract(elliptic, shooting))) < 1e-8, alpha


def test_elastica_small_load_is_linear_beam_theory():
    # alpha = 1e-3: the first nonlinear terms are relative O(alpha^2) = 1e-6, so 1e-5 relative
    drop, shortening, rotation = st.elastica_tip(1e-3)
    assert drop == pytest.approx(1e-3 / 3.0, rel=1e-5)
    assert rotation == pytest.approx(1e-3 / 2.0, rel=1e-5)
    # shortening = (1/2) int theta^2 ds = alpha^2/15 for theta = alpha (s - s^2/2) (second order)
    assert shortening == pytest.approx(1e-6 / 15.0, rel=1e-3)


def test_reissner_without_compliance_is_the_elastica():
    # same ODE when both compliances are zero: agreement to the integration tolerance
    for alpha in (0.5, 2.0, 20.0):
        assert np.allclose(st.elastica_tip_reissner(alpha, 0.0, 0.0), st.elastica_tip(alpha),
                           rtol=0.0, atol=1e-9)


def test_reissner_converges_linearly_to_the_elastica():
    # the compliances enter at first order: halving them must halve the difference (to 2 %),
    # and compliance 1e-6 must stay within 1e-4 of the inextensible tip at alpha = 10
    alpha = 10.0
    base = np.array(st.elastica_tip(alpha))
    d1 = np.array(st.elastica_tip_reissner(alpha, 1e-4, 2e-4)) - base
    d2 = np.array(st.elastica_tip_reissner(alpha, 0.5e-4, 1e-4)) - base
    assert np.all(np.abs(d1) > 1e-6)
    assert np.allclose(d2 / d1, 0.5, atol=0.01)
    assert np.max(np.abs(np.array(st.elastica_tip_reissner(alpha, 1e-6, 1e-6)) - base)) < 1e-4


def test_reissner_extension_and_shear_add_drop():
    # at a large load the axis is in tension and the shear strain tilts the tip further down
    alpha = 5.0
    inext = st.elastica_tip(alpha)[0]
    assert st.elastica_tip_reissner(alpha, 0.01, 0.0)[0] > inext + 1e-3
    assert st.elastica_tip_reissner(alpha, 0.0, 0.01)[0] > inext + 1e-3


def _reissner_by_quadrature(alpha, e, g):
    """Reissner cantilever by its first integral: theta'' = -dPhi/dtheta with
    Phi = alpha sin(theta) + alpha^2 (e - g) sin(theta)^2/2, so theta'^2 = 2 (Phi(theta0) - Phi(theta))
    and every tip quantity is a quadrature over theta (theta = theta0 - u^2 removes the root singularity)."""

    def drop_of_phi(th0, u):
        # Phi(theta0) - Phi(theta0 - u^2) factored so that small u keeps its digits
        th = th0 - u * u
        d_sin = 2.0 * math.cos(th0 - 0.5 * u * u) * math.sin(0.5 * u * u)
        return d_sin * (alpha + 0.5 * alpha ** 2 * (e - g) * (math.sin(th0) + math.sin(th)))

    def over_theta(f, th0):
        def integrand(u):
            return 2.0 * u * f(th0 - u * u) / math.sqrt(2.0 * drop_of_phi(th0, u))
        return integrate.quad(integrand, 0.0, math.sqrt(th0), epsabs=1e-14, epsrel=1e-12, limit=200)[0]

    th0 = optimize.brentq(lambda th: over_theta(lambda _t: 1.0, th) - 1.0, 1e-6, 0.5 * math.pi - 1e-6,
                          xtol=1e-15)
    x = over_theta(lambda th: (1 + alpha * e * math.sin(th)) * math.cos(th)
                   - alpha * g * math.cos(th) * math.sin(th), th0)
    y = over_theta(lambda th: (1 + alpha * e * math.sin(th)) * math.sin(th)
                   + alpha * g * math.cos(th) ** 2, th0)
    return y, 1.0 - x, th0


@pytest.mark.parametrize("alpha, e, g", [(5.0, 0.01, 0.03), (10.0, 0.02, 0.0), (2.0, 0.0, 0.05), (15.0, 0.005, 0.005)])
def test_reissner_shooting_against_its_first_integral(alpha, e, g):
    # two independent solutions of the same equations, each to ~1e-12: 1e-8
    shooting = st.elastica_tip_reissner(alpha, e, g)
    quadrature = _reissner_by_quadrature(alpha, e, g)
    assert np.max(np.abs(np.subtract(shooting, quadrature))) < 1e-8, (shooting, quadrature)
    assert abs(shooting[0] - st.elastica_tip(alpha)[0]) > 1e-3  # the compliances matter here


@pytest.mark.parametrize("slenderness", [3.0, 5.0, 10.0])
def test_reissner_small_load_is_the_linear_timoshenko_cantilever(slenderness):
    # alpha = 1e-5: geometric nonlinearity is relative O(alpha) at most, so 1e-5 relative; the tip
    # ratio of the deep-cantilever formula follows from the section's compliances
    nu, f_s = 0.3, st.shear_form_factor_circle(0.3)
    axial = (1.0 / slenderness) ** 2 / 16.0            # E I/(E A L^2) = d^2/(16 L^2)
    shear = f_s * (1.0 + nu) * (1.0 / slenderness) ** 2 / 8.0
    alpha = 1e-5
    drop = st.elastica_tip_reissner(alpha, axial, shear)[0]
    ratio = st.timoshenko_cantilever_tip_ratio(slenderness, nu, f_s)
    assert drop / (alpha / 3.0) == pytest.approx(ratio, rel=1e-5)
    assert ratio > 1.0 + 1e-3


# --- 2. roll-up -----------------------------------------------------------------------------------


def test_rollup_closes_into_a_circle():
    # round-off only: sin(2 pi) ~ 2.4e-16
    x, y, rot = st.rollup_tip(2.0 * math.pi)
    assert math.hypot(x, y) < 1e-14
    assert rot == pytest.approx(2.0 * math.pi, rel=0, abs=0)
    x, y, _ = st.rollup_tip(math.pi)  # half circle: tip above the root at the diameter 2/m
    assert (x, y) == pytest.approx((0.0, 2.0 / math.pi), abs=1e-15)


def test_rollup_tip_lies_on_the_circle_of_radius_EI_over_M():
    # the tip is on the circle centred at (0, 1/m) of radius 1/m; the arc length from the root is 1
    rng = _rng("rollup")
    for m in rng.uniform(0.05, 2.0 * math.pi, 20):
        x, y, rot = st.rollup_tip(m)
        assert math.hypot(x, y - 1.0 / m) == pytest.approx(1.0 / m, rel=1e-13)
        chord = math.hypot(x, y)
        assert chord == pytest.approx(2.0 / m * math.sin(m / 2.0), rel=1e-12)  # chord of arc 1
        assert rot == m
    assert st.rollup_tip(1e-12) == pytest.approx((1.0, 5e-13, 1e-12), rel=1e-9)


# --- 3. deep cantilever ---------------------------------------------------------------------------


def test_timoshenko_tip_ratio_from_the_section_formulas():
    # the ratio written with A, I, G of a circle of diameter L/slenderness; exact arithmetic
    E, nu, L = 70e9, 0.33, 2.0
    for slenderness, f_s in [(2.0, 10.0 / 9.0), (5.0, st.shear_form_factor_circle(nu)), (50.0, 1.2)]:
        d = L / slenderness
        A, I, G = math.pi * d ** 2 / 4.0, math.pi * d ** 4 / 64.0, E / (2.0 * (1.0 + nu))
        expected = 1.0 + 3.0 * f_s * E * I / (G * A * L ** 2)
        assert st.timoshenko_cantilever_tip_ratio(slenderness, nu, f_s) == pytest.approx(expected, rel=1e-14)
    assert st.timoshenko_cantilever_tip_ratio(1e4, 0.3, 10.0 / 9.0) == pytest.approx(1.0, abs=1e-8)
    sec = st.circular_section(0.2, E, nu)
    assert sec["I"] / sec["A"] == pytest.approx(0.2 ** 2 / 16.0, rel=1e-14)


# --- 4. portal frame ------------------------------------------------------------------------------


def _frame_element_stiffness(x1, y1, x2, y2, EA, EI):
    """Global stiffness of a 2D Euler-Bernoulli frame element (dofs u, v, theta at each end)."""
    L = math.hypot(x2 - x1, y2 - y1)
    c, s = (x2 - x1) / L, (y2 - y1) / L
    a, b12, b6, b4, b2 = EA / L, 12 * EI / L ** 3, 6 * EI / L ** 2, 4 * EI / L, 2 * EI / L
    k_local = np.array([
        [a, 0, 0, -a, 0, 0],
        [0, b12, b6, 0, -b12, b6],
        [0, b6, b4, 0, -b6, b2],
        [-a, 0, 0, a, 0, 0],
        [0, -b12, -b6, 0, b12, -b6],
        [0, b6, b2, 0, -b6, b4],
    ])
    rot = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]])
    T = linalg.block_diag(rot, rot)
    return T.T @ k_local @ T


def _portal_sway_by_direct_stiffness(k, h=1.0, b=1.7, EI_c=1.0, H=1.0):
    """Sway of the loaded corner by the direct stiffness method; EA 1e9 E I_c/h^2 (axially rigid)."""
    EI_b = k * EI_c * b / h
    EA = 1e9 * EI_c / h ** 2
    nodes = [(0.0, 0.0), (0.0, h), (b, h), (b, 0.0)]
    elements = [(0, 1, EI_c), (1, 2, EI_b), (3, 2, EI_c)]
    K = np.zeros((12, 12))
    for i, j, EI in elements:
        ke = _frame_element_stiffness(*nodes[i], *nodes[j], EA, EI)
        dofs = [3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2]
        K[np.ix_(dofs, dofs)] += ke
    free = [3, 4, 5, 6, 7, 8]  # nodes 0 and 3 are fixed
    F = np.zeros(12)
    F[3] = H
    u = np.linalg.solve(K[np.ix_(free, free)], F[free])
    return u[0] / (H * h ** 3 / EI_c)


def test_portal_sway_against_a_direct_stiffness_solve():
    # axial compliance of the stiffness model is 1e-9 relative and the solve is well conditioned
    # enough for 1e-6 relative
    rng = _rng("portal")
    for k in rng.uniform(0.1, 10.0, 12):
        assert st.portal_sway_ratio(k) == pytest.approx(_portal_sway_by_direct_stiffness(k), rel=1e-6), k


def test_portal_sway_limits():
    # k -> 0: two cantilevers (1/6); k -> infinity: two fixed-guided columns (1/24)
    assert st.portal_sway_ratio(0.0) == pytest.approx(1.0 / 6.0, rel=1e-15)
    assert st.portal_sway_ratio(1e9) == pytest.approx(1.0 / 24.0, rel=1e-8)


# --- 5. pinched ring ------------------------------------------------------------------------------


def test_thin_ring_values():
    # the classical numbers to their 5 digits
    short, wide = st.ring_pinched(0.3, 2.0)
    assert short == pytest.approx(0.14878, abs=5e-6)
    assert wide == pytest.approx(0.13662, abs=5e-6)
    assert short == pytest.approx(math.pi / 4 - 2 / math.pi, rel=1e-15)


def _ring_energy(P, Q, R, EI, EA, GA_fs):
    """Complementary energy of the whole ring by quadrature: pinch P (inward, along y) and pull Q
    (outward, along x); the redundant moment at the x-axis cut from zero relative rotation."""

    def resultants(phi, M0):
        # quarter from the x-axis cut (phi = 0) to the load point (phi = pi/2); forces on the part
        # before phi: (Q/2, P/2) at (R, 0) and the couple M0
        M = M0 + 0.5 * P * R * (1.0 - math.cos(phi)) + 0.5 * Q * R * math.sin(phi)
        N = -0.5 * Q * math.sin(phi) + 0.5 * P * math.cos(phi)
        V = 0.5 * Q * math.cos(phi) + 0.5 * P * math.sin(phi)
        return M, N, V

    def rotation(M0):  # dU/dM0 over the quarter
        # the integral is ~0 at the root, so the tolerance is absolute, on the moment scale
        return integrate.quad(lambda p: resultants(p, M0)[0] / EI * R, 0.0, 0.5 * math.pi,
                              epsabs=1e-14 * scale * R / EI, epsrel=1e-13)[0]

    scale = (abs(P) + abs(Q)) * R + 1.0
    M0 = optimize.brentq(rotation, -scale, scale, xtol=1e-15 * scale, rtol=1e-15)

    def density(phi):
        M, N, V = resultants(phi, M0)
        return (M * M / EI + N * N / EA + V * V / GA_fs) * 0.5 * R

    return 4.0 * integrate.quad(density, 0.0, 0.5 * math.pi, epsabs=0, epsrel=1e-13)[0]


def test_ring_castigliano_against_the_energy_by_quadrature():
    # U is quadratic in (P, Q), so central differences are exact up to the quadrature's ~1e-13
    rng = _rng("ring")
    for _ in range(4):
        R, EI = rng.uniform(0.1, 2.0), rng.uniform(0.5, 5.0)
        EA = EI / (R * R) / rng.uniform(0.001, 0.2)      # EI/(EA R^2) in [0.001, 0.2]
        GA_fs = EI / (R * R) / rng.uniform(0.001, 0.3)
        P, h = 1.0, 0.5
        unit = P * R ** 3 / EI
        short = (_ring_energy(P + h, 0.0, R, EI, EA, GA_fs) - _ring_energy(P - h, 0.0, R, EI, EA, GA_fs)) / (2 * h)
        wide = (_ring_energy(P, h, R, EI, EA, GA_fs) - _ring_energy(P, -h, R, EI, EA, GA_fs)) / (2 * h)
        expected = st.ring_pinched(R, EI, EA, GA_fs)
        assert short / unit == pytest.approx(expected[0], rel=1e-9)
        assert wide / unit == pytest.approx(expected[1], rel=1e-9)
        # the compliance terms matter at these ratios: the thin-ring value alone would fail
        assert abs(expected[0] - st.ring_pinched(R, EI)[0]) > 1e-4


# --- 6. ring buckling -----------------------------------------------------------------------------


def test_ring_buckling_loads():
    # exact coefficients: 3 (follower pressure), 4 (central), 4.5 (dead) times E I/R^3
    R, EI = 0.5, 3.0
    assert st.ring_buckling_load(R, EI) == pytest.approx(3.0 * EI / R ** 3, rel=1e-15)
    assert st.ring_buckling_load(R, EI, "dead") == pytest.approx(4.5 * EI / R ** 3, rel=1e-15)
    assert st.ring_buckling_load(R, EI, "central") == pytest.approx(4.0 * EI / R ** 3, rel=1e-15)
    with pytest.raises(ValueError):
        st.ring_buckling_load(R, EI, "hydrostatic!")


# --- 7. plates --------------------------------------------------------------------------------------


def _levy_centre_deflection(aspect):
    """Centre of the simply supported a x b plate (b = aspect a) by Levy's single series
    (Timoshenko & Woinowsky-Krieger sec. 30): an independent summation of the same solution."""
    total = 0.0
    for m in range(1, 400, 2):
        am = m * math.pi * aspect / 2.0
        edge = (am * math.tanh(am) + 2.0) / (2.0 * math.cosh(am)) if am < 700.0 else 0.0
        term = (1.0 - edge) / m ** 5
        total += (-1) ** ((m - 1) // 2) * term
    return 4.0 / math.pi ** 5 * total


def test_square_plate_centre_navier_against_levy():
    # both series converged to ~1e-12; the function promises 1e-10 relative
    w = st.plate_centre_deflection("square_simply_supported", 0.3)
    assert w == pytest.approx(0.00406, abs=5e-6)
    assert w == pytest.approx(_levy_centre_deflection(1.0), rel=1e-10)
    assert st.plate_centre_deflection("square_simply_supported", 0.1) == w  # nu-independent


@pytest.mark.parametrize("aspect, tabled", [(1.5, 0.00772), (2.0, 0.01013), (3.0, 0.01223), (4.0, 0.01282), (5.0, 0.01297)])
def test_rectangular_plate_centre_against_the_table(aspect, tabled):
    # Timoshenko & Woinowsky-Krieger Table 8 (coefficient alpha of w = alpha q a^4/D), 3 digits;
    # and Levy's series to 1e-9
    w = st.plate_rectangle_ss_deflection(0.5, 0.5 * aspect, aspect)
    assert w == pytest.approx(tabled, abs=5e-6)
    assert w == pytest.approx(_levy_centre_deflection(aspect), rel=1e-9)


def test_rectangular_plate_symmetry_edges_and_strip_limit():
    rng = _rng("plate")
    aspect = 1.7
    x = rng.uniform(0.0, 1.0, 30)
    y = rng.uniform(0.0, aspect, 30)
    w = st.plate_rectangle_ss_deflection(x, y, aspect)
    # mirror symmetry about both centre lines: same sums with sines of mirrored arguments, 1e-10
    assert np.allclose(w, st.plate_rectangle_ss_deflection(1.0 - x, y, aspect), rtol=1e-10, atol=1e-15)
    assert np.allclose(w, st.plate_rectangle_ss_deflection(x, aspect - y, aspect), rtol=1e-10, atol=1e-15)
    # swapping the sides of a rectangle: w_{b x a}(y, x) a'^4 scaling, a' = b
    w_swapped = st.plate_rectangle_ss_deflection(y / aspect, x / aspect, 1.0 / aspect) * aspect ** 4
    assert np.allclose(w, w_swapped, rtol=1e-9, atol=1e-14)
    assert np.all(w > 0)
    edges = st.plate_rectangle_ss_deflection(np.array([0.0, 1.0, 0.3, 0.3]), np.array([0.4, 0.4, 0.0, aspect]), aspect)
    assert np.max(np.abs(edges)) < 1e-14
    # a long plate's centre tends to the strip in cylindrical bending, 5/384: Levy's edge term is
    # 4/pi^5 (5 pi + 2)/(2 cosh 5 pi) = 2.7e-6 relative at b/a = 10, hence 1e-5
    long_plate = st.plate_rectangle_ss_deflection(0.5, 5.0, 10.0)
    assert long_plate == pytest.approx(5.0 / 384.0, rel=1e-5)
    assert long_plate < 5.0 / 384.0
    assert long_plate == pytest.approx(_levy_centre_deflection(10.0), rel=1e-9)


def test_navier_partial_sums_converge_to_the_returned_value():
    # the truncation error of the centre's series falls by about 2^4 per doubling (tail ~ N^-4)
    exact = st.plate_centre_deflection("square_simply_supported")
    errors = [abs(st._navier_partial(0.5, 0.5, 1.0, n) - exact) for n in (8, 16, 32, 64)]
    assert all(e2 < e1 / 8.0 for e1, e2 in zip(errors, errors[1:]))
    assert errors[-1] < 1e-8 * exact


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.3, 0.45])
def test_circular_plates_from_the_axisymmetric_solution(nu):
    # w = r^4/64 + C1 r^2 + C2 (per q/D, a = 1) with the edge conditions solved here: exact algebra
    def centre(clamped):
        # rows: w(1) = 0; clamped w'(1) = 0, or simply supported w''(1) + nu w'(1) = 0
        if clamped:
            A = np.array([[1.0, 1.0], [2.0, 0.0]]); rhs = -np.array([1 / 64, 4 / 64])
        else:
            A = np.array([[1.0, 1.0], [2.0 + 2.0 * nu, 0.0]]); rhs = -np.array([1 / 64, (12 + 4 * nu) / 64])
        return np.linalg.solve(A, rhs)[1]

    assert st.plate_centre_deflection("circle_clamped", nu) == pytest.approx(centre(True), rel=1e-14)
    assert st.plate_centre_deflection("circle_simply_supported", nu) == pytest.approx(centre(False), rel=1e-14)
    with pytest.raises(ValueError):
        st.plate_centre_deflection("triangle", nu)


# --- 8. Hencky membrane -----------------------------------------------------------------------------


def _membrane_by_shooting(nu):
    """Foppl-Hencky membrane shot from the centre in stress-displacement form (S, U, W), edge u = 0.

    Units: S = sigma_r/(E q^2 a^2/t^2)^(1/3), U = u/(a (q a/(E t))^(2/3)), W as w0; rho = r/a."""
    rho0 = 1e-3

    def rhs(rho, state):
        S, U, _W = state
        s_theta = U / rho + nu * S            # Hooke: eps_theta = s_theta - nu S = U/rho
        eps_r = S - nu * s_theta
        slope = -rho / (2.0 * S)              # vertical equilibrium
        return [(s_theta - S) / rho, eps_r - 0.5 * slope ** 2, slope]

    def edge(b0):
        b1 = -1.0 / (64.0 * b0 ** 2)          # start on the centre's regular expansion
        start = [b0 + b1 * rho0 ** 2, rho0 * ((1 - nu) * b0 + (3 - nu) * b1 * rho0 ** 2), 0.0]
        sol = integrate.solve_ivp(rhs, (rho0, 1.0), start, method="DOP853", rtol=1e-12, atol=1e-14)
        return sol.y[:, -1]

    b0 = optimize.brentq(lambda b: edge(b)[1], 0.2, 1.0, xtol=1e-14)
    w0 = -edge(b0)[2] + rho0 ** 2 / (4.0 * b0)  # plus the centre's cap, rho0^2/(4 b0)
    return b0, w0


@pytest.mark.parametrize("nu", [0.3, 0.5, 0.0])
def test_hencky_series_against_a_shooting_solve(nu):
    # series with 80 terms ~1e-12, shooting start error ~rho0^4 = 1e-12: 1e-8 relative
    series = st.hencky_membrane(nu)
    b0, w0 = _membrane_by_shooting(nu)
    print(f"nu = {nu}: w0 = {series['w0']:.6f}, sigma_r(0) = {series['sigma_centre']:.6f}")
    assert series["w0"] == pytest.approx(w0, rel=1e-8)
    assert series["sigma_centre"] == pytest.approx(b0, rel=1e-8)
    assert st.hencky_membrane_centre(nu) == series["w0"]


def test_hencky_values_for_nu_03():
    # the corrected Hencky solution: centre stress 1.7244/4 in Hencky's normalisation (4 digits);
    # the centre deflection coefficient is 0.6534, 1.3 % below the 0.662 sometimes quoted
    m = st.hencky_membrane(0.3)
    assert 4.0 * m["sigma_centre"] == pytest.approx(1.7244, abs=5e-5)
    assert m["w0"] == pytest.approx(0.6534, abs=5e-5)
    # edge: zero hoop strain, sigma_theta = nu sigma_r
    assert m["sigma_theta_edge"] == pytest.approx(0.3 * m["sigma_r_edge"], rel=1e-12)


# --- 9. Timoshenko cantilever frequency ----------------------------------------------------------


def _circular_beam(slenderness, L=1.0, E=210e9, nu=0.3, rho=7800.0):
    d = L / slenderness
    sec = st.circular_section(d, E, nu)
    return dict(L=L, E=E, G=sec["G"], rho=rho, A=sec["A"], I=sec["I"],
                kappa=1.0 / st.shear_form_factor_circle(nu))


def _euler_bernoulli_frequency(p):
    root = optimize.brentq(lambda x: 1.0 + math.cos(x) * math.cosh(x), 1.5, 2.5, xtol=1e-15)
    return root ** 2 / (2 * math.pi * p["L"] ** 2) * math.sqrt(p["E"] * p["I"] / (p["rho"] * p["A"]))


def _timoshenko_fe_frequency(p, n_elements):
    """First frequency (Hz) of a clamped-free Timoshenko beam: 2-node elements (w, psi), one-point shear
    integration (no locking), consistent translational and rotary mass."""
    h = p["L"] / n_elements
    EI, kGA = p["E"] * p["I"], p["kappa"] * p["G"] * p["A"]
    k_bend = EI / h * np.array([[0, 0, 0, 0], [0, 1, 0, -1], [0, 0, 0, 0], [0, -1, 0, 1.0]])
    B = np.array([-1.0 / h, -0.5, 1.0 / h, -0.5])  # w' - psi at the element midpoint
    k_el = k_bend + kGA * h * np.outer(B, B)
    m2 = h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    m_el = np.zeros((4, 4))
    m_el[np.ix_([0, 2], [0, 2])] = p["rho"] * p["A"] * m2
    m_el[np.ix_([1, 3], [1, 3])] = p["rho"] * p["I"] * m2
    n = 2 * (n_elements + 1)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    for e in range(n_elements):
        dofs = slice(2 * e, 2 * e + 4)
        K[dofs, dofs] += k_el
        M[dofs, dofs] += m_el
    K, M = K[2:, 2:], M[2:, 2:]  # clamp node 0
    omega2 = linalg.eigh(K, M, eigvals_only=True, subset_by_index=[0, 0])[0]
    return math.sqrt(omega2) / (2 * math.pi)


def test_slender_timoshenko_cantilever_is_euler_bernoulli():
    # slenderness 200: shear and rotary inertia lower f by ~1e-5 relative; the bound is 1e-4
    p = _circular_beam(200.0)
    f = st.timoshenko_cantilever_frequency(**p)
    assert f == pytest.approx(_euler_bernoulli_frequency(p), rel=1e-4)
    assert f < _euler_bernoulli_frequency(p)


@pytest.mark.parametrize("slenderness", [2.0, 4.0])
def test_deep_timoshenko_cantilever_against_finite_elements(slenderness):
    # 200 linear elements converge as h^2 (error ~1e-5 here); Richardson with 100 elements removes
    # that term, leaving ~1e-8; 1e-6 relative on the extrapolated value
    p = _circular_beam(slenderness)
    f = st.timoshenko_cantilever_frequency(**p)
    f200 = _timoshenko_fe_frequency(p, 200)
    f100 = _timoshenko_fe_frequency(p, 100)
    extrapolated = (4.0 * f200 - f100) / 3.0
    print(f"L/d = {slenderness}: exact {f:.6f} Hz, FE200 {f200:.6f}, extrapolated {extrapolated:.6f}, "
          f"Euler-Bernoulli {_euler_bernoulli_frequency(p):.6f}")
    assert f == pytest.approx(f200, rel=1e-4)
    assert f == pytest.approx(extrapolated, rel=1e-6)
    assert f < 0.97 * _euler_bernoulli_frequency(p)  # deep enough for the check to matter


def test_polygon_ring_under_pressure_tends_to_the_thin_rings_hoop_strain():
    """R'/R = 1/(1 + q R cos(pi/N)/(E A)): the hoop force of a polygon is q times its apothem; as N grows
    it tends to the continuous ring's q R (relative gap in the shrinkage (pi/N)^2/2, to 1e-6 at N = 4096
    from the cosine's series), and at N = 4 the apothem is R/sqrt(2) exactly."""
    R, q, EA = 1.0, 3.0, 1e6
    shrink = lambda n: 1.0 - st.polygon_ring_radius_under_pressure(R, q, EA, n) / R  # noqa: E731
    ring = 1.0 - 1.0 / (1.0 + q * R / EA)
    assert abs(shrink(4096) / ring - 1.0) < 1e-6
    square = 1.0 - 1.0 / (1.0 + q * R / (EA * math.sqrt(2.0)))
    assert abs(shrink(4) - square) <= 1e-15
    with pytest.raises(ValueError, match="segments"):
        st.polygon_ring_radius_under_pressure(R, q, EA, 2)
