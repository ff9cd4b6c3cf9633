"""The C++ core (core/, through its stdin driver) against the independent NumPy reference.

Given a bond between two particles and the same sequence of positions and velocities,
when both implementations advance it step by step,
then every end force, moment, local total and energy agrees to 1e-9 of the largest force.

Why 1e-9: both follow docs/bond-algorithm.md operation for operation up to the order of
floating-point sums (dense 12x12 product in NumPy, sparse in C++), so they may differ by a few
ulps per step; over 400 steps accumulated totals stay ~1e-13 relative. 1e-9 leaves room for
libm differences (sin, cos, sqrt of the frame update) without hiding a wrong sign or factor,
which would show at 1e-3 or worse.
"""
from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tbbm.reference.bond import apply_releases, bond_energy_modes, bond_step, create_bonds
from tbbm.cases.verify import bond_directions

DRIVER = Path(__file__).resolve().parents[1] / "core" / "build" / "bond_driver"
pytestmark = pytest.mark.skipif(not DRIVER.exists(), reason="core not built (make -C core)")

PARAMS = {"young": 30e9, "poisson": 0.2, "shear_form_factor": 10.0 / 9.0, "radius": 0.0, "radius_multiplier": 0.8,
          "contact_radius_multiplier": 1.1, "tensile_strength": math.inf, "compressive_strength": math.inf,
          "shear_strength": math.inf, "strength_cov": [0.0, 0.0, 0.0], "frame_rule": "carried"}


def _fmt(x) -> str:
    return "inf" if x == math.inf else repr(float(x))


def trajectory(axis, steps=400, dt=1e-4, seed=0, spin_axis=(0.3, -0.5, 0.8)):
    """A bond that stretches, shears, twists and bends while it turns by ~1 rad: positions,
    velocities and angular velocities (leap-frog values) of both particles at each step."""
    rng = np.random.default_rng(seed)
    length = 2e-3
    xa = np.array([0.1, -0.2, 0.05])
    xb = xa + length * np.asarray(axis)
    spin = np.asarray(spin_axis) / np.linalg.norm(spin_axis) * (1.0 / (steps * dt))  # rad/s, ~1 rad total
    wobble = rng.normal(size=(4, 3))
    states = []
    for k in range(steps):
        t = k * dt
        centre = 0.5 * (xa + xb)
        va = np.cross(spin, xa - centre) + 1e-3 * wobble[0] * math.sin(40 * t)
        vb = np.cross(spin, xb - centre) + 1e-3 * wobble[1] * math.cos(30 * t)
        wa = spin + 0.5 * wobble[2] * math.sin(25 * t)
        wb = spin + 0.5 * wobble[3] * math.cos(35 * t)
        states.append((xa.copy(), xb.copy(), va, vb, wa, wb))
        xa, xb = xa + va * dt, xb + vb * dt
    return length, states, dt


def run_driver(lines: list[str]) -> list[list[float]]:
    proc = subprocess.run([str(DRIVER)], input="\n".join(lines) + "\n", capture_output=True, text=True, check=True)
    return [[float(v) for v in line.split()[1:]] for line in proc.stdout.splitlines()]


def compare(axis, params, ids=(0, 1), seed_strength=7, steps=400, releases=()):
    """releases: (end "a"/"b", local axis 2/3) of the hinges of the bond (the reference condenses its 12x12
    about that axis of its frame at creation, the core its closed form)."""
    length, states, dt = trajectory(axis, steps=steps)
    radius = np.array([0.9e-3, 1.1e-3])
    pos0 = np.array([states[0][0], states[0][1]])
    bonds = create_bonds(np.array([[0, 1]]), pos0, radius, params, seed_strength)
    apply_releases(bonds, [(0, end, bonds.frame[0][local - 1]) for end, local in releases])
    cov_c, cov_t, cov_s = params["strength_cov"]
    p = params
    lines = [" ".join(["params", _fmt(p["young"]), _fmt(p["poisson"]), _fmt(p["shear_form_factor"]),
                       _fmt(p["radius"]), _fmt(p["radius_multiplier"]), _fmt(p["contact_radius_multiplier"]),
                       _fmt(p["tensile_strength"]), _fmt(p["compressive_strength"]), _fmt(p["shear_strength"]),
                       _fmt(cov_c), _fmt(cov_t), _fmt(cov_s), str(seed_strength), p["frame_rule"],
                       p.get("strength_limit", "truncate")]),  # the default of both
             " ".join(["bond", str(ids[0]), str(ids[1])] + [_fmt(v) for v in (*pos0[0], *pos0[1])]
                      + [_fmt(radius[0]), _fmt(radius[1])])]
    lines += [f"release {end} {local}" for end, local in releases]
    for xa, xb, va, vb, wa, wb in states:
        lines.append(" ".join(["step", _fmt(dt)] + [_fmt(v) for vec in (xa, xb, va, vb, wa, wb) for v in vec]))
    out = run_driver(lines)
    bond_line, results = out[0], out[1:]
    ref_rows, failures = [], []
    for xa, xb, va, vb, wa, wb in states:
        pos, vel, w = np.array([xa, xb]), np.array([va, vb]), np.array([wa, wb])
        f, m, _, _, _ = bond_step(bonds, pos, vel, w, dt, 0.0)
        energy = bond_energy_modes(bonds.force_local, bonds.terms).sum() if bonds.intact[0] else 0.0
        ref_rows.append(np.concatenate([f[0], m[0], f[1], m[1], [energy], bonds.force_local[0]]))
        failures.append(int(bonds.failure[0]))
    return bonds, bond_line, np.array(results), np.array(ref_rows), failures


@pytest.mark.parametrize("axis", list(bond_directions()), ids=lambda a: np.array2string(a, precision=2))
def test_core_matches_reference_along_every_direction(axis):
    bonds, bond_line, cpp, ref, _ = compare(axis, PARAMS)
    assert bond_line[0] == pytest.approx(bonds.length0[0], rel=1e-14)
    np.testing.assert_allclose(bond_line[1:7], bonds.terms[0], rtol=1e-13)
    scale = np.abs(ref[:, :12]).max()
    forces = np.concatenate([cpp[:, :12], cpp[:, 14:]], axis=1)
    expected = np.concatenate([ref[:, :12], ref[:, 13:]], axis=1)
    assert np.abs(forces - expected).max() <= 1e-9 * scale
    assert np.abs(cpp[:, 12] - ref[:, 12]).max() <= 1e-9 * ref[:, 12].max()


@pytest.mark.parametrize("releases", [[("a", 2)], [("a", 3)], [("b", 2)], [("b", 3)], [("a", 2), ("b", 3)]],
                         ids=lambda r: "+".join(f"{e}{k}" for e, k in r))
def test_core_matches_reference_with_released_end_moments(releases):
    """A hinged bond (tbbm.reference.bond.release_end_moments, the 12x12 condensed numerically, against the
    core's closed form of docs/bond-algorithm.md "Released end moments") along the same turning, bending and
    twisting path: the same loads and totals to 1e-9 of the largest (the module's bound), and the released
    moments stay exactly zero in the core (their row of the condensed matrix is empty)."""
    bonds, _, cpp, ref, _ = compare([0.6, 0.0, 0.8], PARAMS, releases=releases)
    scale = np.abs(ref[:, :12]).max()
    forces = np.concatenate([cpp[:, :12], cpp[:, 14:]], axis=1)
    expected = np.concatenate([ref[:, :12], ref[:, 13:]], axis=1)
    assert np.abs(forces - expected).max() <= 1e-9 * scale
    assert np.abs(cpp[:, 12] - ref[:, 12]).max() <= 1e-9 * ref[:, 12].max()
    for end, local in releases:
        assert np.all(cpp[:, 14 + (3 if end == "a" else 9) + local - 1] == 0.0)


def test_truncated_strengths_agree():
    """eq 34 read as a truncated normal: over 60 seeds (about 13 redraw a clipped first draw at
    cov 0.8), both implementations draw the same strengths to round-off, and none is 0 or 2 S_mean."""
    params = {**PARAMS, "tensile_strength": 2e6, "compressive_strength": 10e6, "shear_strength": 2e6,
              "strength_cov": [0.0, 0.8, 0.8], "strength_limit": "truncate"}
    clip = {**params, "strength_limit": "clip"}
    differ = 0
    for seed in range(1, 61):
        bonds, bond_line, _, _, _ = compare([0.0, 0.0, 1.0], params, seed_strength=seed, steps=2)
        np.testing.assert_allclose(bond_line[7:10], bonds.strength[0], rtol=1e-14)
        assert 0 < bonds.strength[0][0] < 4e6 and bonds.strength[0][2] == bonds.strength[0][0]
        clipped = compare([0.0, 0.0, 1.0], clip, seed_strength=seed, steps=2)[0].strength[0]
        differ += not np.array_equal(clipped, bonds.strength[0])
    assert differ >= 3  # some first draws were out of range (expected 21 % of 60 = 13)


def test_core_matches_reference_with_the_paper_frame_rule():
    bonds, _, cpp, ref, _ = compare([0.6, 0.0, 0.8], {**PARAMS, "frame_rule": "paper"})
    scale = np.abs(ref[:, :12]).max()
    assert np.abs(cpp[:, :12] - ref[:, :12]).max() <= 1e-9 * scale


def test_core_gives_the_same_loads_when_ids_come_in_reverse_order():
    """Swapping the ids swaps which particle is canonical end a (the frame's e1 reverses), but the
    loads on the two physical particles must not change beyond round-off (1e-9 of the largest)."""
    _, _, cpp, ref, _ = compare([0.0, 1.0, 0.0], PARAMS, ids=(0, 1))
    cpp_rev = compare([0.0, 1.0, 0.0], PARAMS, ids=(1, 0))[2]
    scale = np.abs(cpp[:, :12]).max()
    assert np.abs(cpp_rev[:, :12] - cpp[:, :12]).max() <= 1e-9 * scale
    assert np.abs(cpp_rev[:, 12] - cpp[:, 12]).max() <= 1e-9 * cpp[:, 12].max()


def test_strengths_and_failure_step_agree():
    """Finite, scattered strengths: the same strengths drawn from (seed, ids) and the bond fails in
    the same step and mode in both implementations."""
    params = {**PARAMS, "tensile_strength": 2e6, "compressive_strength": 10e6, "shear_strength": 2e6,
              "strength_cov": [0.0, 0.8, 0.8]}
    for seed in range(1, 12):
        bonds, bond_line, cpp, ref, failures = compare([0.0, 0.0, 1.0], params, seed_strength=seed, steps=200)
        np.testing.assert_allclose(bond_line[7:10], bonds.strength[0], rtol=1e-14)
        assert list(cpp[:, 13].astype(int)) == failures
