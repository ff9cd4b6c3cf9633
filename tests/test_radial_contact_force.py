"""The radial_contact_force record (the particle contacts' outward push on a node set, the grains'
radial stress on a triaxial membrane) against Hertz's law on every engine, and its scene errors.

The scene: a fixed sphere with a ring of six fixed spheres around it in a plane normal to z, each
overlapping it by its own delta_k (opposite ones equal, so the ring's centroid is the centre). No
particle moves, so every step's contact force is Hertz's F_k = 4/3 E* sqrt(R*) delta_k^1.5 along the
line of centres, which is the ring's outward radial direction: the record is sum F_k. A ring of
spheres also touching a second fixed sphere on the axis above the centre adds axial components only.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import tbbm.reference.engine as reference
from engines import engine_params
from tbbm.cases.structures import scene_text
from tbbm.reference.contacts import effective_moduli
from tbbm.scene import load_scene, scene_from_dict
from tbbm.scene.schema import SceneError

R = 1e-3
CENTRE = np.array([0.3, -0.2, 0.1])
MAT = {"density": 2650.0, "young": 1e9, "poisson": 0.25, "friction": 0.5, "rolling_friction": 0.0,
       "restitution": 0.5}

ENGINES = engine_params()


def ring_data(contacts: str = "on", axis: str = "z", start_angle: float = 0.0) -> dict:
    """A fixed sphere at CENTRE, a clamped ring member of six nodes around it (node radii
    rho_0 (1 + a cos 2 theta): opposite nodes overlap it equally, so the ring's centroid is CENTRE), and a
    fixed sphere on the axis above the centre one."""
    top = CENTRE + np.array([0.0, 0.0, 2 * R - 1e-6])
    return {
        "simulation": {"steps": 5, "contacts": contacts},
        "particle_material": MAT,
        "bond": {"young": 1e9, "poisson": 0.25, "radius": 0.3 * R},
        "particles": [{"pos": list(map(float, p)), "radius": R, "fixed": "xyzXYZ"} for p in (CENTRE, top)],
        "members": [{"name": "ring", "kind": "ring", "centre": list(map(float, CENTRE)), "arc_radius": 2 * R - 1.2e-6,
                     "bonds": 6, "particle_radius": R, "imperfection": [1e-4, 2], "start_angle": start_angle}],
        "supports": [{"node_set": "ring.all", "type": "clamped"}],
        "node_sets": [{"name": "axis_pair", "indices": [0, 1]}],
        "records": [{"name": "ring_push", "kind": "radial_contact_force", "node_set": "ring.all", "axis": axis},
                    {"name": "axis_push", "kind": "radial_contact_force", "node_set": "axis_pair", "axis": axis}],
        "output": {"every": 1, "record_every": 1},
    }


def hertz_ring_push(scene, axis: int = 2) -> float:
    """N: sum over the ring's nodes of Hertz's force on each, 4/3 E* sqrt(R*) delta^1.5 along the line of
    centres, times that line's share of the node's radial direction about `axis` (1 for z)."""
    e_star, _ = effective_moduli(MAT["young"], MAT["poisson"])
    nodes = scene.pos[scene.node_sets["ring.all"]]
    offset = nodes - CENTRE
    dist = np.linalg.norm(offset, axis=1)
    delta = 2 * R - dist
    assert np.all(delta > 0.9e-6) and np.ptp(delta) > 1e-7  # every node touches, by unequal overlaps
    along = offset / dist[:, None]
    radial = offset.copy()
    radial[:, axis] = 0.0
    share = np.sum(along * radial, axis=1) / np.linalg.norm(radial, axis=1)
    return float(np.sum(4.0 / 3.0 * e_star * math.sqrt(0.5 * R) * delta ** 1.5 * share))


@pytest.mark.parametrize("engine", ENGINES)
def test_ring_push_is_hertz_on_every_engine(engine, tmp_path):
    # exact up to the order of a 6-term sum and the hosts' own sqrt/pow: 1e-12 relative (measured ~1e-16)
    scene_path = tmp_path / "ring.toml"
    scene_path.write_text(scene_text(ring_data(), "ring of fixed spheres around one"))
    scene = load_scene(scene_path)
    engine.run(scene, out=tmp_path / "run", progress=False)
    rows = np.genfromtxt(tmp_path / "run" / "records.csv", delimiter=",", names=True)
    assert rows["step"][0] == 0 and rows["ring_push"][0] == 0.0  # no step yet: no contact force
    assert len(rows) == 6
    assert rows["ring_push"][1:] == pytest.approx(hertz_ring_push(scene), rel=1e-12)
    # the centre sphere and the one above it: both on the axis line through their centroid, so nothing
    # radial (their contacts with the ring push the centre sphere radially, but it lies on the line)
    assert np.max(np.abs(rows["axis_push"][1:])) <= 1e-9 * hertz_ring_push(scene)


def test_radial_direction_follows_the_axis(tmp_path):
    # about x the nodes' radial direction is (0, y, z) / rho, a share |sin theta| of each line of centres
    # (from 30 degrees on: no node on the x line, where the direction is not defined)
    scene = scene_from_dict(ring_data(axis="x", start_angle=30.0))
    reference.run(scene, out=tmp_path, progress=False)
    rows = np.genfromtxt(tmp_path / "records.csv", delimiter=",", names=True)
    assert rows["ring_push"][-1] == pytest.approx(hertz_ring_push(scene, axis=0), rel=1e-12)


@pytest.mark.parametrize("change, key, value", [
    ({"contacts": "off"}, "records[0].kind", "radial_contact_force"),
    ({"axis": "norm"}, "records[0].axis", "norm"),
])
def test_bad_radial_contact_force_records_name_the_key(change, key, value):
    data = ring_data(**change)
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.key == key and err.value.value == value


def test_radial_contact_force_needs_a_node_set():
    data = ring_data()
    del data["records"][0]["node_set"]
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.key == "records[0].node_set"
