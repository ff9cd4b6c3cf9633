"""The fast relaxation kernel of tbbm.scene.packing gives the same bits as the plain one.

tbbm.scene.packing's _Overlaps / _fire_relax were sped up (buffers, an inner pair list, wall
candidates, energy on demand) on the condition that every packing stays byte-identical to the
files generated before (cache files are named by GENERATOR_VERSION, not by a hash of the
code).  The reference here is the plain formulation they replaced: every pair of the Verlet
list in the sum, a freshly sorted sparse incidence matrix, the energy at every iteration.
Equality is tested with ==/tobytes (bit for bit), never with a tolerance.  Whole file: a few
seconds (about 900 spheres).
"""
import math

import numpy as np
import pytest
import scipy.sparse as sparse
from scipy.spatial import cKDTree

from tbbm.scene import packing as P
class PlainOverlaps:
    """The original (pre-speed-up) formulation of tbbm.scene.packing._Overlaps."""

    def __init__(self, radius, R, H, skin=0.3):
        self.r, self.R, self.H, self.skin = radius, R, H, skin
        self.n = len(radius)
        self.x_ref = None
        self.rebuilds = 0

    def rebuild(self, x, s):
        tree = cKDTree(x)
        cand = tree.query_pairs(2.0 * s * self.r.max() + self.skin, output_type="ndarray")
        d = x[cand[:, 1]] - x[cand[:, 0]]
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))
        keep = dist < s * (self.r[cand[:, 0]] + self.r[cand[:, 1]]) + self.skin
        self.I, self.J = cand[keep, 0].copy(), cand[keep, 1].copy()
        self.sum_r = self.r[self.I] + self.r[self.J]
        m = len(self.I)
        cols = np.concatenate([np.arange(m), np.arange(m)])
        self.incidence = sparse.csr_matrix(
            (np.concatenate([np.ones(m), -np.ones(m)]), (np.concatenate([self.J, self.I]), cols)),
            shape=(self.n, m))
        self.x_ref = x.copy()
        self.s_ref = s
        self.rebuilds += 1

    def ensure_list(self, x, s):
        if self.x_ref is None or s > self.s_ref + 1e-12:
            self.rebuild(x, s)
            return
        moved = x - self.x_ref
        if 2.0 * math.sqrt(np.einsum("ij,ij->i", moved, moved).max()) > self.skin:
            self.rebuild(x, s)

    def forces(self, x, s):
        self.ensure_list(x, s)
        d = x[self.J]
        d -= x[self.I]
        dist = np.sqrt(np.einsum("ij,ij->i", d, d))
        ov = s * self.sum_r - dist
        np.maximum(ov, 0.0, out=ov)
        F = np.asarray(self.incidence @ (d * (ov / np.maximum(dist, 1e-12))[:, None]))
        energy = 0.5 * float(np.dot(ov, ov))
        worst = float(ov.max(initial=0.0))
        sr = s * self.r
        rho = np.hypot(x[:, 0], x[:, 1])
        w = rho + sr - self.R
        hit = w > 0
        if hit.any():
            F[hit, :2] -= (w[hit] / rho[hit])[:, None] * x[hit, :2]
            energy += 0.5 * float(np.dot(w[hit], w[hit]))
            worst = max(worst, float(w[hit].max()))
        lo = np.maximum(sr - x[:, 2], 0.0)
        hi = np.maximum(x[:, 2] + sr - self.H, 0.0)
        F[:, 2] += lo - hi
        energy += 0.5 * float(np.dot(lo, lo) + np.dot(hi, hi))
        worst = max(worst, float(lo.max(initial=0.0)), float(hi.max(initial=0.0)))
        return F, energy, worst

    def mean_overlap(self, x, s):
        d = x[self.J] - x[self.I]
        ov = s * self.sum_r - np.sqrt(np.einsum("ij,ij->i", d, d))
        ov = ov[ov > 0]
        return float(ov.mean()) if len(ov) else 0.0

    def full_size_overlap(self, x):
        d = x[self.J] - x[self.I]
        ov = self.sum_r - np.sqrt(np.einsum("ij,ij->i", d, d))
        rho = np.hypot(x[:, 0], x[:, 1])
        walls = np.maximum.reduce([rho + self.r - self.R, self.r - x[:, 2], x[:, 2] + self.r - self.H])
        return max(float(ov.max(initial=-1.0)), float(walls.max(initial=-1.0)))


def plain_fire(model, x, s, max_iter, done, dt_start=0.1, dt_max=0.5, plateau_window=400):
    """The original _fire_relax (energy every iteration, fresh arrays)."""
    v = np.zeros_like(x)
    dt, alpha, n_positive = dt_start, 0.1, 0
    F, energy, worst = model.forces(x, s)
    window_energy = energy
    for it in range(1, max_iter + 1):
        power = float(np.einsum("ij,ij->", F, v))
        if power > 0.0:
            v_norm = math.sqrt(float(np.einsum("ij,ij->", v, v)))
            f_norm = math.sqrt(float(np.einsum("ij,ij->", F, F)))
            v *= 1.0 - alpha
            v += (alpha * v_norm / max(f_norm, 1e-300)) * F
            n_positive += 1
            if n_positive > 5:
                dt = min(1.1 * dt, dt_max)
                alpha *= 0.99
        else:
            n_positive, dt, alpha = 0, 0.5 * dt, 0.1
            v[:] = 0.0
        v += dt * F
        x = x + dt * v
        F, energy, worst = model.forces(x, s)
        if done(worst, x, it):
            return x, "done", it, energy
        if it % plateau_window == 0:
            if energy > 0.99 * window_energy and energy > 0.0:
                return x, "jammed", it, energy
            window_energy = energy
    return x, "max_iter", max_iter, energy


def same_bits(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


@pytest.fixture(scope="module")
def state():
    """~900 spheres of the paper's radii at random in a 40 x 40 mm cylinder, in mean radii,
    relaxed a little at scale 0.9 (so that the overlaps are those of a packing under growth)."""
    D, H = 0.040, 0.040
    rng = np.random.default_rng(7)
    volume = P.cylinder_volume(D, H)
    radius = P.draw_radii(rng, 0.63 * volume, *P.PAPER_RADII)
    pos = P.random_points_in_cylinder(rng, radius, D, H)
    unit = float(radius.mean())
    r, x, R, Hu = radius / unit, pos / unit, 0.5 * D / unit, H / unit
    x, *_ = plain_fire(PlainOverlaps(r, R, Hu), x, 0.9, 200, lambda w, x_now, it: False)
    return r, x, R, Hu


@pytest.mark.parametrize("s", [0.9, 0.97, 1.0 + P.MARGIN])
def test_forces_bit_identical_along_random_moves(state, s):
    r, x, R, H = state
    plain, fast = PlainOverlaps(r, R, H), P._Overlaps(r, R, H)
    rng = np.random.default_rng(11)
    inner_lists = set()
    for k in range(40):
        # mostly small moves (inner list reused), every 7th a larger one (inner list remade,
        # now and then the Verlet list too)
        x = x + rng.normal(scale=0.04 if k % 7 == 6 else 0.003, size=x.shape)
        Fa, ea, wa = plain.forces(x, s)
        Fb, eb, wb = fast.forces(x, s, energy=(k % 3 == 0))
        if eb is None:
            eb = fast.energy()
        inner_lists.add(id(fast._x_in))
        assert same_bits(Fa, Fb) and Fb.flags.c_contiguous
        assert ea == eb and wa == wb
        assert plain.full_size_overlap(x) == fast.full_size_overlap(x) == fast.full_size_overlap(x.copy())
        if k % 5 == 0:
            assert plain.mean_overlap(x, s) == fast.mean_overlap(x, s)
        assert plain.rebuilds == fast.rebuilds                 # same Verlet-list schedule
        assert same_bits(plain.I, fast.I) and same_bits(plain.J, fast.J)
    assert plain.rebuilds >= 2 and len(inner_lists) >= 3        # every path was exercised
    assert 0 < len(fast._k_in) < len(fast.I)                     # the inner list is a real subset


def test_fire_trajectory_bit_identical(state):
    r, x, R, H = state
    for s, loose in [(0.95, 0.02), (1.0 + P.MARGIN, 1e-4)]:
        plain, fast = PlainOverlaps(r, R, H), P._Overlaps(r, R, H)
        xa, sa, ia, ea = plain_fire(plain, x, s, 600, lambda w, x_now, it: w < loose)
        xb, sb, ib, eb = P._fire_relax(fast, x, s, 600, lambda w, x_now, it: w < loose)
        assert (sa, ia, ea) == (sb, ib, eb)
        assert same_bits(xa, xb)
        assert plain.rebuilds == fast.rebuilds
        assert plain.full_size_overlap(xa) == fast.full_size_overlap(xb)


def test_incidence_is_the_sorted_csr(state):
    # the fast build gives the canonical CSR the sort used to produce (same product order)
    r, x, R, H = state
    plain = PlainOverlaps(r, R, H)
    plain.rebuild(x, 0.97)
    A = P._Overlaps._incidence(plain.I, plain.J, len(r))
    B = plain.incidence
    assert same_bits(A.indptr, B.indptr) and same_bits(A.indices, B.indices) and same_bits(A.data, B.data)


def test_uniaxial_generates_a_missing_packing_with_progress(tmp_path, monkeypatch, capsys):
    # tbbm uniaxial on a fresh machine: the packing is generated into the cache, saying so, and it
    # is the same packing as a cached one made by `python -m tbbm.scene.packing` (positions bit for bit)
    from tbbm.scene import packing as pk
    from tbbm.cases import uniaxial as u
    monkeypatch.setattr(pk, "default_cache_dir", lambda: tmp_path)
    path = u.get_packing("tiny", quiet=False)
    out = capsys.readouterr().out
    assert path.parent == tmp_path and path.exists()
    assert "generating the tiny packing" in out and "packing: " in out
    again = tmp_path / "again"
    pos2, rad2, _meta, _path = pk.cached_cylinder_packing(*pk.SPECIMEN_SIZES["tiny"], *pk.PAPER_RADII, cache_dir=again)
    pos1, rad1, _meta1 = pk.load_packing(path)
    assert np.array_equal(pos1, pos2) and np.array_equal(rad1, rad2)
