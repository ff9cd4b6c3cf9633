"""Packings of the benchmark (NumPy only: runs inside yade's Python and in the venv).

* ``hcp``: a regular hexagonal close packing (HCP, ABAB layers) of equal spheres of radius
  HCP_RADIUS filling a 100 x 200 mm cylinder (every centre at least one radius inside the wall
  and the end planes). HCP_RADIUS = 2.2 mm: that is the reading of the benchmark's target "2.2 mm spheres,
  about 23,600 spheres and 134,000 bonds" that gives those counts (radius 1.1 mm, i.e. diameter
  2.2 mm, gives about 190,000 spheres; see benchmarks/README.md).
* ``random``: the compression test's paper-size random packing, the one committed beside Table 4
  (validation/results/packing_paper.csv.gz, grown by python/tbbm/scene/packing.py): every clone has
  it, where the generator's own cache file is grown per machine and differs by processor.

Units: m.
"""
import json
import math
import gzip
import os

import numpy as np

DIAMETER, HEIGHT = 0.100, 0.200
HCP_RADIUS = 2.2e-3
ETA = 1.1
#: the paper-size random packing: the one Table 4 runs on, committed (28,279 spheres, 115,745 bonds at eta 1.1)
RANDOM_FILE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "validation", "results",
                           "packing_paper.csv.gz")


def hcp_cylinder(radius=HCP_RADIUS, diameter=DIAMETER, height=HEIGHT, gap=1e-9):
    """HCP centres (n,3) inside the cylinder (axis z, base at z = 0) and radii (n,).

    Spacing 2 radius (1 + gap): neighbours touch (a relative gap of 1e-9 keeps the spheres from
    overlapping through round-off; eta = 1.1 bonds the 12 nearest neighbours only, the next
    shell is at 2 sqrt(2) radius)."""
    d = 2.0 * radius * (1.0 + gap)
    dz = d * math.sqrt(2.0 / 3.0)
    R = 0.5 * diameter - radius
    nx = int(diameter / d) + 3
    ny = int(diameter / (d * math.sqrt(3) / 2)) + 3
    nz = int((height - 2 * radius) / dz) + 1
    pts = []
    for k in range(nz):
        z = radius + k * dz
        ox, oy = (0.0, 0.0) if k % 2 == 0 else (0.5 * d, d / (2.0 * math.sqrt(3.0)))
        j = np.arange(-ny, ny + 1)
        i = np.arange(-nx, nx + 1)
        I, J = np.meshgrid(i, j, indexing="ij")
        x = ox + d * (I + 0.5 * (J % 2))
        y = oy + d * (math.sqrt(3.0) / 2.0) * J
        keep = np.hypot(x, y) <= R
        pts.append(np.column_stack([x[keep], y[keep], np.full(keep.sum(), z)]))
    pos = np.concatenate(pts)
    pos = pos[pos[:, 2] <= height - radius]
    return pos, np.full(len(pos), radius)


def load_random(path=RANDOM_FILE):
    """The paper-size random packing: (pos, radius, meta) as tbbm.scene.packing.load_packing."""
    with (gzip.open(path, "rt") if str(path).endswith(".gz") else open(path)) as f:
        meta = json.loads(f.readline()[2:])
        f.readline()
        data = np.loadtxt(f, delimiter=",", ndmin=2)
    return data[:, :3].copy(), data[:, 3].copy(), meta


def get(name):
    if name == "hcp":
        p, r = hcp_cylinder()
        return p, r, {"kind": "HCP", "radius": HCP_RADIUS, "diameter": DIAMETER, "height": HEIGHT}
    if name == "random":
        p, r, meta = load_random()
        meta = dict(meta, kind="random (paper size)", file=RANDOM_FILE)
        return p, r, meta
    raise ValueError("packing %r: hcp or random" % name)


def bond_pairs(pos, radius, eta=ETA):
    """Pairs i<j (m,2), lexicographic, with |x_j - x_i| <= eta (r_i + r_j) (scipy's cKDTree when
    present, else a NumPy cell grid)."""
    try:
        from scipy.spatial import cKDTree
    except ImportError:
        return _bond_pairs_grid(pos, radius, eta)
    cand = cKDTree(pos).query_pairs(2.0 * eta * float(radius.max()), output_type="ndarray")
    cand = np.sort(cand, axis=1)
    dd = np.linalg.norm(pos[cand[:, 1]] - pos[cand[:, 0]], axis=1)
    out = cand[dd <= eta * (radius[cand[:, 0]] + radius[cand[:, 1]])]
    return out[np.lexsort((out[:, 1], out[:, 0]))]


def _bond_pairs_grid(pos, radius, eta=ETA):
    cell = 2.0 * eta * float(radius.max())
    key = np.floor((pos - pos.min(axis=0)) / cell).astype(np.int64)
    dims = key.max(axis=0) + 1
    lin = (key[:, 0] * dims[1] + key[:, 1]) * dims[2] + key[:, 2]
    order = np.argsort(lin, kind="stable")
    lin_sorted = lin[order]
    out = []
    offsets = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    for (a, b, c) in offsets:
        nk = key + np.array([a, b, c])
        ok = np.all((nk >= 0) & (nk < dims), axis=1)
        nl = (nk[:, 0] * dims[1] + nk[:, 1]) * dims[2] + nk[:, 2]
        lo = np.searchsorted(lin_sorted, nl, side="left")
        hi = np.searchsorted(lin_sorted, nl, side="right")
        for i in np.flatnonzero(ok & (hi > lo)):
            js = order[lo[i]:hi[i]]
            js = js[js > i]
            if len(js):
                dd = np.linalg.norm(pos[js] - pos[i], axis=1)
                js = js[dd <= eta * (radius[js] + radius[i])]
                out.extend((i, j) for j in js)
    pairs = np.array(sorted(out), dtype=np.int64).reshape(-1, 2)
    return pairs


if __name__ == "__main__":
    for name in ("hcp", "random"):
        p, r, meta = get(name)
        print(name, len(p), "spheres", len(bond_pairs(p, r)), "bonds (eta 1.1)")
    p, r = hcp_cylinder(radius=1.1e-3)
    print("hcp radius 1.1 mm:", len(p), "spheres (bonds ~6 per sphere)")
