"""Hertz-Mindlin contacts of the reference engine (docs/bond-algorithm.md section 6)."""
from __future__ import annotations

import math
import subprocess
from pathlib import Path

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


# ------------------------------------------------------------------ rolling resistance and carried springs

DRIVER = Path(__file__).resolve().parents[1] / "core" / "build" / "bond_driver"
ROLLING = {**MAT, "density": 2600.0, "rolling_friction": 0.5, "restitution": 0.5}


def _rotate(v, axis, angle):
    """v turned about the unit axis by angle (Rodrigues)."""
    return (v * math.cos(angle) + np.cross(axis, v) * math.sin(angle)
            + axis * np.dot(axis, v) * (1.0 - math.cos(angle)))


def _pair_trajectory(steps, dt, seed):
    """Two touching spheres of unequal radii that approach, slide, roll, twist and turn: (x, v, w) of both per
    step, with the overlap kept in (0.2, 1.8) um."""
    rng = np.random.default_rng(seed)
    radius = np.array([1.0e-3, 1.3e-3])
    n0 = np.array([0.3, -0.8, 0.5]) / np.linalg.norm([0.3, -0.8, 0.5])
    spin_axis = np.array([0.1, 0.4, -0.9]) / np.linalg.norm([0.1, 0.4, -0.9])
    wobble = rng.normal(size=(6, 3))
    states = []
    for k in range(steps):
        t = k * dt
        n = _rotate(n0, spin_axis, 300.0 * t)
        delta = 1e-6 * (1.0 + 0.8 * math.sin(2e4 * t))
        xa = np.array([0.01, 0.02, -0.01])
        xb = xa + n * (radius.sum() - delta)
        env = 0.2 + 30.0 * math.sin(math.pi * k / steps) ** 4  # slow relative motion, fast in mid-run, slow
        va = 1e-3 * env * wobble[0] * math.sin(1e5 * t)
        vb = np.cross(300.0 * spin_axis, xb - xa) + 1e-3 * env * wobble[1] * math.cos(8e4 * t)
        wa = 300.0 * spin_axis + env * (20.0 * wobble[2] * math.sin(1e5 * t) + 5.0 * wobble[4])
        wb = 300.0 * spin_axis + env * (20.0 * wobble[3] * math.cos(1.5e5 * t) - 5.0 * wobble[5])
        states.append((xa, xb, va, vb, wa, wb))
    return radius, states


@pytest.mark.skipif(not DRIVER.exists(), reason="core not built (make -C core)")
@pytest.mark.parametrize("ids,mu_r,restitution", [((0, 1), 0.5, 0.5), ((7, 3), 0.5, 0.5), ((0, 1), 0.05, 1.0)])
def test_core_matches_reference_on_a_single_contact_with_rolling(ids, mu_r, restitution):
    """One contact stepped 600 times through the core (its stdin driver) and the reference on the same states:
    forces, torques, the carried shear displacement and rolling moment agree to 1e-9 of their largest value.
    Why 1e-9: both follow section 6 operation for operation up to the order of a few sums and the cos/sin of
    the turn about n, a few ulps per step; the carried vectors accumulate them over 600 steps to ~1e-13. A
    wrong sign, factor or radius would show at 1e-2 or worse. Ids in either order: the core's canonical pair."""
    dt = 1e-7
    radius, states = _pair_trajectory(600, dt, 3)
    mat = {**ROLLING, "rolling_friction": mu_r, "restitution": restitution}
    mass = 2600.0 * 4.0 / 3.0 * math.pi * radius ** 3
    lines = [f"contact_params {mat['density']!r} {mat['young']!r} {mat['poisson']!r} {mat['friction']!r} "
             f"{mu_r!r} {restitution!r}"]
    for xa, xb, va, vb, wa, wb in states:
        vals = [dt, *ids, *xa, *xb, *va, *vb, *wa, *wb, *radius, *mass]
        lines.append("contact_step " + " ".join(repr(float(v)) if not isinstance(v, int) else str(v) for v in vals))
    out = subprocess.run([str(DRIVER)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    core = np.array([[float(v) for v in line.split()[1:]] for line in out.stdout.splitlines()])
    # the reference numbers particles by id: the smaller id is its particle 0
    order = [0, 1] if ids[0] < ids[1] else [1, 0]
    state = ContactState()
    rolled = slid = 0
    ref = []
    for xa, xb, va, vb, wa, wb in states:
        pos, vel, angvel = (np.array([p, q])[order] for p, q in ((xa, xb), (va, vb), (wa, wb)))
        f, m, _, _ = contact_step(state, np.array([[0, 1]]), np.zeros(1), pos, vel, angvel, radius[order],
                                  mass[order], mat, dt, True)
        f, m = f[order], m[order]  # back to the driver's element order
        ref.append(np.concatenate([f[0], m[0], f[1], m[1], state.shear[0], [0.0], state.rolling[0]]))
        nrm = (pos[1] - pos[0]) / np.linalg.norm(pos[1] - pos[0])
        f_n = float(f[order][1] @ nrm)  # on the larger id, in the reference's numbering
        f_t = np.linalg.norm(f[order][1] - f_n * nrm)
        rolled += bool(np.linalg.norm(state.rolling[0]) >= mu_r * radius.prod() / radius.sum() * f_n * (1 - 1e-12))
        slid += bool(f_t >= mat["friction"] * f_n * (1 - 1e-12))
    ref = np.array(ref)
    assert core.shape == ref.shape
    for cols in (slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12), slice(12, 15), slice(16, 19)):
        scale = np.abs(ref[:, cols]).max()
        assert scale > 0
        assert np.abs(core[:, cols] - ref[:, cols]).max() <= 1e-9 * scale
    assert 0 < slid < len(states)  # sliding and sticking both occur
    if mu_r == 0.5:  # at the rolling cap and below it; mu_r = 0.05 (a 10 times larger elastic angle) stays below
        assert 0 < rolled < len(states)


@pytest.mark.parametrize("axis", ["normal", "tangent", "general"])
def test_reference_rigidly_turning_pair_has_no_rolling_moment_and_carries_its_springs(axis):
    """A touching pair turning rigidly at W (positions on the circle, velocities W x (x - c), both spins W),
    with a stored spring and rolling moment: no rolling increment (w_i - w_j = 0 exactly), the lengths hold to
    1e-12 (u is the round-off of terms ~|W| r), and the vectors follow the pair: exactly (1e-12, the round-off
    of 2000 exact turns) about n, else to the second-order error of the projection, steps (W dt)^2 ~ 3e-6."""
    r, delta, dt, steps = 1e-3, 1e-6, 1e-7, 2000
    n0 = np.array([0.2, 1.0, -0.4]) / np.linalg.norm([0.2, 1.0, -0.4])
    t0 = np.cross(n0, [0.0, 0.0, 1.0])
    t0 /= np.linalg.norm(t0)
    W = {"normal": 400.0 * n0, "tangent": 400.0 * t0, "general": np.array([150.0, -300.0, 200.0])}[axis]
    w = np.linalg.norm(W)
    k = W / w
    centre = np.array([0.01, -0.02, 0.03])
    mass = np.full(2, 2600.0 * 4.0 / 3.0 * math.pi * r ** 3)
    s0, m0 = 1e-9 * t0, 1e-7 * np.cross(n0, t0)
    state = ContactState(keys=np.array([1]), shear=s0[None, :].copy(), rolling=m0[None, :].copy())
    for step in range(1, steps + 1):
        half = _rotate(n0, k, w * step * dt) * (r - delta / 2)
        pos = np.array([centre - half, centre + half])
        vel = np.cross(W, pos - centre)
        contact_step(state, np.array([[0, 1]]), np.zeros(1), pos, vel, np.array([W, W]), np.full(2, r), mass,
                     ROLLING, dt, True)
    s, m = state.shear[0], state.rolling[0]
    tol = 1e-12 if axis == "normal" else 1e-5
    slip = steps * dt * 4e-16 * w * r  # the spring's u dt, u the round-off of terms ~|W| r (a few ulps)
    assert np.linalg.norm(s) == pytest.approx(np.linalg.norm(s0), rel=1e-12, abs=slip)
    assert np.linalg.norm(m) == pytest.approx(np.linalg.norm(m0), rel=1e-12)
    assert np.linalg.norm(s - _rotate(s0, k, w * steps * dt)) < tol * np.linalg.norm(s0) + slip
    assert np.linalg.norm(m - _rotate(m0, k, w * steps * dt)) < tol * np.linalg.norm(m0)


def test_reference_opposite_spins_come_to_rest_without_chatter():
    """Equal spheres, centres held, opposite spins about a tangent (pure relative rolling, no slip), both free
    to turn: the rolling moment stays within mu_r R* F_n (1e-12, a rounding of the scaling), the relative
    rolling changes sign only a rocking half-period (~60 steps at this dt) or more apart, never from one step to
    the next as EDEM's constant torque did, and it decays below 1e-6 of its start (zeta w t ~ 10 by the end)."""
    r, delta, dt = 1e-3, 1e-6, 2.5e-7
    n0 = np.array([0.2, 1.0, -0.4]) / np.linalg.norm([0.2, 1.0, -0.4])
    t0 = np.cross(n0, [0.0, 0.0, 1.0])
    t0 /= np.linalg.norm(t0)
    pos = np.array([-n0, n0]) * (r - delta / 2)
    mass = np.full(2, 2600.0 * 4.0 / 3.0 * math.pi * r ** 3)
    inertia = 0.4 * mass[0] * r * r
    angvel = np.array([1000.0 * t0, -1000.0 * t0])
    state = ContactState()
    previous, last_flip, closest, flips, worst = 2000.0, -10 ** 6, 10 ** 6, 0, 0.0
    for step in range(12000):
        f, m, _, _ = contact_step(state, np.array([[0, 1]]), np.zeros(1), pos, np.zeros((2, 3)), angvel,
                                  np.full(2, r), mass, ROLLING, dt, True)
        f_n = float(f[1] @ n0)
        worst = max(worst, np.linalg.norm(m[0]) / (ROLLING["rolling_friction"] * r / 2 * f_n))
        angvel = angvel + m * dt / inertia
        w_r = float((angvel[0] - angvel[1]) @ t0)
        if w_r * previous < 0 and abs(previous) > 1e-9 * 2000.0:
            closest, last_flip, flips = min(closest, step - last_flip), step, flips + 1
        previous = w_r
    assert worst <= 1.0 + 1e-12
    assert flips >= 1 and closest > 20
    assert np.linalg.norm(angvel[0] - angvel[1]) < 1e-6 * 2000.0
