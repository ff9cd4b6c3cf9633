"""Continuum closed forms for deformable structures built of bonded particles: large-deflection
cantilevers (elastica, Reissner beam, roll-up), the deep Timoshenko cantilever, a portal frame, the
pinched ring, ring buckling, Kirchhoff plates, Hencky's membrane and the Timoshenko cantilever's first
natural frequency.

Every value here comes from the continuum theory (closed forms, series, elliptic integrals, or a
one-dimensional ODE solved to round-off), never from a particle model. Results are dimensionless
unless a docstring says otherwise; each docstring names the normalisation and the source.
"""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np
from scipy import integrate, optimize, special

# ---------------------------------------------------------------------------------------------
# 1. Cantilever under a dead tip load: the elastica
# ---------------------------------------------------------------------------------------------


def _check_alpha(alpha: float) -> float:
    alpha = float(alpha)
    if not alpha > 0.0 or not math.isfinite(alpha):
        raise ValueError(f"alpha = {alpha!r}: the load parameter P L^2/(E I) must be finite and > 0")
    return alpha


def elastica_tip(alpha: float) -> Tuple[float, float, float]:
    """Tip of an inextensible, unshearable cantilever under a dead tip load, by elliptic integrals.

    The load P is perpendicular to the undeformed axis and keeps its direction; alpha = P L^2/(E I).
    Returns (tip drop / L, shortening / L, tip rotation in rad), the drop along the load and the
    shortening along the undeformed axis.

    Theory (Bisshopp & Drucker 1945, Q. Appl. Math. 3:272-275; Frisch-Fay 1962, Flexible Bars, ch. 3):
    E I theta' = P (x_L - x) gives theta'' = -alpha cos(theta) (s/L as the arc length), theta(0) = 0,
    theta'(1) = 0, and the first integral theta'^2 = 2 alpha (sin theta0 - sin theta), theta0 the tip
    rotation. With 1 + sin(theta) = 2 k^2 sin^2(phi):

        sqrt(alpha) = K(k) - F(phi0, k),   sin(phi0) = 1 / (k sqrt 2),   k^2 = (1 + sin theta0)/2,
        drop / L       = 1 - 2 (E(k) - E(phi0, k)) / sqrt(alpha),
        x_tip / L      = sqrt(2 sin(theta0) / alpha)   (shortening = 1 - x_tip / L).

    theta0 is found by a bracketing root finder; scipy's parameter is m = k^2 and K(m) uses ellipkm1 so
    that m near 1 (large alpha) keeps its digits. Checked against the shooting solve
    ``elastica_tip_shooting`` to 1e-8 for alpha in [0.5, 20] (and to 1e-11 at alpha = 50 and 100);
    from about alpha = 1e-3 down, K - F cancels and the shortening loses digits.
    """
    alpha = _check_alpha(alpha)
    root_alpha = math.sqrt(alpha)

    def mismatch(theta0: float) -> float:
        sin_t = math.sin(theta0)
        m = 0.5 * (1.0 + sin_t)
        phi0 = math.asin(min(1.0, 1.0 / math.sqrt(2.0 * m)))
        return special.ellipkm1(0.5 * (1.0 - sin_t)) - special.ellipkinc(phi0, m) - root_alpha

    # theta0 runs from 0 (no load) to pi/2 (infinite load); mismatch goes from -sqrt(alpha) to +inf
    theta0 = optimize.brentq(mismatch, 1e-300, 0.5 * math.pi * (1.0 - 1e-15), xtol=1e-15, rtol=1e-15,
                             maxiter=500)
    sin_t = math.sin(theta0)
    m = 0.5 * (1.0 + sin_t)
    phi0 = math.asin(min(1.0, 1.0 / math.sqrt(2.0 * m)))
    drop = 1.0 - 2.0 * (special.ellipe(m) - special.ellipeinc(phi0, m)) / root_alpha
    shortening = 1.0 - math.sqrt(2.0 * sin_t / alpha)
    return drop, shortening, theta0


def _shoot_cantilever(rhs, alpha: float, upper: float, rtol: float = 1e-12, atol: float = 1e-13):
    """Find the root curvature kappa0 (times L) that makes the tip moment zero; returns the tip state.

    rhs(s, state) with state = (theta, kappa, x, y), lengths over L. The upper end is widened until
    kappa(1) > 0, then kappa0 steps down until kappa(1) < 0 and Brent's method refines the root.
    """

    def tip(kappa0: float):
        sol = integrate.solve_ivp(rhs, (0.0, 1.0), [0.0, kappa0, 0.0, 0.0], method="DOP853",
                                  rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"shooting integration failed: {sol.message}")
        return sol.y[:, -1]

    high = upper
    while tip(high)[1] <= 0.0:
        high *= 1.5
        if high > 1e3 * upper:
            raise RuntimeError("no bracket for the root curvature of the shooting solve")
    # step down from the top: the first sign change is the principal (loop-free) equilibrium; at
    # kappa0 = 0 a heavily loaded beam swings past -pi/2 like a pendulum and kappa(1) may be > 0 again
    step = high / 64.0
    low = high - step
    while tip(low)[1] > 0.0:
        high, low = low, low - step
        if low <= 0.0:
            raise RuntimeError("no sign change of the tip moment in the shooting solve")
    kappa0 = optimize.brentq(lambda k0: tip(k0)[1], low, high, xtol=1e-14, rtol=1e-15, maxiter=200)
    return tip(kappa0)


def elastica_tip_shooting(alpha: float) -> Tuple[float, float, float]:
    """The same inextensible elastica as ``elastica_tip``, by a shooting solve (independent check).

    theta'' = -alpha cos(theta) on s/L in [0, 1], x' = cos(theta), y' = sin(theta), theta(0) = 0,
    theta'(0) = kappa0 found so that theta'(1) = 0 (zero tip moment). Integrated with DOP853
    (rtol 1e-12), kappa0 by Brent's method; kappa0 lies in (0, alpha] since kappa0 = alpha x_tip / L.
    Returns (tip drop / L, shortening / L, tip rotation in rad). Source: the equilibrium
    E I theta' = P (x_L - x) of Bisshopp & Drucker (1945), differentiated once. Checked to
    alpha = 100; beyond, the downward stepping of kappa0 can land on a looped branch.
    """
    alpha = _check_alpha(alpha)

    def rhs(_s, state):
        theta, kappa = state[0], state[1]
        return [kappa, -alpha * math.cos(theta), math.cos(theta), math.sin(theta)]

    theta, _kappa, x, y = _shoot_cantilever(rhs, alpha, upper=alpha)
    return float(y), float(1.0 - x), float(theta)


def elastica_tip_reissner(alpha: float, axial_compliance: float = 0.0,
                          shear_compliance: float = 0.0) -> Tuple[float, float, float]:
    """Tip of an extensible, shear-deformable cantilever (Reissner's geometrically exact beam) under a
    dead tip load perpendicular to the undeformed axis; shooting solve.

    Parameters (all dimensionless): alpha = P L^2/(E I); axial_compliance = E I/(E A L^2);
    shear_compliance = f_s E I/(G A L^2), f_s the shear form factor (1/kappa). For a circular section
    of diameter d: E I/(E A L^2) = (d/L)^2/16 and f_s E I/(G A L^2) = f_s (1 + nu)(d/L)^2/8.
    Returns (tip drop / L, shortening / L, tip rotation in rad), measured on the reference length L.

    Theory (Reissner 1972, ZAMP 23:795-804, planar finite-strain beam): with s the reference arc
    length, the section rotation theta, the tip force F = (0, P) constant in the global frame,
        N = P sin(theta), V = P cos(theta)               (section components of F),
        eps = N/(E A), gamma = f_s V/(G A), kappa = M/(E I), M = P (x_L - x),
        x' = (1 + eps) cos(theta) - gamma sin(theta),  y' = (1 + eps) sin(theta) + gamma cos(theta),
        theta'' = -alpha x'  (the derivative of E I theta' = P (x_L - x)).
    theta(0) = 0, theta'(1) = 0; the root curvature is shot for as in ``elastica_tip_shooting``.
    Reduces to the inextensible elastica for zero compliances and, for a small load, to the linear
    Timoshenko cantilever: drop / L -> alpha (1/3 + shear_compliance).
    """
    alpha = _check_alpha(alpha)
    e = float(axial_compliance)
    g = float(shear_compliance)
    if e < 0.0 or g < 0.0:
        raise ValueError("axial and shear compliances must be >= 0")

    def rhs(_s, state):
        theta, kappa = state[0], state[1]
        c, s = math.cos(theta), math.sin(theta)
        stretch = 1.0 + alpha * e * s
        shear = alpha * g * c
        dx = stretch * c - shear * s
        dy = stretch * s + shear * c
        return [kappa, -alpha * dx, dx, dy]

    theta, _kappa, x, y = _shoot_cantilever(rhs, alpha, upper=alpha)
    return float(y), float(1.0 - x), float(theta)


# ---------------------------------------------------------------------------------------------
# 2. Cantilever under a tip moment: roll-up
# ---------------------------------------------------------------------------------------------


def rollup_tip(m: float) -> Tuple[float, float, float]:
    """Tip of a cantilever under a tip moment M (any beam theory with kappa = M/(E I): Euler's elastica).

    m = M L/(E I). The curvature is uniform, so the axis is an arc of the circle of radius E I/M
    (R/L = 1/m) centred at (0, L/m) above the root: theta(s) = m s/L and
        x_tip / L = sin(m)/m,   y_tip / L = (1 - cos m)/m,   tip rotation = m (rad).
    At m = 2 pi the beam closes into a full circle and the tip is back at the root. Written with
    sinc so that m -> 0 gives (1, 0, 0) without cancellation. Source: e.g. Bathe & Bolourchi (1979),
    Int. J. Numer. Meth. Eng. 14:961-986 (the standard roll-up test); the formula is the circle.
    """
    m = float(m)
    x = float(np.sinc(m / math.pi))
    half = 0.5 * m
    y = float(half * np.sinc(half / math.pi) ** 2)  # (1 - cos m)/m = (m/2) (sin(m/2)/(m/2))^2
    return x, y, m


# ---------------------------------------------------------------------------------------------
# 3. Deep cantilever (Timoshenko), small deflection
# ---------------------------------------------------------------------------------------------


def circular_section(d: float, E: float, nu: float) -> dict:
    """Solid circular section of diameter d: A = pi d^2/4, I = pi d^4/64, G = E/(2 (1 + nu)).

    Units follow the inputs (d in m and E in Pa give A in m^2, I in m^4, G in Pa).
    """
    return {"A": math.pi * d * d / 4.0, "I": math.pi * d ** 4 / 64.0, "G": E / (2.0 * (1.0 + nu))}


def shear_form_factor_circle(nu: float) -> float:
    """Cowper's (1966, J. Appl. Mech. 33:335-340) shear form factor f_s = 1/kappa of a solid circle:
    (7 + 6 nu)/(6 (1 + nu)); 10/9 is its energy-based nu-independent counterpart."""
    return (7.0 + 6.0 * nu) / (6.0 * (1.0 + nu))


def timoshenko_cantilever_tip_ratio(slenderness: float, nu: float, shear_form_factor: float) -> float:
    """Tip deflection of a Timoshenko cantilever under a tip load over the Euler-Bernoulli P L^3/(3 E I).

    delta = P L^3/(3 E I) + f_s P L/(G A), so the ratio is 1 + 3 f_s E I/(G A L^2). For the circular
    section of diameter d = L/slenderness (A = pi d^2/4, I = pi d^4/64, G = E/(2 (1 + nu))):
    E I/(G A L^2) = 2 (1 + nu)/(16 slenderness^2), i.e. ratio = 1 + 3 f_s (1 + nu)/(8 slenderness^2).
    Source: Timoshenko (1955), Strength of Materials, Part I, 3rd ed., the effect of the shearing
    force on the deflection of beams (delta = P L^3/(3 E I) + f_s P L/(G A)); f_s e.g. from
    ``shear_form_factor_circle`` (Cowper 1966) or 10/9.
    """
    if not slenderness > 0:
        raise ValueError("slenderness L/d must be > 0")
    ei_over_ga_l2 = 2.0 * (1.0 + nu) / (16.0 * slenderness ** 2)
    return 1.0 + 3.0 * shear_form_factor * ei_over_ga_l2


def timoshenko_cantilever_tip_load_deflection(x, L: float, P: float, EI: float, GA_over_fs: float):
    """Deflection (m, in the load's direction) at x (m, from the clamped end) of a Timoshenko cantilever
    of length L (m) under a tip load P (N): w = P x^2 (3 L - x)/(6 E I) + f_s P x/(G A), the bending part
    and the shear part (GA_over_fs = G A / f_s, N); at x = L the tip deflection of
    timoshenko_cantilever_tip_ratio. Source: Timoshenko (1955), Strength of Materials, Part I, as there.
    A chain of TBBM bonds (exact Timoshenko beam elements) has these deflections at its nodes."""
    x = np.asarray(x, dtype=float)
    return P * x * x * (3.0 * L - x) / (6.0 * EI) + P * x / GA_over_fs


# ---------------------------------------------------------------------------------------------
# 4. Portal frame under a horizontal force
# ---------------------------------------------------------------------------------------------


def portal_sway_ratio(k: float) -> float:
    """Sway of a fixed-base portal frame under a horizontal force H at a top corner, over H h^3/(E I_c).

    Columns of height h and E I_c, beam of span b and E I_b, rigid joints, axial and shear
    deformation neglected; k = I_b h/(I_c b). Result: (2 + 3 k)/(12 (1 + 6 k)).

    Derivation (slope-deflection method, e.g. Hibbeler, Structural Analysis, the chapter on frames
    with sidesway): with the beam axially rigid both joints sway by Delta
    (psi = Delta/h) and, by antisymmetry, rotate by the same theta. End moments:
        column top  M_t = (2 E I_c/h)(2 theta - 3 psi),  column base M_b = (2 E I_c/h)(theta - 3 psi),
        beam end    M_beam = (2 E I_b/b)(2 theta + theta) = 6 E I_b theta/b.
    Joint equilibrium M_t + M_beam = 0 gives theta (2 + 3 k) = 3 psi. Storey shear:
        H = -2 (M_t + M_b)/h = (12 E I_c/h^2)(2 psi - theta) = (12 E I_c/h^2) psi (1 + 6 k)/(2 + 3 k),
    so Delta = H h^3 (2 + 3 k)/(12 E I_c (1 + 6 k)). Limits: k -> 0 gives two cantilevers
    (1/6), k -> infinity two fixed-fixed columns (1/24).
    """
    k = float(k)
    if k < 0:
        raise ValueError("k = I_b h/(I_c b) must be >= 0")
    return (2.0 + 3.0 * k) / (12.0 * (1.0 + 6.0 * k))


# ---------------------------------------------------------------------------------------------
# 5. Pinched ring
# ---------------------------------------------------------------------------------------------


def ring_pinched(R: float, EI: float, EA: float | None = None,
                 GA_fs: float | None = None) -> Tuple[float, float]:
    """Thin circular ring pinched by two equal opposite point loads P along a diameter.

    R: radius of the centre line (m); EI: bending stiffness (N m^2); EA: axial stiffness (N), None for
    inextensible; GA_fs: shear stiffness G A/f_s (N), f_s the shear form factor, None for unshearable.
    Returns (shortening of the loaded diameter, widening of the diameter across) over P R^3/(E I).

    Castigliano (Timoshenko 1955, Strength of Materials, Part I, curved bars: the thin ring pinched
    by two forces; Young & Budynas, Roark's Formulas for Stress and Strain, 7th ed., Table 9.2 case 1,
    for the bending part). phi is the angle from the unloaded diameter
    (phi = 0 at the widening point, pi/2 at the load point); on a quarter ring, by symmetry the cut at
    phi = 0 carries the normal force P/2, no shear and the indeterminate moment M0:
        M(phi) = M0 + (P R/2)(1 - cos phi),  N = (P/2) cos phi,  V = (P/2) sin phi.
    Zero rotation of the cut relative to the load point, dU/dM0 = integral of M dphi = 0, gives
    M0 = -(P R/2)(1 - 2/pi), i.e. M = (P R/2)(2/pi - cos phi). With U = 4 integral over the quarter
    of [M^2/(2 E I) + N^2/(2 E A) + f_s V^2/(2 G A)] R dphi:
        shortening = dU/dP = P R^3/(E I) (pi/4 - 2/pi) + (pi/4) P R/(E A) + (pi/4) f_s P R/(G A).
    Across, by unit outward forces at phi = 0 (a statically admissible field with zero moment at the
    load point: m = -(R/2)(1 - sin phi), n = -(1/2) sin phi, v = (1/2) cos phi):
        widening = P R^3/(E I) (2/pi - 1/2) - (1/2) P R/(E A) + (1/2) f_s P R/(G A).
    Thin-ring energy (no curved-beam coupling of M and N, a term of order (t/R)^2 relative to the
    compliances kept). Thin ring: pi/4 - 2/pi = 0.14878 and 2/pi - 1/2 = 0.13662.
    """
    axial = 0.0 if EA is None else EI / (EA * R * R)
    shear = 0.0 if GA_fs is None else EI / (GA_fs * R * R)
    shortening = math.pi / 4.0 - 2.0 / math.pi + (math.pi / 4.0) * (axial + shear)
    widening = 2.0 / math.pi - 0.5 + 0.5 * (shear - axial)
    return shortening, widening


# ---------------------------------------------------------------------------------------------
# 6. Ring buckling under a uniform radial line load
# ---------------------------------------------------------------------------------------------

#: Critical q R^3/(E I) of the inextensible thin ring (lowest, oval mode n = 2) by load behaviour:
#: "follower": pressure normal to the deformed ring (hydrostatic), n^2 - 1 = 3 (Levy 1884);
#: "central": directed to the ring's initial centre, 4; "dead": constant direction, 4.5.
RING_BUCKLING_COEFFICIENTS = {"follower": 3.0, "central": 4.0, "dead": 4.5}


def ring_buckling_load(R: float, EI: float, load: str = "follower") -> float:
    """Critical uniform radial line load q_cr (N/m) of a thin circular ring, inextensible axis.

    R: centre-line radius (m), EI (N m^2). load = "follower" (hydrostatic pressure, stays normal to
    the deformed ring): q_cr = 3 E I/R^3 (Levy 1884; Timoshenko & Gere 1961, Theory of Elastic
    Stability, 2nd ed., ch. 7; (n^2 - 1) E I/R^3 for n lobes). A load directed to the
    ring's initial centre ("central") gives 4 E I/R^3 and a dead load keeping its direction ("dead")
    4.5 E I/R^3 (Boresi 1955, J. Appl. Mech. 22:95-102; Simitses & Hodges 2006, Fundamentals of
    Structural Stability, ch. 7). A particle ring loaded by fixed-direction forces is the dead case.
    """
    try:
        coefficient = RING_BUCKLING_COEFFICIENTS[load]
    except KeyError:
        raise ValueError(f"load = {load!r}: one of {sorted(RING_BUCKLING_COEFFICIENTS)}") from None
    return coefficient * EI / R ** 3


def polygon_ring_radius_under_pressure(R: float, q: float, EA: float, segments: int) -> float:
    """Radius (m) of the nodes of a ring of `segments` straight bonds (a regular polygon, nodes at radius R)
    under a follower line load q (N/m, inwards) well below buckling, the exact answer of the discrete model.

    Each side carries q times its current length along its normal, half to each end; at a node the two
    halves add to q |d| cos(pi/N) radially (|d| = 2 R' sin(pi/N)), balanced by the two sides' hoop forces
    2 N sin(pi/N): N = q R' cos(pi/N), q times the apothem. No node turns (symmetry), so the sides only
    shorten, by N L0/(E A): R' = R (1 - q R' cos(pi/N)/(E A)), hence
        R' = R / (1 + q R cos(pi/N) / (E A)).
    The follower load acts on the shrunk polygon, hence R' on the right. EA: axial stiffness (N)."""
    if segments < 3:
        raise ValueError(f"segments = {segments}: a ring needs at least 3")
    return R / (1.0 + q * R * math.cos(math.pi / segments) / EA)


# ---------------------------------------------------------------------------------------------
# 7. Kirchhoff plates under uniform pressure
# ---------------------------------------------------------------------------------------------


def plate_flexural_rigidity(E: float, t: float, nu: float) -> float:
    """D = E t^3/(12 (1 - nu^2)) (N m with E in Pa and t in m); Timoshenko & Woinowsky-Krieger 1959."""
    return E * t ** 3 / (12.0 * (1.0 - nu * nu))


def _navier_partial(x_over_a, y_over_a, aspect, n_terms):
    """Navier double sum over odd m, n < 2 n_terms of the simply supported a x b plate, w/(q a^4/D)."""
    idx = 2 * np.arange(n_terms) + 1.0
    sx = np.sin(np.pi * np.multiply.outer(x_over_a, idx))          # (..., M)
    sy = np.sin(np.pi * np.multiply.outer(y_over_a / aspect, idx))  # (..., N), y/b = (y/a)/(b/a)
    mm, nn = np.meshgrid(idx, idx, indexing="ij")
    coeff = 1.0 / (mm * nn * (mm * mm + (nn / aspect) ** 2) ** 2)
    return (16.0 / np.pi ** 6) * np.einsum("...m,mn,...n->...", sx, coeff, sy)


def plate_rectangle_ss_deflection(x_over_a, y_over_a, aspect: float = 1.0, rtol: float = 1e-10):
    """Deflection of a simply supported rectangular Kirchhoff plate under uniform pressure q.

    Plate 0 <= x <= a, 0 <= y <= b, aspect = b/a; x_over_a, y_over_a (arrays broadcast together) are
    x/a and y/a. Returns w/(q a^4/D), D = E t^3/(12 (1 - nu^2)); independent of nu. Navier's solution
    (Timoshenko & Woinowsky-Krieger 1959, Theory of Plates and Shells, 2nd ed., ch. 5):
        w = 16 q/(pi^6 D) sum_{m,n odd} sin(m pi x/a) sin(n pi y/b) / (m n (m^2/a^2 + n^2/b^2)^2).
    The number of terms is doubled until the change is below rtol times the centre's magnitude scale
    (5/384 min(1, aspect)^4), so points on the edges converge too.
    """
    x = np.asarray(x_over_a, dtype=float)
    y = np.asarray(y_over_a, dtype=float)
    x, y = np.broadcast_arrays(x, y)
    scale = 5.0 / 384.0 * min(1.0, aspect) ** 4
    n_terms = 32
    previous = _navier_partial(x, y, aspect, n_terms)
    while True:
        n_terms *= 2
        current = _navier_partial(x, y, aspect, n_terms)
        if np.all(np.abs(current - previous) <= rtol * np.maximum(np.abs(current), scale)):
            return current if current.ndim else float(current)
        if n_terms >= 4096:
            raise RuntimeError("Navier series did not reach the tolerance with 8192 terms a side")
        previous = current


PLATE_SHAPES = ("square_simply_supported", "circle_clamped", "circle_simply_supported")


def plate_centre_deflection(shape: str, nu: float = 0.3) -> float:
    """Centre deflection of a Kirchhoff plate under uniform pressure q, over q a^4/D.

    a = side (square) or radius (circle); D = E t^3/(12 (1 - nu^2)). Small deflection.
    * "square_simply_supported": Navier's double series at the centre, summed to 1e-10 relative
      (0.00406235, independent of nu; Timoshenko & Woinowsky-Krieger 1959, ch. 5, Table 8);
    * "circle_clamped": 1/64 (T & W-K ch. 3, uniformly loaded circular plates);
    * "circle_simply_supported": (5 + nu)/(64 (1 + nu)) (same place).
    """
    if shape == "square_simply_supported":
        return float(plate_rectangle_ss_deflection(0.5, 0.5, 1.0, rtol=1e-10))
    if shape == "circle_clamped":
        return 1.0 / 64.0
    if shape == "circle_simply_supported":
        return (5.0 + nu) / (64.0 * (1.0 + nu))
    raise ValueError(f"shape = {shape!r}: one of {PLATE_SHAPES}")


# ---------------------------------------------------------------------------------------------
# 8. Hencky's clamped circular membrane under uniform pressure
# ---------------------------------------------------------------------------------------------


def _series_reciprocal_power(b: np.ndarray, power: int) -> np.ndarray:
    """Coefficients of S^(-power) for the power series S = sum b_n z^n (b_0 != 0), same length."""
    n = len(b)
    s_pow = np.zeros(n)
    s_pow[0] = 1.0
    for _ in range(power):
        s_pow = np.convolve(s_pow, b)[:n]
    out = np.zeros(n)
    out[0] = 1.0 / s_pow[0]
    for k in range(1, n):
        out[k] = -np.dot(s_pow[1:k + 1], out[k - 1::-1][:k]) / s_pow[0]
    return out


def hencky_series(b0: float, n_terms: int = 60) -> np.ndarray:
    """Coefficients b_n of the radial stress series S(rho) = sum b_n rho^(2n) of Hencky's membrane.

    S = sigma_r/(E q^2 a^2/t^2)^(1/3), rho = r/a. The Foppl-Hencky equations (below) reduce to
    rho^-3 (rho^3 S')' = -1/(8 S^2), so 4 n (n + 1) b_n = -(1/8) [rho^(2(n-1))] S^-2, a recursion in
    the b_0..b_(n-1) already known (Hencky 1915, Z. Math. Phys. 63:311-317; Fichter 1997, NASA
    TP-3658, whose series has Hencky's arithmetic slip corrected, as Chien 1948 did).
    """
    b = np.zeros(n_terms)
    b[0] = b0
    for n in range(1, n_terms):
        inv_sq = _series_reciprocal_power(b[:n], 2)
        b[n] = -inv_sq[n - 1] / (8.0 * 4.0 * n * (n + 1))
    return b


def _hencky_edge_mismatch(b0: float, nu: float, n_terms: int) -> float:
    b = hencky_series(b0, n_terms)
    n = np.arange(n_terms)
    S1 = b.sum()
    dS1 = (2.0 * n * b).sum()
    return dS1 + (1.0 - nu) * S1  # u(a) = 0  <=>  a sigma_r'(a) + (1 - nu) sigma_r(a) = 0


def hencky_membrane(nu: float, n_terms: int = 80) -> dict:
    """Hencky's clamped circular membrane under uniform pressure q: centre deflection and stresses.

    Radius a, thickness t, modulus E, Poisson's ratio nu; no bending stiffness; u = w = 0 at r = a.
    Returns {"w0": w0/(a (q a/(E t))^(1/3)), "sigma_centre": sigma_r(0)/(E q^2 a^2/t^2)^(1/3),
    "sigma_r_edge", "sigma_theta_edge" (same scale), "b": the series coefficients}.

    Theory (Foppl-Hencky; Hencky 1915; Fichter 1997, NASA TP-3658): with S = sigma_r/s0,
    s0 = (E q^2 a^2/t^2)^(1/3), W = w/(a (q a/(E t))^(1/3)), rho = r/a:
        vertical equilibrium     S W' = -rho/2,
        in-plane equilibrium     sigma_theta = (r sigma_r)',
        compatibility + Hooke     rho^2 S'' + 3 rho S' = -W'^2/2 = -rho^2/(8 S^2)   (nu drops out),
        edge u(a) = 0            S'(1) + (1 - nu) S(1) = 0.
    S = sum b_n rho^(2n) by ``hencky_series``; b_0 (the centre stress) is the root of the edge
    condition (Brent); then W(0) = integral_0^1 rho/(2 S) drho = sum c_n/(4 (n + 1)) with
    1/S = sum c_n rho^(2n). 80 terms give about 12 digits at rho = 1.
    """
    if not -1.0 < nu < 0.5 + 1e-12:
        raise ValueError("nu must lie in (-1, 0.5]")
    # the edge mismatch goes from positive (small b0: edge still pulled) to negative over this range
    b0 = optimize.brentq(_hencky_edge_mismatch, 0.2, 3.0, args=(nu, n_terms), xtol=1e-15, rtol=1e-15)
    b = hencky_series(b0, n_terms)
    c = _series_reciprocal_power(b, 1)
    n = np.arange(n_terms)
    w0 = float(np.sum(c / (4.0 * (n + 1))))
    S1 = float(b.sum())
    return {"w0": w0, "sigma_centre": float(b0), "sigma_r_edge": S1, "sigma_theta_edge": nu * S1,
            "b": b}


def hencky_membrane_centre(nu: float) -> float:
    """Centre deflection of Hencky's membrane, w0/(a (q a/(E t))^(1/3)): 0.65344 for nu = 0.3.

    The exact solution of the Foppl-Hencky equations (centre stress 4 S(0) = 1.7244 in Hencky's
    normalisation for nu = 0.3). The value 0.662 sometimes quoted for nu = 0.3 is 1.3 % higher than
    this solution; a shooting solve of the same equations gives the series' value.

    See ``hencky_membrane`` for the theory (Hencky 1915; Fichter 1997, NASA TP-3658).
    """
    return hencky_membrane(nu)["w0"]


# ---------------------------------------------------------------------------------------------
# 9. First natural frequency of a clamped-free Timoshenko beam
# ---------------------------------------------------------------------------------------------

#: First root of 1 + cos(x) cosh(x) = 0 (Euler-Bernoulli cantilever), 1.87510407.
EULER_BERNOULLI_CANTILEVER_ROOT = 1.8751040687119611


def _timoshenko_cantilever_determinant(b: float, r2: float, s2: float) -> float:
    """Frequency determinant of the clamped-free Timoshenko beam at b^2 = rho A omega^2 L^4/(E I)."""
    bb = b * b
    disc = math.sqrt(bb * bb * (r2 - s2) ** 2 + 4.0 * bb)
    alpha = math.sqrt(0.5 * (-bb * (r2 + s2) + disc))
    beta = math.sqrt(0.5 * (bb * (r2 + s2) + disc))
    ka = (alpha * alpha + bb * s2) / alpha  # psi/w' factor of the hyperbolic pair
    kb = (beta * beta - bb * s2) / beta     # and of the trigonometric pair
    ch, sh, c, s = math.cosh(alpha), math.sinh(alpha), math.cos(beta), math.sin(beta)
    # unknowns (C1..C4) of W = C1 cosh + C2 sinh + C3 cos + C4 sin; rows: W(0), Psi(0), Psi'(1), W'-Psi at 1
    mat = np.array([
        [1.0, 0.0, 1.0, 0.0],
        [0.0, ka, 0.0, kb],
        [ka * alpha * ch, ka * alpha * sh, -kb * beta * c, -kb * beta * s],
        [(alpha - ka) * sh, (alpha - ka) * ch, -(beta - kb) * s, (beta - kb) * c],
    ])
    # scale out cosh so the determinant stays O(1) for large alpha
    return float(np.linalg.det(mat) / ch)


def timoshenko_cantilever_frequency(L: float, E: float, G: float, rho: float, A: float, I: float,
                                    kappa: float) -> float:
    """First bending natural frequency (Hz) of a clamped-free Timoshenko beam.

    L (m), E and G (Pa), rho (kg/m^3), A (m^2), I (m^4), kappa the shear coefficient (1/f_s).
    Shear deformation and rotary inertia included (Timoshenko 1921; Traill-Nash & Collar 1953,
    Q. J. Mech. Appl. Math. 6:186-222; Huang 1961, J. Appl. Mech. 28:579-584). With
    b^2 = rho A omega^2 L^4/(E I), r^2 = I/(A L^2), s^2 = E I/(kappa G A L^2), the solutions
    exp(mu x/L) have mu^4 + b^2 (r^2 + s^2) mu^2 + b^2 (b^2 r^2 s^2 - 1) = 0, roots +-alpha and
    +-i beta below the cut-off b r s = 1, with
        alpha, beta = sqrt((-+ b^2 (r^2 + s^2) + sqrt(b^4 (r^2 - s^2)^2 + 4 b^2))/2)
    and the rotation psi = w (mu^2 + b^2 s^2)/(mu L). Clamped end: w = psi = 0; free end: psi' = 0
    (moment) and w' - psi = 0 (shear force). The 4x4 determinant of these conditions is the exact
    frequency equation (Huang's closed form is its expansion); its first root is bracketed by a scan
    up from b = 0 and refined by Brent's method. f = b/(2 pi L^2) sqrt(E I/(rho A)); for a slender beam
    b -> 1.8751^2 (Euler-Bernoulli).
    """
    r2 = I / (A * L * L)
    s2 = E * I / (kappa * G * A * L * L)
    cutoff = 1.0 / math.sqrt(r2 * s2)
    b_euler = EULER_BERNOULLI_CANTILEVER_ROOT ** 2
    # the first root is at most the Euler-Bernoulli one; scan finely below it for the sign change
    grid = np.linspace(1e-3 * b_euler, min(1.0001 * b_euler, 0.999 * cutoff), 400)
    values = [_timoshenko_cantilever_determinant(b, r2, s2) for b in grid]
    for i in range(len(grid) - 1):
        if values[i] == 0.0 or values[i] * values[i + 1] < 0.0:
            b = optimize.brentq(_timoshenko_cantilever_determinant, grid[i], grid[i + 1],
                                args=(r2, s2), xtol=1e-14, rtol=1e-15)
            return b / (2.0 * math.pi * L * L) * math.sqrt(E * I / (rho * A))
    raise RuntimeError("no first root of the Timoshenko cantilever frequency equation below cut-off")
