"""Bond strengths S = S_mean (1 + cov N), one standard normal N per bond (eqs 32-34).

N is a pure function of (seed, smaller id, larger id) (docs/bond-algorithm.md section 5), so
any pair order, host or parallel split draws the same strengths.
"""
from __future__ import annotations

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
