"""Bond strengths S = S_mean (1 + cov N), one standard normal N per bond (eqs 32-34).

N is a pure function of (seed, smaller id, larger id) (docs/bond-algorithm.md section 5), so
any pair order, host or parallel split draws the same strengths.
"""
from __future__ import annotations

import math

import numpy as np

MAX_DRAWS = 1000  # draws of one bond's chain before the clip takes over (a bound below ~0.003)

def splitmix64(z: np.ndarray) -> np.ndarray:
    """One SplitMix64 output per input word (uint64 arrays; arithmetic wraps modulo 2**64)."""
    with np.errstate(over="ignore"):
        z = np.asarray(z, dtype=np.uint64) + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))


def _normal_from_hash(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, g): Box-Muller on the uniforms of h and of g = splitmix64(h)."""
    g = splitmix64(h)
    u1 = ((h >> np.uint64(11)).astype(np.float64) + 0.5) / 2.0 ** 53
    u2 = (g >> np.uint64(11)).astype(np.float64) / 2.0 ** 53
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2), g


def bond_standard_normal(seed: int, i: np.ndarray, j: np.ndarray, bound: float = np.inf,
                         max_draws: int = MAX_DRAWS) -> np.ndarray:
    """Standard normal per bond from (seed, min(i, j), max(i, j)) by Box-Muller on two hashes.

    bound < inf: a truncated normal, |N| <= bound: a bond whose draw falls outside takes the next
    draw of its chain h <- splitmix64(g) (docs/bond-algorithm.md section 5), up to max_draws draws.
    """
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    a = np.minimum(i, j).astype(np.uint64)
    b = np.maximum(i, j).astype(np.uint64)
    h = splitmix64(splitmix64(splitmix64(np.uint64(seed)) ^ a) ^ b)
    n, g = _normal_from_hash(np.atleast_1d(h))
    if np.isfinite(bound):
        out = np.abs(n) > bound
        for _ in range(1, max_draws):
            if not out.any():
                break
            n_next, g_next = _normal_from_hash(splitmix64(g[out]))
            n[out], g[out] = n_next, g_next
            out[out] = np.abs(n_next) > bound
    return n.reshape(np.shape(h))


def truncation_bound(mean, cov) -> float:
    """Largest |N| keeping every finite strength in [0, 2 mean]: 1 / max cov (inf if all cov are 0)."""
    mean, cov = np.asarray(mean, dtype=float), np.asarray(cov, dtype=float)
    c = float(np.max(np.where(np.isfinite(mean), cov, 0.0), initial=0.0))
    return 1.0 / c if c > 0 else np.inf


def bond_strengths(mean: np.ndarray, cov: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Strengths (nb, 3) in Pa from means (3,) [tensile, compressive, shear], covs (3,) and N (nb,).

    Clipped to [0, 2 mean] (eq 34; a truncated N never reaches the clip); an infinite mean stays infinite.
    """
    mean = np.asarray(mean, dtype=float)
    cov = np.asarray(cov, dtype=float)
    finite = np.isfinite(mean)
    scale = np.where(finite, mean, 0.0)
    drawn = scale * (1.0 + cov * normal[:, None])
    drawn = np.clip(drawn, 0.0, 2.0 * scale)
    return np.where(finite, drawn, np.inf)


# The draw's realised coefficient of variation. Eq 34 limits S to [0, 2 S_mean], so the cov a scene
# gives (the normal's, "nominal") is not the cov of the strengths drawn: the truncated normal on
# |N| <= 1/cov keeps a fraction of the spread, the clip moves the tails onto 0 and 2 S_mean.

def _normal_pdf(x: float) -> float:
    return math.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)


def _normal_mass(a: float) -> float:
    """P(|N| <= a) = 2 Phi(a) - 1 = erf(a / sqrt 2) of a standard normal."""
    return math.erf(a / math.sqrt(2.0))


def truncated_normal_sd(bound: float) -> float:
    """Standard deviation of a standard normal truncated to |N| <= bound [-]: sqrt(1 - 2 b phi(b) / P(|N| <= b));
    1 for an infinite bound, b / sqrt(3) (the uniform's) as b -> 0."""
    if not np.isfinite(bound):
        return 1.0
    if bound < 1e-4:  # the series' first terms: the closed form loses digits to cancellation
        return bound / math.sqrt(3.0) * (1.0 - bound * bound / 15.0)
    return math.sqrt(1.0 - 2.0 * bound * _normal_pdf(bound) / _normal_mass(bound))


def realised_cov(cov, limit: str, mean=(1.0, 1.0, 1.0)) -> np.ndarray:
    """Coefficient of variation of the strengths actually drawn [-], per mode, for nominal covs (3,)
    under limit "truncate" (one N shared, |N| <= 1 / max cov over the finite means) or "clip"
    (each mode S = clip(S_mean (1 + cov N), 0, 2 S_mean)); an infinite mean gives 0 (no spread).

    Truncate: cov x truncated_normal_sd(1 / max cov); at 0.8, 0.519. Clip: the clipped variable
    1 + cov N keeps mean 1 (symmetric limits) and has variance cov^2 (P - 2 a phi(a)) + (1 - P),
    a = 1 / cov, P = P(|N| <= a); at 0.8, 0.651. The redraw chain's 1000-draw limit is ignored
    (it matters below a bound of about 0.003)."""
    cov = np.asarray(cov, dtype=float)
    finite = np.isfinite(np.asarray(mean, dtype=float))
    if limit == "truncate":
        bound = truncation_bound(mean, cov)
        return np.where(finite, cov * truncated_normal_sd(bound), 0.0)
    if limit != "clip":
        raise ValueError(f"strength_limit = {limit!r}: must be 'clip' or 'truncate'")
    out = np.zeros(3)
    for k in range(3):
        c = float(cov[k])
        if not finite[k] or c == 0.0:
            continue
        a = 1.0 / c
        p = _normal_mass(a)
        out[k] = math.sqrt(c * c * (p - 2.0 * a * _normal_pdf(a)) + (1.0 - p))
    return out


#: the largest realised cov each limit can draw: the truncated normal tends to a uniform on
#: [0, 2 S_mean] (1 / sqrt 3), the clip to the two points 0 and 2 S_mean (1, never reached)
REALISED_COV_LIMIT = {"truncate": 1.0 / math.sqrt(3.0), "clip": 1.0}


def nominal_cov_for_realised(target, limit: str, mean=(1.0, 1.0, 1.0)) -> np.ndarray:
    """The nominal covs (3,) whose draw under limit has the realised covs target (3,) [-] (the inverse of
    realised_cov, by bisection on its monotone branch to 1e-12 relative). Raises ValueError for a
    target at or above REALISED_COV_LIMIT[limit] (no draw limited to [0, 2 S_mean] reaches it)."""
    target = np.asarray(target, dtype=float)
    finite = np.isfinite(np.asarray(mean, dtype=float))
    top = REALISED_COV_LIMIT[limit] if limit in REALISED_COV_LIMIT else None
    if top is None:
        raise ValueError(f"strength_limit = {limit!r}: must be 'clip' or 'truncate'")
    live = finite & (target > 0)
    if np.any(target[live] >= top):
        raise ValueError(f"a realised cov of {float(np.max(target[live]))!r} cannot be drawn within [0, 2 S_mean] "
                         f"by the {limit} reading (its realised cov stays below {top:.4f})")

    def solve(f, t):  # f increasing from 0 towards top on (0, inf): bracket, then bisect
        lo, hi = 0.0, max(t, 1e-300)
        while f(hi) < t:
            lo, hi = hi, 2.0 * hi
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if f(mid) < t:
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-12 * hi:
                break
        return 0.5 * (lo + hi)

    out = np.where(live, 0.0, target)
    if not live.any():
        return out
    if limit == "truncate":  # the largest target fixes the shared bound; the others scale by its sd
        t_max = float(np.max(target[live]))
        c_max = solve(lambda c: c * truncated_normal_sd(1.0 / c), t_max)
        return np.where(live, target / truncated_normal_sd(1.0 / c_max), out)
    for k in np.flatnonzero(live):
        out[k] = solve(lambda c: realised_cov(np.where(np.arange(3) == k, c, 0.0), "clip")[k], float(target[k]))
    return out
