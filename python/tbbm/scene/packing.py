"""Dense random sphere packings in a cylinder (Brown, Chen & Ooi 2014 specimen), NumPy/SciPy only.

Units: every length is in metres (positions, radii, diameters, heights); porosities and
fractions are dimensionless; times are wall-clock seconds.

Algorithm (collective rearrangement by soft-sphere energy minimisation with growth)
-----------------------------------------------------------------------------------
1. Radii are drawn uniformly in [r_min, r_max] from ``numpy.random.default_rng(seed)`` one
   after another until the solid volume is closest to (1 - porosity) x cylinder volume;
   that fixes the number of spheres.
2. Centres are placed uniformly at random inside the container (overlaps allowed) and all
   radii are multiplied by a scale factor s < 1 (start: solid fraction 0.45).
3. s is raised in small steps; after each step the overlaps are relaxed by minimising the
   harmonic overlap energy  E = 1/2 sum_pairs max(0, s(r_i + r_j) - |x_j - x_i|)^2
   + 1/2 sum_walls (penetration)^2  with FIRE (Bitzek et al. 2006).  The force of that energy
   pushes every overlapping pair apart along its centre line by an amount proportional to the
   overlap, equally for both spheres, and pushes spheres that cross the cylinder wall
   (radial distance > D/2 - r) or the end plates (z < r, z > H - r) back inside: the
   Labra-Onate / Mościński-Bargieł "relax the overlaps collectively" idea, but with FIRE's
   inertia and adaptive step, which converges much faster near random close packing than
   plain push-apart (Jacobi / steepest-descent) sweeps.  Pairs come from a Verlet list
   (``scipy.spatial.cKDTree.query_pairs``, skin 0.3 mean radius, rebuilt when a sphere has
   moved half the skin).
4. The last step is s = 1 + MARGIN (a 0.05 % over-size); relaxation stops when the largest
   overlap *at full size* (pairs and walls) is below OVERLAP_TOLERANCE x r_min.  Spheres are
   then projected exactly inside the container.
5. If the container is too small for the requested solid fraction (walls lower the random
   close packing of a small cylinder), the relaxation stalls with a finite energy (jammed).
   Then randomly chosen spheres (uniformly, so the radius distribution stays unbiased) are
   removed in small batches and the relaxation resumed until it converges; the porosity
   actually reached is returned in the meta data (``porosity_reached``) and printed.
"""
from __future__ import annotations

import argparse
import gzip
import json
import math
import os
import time
from pathlib import Path
from typing import Callable

import numpy as np
import scipy.sparse as sparse
from scipy.spatial import cKDTree

GENERATOR_VERSION = "fire-growth-1"

# Largest overlap (pair or wall) left in a packing, as a fraction of r_min.
OVERLAP_TOLERANCE = 1e-3
# Over-size of the last relaxation step, so full-size spheres end with small gaps.
MARGIN = 5e-4

PAPER_RADII = (1.15e-3, 2.71e-3)            # m, Brown, Chen & Ooi 2014
# name: (diameter m, height m); D/H = 1/2 for all
SPECIMEN_SIZES = {
    "paper": (0.100, 0.200),                # ~28,000 spheres
    "medium": (0.050, 0.100),               # 1/8 of the paper's volume, ~3,500 spheres
    "small": (0.032, 0.064),                # ~1/30 of the paper's volume, ~900 spheres
    "tiny": (0.022, 0.044),                 # ~1/94, ~300 spheres (tests)
}
PAPER_VALUES = {"spheres": 28982, "porosity": 0.37, "bonds": 119109, "bonds_per_particle": 8.22}


# ----------------------------------------------------------------------------- geometry

def cylinder_volume(diameter: float, height: float) -> float:
    """Volume (m^3) of a cylinder of diameter and height in m."""
    return math.pi * 0.25 * diameter ** 2 * height


def sphere_volumes(radius: np.ndarray) -> np.ndarray:
    """Volumes (m^3) of spheres of the given radii (m)."""
    return 4.0 / 3.0 * math.pi * np.asarray(radius, dtype=float) ** 3


def draw_radii(rng: np.random.Generator, solid_volume: float, r_min: float, r_max: float) -> np.ndarray:
    """Radii (m) uniform in [r_min, r_max], drawn in order until their volume sum is closest
    to solid_volume (m^3)."""
    mean_volume = 4.0 / 3.0 * math.pi * (r_max ** 4 - r_min ** 4) / (4.0 * (r_max - r_min)) \
        if r_max > r_min else 4.0 / 3.0 * math.pi * r_min ** 3
    radii = np.empty(0)
    while True:
        more = rng.uniform(r_min, r_max, int(1.05 * solid_volume / mean_volume) + 16)
        radii = np.concatenate([radii, more])
        cumulative = np.cumsum(sphere_volumes(radii))
        if cumulative[-1] >= solid_volume:
            break
    k = int(np.searchsorted(cumulative, solid_volume))
    if k > 0 and abs(cumulative[k - 1] - solid_volume) <= abs(cumulative[k] - solid_volume):
        k -= 1
    return radii[:k + 1]


def random_points_in_cylinder(rng: np.random.Generator, radius: np.ndarray, diameter: float,
                              height: float) -> np.ndarray:
    """Centres (n,3) m uniform in the part of the cylinder where a sphere of each radius fits."""
    n = len(radius)
    room = np.maximum(0.5 * diameter - radius, 0.0)
    rho = room * np.sqrt(rng.random(n))
    theta = 2.0 * math.pi * rng.random(n)
    z = radius + rng.random(n) * np.maximum(height - 2.0 * radius, 0.0)
    return np.column_stack([rho * np.cos(theta), rho * np.sin(theta), z])


def pair_overlaps(pos: np.ndarray, radius: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Overlap r_i + r_j - |x_j - x_i| (m, negative = gap) of each pair (m,2)."""
    d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    return radius[pairs[:, 0]] + radius[pairs[:, 1]] - np.sqrt(np.einsum("ij,ij->i", d, d))


def contact_pairs(pos: np.ndarray, radius: np.ndarray, gap: float = 0.0) -> np.ndarray:
    """Pairs i<j (m,2) whose surfaces are closer than gap (m)."""
    tree = cKDTree(pos)
    cand = tree.query_pairs(2.0 * radius.max() + gap, output_type="ndarray")
    if len(cand) == 0:
        return cand.reshape(0, 2)
    return cand[pair_overlaps(pos, radius, cand) > -gap]


def max_overlap(pos: np.ndarray, radius: np.ndarray, diameter: float, height: float) -> float:
    """Largest overlap (m) of any pair of spheres or of a sphere with the container walls
    (0 if none)."""
    worst = 0.0
    pairs = contact_pairs(pos, radius)
    if len(pairs):
        worst = max(worst, float(pair_overlaps(pos, radius, pairs).max()))
    return max(worst, float(wall_penetration(pos, radius, diameter, height).max(initial=0.0)))


def wall_penetration(pos, radius, diameter, height) -> np.ndarray:
    """Per sphere, the largest distance (m) by which it crosses the cylinder wall or the end
    plates (<= 0 when inside)."""
    rho = np.hypot(pos[:, 0], pos[:, 1])
    return np.maximum.reduce([rho + radius - 0.5 * diameter, radius - pos[:, 2],
                              pos[:, 2] + radius - height])


def project_inside(pos, radius, diameter, height) -> np.ndarray:
    """Centres moved the least so that every sphere is inside the cylinder."""
    pos = pos.copy()
    rho = np.hypot(pos[:, 0], pos[:, 1])
    room = np.maximum(0.5 * diameter - radius, 0.0)
    out = rho > room
    pos[out, :2] *= (room[out] / rho[out])[:, None]
    pos[:, 2] = np.clip(pos[:, 2], radius, height - radius)
    return pos


# ----------------------------------------------------------------------------- relaxation

class _Overlaps:
    """Harmonic overlap energy of spheres (scale s) in a cylinder, on a Verlet list.

    Internally in units of the mean radius (lengths O(1)).

    Speed without changing a bit of the result (packing files are compared byte for byte with
    earlier ones):

    * The Verlet list is the same (same cKDTree query, filter and pair order k) and is rebuilt
      at the same iterations (same displacement test against x_ref).
    * Forces are summed over an inner list: the pairs of the Verlet list that were closer than
      s (r_i + r_j) + INNER_SKIN when it was made, in increasing k, remade when a sphere has
      moved INNER_SKIN/2 since.  The other pairs do not overlap (their force and energy terms
      are exactly +0.0), and leaving them out of the sparse product does not change a bit:
      F_i is the sum over the pairs of i in increasing k starting from +0.0, such a running sum
      is never -0.0, and adding +/-0.0 to it is exact.  The energy, which FIRE looks at only
      every plateau_window iterations, is computed on demand from the full-length overlap
      vector (zeros outside the inner list), i.e. the same vector as before and the same
      BLAS dot product.
    * Every array gets the same IEEE operations in the same order as the plain expressions in
      the comments (x[J] - x[I] by np.take, einsum and the incidence product on the same
      C-contiguous layouts); results go to per-list buffers instead of fresh arrays.
    * The side wall is evaluated on the spheres that can reach it before the next rebuild,
      in increasing index order as the boolean mask had them."""

    INNER_SKIN = 0.1           # mean radii; any value > 0 gives the same result, only speed

    def __init__(self, radius, R, H, skin=0.3):
        self.r, self.R, self.H, self.skin = radius, R, H, skin
        self.n = len(radius)
        self.x_ref = None
        self._moved = np.empty((self.n, 3))
        self._moved2 = np.empty(self.n)
        self._sr_s, self._sr = None, None

    @staticmethod
    def _incidence(I, J, n):
        """Sparse (n, m) matrix with +1 at (J[k], k) and -1 at (I[k], k).  The entries are given
        in the order (J[0], 0), (I[0], 0), (J[1], 1), ... so COO -> CSR (stable within a row)
        gives every row's columns increasing: the canonical CSR (no index sort needed), whose
        product sums each row over its pairs in increasing k."""
        m = len(I)
        rows = np.empty(2 * m, dtype=I.dtype)
        rows[0::2] = J
        rows[1::2] = I
        vals = np.empty(2 * m)
        vals[0::2] = 1.0
        vals[1::2] = -1.0
        return sparse.csr_matrix((vals, (rows, np.repeat(np.arange(m), 2))), shape=(n, m))

    def rebuild(self, x, s):
        tree = cKDTree(x)
        cand = tree.query_pairs(2.0 * s * self.r.max() + self.skin, output_type="ndarray")
        ci, cj = cand[:, 0], cand[:, 1]
        d = np.take(x, cj, axis=0)                       # x[cand[:, 1]] - x[cand[:, 0]]
        d -= np.take(x, ci, axis=0)
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))
        keep = dist < s * (self.r[ci] + self.r[cj]) + self.skin
        self.I, self.J = cand[keep, 0].copy(), cand[keep, 1].copy()
        self.sum_r = self.r[self.I] + self.r[self.J]
        m = len(self.I)
        self.x_ref = x.copy()
        self.s_ref = s
        self.rebuilds = getattr(self, "rebuilds", 0) + 1
        # work arrays of the inner lists (their leading parts)
        self._d = np.empty((m, 3))
        self._dI = np.empty((m, 3))
        self._dist = np.empty(m)
        self._ov = np.empty(m)
        self._q = np.empty(m)
        self._ssr_s, self._ssr = None, None
        self._x_in = None            # no inner list yet
        self._moved_in = None        # max |x - x_in| of the current call (ensure_list)
        self._dist_x = None          # positions the inner distances belong to (set by forces)
        self._wall = self._wall_candidates(x, s)
        self._wall_s, self._wall_sr = None, None

    def ensure_list(self, x, s):
        """Rebuild the Verlet list if s grew or a sphere has moved more than skin/2 since the
        last rebuild (2 max|x - x_ref| > skin).  That test is skipped only when it is certainly
        false: |x - x_ref| <= |x - x_in| + |x_in - x_ref| (inner list, see _ensure_inner)."""
        if self.x_ref is None or s > self.s_ref + 1e-12:
            self.rebuild(x, s)
            return
        self._moved_in = None
        if self._x_in is not None and self._s_in == s:
            moved = np.subtract(x, self._x_in, out=self._moved)
            moved2 = np.einsum("ij,ij->i", moved, moved, out=self._moved2)
            self._moved_in = math.sqrt(moved2.max())
            if 2.0 * (self._moved_in + self._in_from_ref) < self.skin - 1e-9:
                return
        moved = np.subtract(x, self.x_ref, out=self._moved)
        moved2 = np.einsum("ij,ij->i", moved, moved, out=self._moved2)
        if 2.0 * math.sqrt(moved2.max()) > self.skin:
            self.rebuild(x, s)

    def _scaled_sum_r(self, s):
        """s * (r_i + r_j) over the Verlet list, computed once per (list, s)."""
        if self._ssr_s != s:
            self._ssr, self._ssr_s = s * self.sum_r, s
        return self._ssr

    def _scaled_r(self, s):
        if self._sr_s != s:
            self._sr, self._sr_s = s * self.r, s
        return self._sr

    def _ensure_inner(self, x, s):
        """(Re)make the inner list if there is none for this list and s, or if a sphere has moved
        more than (INNER_SKIN - 1e-9)/2 since it was made.  Pairs left out were at least
        s (r_i + r_j) + INNER_SKIN apart and came at most INNER_SKIN - 1e-9 closer, so their
        overlap is negative (by far more than rounding)."""
        if self._x_in is not None and self._s_in == s and self._moved_in is not None:
            # self._moved_in = max |x - x_in|, from ensure_list just before
            if 2.0 * self._moved_in <= self.INNER_SKIN - 1e-9:
                return
        dist = self._full_distances(x)
        self._k_in = np.flatnonzero(dist < self._scaled_sum_r(s) + self.INNER_SKIN)
        k = self._k_in
        self._I_in, self._J_in = self.I[k], self.J[k]
        self._sum_r_in = self.sum_r[k]
        self._ssr_in = self._scaled_sum_r(s)[k]
        self._incidence_in = self._incidence(self._I_in, self._J_in, self.n)
        self._x_in, self._s_in = x.copy(), s
        moved = np.subtract(x, self.x_ref, out=self._moved)
        self._in_from_ref = math.sqrt(np.einsum("ij,ij->i", moved, moved, out=self._moved2).max())
        self._dist_x = None

    def forces(self, x, s, energy=True):
        """Forces (n,3), energy and largest overlap at scale s.  With energy=False the energy
        is None; energy() gives it (the same number) until the next call of forces."""
        self.ensure_list(x, s)
        self._ensure_inner(x, s)
        m = len(self._k_in)
        d = np.take(x, self._J_in, axis=0, out=self._d[:m], mode="clip")    # d = x[J] - x[I]
        np.subtract(d, np.take(x, self._I_in, axis=0, out=self._dI[:m], mode="clip"), out=d)
        dist = np.einsum("ij,ij->i", d, d, out=self._dist[:m])
        np.sqrt(dist, out=dist)                                             # |d|
        ov = np.subtract(self._ssr_in, dist, out=self._ov[:m])              # s (r_i + r_j) - |d|
        np.maximum(ov, 0.0, out=ov)
        q = np.maximum(dist, 1e-12, out=self._q[:m])
        np.divide(ov, q, out=q)
        np.multiply(d, q[:, None], out=d)                                   # d * ov / |d|
        F = np.asarray(self._incidence_in @ d)
        self._dist_x = x
        worst = float(ov.max(initial=0.0))
        sr = self._scaled_r(s)
        cand = self._wall
        if self._wall_s != s:
            self._wall_sr, self._wall_s = sr[cand], s
        w_hit = self._side_wall(x, F)
        if w_hit is not None:
            worst = max(worst, float(w_hit.max()))
        lo = np.maximum(sr - x[:, 2], 0.0)
        hi = np.maximum(x[:, 2] + sr - self.H, 0.0)
        F[:, 2] += lo - hi
        worst = max(worst, float(lo.max(initial=0.0)), float(hi.max(initial=0.0)))
        self._energy, self._energy_terms = None, (ov, w_hit, lo, hi)
        return F, (self.energy() if energy else None), worst

    def _side_wall(self, x, F):
        """The side wall's push, added to F (n, 3) in place, on the candidates only (the others have
        w <= 0): rho = hypot(x, y); w = rho + s r - R; hit = w > 0;
        F[hit, :2] -= (w[hit] / rho[hit])[:, None] * x[hit, :2]. Returns the penetrations w[hit], or None."""
        cand = self._wall
        xc = x[cand]
        rho = np.hypot(xc[:, 0], xc[:, 1])
        w = rho + self._wall_sr - self.R
        hit = w > 0
        if not hit.any():
            return None
        w_hit = w[hit]
        F[cand[hit], :2] -= (w_hit / rho[hit])[:, None] * xc[hit, :2]
        return w_hit

    def _wall_candidates(self, x, s):
        """Spheres that can reach the side wall before the next rebuild: until then every sphere
        stays within skin/2 of x_ref (ensure_list) and s <= s_ref + 1e-12, so a sphere with
        hypot(x, y) + s r > R had hypot(x_ref, y_ref) + s_ref r > R - skin/2 (the 1e-9 mean
        radii cover rounding, ~1e-14 here)."""
        rho_ref = np.hypot(x[:, 0], x[:, 1])
        return np.flatnonzero(rho_ref + s * self.r > self.R - 0.5 * self.skin - 1e-9)

    def _wall_penetration(self, x):
        """Per sphere at full size, its largest penetration of the side wall or the end plates."""
        rho = np.hypot(x[:, 0], x[:, 1])
        return np.maximum.reduce([rho + self.r - self.R, self.r - x[:, 2], x[:, 2] + self.r - self.H])

    def energy(self):
        """Energy of the last forces() call: the same expression as ever on the same vectors
        (the pair overlaps over the whole Verlet list, zeros outside the inner list), evaluated
        only on demand (long dot products go to multi-threaded BLAS, whose thread wake-ups
        cost more than the rest of an iteration's bookkeeping)."""
        if self._energy is None:
            ov_in, w_hit, lo, hi = self._energy_terms
            ov = np.zeros(len(self.I))
            ov[self._k_in] = ov_in
            energy = 0.5 * float(np.dot(ov, ov))
            if w_hit is not None:
                energy += 0.5 * float(np.dot(w_hit, w_hit))
            energy += 0.5 * float(np.dot(lo, lo) + np.dot(hi, hi))
            self._energy = energy
        return self._energy

    def _full_distances(self, x):
        """|x_J - x_I| over the whole Verlet list."""
        d = np.take(x, self.J, axis=0, out=self._d, mode="clip")
        np.subtract(d, np.take(x, self.I, axis=0, out=self._dI, mode="clip"), out=d)
        dist = np.einsum("ij,ij->i", d, d, out=self._dist)
        self._dist_x = None          # the buffers now hold the whole list
        return np.sqrt(dist, out=dist)

    def mean_overlap(self, x, s):
        """Mean overlap (mean-radius units) of the overlapping pairs at scale s."""
        ov = s * self.sum_r - self._full_distances(x)
        ov = ov[ov > 0]
        return float(ov.mean()) if len(ov) else 0.0

    def full_size_overlap(self, x):
        """Largest overlap at s = 1 (mean-radius units) over the Verlet list and walls."""
        walls = self._wall_penetration(x)
        worst = -1.0
        if self._dist_x is x and self._s_in >= 1.0:
            # pairs outside the inner list are farther apart than s_in (r_i + r_j) >= r_i + r_j
            # (full-size overlap < 0), so if an inner pair overlaps (>= 0) it is the maximum
            worst = float((self._sum_r_in - self._dist[:len(self._k_in)]).max(initial=-1.0))
        if worst < 0.0:
            worst = float((self.sum_r - self._full_distances(x)).max(initial=-1.0))
        return max(worst, float(walls.max(initial=-1.0)))


class _BoxOverlaps(_Overlaps):
    """_Overlaps in a square prism |x|, |y| <= R (R its half side), 0 <= z <= H, instead of a cylinder."""

    def _side_wall(self, x, F):
        """The four side planes' push, added to F in place: w = |x_c| + s r - R per plane c of x, y."""
        cand = self._wall
        xc = x[cand]
        hits = []
        for c in (0, 1):
            w = np.abs(xc[:, c]) + self._wall_sr - self.R
            hit = w > 0
            if hit.any():
                F[cand[hit], c] -= np.sign(xc[hit, c]) * w[hit]
                hits.append(w[hit])
        return np.concatenate(hits) if hits else None

    def _wall_candidates(self, x, s):
        reach = np.maximum(np.abs(x[:, 0]), np.abs(x[:, 1])) + s * self.r
        return np.flatnonzero(reach > self.R - 0.5 * self.skin - 1e-9)

    def _wall_penetration(self, x):
        return np.maximum.reduce([np.abs(x[:, 0]) + self.r - self.R, np.abs(x[:, 1]) + self.r - self.R,
                                  self.r - x[:, 2], x[:, 2] + self.r - self.H])


def _fire_relax(model: _Overlaps, x, s, max_iter, done: Callable[[float, np.ndarray, int], bool],
                dt_start=0.1, dt_max=0.5, plateau_window=400):
    """FIRE minimisation (Bitzek et al. 2006, unit masses) of the overlap energy at scale s.

    Stops when done(worst overlap, x, iteration) is true (returns 'done'), when the energy stops
    decreasing by 1 % over plateau_window iterations while still > 0 ('jammed'), or after
    max_iter iterations ('max_iter').  Returns (x, status, iterations, energy).
    (x is never modified in place: every iteration makes a new array.)"""
    v = np.zeros_like(x)
    tmp = np.empty_like(x)
    dt, alpha, n_positive = dt_start, 0.1, 0
    F, window_energy, worst = model.forces(x, s)
    for it in range(1, max_iter + 1):
        power = float(np.einsum("ij,ij->", F, v))
        if power > 0.0:
            v_norm = math.sqrt(float(np.einsum("ij,ij->", v, v)))
            f_norm = math.sqrt(float(np.einsum("ij,ij->", F, F)))
            v *= 1.0 - alpha
            v += np.multiply(alpha * v_norm / max(f_norm, 1e-300), F, out=tmp)
            n_positive += 1
            if n_positive > 5:
                dt = min(1.1 * dt, dt_max)
                alpha *= 0.99
        else:
            n_positive, dt, alpha = 0, 0.5 * dt, 0.1
            v[:] = 0.0
        v += np.multiply(dt, F, out=tmp)
        x = x + np.multiply(dt, v, out=tmp)
        F, _, worst = model.forces(x, s, energy=False)
        if done(worst, x, it):
            return x, "done", it, model.energy()
        if it % plateau_window == 0:
            energy = model.energy()
            if energy > 0.99 * window_energy and energy > 0.0:
                return x, "jammed", it, energy
            window_energy = energy
    return x, "max_iter", max_iter, model.energy()


def cylinder_packing(diameter: float, height: float, r_min: float, r_max: float,
                     porosity: float = 0.37, seed: int = 1,
                     progress: Callable[[str], None] | None = None, return_meta: bool = False):
    """Dense random packing of spheres, radii uniform in [r_min, r_max] (m), in a cylinder of
    diameter and height (m), axis along z, base at z = 0, centred on x = y = 0.

    Returns (pos (n,3) m, radius (n,) m), or (pos, radius, meta) with return_meta.  The
    packing has no pair or wall overlap larger than OVERLAP_TOLERANCE x r_min and every sphere
    inside the container.  When the requested porosity is below what the container allows
    (small cylinders: wall effect), spheres are removed at random until the packing relaxes
    and meta['porosity_reached'] says what was reached.  See the module docstring."""
    container = {
        "volume": cylinder_volume(diameter, height),
        "points": lambda rng, radius: random_points_in_cylinder(rng, radius, diameter, height),
        "model": lambda r, unit: _Overlaps(r, 0.5 * diameter / unit, height / unit),
        "project": lambda pos, radius: project_inside(pos, radius, diameter, height),
        "porosity": lambda pos, radius: packing_porosity(pos, radius, diameter, height),
        "max_overlap": lambda pos, radius: max_overlap(pos, radius, diameter, height),
        "meta": {"generator": "tbbm.scene.packing.cylinder_packing", "diameter": diameter, "height": height},
    }
    return _dense_packing(container, r_min, r_max, porosity, seed, progress, return_meta)


def box_packing(side: float, height: float, r_min: float, r_max: float, porosity: float = 0.37, seed: int = 1,
                progress: Callable[[str], None] | None = None, return_meta: bool = False):
    """cylinder_packing's dense random packing in a square prism |x|, |y| <= side/2, 0 <= z <= height (m),
    the same algorithm with four plane side walls."""
    half = 0.5 * side

    def points(rng, radius):
        room = np.maximum(half - radius, 0.0)
        xy = (2.0 * rng.random((len(radius), 2)) - 1.0) * room[:, None]
        z = radius + rng.random(len(radius)) * np.maximum(height - 2.0 * radius, 0.0)
        return np.column_stack([xy, z])

    def project(pos, radius):
        pos = pos.copy()
        room = np.maximum(half - radius, 0.0)
        for c in (0, 1):
            pos[:, c] = np.clip(pos[:, c], -room, room)
        pos[:, 2] = np.clip(pos[:, 2], radius, height - radius)
        return pos

    def worst(pos, radius):
        pairs = contact_pairs(pos, radius)
        pair = float(pair_overlaps(pos, radius, pairs).max()) if len(pairs) else 0.0
        walls = np.maximum.reduce([np.abs(pos[:, 0]) + radius - half, np.abs(pos[:, 1]) + radius - half,
                                   radius - pos[:, 2], pos[:, 2] + radius - height])
        return max(pair, float(walls.max(initial=0.0)), 0.0)

    container = {
        "volume": side * side * height,
        "points": points,
        "model": lambda r, unit: _BoxOverlaps(r, half / unit, height / unit),
        "project": project,
        # every sphere lies inside the prism: its porosity is exact without cut volumes
        "porosity": lambda pos, radius: 1.0 - float(np.sum(sphere_volumes(radius))) / (side * side * height),
        "max_overlap": worst,
        "meta": {"generator": "tbbm.scene.packing.box_packing", "side": side, "height": height},
    }
    return _dense_packing(container, r_min, r_max, porosity, seed, progress, return_meta)


def _dense_packing(container: dict, r_min: float, r_max: float, porosity: float, seed: int,
                   progress: Callable[[str], None] | None, return_meta: bool):
    """The growth-and-relaxation of the module docstring in a container: a dict of its volume (m^3) and
    functions points(rng, radius), model(radius in mean radii, mean radius), project(pos, radius),
    porosity(pos, radius), max_overlap(pos, radius) and the meta entries naming it."""
    say = progress or (lambda msg: None)
    t_start = time.perf_counter()
    rng = np.random.default_rng(seed)
    volume = container["volume"]
    radius = draw_radii(rng, (1.0 - porosity) * volume, r_min, r_max)
    n_drawn = len(radius)
    pos = container["points"](rng, radius)

    unit = float(radius.mean())
    r, x = radius / unit, pos / unit
    tol = OVERLAP_TOLERANCE * r_min / unit
    solid = float(sphere_volumes(radius).sum()) / volume
    model = container["model"](r, unit)

    # growth schedule: from solid fraction 0.45 to full size (+ MARGIN)
    s_final = 1.0 + MARGIN
    s = min((0.45 / solid) ** (1.0 / 3.0), 1.0)
    iterations = 0
    loose = 0.02                     # overlap (mean radii) tolerated between growth steps
    while s < s_final:
        x, status, it, energy = _fire_relax(model, x, s, 3000, lambda w, x_now, it: w < loose)
        iterations += it
        say(f"s={s:.4f} solid={solid * s ** 3:.4f} {status} after {it} it, E={energy:.3g}")
        if status == "jammed":
            break
        step = 0.01 if solid * s ** 3 < 0.56 else 0.004
        s = min(s + step, s_final)

    removed = 0
    while True:
        x, status, it, energy = _final_relax(model, x, s_final, tol)
        iterations += it
        worst = model.full_size_overlap(x)
        say(f"final s={s_final:.4f} n={len(r)} {status} after {it} it, E={energy:.3g}, "
            f"largest overlap {worst * unit / r_min:.2e} r_min")
        if status == "done":
            break
        # jammed: remove a random batch and relax again.  Batch: the volume excess of a jammed
        # packing is about 3 x strain = 3 x mean overlap / mean diameter (= 1.5 x mean overlap
        # in mean radii); take that fraction, between one sphere and 5 %.
        k = int(np.clip(round(1.5 * model.mean_overlap(x, s_final) * len(r)), 1, max(1, 0.05 * len(r))))
        keep = np.ones(len(r), bool)
        keep[rng.choice(len(r), k, replace=False)] = False
        r, x = r[keep], x[keep]
        removed += k
        model = container["model"](r, unit)

    pos = container["project"](x * unit, r * unit)
    radius = r * unit
    meta = {
        **container["meta"], "generator_version": GENERATOR_VERSION, "r_min": r_min, "r_max": r_max,
        "porosity_target": porosity, "seed": seed, "spheres": int(len(radius)),
        "spheres_drawn": int(n_drawn), "spheres_removed": int(removed),
        "porosity_reached": container["porosity"](pos, radius),
        "max_overlap_over_r_min": container["max_overlap"](pos, radius) / r_min,
        "overlap_tolerance_over_r_min": OVERLAP_TOLERANCE, "fire_iterations": int(iterations),
        "wall_seconds": time.perf_counter() - t_start,
    }
    return (pos, radius, meta) if return_meta else (pos, radius)


def _final_relax(model: _Overlaps, x, s_final, tol, max_iter=30000):
    """Relax at s_final until the largest full-size overlap (pairs and walls) is below tol
    (mean-radius units), or the system jams."""
    slack = (s_final - 1.0) * float(model.r.min())   # walls see one radius, pairs two

    def done(worst, x_now, it):
        # the full-size overlap is at most worst - slack; check it exactly every 10 iterations
        return worst - slack <= tol or (it % 10 == 0 and model.full_size_overlap(x_now) < tol)

    return _fire_relax(model, x, s_final, max_iter, done, plateau_window=1000)


# ----------------------------------------------------------------------------- measures

def _lens_area(a, d, R):
    """Area of the intersection of a disc of radius a (centre at distance d from the origin)
    with the disc of radius R about the origin; arrays broadcast."""
    a = np.maximum(a, 0.0)
    out = np.zeros(np.broadcast(a, d).shape)
    inside = d + a <= R
    out = np.where(inside, math.pi * a ** 2, out)
    contains = (d + R <= a)
    out = np.where(contains, math.pi * R ** 2, out)
    part = ~inside & ~contains & (d < a + R) & (a > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        dd = np.where(part, d, 1.0)
        aa = np.where(part, a, 1.0)
        c1 = np.clip((dd ** 2 + aa ** 2 - R ** 2) / (2 * dd * aa), -1, 1)
        c2 = np.clip((dd ** 2 + R ** 2 - aa ** 2) / (2 * dd * R), -1, 1)
        k = (-dd + aa + R) * (dd + aa - R) * (dd - aa + R) * (dd + aa + R)
        lens = aa ** 2 * np.arccos(c1) + R ** 2 * np.arccos(c2) - 0.5 * np.sqrt(np.maximum(k, 0))
    return np.where(part, lens, out)


def sphere_volume_in_cylinder(pos, radius, cyl_radius, z_low, z_high, nodes=96) -> np.ndarray:
    """Volume (m^3) of each sphere inside the cylinder rho <= cyl_radius, z_low <= z <= z_high.

    Exact for spheres wholly inside or outside; for spheres cut by the boundary the volume is
    the integral over z of the closed-form area of the intersection of the sphere's slice (a
    disc) with the cylinder's cross-section (a disc), by Gauss-Legendre quadrature with
    `nodes` points on each of the sub-intervals between the z where the slice's relation to the
    circle changes (relative error < 1e-6 of the sphere volume)."""
    pos = np.asarray(pos, float)
    radius = np.asarray(radius, float)
    rho = np.hypot(pos[:, 0], pos[:, 1])
    z = pos[:, 2]
    vol = sphere_volumes(radius)
    inside = (rho + radius <= cyl_radius) & (z - radius >= z_low) & (z + radius <= z_high)
    outside = (rho - radius >= cyl_radius) | (z + radius <= z_low) | (z - radius >= z_high)
    out = np.where(inside, vol, 0.0)
    cut = np.flatnonzero(~inside & ~outside)
    if len(cut) == 0:
        return out
    t, w = np.polynomial.legendre.leggauss(nodes)
    for k in cut:
        a0, a1 = max(z[k] - radius[k], z_low), min(z[k] + radius[k], z_high)
        # split where the slice radius a(z) equals |R - rho| or R + rho (kinks of the integrand)
        breaks = [a0, a1]
        for c in (abs(cyl_radius - rho[k]), cyl_radius + rho[k]):
            if c < radius[k]:
                h = math.sqrt(radius[k] ** 2 - c ** 2)
                breaks += [z[k] - h, z[k] + h]
        breaks = np.unique(np.clip(breaks, a0, a1))
        total = 0.0
        for lo, hi in zip(breaks[:-1], breaks[1:]):
            if hi <= lo:
                continue
            zz = 0.5 * (hi - lo) * t + 0.5 * (hi + lo)
            a = np.sqrt(np.maximum(radius[k] ** 2 - (zz - z[k]) ** 2, 0.0))
            total += 0.5 * (hi - lo) * float(np.dot(w, _lens_area(a, rho[k], cyl_radius)))
        out[k] = total
    return out


def packing_porosity(pos, radius, diameter, height) -> float:
    """Porosity (-) of the whole cylinder: 1 - (sphere volume inside the cylinder) / (cylinder
    volume); sphere parts outside the cylinder (if any) are clipped exactly."""
    solid = sphere_volume_in_cylinder(pos, radius, 0.5 * diameter, 0.0, height).sum()
    return 1.0 - float(solid) / cylinder_volume(diameter, height)


def core_porosity(pos, radius, diameter, height, wall_distance=None) -> float:
    """Porosity (-) of the inner cylinder whose surface is wall_distance (m; default
    2 r_max = 2 radius.max()) away from the side wall and both end plates; spheres are clipped
    to that region exactly (see sphere_volume_in_cylinder)."""
    if wall_distance is None:
        wall_distance = 2.0 * float(np.max(radius))
    core_r, z0, z1 = 0.5 * diameter - wall_distance, wall_distance, height - wall_distance
    if core_r <= 0 or z1 <= z0:
        raise ValueError(f"no core left {wall_distance} m away from the walls")
    solid = sphere_volume_in_cylinder(pos, radius, core_r, z0, z1).sum()
    return 1.0 - float(solid) / (math.pi * core_r ** 2 * (z1 - z0))


def fabric_tensor(pos, pairs) -> np.ndarray:
    """Contact fabric tensor (3,3, dimensionless) F = <n n> over the unit branch vectors n of
    the pairs (m,2)."""
    d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    n = d / np.linalg.norm(d, axis=1)[:, None]
    return n.T @ n / len(n)


def fabric_anisotropy(pos, radius, pairs) -> float:
    """Scalar anisotropy (-) of the contact fabric: sqrt(3/2 dev(F):dev(F)) with
    dev(F) = F - I/3.  It is 0 for an isotropic fabric and 1 when all contacts are parallel.
    For m independent isotropic random directions its expected square is 1/m, so the
    statistical noise level is about 1/sqrt(m).  (radius is accepted for a uniform API.)"""
    dev = fabric_tensor(pos, np.asarray(pairs)) - np.eye(3) / 3.0
    return float(math.sqrt(1.5 * np.sum(dev * dev)))


def coordination_histogram(n: int, pairs) -> np.ndarray:
    """Counts h[k] of the n particles that take part in exactly k of the pairs."""
    pairs = np.asarray(pairs).reshape(-1, 2)
    per_particle = np.bincount(pairs.ravel(), minlength=n)
    return np.bincount(per_particle)


def bond_pairs_within(pos, radius, eta) -> np.ndarray:
    """Pairs i<j (m,2) with |x_j - x_i| <= eta (r_i + r_j) (the bonding criterion)."""
    tree = cKDTree(pos)
    cand = tree.query_pairs(2.0 * eta * float(np.max(radius)), output_type="ndarray")
    if len(cand) == 0:
        return cand.reshape(0, 2)
    d = np.linalg.norm(pos[cand[:, 1]] - pos[cand[:, 0]], axis=1)
    keep = d <= eta * (radius[cand[:, 0]] + radius[cand[:, 1]])
    out = cand[keep]
    return out[np.lexsort((out[:, 1], out[:, 0]))]


# ----------------------------------------------------------------------------- files

def save_packing(path, pos, radius, meta: dict) -> None:
    """Write a packing: first line '# ' + meta as JSON, then 'x,y,z,r' (m), one sphere a line
    with repr-precision floats."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    with open(tmp, "w") as f:
        f.write("# " + json.dumps(meta, sort_keys=True) + "\n")
        f.write("x,y,z,r\n")
        for (x, y, z), r in zip(np.asarray(pos, float).tolist(), np.asarray(radius, float).tolist()):
            f.write(f"{x!r},{y!r},{z!r},{r!r}\n")
    os.replace(tmp, path)


def _open_packing(path):
    return gzip.open(path, "rt") if str(path).endswith(".gz") else open(path)


def _read_meta(f, path) -> dict:
    first = f.readline()
    if not first.startswith("# "):
        raise ValueError(f"{path}: first line is not a '# ' JSON comment")
    return json.loads(first[2:])


def packing_meta(path) -> dict:
    """The meta dict of a packing file (its first line) without reading the spheres."""
    with _open_packing(path) as f:
        return _read_meta(f, path)


def load_packing(path):
    """Read a file written by save_packing, or its gzip (``.gz``): (pos (n,3) m, radius (n,) m, meta dict)."""
    with _open_packing(path) as f:
        meta = _read_meta(f, path)
        header = f.readline().strip()
        if header != "x,y,z,r":
            raise ValueError(f"{path}: header {header!r}, expected 'x,y,z,r'")
        data = np.loadtxt(f, delimiter=",", ndmin=2)
    return data[:, :3].copy(), data[:, 3].copy(), meta


def packing_file_name(diameter, height, r_min, r_max, porosity, seed) -> str:
    """Cache file name from the parameters (lengths in micrometres) and GENERATOR_VERSION."""
    um = lambda v: f"{round(v * 1e6):d}"
    return (f"cyl_D{um(diameter)}um_H{um(height)}um_r{um(r_min)}-{um(r_max)}um"
            f"_n{porosity:.4f}_s{seed}_{GENERATOR_VERSION}.csv")


def default_cache_dir() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "tbbm" / "packings"


def cached_packing_path(diameter, height, r_min, r_max, porosity=0.37, seed=1, cache_dir=None) -> Path:
    """Where cached_cylinder_packing keeps (or finds) this packing: cache_dir or ~/.cache/tbbm/packings/."""
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return folder / packing_file_name(diameter, height, r_min, r_max, porosity, seed)


def cached_cylinder_packing(diameter, height, r_min, r_max, porosity=0.37, seed=1, cache_dir=None,
                            progress=None):
    """cylinder_packing through a file cache (cache_dir or ~/.cache/tbbm/packings/).
    Returns (pos m, radius m, meta, path); meta['cache_hit'] tells whether it was read."""
    path = cached_packing_path(diameter, height, r_min, r_max, porosity, seed, cache_dir)
    if path.exists():
        pos, radius, meta = load_packing(path)
        meta["cache_hit"] = True
        return pos, radius, meta, path
    pos, radius, meta = cylinder_packing(diameter, height, r_min, r_max, porosity, seed, progress,
                                         return_meta=True)
    save_packing(path, pos, radius, meta)
    meta = dict(meta, cache_hit=False)
    return pos, radius, meta, path


def cached_box_packing(side, height, r_min, r_max, porosity=0.37, seed=1, cache_dir=None, progress=None):
    """box_packing through the file cache of cached_cylinder_packing (the file named box_B..., as the
    cylinder's by its parameters and GENERATOR_VERSION). Returns (pos m, radius m, meta, path)."""
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = folder / ("box_B" + packing_file_name(side, height, r_min, r_max, porosity, seed).split("_D", 1)[1])
    if path.exists():
        pos, radius, meta = load_packing(path)
        meta["cache_hit"] = True
        return pos, radius, meta, path
    pos, radius, meta = box_packing(side, height, r_min, r_max, porosity, seed, progress, return_meta=True)
    save_packing(path, pos, radius, meta)
    return pos, radius, dict(meta, cache_hit=False), path


# ----------------------------------------------------------------------------- report

def packing_report(pos, radius, diameter, height, eta=1.1) -> dict:
    """Numbers used to check a packing against the paper."""
    bonds = bond_pairs_within(pos, radius, eta)
    contacts = contact_pairs(pos, radius, gap=1e-2 * float(np.min(radius)))
    n = len(radius)
    return {
        "spheres": n,
        "porosity": packing_porosity(pos, radius, diameter, height),
        "core_porosity": core_porosity(pos, radius, diameter, height),
        "bonds": int(len(bonds)),
        "bonds_per_particle": 2.0 * len(bonds) / n,
        "bond_histogram": coordination_histogram(n, bonds).tolist(),
        "bond_anisotropy": fabric_anisotropy(pos, radius, bonds),
        "bond_anisotropy_noise": 1.0 / math.sqrt(max(len(bonds), 1)),
        "contacts": int(len(contacts)),
        "contact_anisotropy": fabric_anisotropy(pos, radius, contacts),
        "max_overlap": max_overlap(pos, radius, diameter, height),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description="Generate (or read from cache) a cylinder packing")
    parser.add_argument("--size", choices=sorted(SPECIMEN_SIZES), default="small")
    parser.add_argument("--porosity", type=float, default=0.37)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--cache-dir", default=None)
    parser.add_argument("--quiet", action="store_true")
    parser.add_argument("--plot", help="PNG of the bonds-per-particle histogram (cf. the paper's Fig. 6)")
    parser.add_argument("--file", help="report this packing file (CSV or .csv.gz) instead of generating --size")
    args = parser.parse_args(argv)
    if args.file:  # a given packing: its own container and radii, from its meta line
        pos, radius, meta = load_packing(args.file)
        diameter, height, path = meta["diameter"], meta["height"], args.file
        r_min, r_max = meta["r_min"], meta["r_max"]
        args.size = next((k for k, v in SPECIMEN_SIZES.items() if v == (diameter, height)), "custom")
        args.seed, args.porosity = meta.get("seed"), meta.get("porosity_target")
    else:
        diameter, height = SPECIMEN_SIZES[args.size]
        r_min, r_max = PAPER_RADII
        progress = None if args.quiet else (lambda m: print("  " + m, flush=True))
        pos, radius, meta, path = cached_cylinder_packing(diameter, height, r_min, r_max, args.porosity,
                                                          args.seed, args.cache_dir, progress)
    rep = packing_report(pos, radius, diameter, height)
    scale = cylinder_volume(diameter, height) / cylinder_volume(*SPECIMEN_SIZES["paper"])
    print(f"packing {args.size}: D = {diameter * 1e3:g} mm, H = {height * 1e3:g} mm, "
          f"r in [{r_min * 1e3:g}, {r_max * 1e3:g}] mm, seed {args.seed}")
    print(f"file {path} ({'given' if args.file else 'cache hit' if meta['cache_hit'] else 'generated'})")
    print(f"{'':28s}{'this':>12s}{'paper':>12s}")
    print(f"{'spheres':28s}{rep['spheres']:12d}{PAPER_VALUES['spheres']:12d}"
          + (f"   (paper x volume ratio {PAPER_VALUES['spheres'] * scale:.0f})" if args.size != "paper" else ""))
    print(f"{'porosity overall':28s}{rep['porosity']:12.4f}{PAPER_VALUES['porosity']:12.2f}"
          f"   (target {args.porosity})")
    print(f"{'porosity core (2 r_max in)':28s}{rep['core_porosity']:12.4f}")
    print(f"{'bonds, eta = 1.1':28s}{rep['bonds']:12d}{PAPER_VALUES['bonds']:12d}")
    print(f"{'bonds per particle':28s}{rep['bonds_per_particle']:12.2f}{PAPER_VALUES['bonds_per_particle']:12.2f}")
    print(f"{'bond fabric anisotropy':28s}{rep['bond_anisotropy']:12.4f}"
          f"   (noise 1/sqrt(bonds) = {rep['bond_anisotropy_noise']:.4f})")
    print(f"{'largest overlap / r_min':28s}{rep['max_overlap'] / r_min:12.2e}")
    print(f"{'wall seconds (generation)':28s}{meta['wall_seconds']:12.1f}")
    hist = rep["bond_histogram"]
    print("bonds per particle histogram: " + ", ".join(f"{k}:{c}" for k, c in enumerate(hist) if c))
    if args.plot:
        plot_coordination(hist, rep, args.plot)
        print(f"histogram plot {args.plot}")
    return 0


def plot_coordination(hist, rep: dict, path) -> None:
    """Bar chart of the number of particles with k bonds (eta 1.1), as the paper's Fig. 6."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.bar(np.arange(len(hist)), hist, color="0.4")
    ax.set_xlabel("bonds per particle")
    ax.set_ylabel("particles")
    ax.set_title(f"{rep['spheres']} spheres, {rep['bonds']} bonds, {rep['bonds_per_particle']:.2f} per particle "
                 f"(paper: {PAPER_VALUES['bonds_per_particle']})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
