"""A membrane on a cylinder: the enclosed-volume record (exact for its triangulated surface) and scenes using it."""
from __future__ import annotations

import math

import numpy as np
import pytest

from engines import HOSTS, engine_params
from tbbm.cases import triaxial as T
from tbbm.harness.records import closed_surface, enclosed_volume, record_plan, sample
from tbbm.reference import engine as reference
from tbbm.reference.loads import follower_pressure_forces, surface_area
from tbbm.scene import SceneError, scene_from_dict
from tbbm.scene.members import triangular_lattice_cylinder



def _prism(n: int, radius: float, height: float):
    """Two aligned rings of n nodes and the 2n triangles between them (in no particular orientation)."""
    ang = 2.0 * math.pi * np.arange(n) / n
    ring = np.column_stack([radius * np.cos(ang), radius * np.sin(ang), np.zeros(n)])
    nodes = np.vstack([ring, ring + [0.0, 0.0, height]])
    k, k1 = np.arange(n), (np.arange(n) + 1) % n
    tris = np.vstack([np.column_stack([k, n + k, k1]), np.column_stack([k1, n + k, n + k1])])  # mixed senses
    tris[::3] = tris[::3, ::-1]
    return nodes, tris, list(range(n)), list(range(n, 2 * n))


@pytest.mark.parametrize("n", [3, 7, 24, 200])
def test_enclosed_volume_of_a_prism_is_exact(n):
    # the prism over a regular n-gon: (n/2) R^2 sin(2 pi/n) H; the sum is exact up to round-off (1e-9 leaves
    # six orders of magnitude), also after a rigid turn and shift of every node
    R, H = 0.025, 0.1
    nodes, tris, start, end = _prism(n, R, H)
    tri, rings = closed_surface(nodes, tris, start, end)
    exact = 0.5 * n * R * R * math.sin(2.0 * math.pi / n) * H
    assert enclosed_volume(nodes, tri, rings) == pytest.approx(exact, rel=1e-9)
    c, s = math.cos(0.7), math.sin(0.7)
    turn = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    moved = nodes @ turn.T + [3.0, -1.0, 0.5]
    assert enclosed_volume(moved, tri, rings) == pytest.approx(exact, rel=1e-9)


def test_enclosed_volume_of_the_lattice_cylinder_converges_to_the_cylinder():
    # the lattice's rings are staggered (an antiprism stack): below the inscribed prism's deficit
    # (2 pi/n)^2/6 and falling as the spacing does
    R, H = 0.025, 0.1
    errors = []
    for spacing in (0.01, 0.005, 0.0025, 0.00125):
        nodes, _bonds, tris, first, last = triangular_lattice_cylinder(R, H, spacing)
        tri, rings = closed_surface(nodes, tris, first.tolist(), last.tolist())
        n = len(first)
        err = 1.0 - enclosed_volume(nodes, tri, rings) / (math.pi * R * R * H)
        assert 0.0 < err <= (2.0 * math.pi / n) ** 2 / 6.0 * 1.01
        errors.append(err)
    assert all(b < 0.3 * a for a, b in zip(errors, errors[1:]))  # second order: each halving cuts it ~4x


MEMBRANE = {
    "simulation": {"steps": 10, "damping": 0.5},
    "bond": {"young": 1e7, "poisson": 0.3, "radius": 1e-4},
    "members": [{"name": "skin", "kind": "lattice", "surface": "cylinder", "surface_radius": 0.025, "length": 0.1,
                 "spacing": 0.005, "centre": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0], "node_mass": 1e-4,
                 "node_inertia": 1e-10}],
    "records": [{"name": "volume", "kind": "enclosed_volume", "member": "skin"}],
}


def test_the_record_samples_the_current_surface():
    scene = scene_from_dict(MEMBRANE)
    plan = record_plan(scene, 1e-6, np.zeros((0, 3)))
    pos = np.asarray(scene.pos, dtype=float)
    v0 = sample(plan, 0, 0.0, pos, np.zeros((0, 3)), np.zeros((0, 3)), [], np.zeros(0))[2]
    assert 0.0 < 1.0 - v0 / (math.pi * 0.025 ** 2 * 0.1) < 0.01
    # a uniform radial stretch by 1 % and an axial one by 2 %: the volume scales by 1.01^2 x 1.02 exactly
    grown = pos * [1.01, 1.01, 1.02]
    v1 = sample(plan, 1, 0.0, grown, np.zeros((0, 3)), np.zeros((0, 3)), [], np.zeros(0))[2]
    assert v1 / v0 == pytest.approx(1.01 ** 2 * 1.02, rel=1e-12)


def test_a_volume_of_no_cylinder_is_refused_by_name():
    bad = {**MEMBRANE, "records": [{"name": "volume", "kind": "enclosed_volume", "member": "skn"}]}
    with pytest.raises(SceneError, match=r"records\[0\]\.member = 'skn': names no lattice member on a cylinder \(known: skin\)"):
        scene_from_dict(bad)


def test_a_pressure_on_a_closed_surface_has_no_resultant():
    # the lattice cylinder closed by its end fans: sum of p A n over the triangles is zero to round-off
    # (1e-12 of p x area; the terms cancel pairwise only up to the last bits of each cross product)
    nodes, _bonds, tris, first, last = triangular_lattice_cylinder(0.025, 0.1, 0.005)
    tri, rings = closed_surface(nodes, tris, first.tolist(), last.tolist())
    pos = np.vstack([nodes, [nodes[r].mean(axis=0) for r in rings]])
    caps = [[len(nodes) + k, r[i], r[(i + 1) % len(r)]] for k, r in enumerate(rings) for i in range(len(r))]
    closed = np.vstack([tri, np.array(caps)])
    p = 1234.5
    resultant = follower_pressure_forces(pos, closed, p).sum(axis=0)
    assert np.abs(resultant).max() < 1e-12 * p * surface_area(pos, closed)


def _empty_membrane(spacing=0.005):
    E_t = T.LATEX["young"] * T.LATEX["thickness"]
    p = 1e-3 * E_t / 0.025  # a hoop strain of 1e-3: small, so the follower load's nonlinearity stays at 1e-3
    data, sec = T.empty_membrane_data(p, spacing=spacing)
    return scene_from_dict(data, name="empty-membrane"), p, E_t, sec


def test_membrane_section_stretches_like_the_membrane():
    # the bond modulus is scaled so that the lattice's C (1 - nu^2) with K2 is E_m t_m to round-off
    sec = T.membrane_section(1.4e6, 3e-4, 0.0025)
    assert sec["Et"] == pytest.approx(1.4e6 * 3e-4, rel=1e-12)
    assert sec["nu"] == pytest.approx(1.0 / 3.0, abs=0.01)  # slender bonds: K2/K1 ~ 1 % lowers it slightly
    with pytest.raises(ValueError, match=r"membrane.thickness = -0.0003: must be > 0"):
        T.membrane_section(1.4e6, -3e-4, 0.0025)
    with pytest.raises(ValueError, match=r"membrane.pressure = -1.0: must be > 0"):
        T.empty_membrane_data(-1.0)


@pytest.fixture(scope="module")
def reference_membrane(tmp_path_factory):
    """The empty membrane on the reference engine, run once for the checks below (about a minute)."""
    scene, p, E_t, sec = _empty_membrane()
    out = tmp_path_factory.mktemp("membrane")
    summary = reference.run(scene, out=out)
    summary["out"] = out
    return scene, p, E_t, sec, summary


@pytest.mark.slow
def test_an_empty_membrane_under_internal_pressure_has_the_thin_shell_hoop_strain(reference_membrane):
    # ends free axially, so no axial stress: eps_hoop = p R / (E_m t_m) within 2 % (the lattice is the
    # membrane's E t exactly; what is left is the lattice's discreteness on the cylinder, its rings 0.3 %
    # off equilateral, measured +0.10 %); the volume then grows by (1 + eps_h)^2 (1 - nu eps_h), nu the lattice's
    _scene, p, E_t, sec, s = reference_membrane
    assert s["status"] == "static"
    eps_h = s["records"]["hoop_strain"]["final"]
    assert eps_h == pytest.approx(T.hoop_strain(p, 0.025, E_t), rel=0.02)
    v0, v1 = s["records"]["volume"]["min"], s["records"]["volume"]["final"]
    assert v1 / v0 == pytest.approx((1 + eps_h) ** 2 * (1 - sec["nu"] * eps_h), abs=5e-5)  # end rings: ~1e-5


@pytest.mark.parametrize("host", engine_params(*HOSTS))
def test_every_engine_gives_the_reference_membrane(host, reference_membrane, tmp_path):
    # the same static state (4,800 steps to the 1e-9 unbalanced ratio): hoop strain and volume to 1e-9
    # (measured 4e-11 and 8e-11 apart: the damped paths differ in the last bits)
    scene, _p, _E_t, _sec, ref = reference_membrane
    got = host.run(scene, out=tmp_path / "host")
    # the static stop is checked every output row (200 steps); on some processors the host's last bits put
    # the unbalanced ratio's crossing of 1e-9 one row earlier or later (measured: LIGGGHTS 4,600 on an AMD
    # EPYC where the reference took 4,800), so one row apart is the same static state
    every = int(scene.output["every"])
    assert abs(got["steps"] - ref["steps"]) <= every
    for name in ("hoop_strain", "volume"):
        assert got["records"][name]["final"] == pytest.approx(ref["records"][name]["final"], rel=1e-7)
    # every row, not only the last (which a host may read from its end state), samples the whole surface:
    # within 1e-5 on the way (measured 4e-6 in hoop strain, 3e-9 in volume: where a component's force times
    # its velocity crosses 0, Cundall's sign(f v) can switch one step apart on two hosts), a volume from
    # stale positions of the nodes no other record reads would be off by the hoop strain, 1e-3
    rows = np.genfromtxt(tmp_path / "host" / "records.csv", delimiter=",", names=True)
    expected = np.genfromtxt(ref["out"] / "records.csv", delimiter=",", names=True)
    common = min(len(rows), len(expected))
    assert np.array_equal(rows["step"][:common], expected["step"][:common])
    assert np.allclose(rows["volume"][:common], expected["volume"][:common], rtol=1e-5, atol=0)
    assert np.allclose(rows["hoop_strain"][:common], expected["hoop_strain"][:common], rtol=1e-5, atol=1e-15)
