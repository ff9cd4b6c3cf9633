"""Hertz-Mindlin contacts of the reference engine (docs/bond-algorithm.md section 6)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import tbbm.reference.engine as reference
from tbbm.reference.contacts import ContactState, contact_step, effective_moduli
from tbbm.scene import scene_from_dict

MAT = {"density": 2500.0, "young": 30e9, "poisson": 0.2, "friction": 0.5, "rolling_friction": 0.0,
       "restitution": 1.0}


def test_normal_force_is_hertz():
    """Static overlap, no velocity: F = 4/3 E* sqrt(R*) delta^1.5 to round-off."""
    r = 1e-3
    delta = 1e-6
    pos = np.array([[0.0, 0.0, 0.0], [2 * r - delta, 0.0, 0.0]])
    zero = np.zeros((2, 3))
    f, m, _, _ = contact_step(ContactState(), np.array([[0, 1]]), np.zeros(1), pos, zero, zero,
                              np.array([r, r]), np.array([1e-5, 1e-5]), MAT, 1e-8, False)
    e_star, _ = effective_moduli(30e9, 0.2)
    assert f[1, 0] == pytest.approx(4.0 / 3.0 * e_star * math.sqrt(r / 2) * delta ** 1.5, rel=1e-12)
    assert np.abs(f.sum(axis=0)).max() == 0.0


@pytest.mark.parametrize("e", [1.0, 0.5])
def test_head_on_collision_restitution(e):
    """Two spheres collide head-on: rebound speed / impact speed close to e. EDEM's damping
    coefficient (-2 sqrt(5/6) beta sqrt(S_n m*)) linearises the Hertz spring, and the no-pull
    clamp (Fn >= 0) ends the contact before the damping force would pull: both raise the rebound
    (Thornton et al. 2013 report the same bias). Measured 0.548 for e = 0.5: tested as
    e <= e_eff <= 1.12 e. For e = 1 exact elasticity: speed and energy to 1e-3."""
    v0 = 0.5
    scene = scene_from_dict({
        "simulation": {"duration": 2e-4, "contacts": "on"},
        "particle_material": {**MAT, "restitution": e},
        "particles": [{"pos": [0.0, 0.0, 0.0], "radius": 1e-3, "velocity": [v0, 0.0, 0.0]},
                      {"pos": [2.01e-3, 0.0, 0.0], "radius": 1e-3, "velocity": [-v0, 0.0, 0.0]}],
        "output": {"every": 1000},
    })
    summary = reference.run(scene)
    v_after = summary["particles"][1]["velocity"][0] - summary["particles"][0]["velocity"][0]
    assert e * (1 - 1e-3) <= v_after / (2 * v0) <= 1.12 * e
    if e == 1.0:
        m = scene.mass[0]
        assert summary["energy"]["kinetic"] == pytest.approx(2 * 0.5 * m * v0 ** 2, rel=1e-3)


def test_pairs_of_one_material_in_a_two_material_table_are_the_one_material_law_bit_for_bit():
    """Particles all of material 0 of a two-material table: the per-pair arrays give the scalar law's bits
    (sliding, damping and rolling friction included); a pair of materials 0 and 1 gives Hertz with the mixed
    E* to 1e-12."""
    from tbbm.reference.contacts import pair_material_table

    rng = np.random.default_rng(7)
    n = 40
    pos = rng.uniform(0, 6e-3, (n, 3))
    radius = rng.uniform(0.8e-3, 1.2e-3, n)
    vel, angvel = rng.normal(0, 0.1, (n, 3)), rng.normal(0, 50, (n, 3))
    mass = rng.uniform(1e-6, 2e-6, n)
    mat = {**MAT, "rolling_friction": 0.05, "restitution": 0.6}
    other = {**MAT, "young": 5e9, "poisson": 0.4, "friction": 0.1}
    table = pair_material_table([mat, other])
    from tbbm.reference.contacts import candidate_pairs

    pairs = candidate_pairs(pos, radius)
    assert len(pairs) > 10
    s1, s2 = ContactState(), ContactState()
    for _ in range(3):
        a = contact_step(s1, pairs, np.zeros(len(pairs)), pos, vel, angvel, radius, mass, mat, 1e-6, True)
        b = contact_step(s2, pairs, np.zeros(len(pairs)), pos, vel, angvel, radius, mass, mat, 1e-6, True, table,
                         np.zeros(n, dtype=np.int64))
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) and s1.energy == s2.energy
        assert np.array_equal(s1.shear, s2.shear)
        pos = pos + vel * 1e-6
    r, delta = 1e-3, 1e-6
    two = np.array([[0.0, 0.0, 0.0], [2 * r - delta, 0.0, 0.0]])
    zero = np.zeros((2, 3))
    f, _, _, _ = contact_step(ContactState(), np.array([[0, 1]]), np.zeros(1), two, zero, zero, np.array([r, r]),
                              np.array([1e-5, 1e-5]), mat, 1e-8, False, table, np.array([0, 1]))
    e_star = 1.0 / ((1 - 0.2 ** 2) / 30e9 + (1 - 0.4 ** 2) / 5e9)
    assert f[1, 0] == pytest.approx(4.0 / 3.0 * e_star * math.sqrt(r / 2) * delta ** 1.5, rel=1e-12)
