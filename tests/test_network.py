"""The bond network's linear modulus (tbbm.analysis.network) on a lattice with a closed form."""
from __future__ import annotations

import math

import numpy as np
import pytest

from tbbm.analysis.network import network_modulus

BOND = {"young": 40e9, "poisson": 0.2, "shear_form_factor": 10.0 / 9.0, "radius": 0.0, "radius_multiplier": 1.0,
        "tensile_strength": math.inf, "compressive_strength": math.inf, "shear_strength": math.inf,
        "strength_cov": [0.0, 0.0, 0.0], "frame_rule": "carried"}


def test_simple_cubic_lattice_has_modulus_pi_over_4_of_the_bond():
    """Spheres of radius r on a cubic lattice of spacing 2r, bonded to their 6 neighbours with bond
    radius r: along an axis each column of bonds carries E_b pi r^2 per cell area (2r)^2, and the
    lateral bonds see no strain (no Poisson coupling in this lattice), so E = pi/4 E_b exactly:
    tested to 1e-9 (round-off of the sparse solve)."""
    r, n = 1e-3, 6
    grid = np.array([(i, j, k) for i in range(n) for j in range(n) for k in range(n)], dtype=float) * 2 * r
    radius = np.full(len(grid), r)
    index = {tuple(p): m for m, p in enumerate(np.round(grid / (2 * r)).astype(int).tolist())}
    pairs = [[m, index[(i + di, j + dj, k + dk)]] for (i, j, k), m in index.items()
             for di, dj, dk in ((1, 0, 0), (0, 1, 0), (0, 0, 1)) if (i + di, j + dj, k + dk) in index]
    result = network_modulus(grid, radius, np.array(pairs), BOND, area=(2 * r * n) ** 2, grip=0.5 * r)
    assert result["modulus"] == pytest.approx(math.pi / 4 * BOND["young"], rel=1e-9)
