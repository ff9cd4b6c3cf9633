"""Structures on the reference engine: follower loads against their closed forms, member generators,
the third edition's bad input, and every structure case at the parameters of its goal
(tbbm.cases.structures, docs/structures.md), with random parameters in the stated ranges."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tbbm.cases import structures as S
from tbbm.reference import engine as reference
from tbbm.reference.loads import (follower_line_load_forces, follower_pressure_forces, ramp_factor,
                                  structural_loads, surface_area)
from tbbm.scene import SceneError, scene_from_dict
from tbbm.scene.members import (triangular_lattice_cylinder, triangular_lattice_disc,
                                triangular_lattice_rectangle)

ROOT = Path(__file__).resolve().parents[1]
TBBM = [sys.executable, "-m", "tbbm.cli.main"]
SEED = 20140311


# --- follower loads ---------------------------------------------------------------------------------

def regular_polygon(n, R):
    ang = 2 * math.pi * np.arange(n) / n
    return np.stack([R * np.cos(ang), R * np.sin(ang), np.zeros(n)], axis=1)


def test_line_load_on_a_regular_polygon_is_radial_with_the_chord_share():
    """Each node of a regular N-gon under q takes q x (chord length) x cos(pi/N) towards the centre (the two
    half chords' normals meet at the node with angle 2 pi/N); the resultant is zero."""
    n, R, q = 12, 2.0, 3.5
    pos = regular_polygon(n, R)
    seg = np.array([[k, (k + 1) % n] for k in range(n)])
    f = follower_line_load_forces(pos, seg, q, np.array([0.0, 0.0, 1.0]))
    chord = 2 * R * math.sin(math.pi / n)
    expected = -q * chord * math.cos(math.pi / n) * pos / R
    assert np.allclose(f, expected, rtol=1e-13, atol=1e-13 * q * chord)
    assert np.abs(f.sum(axis=0)).max() < 1e-12 * q * chord


def test_line_load_follows_a_rotation():
    """Turning the chain turns its line load with it (a follower load), unlike a dead load."""
    pos = np.array([[0.0, 0, 0], [1.0, 0.2, 0], [2.1, 0.1, 0], [3.0, 0.5, 0]])
    seg = np.array([[0, 1], [1, 2], [2, 3]])
    phi = 0.7
    rot = np.array([[math.cos(phi), -math.sin(phi), 0], [math.sin(phi), math.cos(phi), 0], [0, 0, 1]])
    z = np.array([0.0, 0.0, 1.0])
    f0 = follower_line_load_forces(pos, seg, 2.0, z)
    f1 = follower_line_load_forces(pos @ rot.T, seg, 2.0, z)
    assert np.allclose(f1, f0 @ rot.T, atol=1e-14)
    # and the total is q times the chord of the chain turned by 90 degrees (q axis x (x_end - x_start))
    assert np.allclose(f0.sum(axis=0), 2.0 * np.cross(z, pos[-1] - pos[0]), atol=1e-14)


def test_pressure_on_a_flat_patch_and_on_a_closed_surface():
    """A flat rectangle a x b under p carries p a b along its normal; a closed surface (a tetrahedron,
    outward normals) carries no resultant."""
    nodes, _, tris = triangular_lattice_rectangle((2.0, 1.0), 0.25)
    pos = np.column_stack([nodes, np.zeros(len(nodes))])
    f = follower_pressure_forces(pos, tris, 10.0)
    assert surface_area(pos, tris) == pytest.approx(2.0, rel=1e-12)
    assert np.allclose(np.abs(f.sum(axis=0)), [0, 0, 10.0 * 2.0], rtol=1e-12, atol=1e-12)
    tet = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    assert np.abs(follower_pressure_forces(tet, faces, 7.0).sum(axis=0)).max() < 1e-14


def test_ramp_factor():
    assert [ramp_factor(t, 2.0) for t in (-1.0, 0.0, 1.0, 2.0, 5.0)] == [0.0, 0.0, 0.5, 1.0, 1.0]
    assert ramp_factor(0.0, 0.0) == 1.0


# --- generators ------------------------------------------------------------------------------------

def test_lattices_cover_their_surfaces():
    """The triangles of each lattice tile its surface: the rectangle exactly, the disc as its inscribed
    polygon of 6 nr sides, the cylinder as its inscribed prism."""
    nodes, bonds, tris = triangular_lattice_rectangle((1.0, 0.6), 0.1)
    pos = np.column_stack([nodes, np.zeros(len(nodes))])
    assert surface_area(pos, tris) == pytest.approx(0.6, rel=1e-12)
    pitch_factor = math.sqrt(3 * math.sqrt(3) / (2 * math.pi))
    nodes, bonds, tris, rim = triangular_lattice_disc(1.0, 0.125 / pitch_factor)
    pos = np.column_stack([nodes, np.zeros(len(nodes))])
    sides = len(rim)
    assert sides == 48
    # each node has the area of a regular lattice's, sqrt(3) s^2 / 2 (up to the rim's half ring)
    s = 0.125 / pitch_factor
    assert math.pi / len(nodes) == pytest.approx(math.sqrt(3) / 2 * s * s, rel=0.15)
    assert surface_area(pos, tris) == pytest.approx(0.5 * sides * math.sin(2 * math.pi / sides), rel=1e-12)
    lengths = np.linalg.norm(pos[bonds[:, 1]] - pos[bonds[:, 0]], axis=1)
    assert lengths.max() / lengths.min() < 2.0
    pos, bonds, tris, first, last = triangular_lattice_cylinder(1.0, 2.0, 0.2)
    n = len(first)
    assert surface_area(pos, tris) == pytest.approx(2.0 * n * math.sin(math.pi / n) * 2.0, rel=0.05)


def _frame_scene(**extra):
    data = {
        "simulation": {"steps": 10},
        "bond": {"young": 1e9, "radius": 0.01},
        "sections": [{"name": "thick", "radius": 0.02}],
        "members": [{"name": "f", "kind": "polyline", "points": [[0, 0, 0], [0, 1, 0], [1, 1, 0]],
                     "bonds_per_segment": 2, "segment_sections": ["bond", "thick"]},
                    {"name": "r", "kind": "ring", "centre": [5, 0, 0], "arc_radius": 1.0, "bonds": 8}],
        "supports": [{"node_set": "f.start", "type": "clamped"}],
    }
    data.update(extra)
    return data


def test_members_sections_and_node_sets():
    scene = scene_from_dict(_frame_scene())
    prep = reference.prepare(scene)
    assert scene.n_particles == 5 + 8
    assert [s["name"] for s in scene.sections] == ["bond", "thick"]
    assert scene.sections[0] is not scene.bond and scene.sections[0]["young"] == scene.bond["young"]
    # corner shared: 5 nodes, 4 bonds on the polyline; 8 on the ring (closed)
    assert len(prep.bonds.a) == 12
    assert prep.bonds.section.tolist().count(1) == 2
    thick = prep.bonds.section == 1
    assert np.allclose(prep.bonds.geometry["r"][thick], 0.02) and np.allclose(prep.bonds.geometry["r"][~thick], 0.01)
    # stiffness per bond from its own section: K1 = E A / L
    assert np.allclose(prep.bonds.terms[:, 0], 1e9 * math.pi * prep.bonds.geometry["r"] ** 2 / prep.bonds.length0)
    assert scene.node_sets["f.corners"].tolist() == [2]
    assert scene.blocked[scene.node_sets["f.start"][0]].all()
    assert scene.node_sets["r.half"].tolist() == [5 + 4]


@pytest.mark.parametrize("change, key", [
    ({"sections": [{"name": "thick", "radius": 0.02}, {"name": "spare", "radius": 0.03}]}, "sections[1].name"),
    ({"supports": [{"node_set": "f.nowhere", "type": "clamped"}]}, "supports[0].node_set"),
    ({"loads": [{"node_set": "f.all", "kind": "pressure", "value": 1.0}]}, "loads[0].kind"),
    ({"loads": [{"node_set": "f.end", "kind": "line", "value": 1.0}]}, "loads[0].node_set"),
    ({"loads": [{"node_set": "f.end", "kind": "force"}]}, "loads[0].force"),
    ({"node_sets": [{"name": "empty", "box_min": [9, 9, 9], "box_max": [10, 10, 10]}]}, "node_sets[0].name"),
    ({"records": [{"name": "d", "kind": "node_displacement", "node_set": "nope"}]}, "records[0].node_set"),
    ({"records": [{"name": "d", "kind": "node_rotation", "node_set": "f.end", "axis": "norm"}]}, "records[0].axis"),
])
def test_bad_structure_input_names_the_key(change, key):
    with pytest.raises(SceneError) as err:
        scene_from_dict(_frame_scene(**change))
    assert err.value.key == key


def test_line_load_on_a_lattice_is_refused():
    data = _frame_scene()
    data["members"].append({"name": "p", "kind": "lattice", "surface": "rectangle", "size": [1.0, 1.0],
                            "spacing": 0.5, "centre": [0, 5, 0]})
    data["loads"] = [{"node_set": "p.all", "kind": "line", "value": 1.0}]
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.key == "loads[0].kind" and "pressure" in str(err.value)


def test_cli_bad_structure_scene_exits_2_and_writes_nothing(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text('[simulation]\nsteps = 5\n[bond]\nradius = 0.01\n'
                     '[[members]]\nname = "b"\nkind = "chain"\nstart = [0, 0, 0]\nend = [1, 0, 0]\nbonds = 4\n'
                     '[[loads]]\nnode_set = "b.all"\nkind = "pressure"\nvalue = 5.0\n')
    out = tmp_path / "out"
    proc = subprocess.run(TBBM + ["run", str(scene), "--out", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert "loads[0].kind" in proc.stderr and "line load" in proc.stderr
    assert not out.exists()


def test_cli_verify_structure_bad_parameter_exits_2():
    proc = subprocess.run(TBBM + ["verify", "structure", "--case", "portal", "--k", "50", "--json"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "--k" in proc.stderr and proc.stdout == ""
    proc = subprocess.run(TBBM + ["verify", "structure", "--case", "ring", "--alpha", "2"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2 and "--alpha" in proc.stderr


# --- engine: reactions, energy, contacts ----------------------------------------------------------------

def test_reaction_and_member_forces_of_a_short_cantilever(tmp_path):
    """Two bonds, tip load P: the root's reaction is P and its moment P L (statics), the member's bonds carry
    shear P and the moment P (L - s) at end b (exact: the bond is the member's exact element)."""
    data = S.cantilever_data(1.0, 0.05, 2, tip_force=[0.0, -2.0, 0.0])
    data["records"].append({"name": "root_moment", "kind": "reaction", "node_set": "beam.start", "axis": "Z"})
    scene = scene_from_dict(data)
    summary = reference.run(scene, out=tmp_path, progress=False)
    assert summary["status"] == "static"
    rec = summary["records"]
    assert rec["root_force"]["final"] == pytest.approx(2.0, rel=1e-8)
    # the load -P y at x = L turns about -z by P L; the clamp holds +P L about z
    assert rec["root_moment"]["final"] == pytest.approx(2.0, rel=1e-6)
    lines = (tmp_path / "member_forces.csv").read_text().splitlines()
    assert lines[0].split(",")[:6] == ["member", "bond", "i", "j", "section", "s"]
    rows = [dict(zip(lines[0].split(","), ln.split(","))) for ln in lines[1:]]
    assert [float(r["s"]) for r in rows] == pytest.approx([0.25, 0.75])
    assert all(abs(abs(float(r["V2"])) - 2.0) < 1e-6 for r in rows)
    assert abs(float(rows[0]["M3"])) == pytest.approx(2.0 * 0.5, rel=1e-5)  # end b of bond 0 at x = 0.5


def test_follower_line_load_work_enters_the_energy_balance():
    """A ring squeezed by a ramped follower line load, undamped: the external work of the follower forces
    (at mid-step velocities) equals kinetic plus bond energy. Tolerance 1e-4 of the work: leap-frog's own
    energy error of the ringing ring, measured 5e-4, 2.3e-5 and 4.1e-5 at dt_safety 0.5, 0.25 and 0.125 (not
    a bias that shrinks with dt: it oscillates); a work left out would miss by 100 %."""
    data = S.ring_data(16, 1.0, 0.1)
    data["simulation"] = {"steps": 6000, "dt_safety": 0.25}
    data["loads"] = [{"node_set": "ring.all", "kind": "line", "value": 2e4, "ramp": 0.01}]
    data["output"] = {"every": 100}
    summary = reference.run(scene_from_dict(data), progress=False)
    e = summary["energy"]
    assert e["external_work"] > 0
    balance = e["external_work"] - e["kinetic"] - e["bond"] - e["dissipated"]
    assert abs(balance) <= 1e-4 * e["external_work"]


def test_no_contacts_inside_a_member():
    """A ring of touching particles: contacts on, yet the particles of the member never push on each other
    by contact (bonded neighbours), so a free ring at rest stays at rest."""
    data = S.ring_data(16, 1.0, 0.1)
    data["members"][0]["particle_radius"] = 0.3  # neighbours and next neighbours overlap
    data["simulation"] = {"steps": 20, "contacts": "on"}
    summary = reference.run(scene_from_dict(data), progress=False)
    assert max(abs(c) for p in summary["particles"] for c in p["force"]) == 0.0


def test_structural_loads_dead_and_ramped():
    data = S.cantilever_data(1.0, 0.05, 4, tip_force=[0.0, -3.0, 0.0])
    data["loads"][0]["ramp"] = 2.0
    scene = scene_from_dict(data)
    f, m = structural_loads(scene.loads, scene.n_particles, scene.pos, 0.5)
    assert f[-1].tolist() == [0.0, -0.75, 0.0] and not f[:-1].any() and not m.any()


# --- the cases at their goals ------------------------------------------------------------------------------

def check(result):
    """Every case test prints its result and holds it to the case's goal (tbbm.cases.structures.GOALS)."""
    shown = {k: v for k, v in result.items() if k not in ("goal_why",)}
    print(json.dumps(shown, default=str))
    assert result["rel_error"] <= result["goal"], result


@pytest.mark.parametrize("slenderness", [1.0, 2.0, 5.0])
def test_deep_cantilever(slenderness):
    """Goal 1e-6 (GOALS): 10 bonds, PL^2/EI = 1e-5."""
    check(S.deep_cantilever(reference, slenderness=slenderness))


def test_tip_load_deflection_curve_is_the_chains_at_every_node():
    """The closed-form deflection curve the vibration case starts from, P x^2 (3L - x)/(6 EI) + f_s P x/(GA):
    at the tip it is timoshenko_cantilever_tip_ratio's P L^3/(3 EI) x ratio (1e-12, two closed forms), and
    at every node of the deep cantilever (10 bonds, L/d = 5, at rest under the tip load on the reference)
    the chain's own deflection within 1e-6 of the tip's (the static stop's tolerance; measured 1.8e-9)."""
    from tbbm.analysis import structures as cf
    L, d = 1.0, 0.2
    p = S.circle_props(0.5 * d)
    P = 1e-5 * p["EI"] / L ** 2
    tip = cf.timoshenko_cantilever_tip_load_deflection(L, L, P, p["EI"], p["GA_fs"])
    assert tip == pytest.approx(cf.timoshenko_cantilever_tip_ratio(5.0, S.NU, S.FS) * P * L ** 3 / (3.0 * p["EI"]), rel=1e-12)
    scene = scene_from_dict(S.cantilever_data(L, d, 10, tip_force=[0.0, -P, 0.0]))
    got = np.array([q["pos"][1] for q in reference.run(scene, progress=False)["particles"]])
    want = -cf.timoshenko_cantilever_tip_load_deflection(scene.pos[:, 0], L, P, p["EI"], p["GA_fs"])
    assert np.abs(got - want).max() <= 1e-6 * tip


@pytest.mark.slow
def test_deep_cantilever_slender():
    check(S.deep_cantilever(reference, slenderness=20.0))


def test_portal_random_k():
    """Goal 0.5 %: k from [0.1, 10] (log-uniform), members L/d >= 50."""
    k = float(10 ** np.random.default_rng(SEED).uniform(-1, 1))
    print(f"seed {SEED}: k = {k:.6g}")
    check(S.portal(reference, k=k))


@pytest.mark.slow
@pytest.mark.parametrize("k", [0.1, 1.0, 10.0])
def test_portal(k):
    check(S.portal(reference, k=k))


@pytest.mark.slow
def test_ring_pinched():
    """Goal 0.5 %: 64 bonds, both diameters, axial and shear terms in the closed form."""
    check(S.ring(reference, segments=64))


@pytest.mark.slow
def test_roll_up():
    """Goal 1 % of L: 20 bonds close into a circle under M = 2 pi EI/L."""
    check(S.roll_up(reference))


@pytest.mark.slow
def test_elastica_random_alpha():
    """Goal: drop and shortening within 0.005 L, rotation 0.5 %; alpha from [0.5, 20], N = 20, L/d = 40."""
    alpha = float(np.random.default_rng(SEED + 1).uniform(0.5, 20.0))
    print(f"seed {SEED + 1}: alpha = {alpha:.6g}")
    check(S.elastica(reference, alpha=alpha))


@pytest.mark.slow
def test_cantilever_vibration_slender_and_deep():
    """Goal 0.5 % of timoshenko_cantilever_frequency, L/d = 20 and 4, 20 bonds."""
    for slenderness in (20.0, 4.0):
        check(S.cantilever_vibration(reference, slenderness=slenderness))


@pytest.mark.slow
def test_ring_buckling():
    """Goal 2 % of 3 EI/R^3 by the Southwell rule of the case's docstring."""
    check(S.ring_buckling(reference))


# --- scene files and the command line -----------------------------------------------------------------------

def test_structure_scene_files_are_current():
    """scenes/structures/*.toml are written by tbbm.cases.structures.structure_scenes (closed-form expects)."""
    for name, text in S.structure_scenes().items():
        path = ROOT / "scenes" / "structures" / f"{name}.toml"
        assert path.read_text() == text, f"{path} is stale: rewrite it from structure_scenes()"


def test_deep_cantilever_scene_meets_its_expectations(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run(TBBM + ["run", str(ROOT / "scenes/structures/deep-cantilever.toml"), "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count(" ok") == 2
    assert (out / "member_forces.csv").is_file()


def test_cli_verify_structure_json():
    proc = subprocess.run(TBBM + ["verify", "structure", "--case", "deep-cantilever", "--slenderness", "2",
                                  "--engine", "reference", "--json"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    for key in ("case", "slenderness", "value", "closed_form", "rel_error", "bonds", "steps", "wall_seconds"):
        assert key in r
    assert r["case"] == "deep-cantilever" and r["bonds"] == 10
    assert r["closed_form"] == pytest.approx(1 + 3 * (10 / 9) * 1.3 / (8 * 4))
    assert r["rel_error"] <= 1e-6


# --- hinges ----------------------------------------------------------------------------------------------

def _hinged_beam():
    """Two cantilevers facing each other (clamped at x = 0 and x = 2a + l), joined by a bond of length l from
    the left one's tip; with the hinge, that bond carries no moment about z at the right one's first node."""
    a, gap, d = 0.5, 0.1, 0.05
    data = {
        "simulation": {"duration": 1e6, "damping": 0.8, "dt_safety": 0.9, "static_tolerance": 1e-10},
        "bond": {"young": 200e9, "poisson": 0.3, "radius": d / 2},
        "members": [{"name": "L", "kind": "chain", "start": [0, 0, 0], "end": [a, 0, 0], "bonds": 2,
                     "node_mass": 1.0, "node_inertia": (d / 2) ** 2},
                    {"name": "R", "kind": "chain", "start": [a + gap, 0, 0], "end": [2 * a + gap, 0, 0], "bonds": 2,
                     "node_mass": 1.0, "node_inertia": (d / 2) ** 2}],
        "supports": [{"node_set": "L.start", "type": "clamped"}, {"node_set": "R.end", "type": "clamped"},
                     {"node_set": "L.all", "fixed": "zXY"}, {"node_set": "R.all", "fixed": "zXY"}],
        # small: a tie between two clamps stiffens with the deflection squared (2.5e-6 at 100 N)
        "loads": [{"node_set": "R.start", "kind": "force", "force": [0.0, -1.0, 0.0]}],
        "records": [{"name": "w", "kind": "node_displacement", "node_set": "R.start", "axis": "y"},
                    {"name": "turn_left", "kind": "node_rotation", "node_set": "L.end", "axis": "z"},
                    {"name": "turn_right", "kind": "node_rotation", "node_set": "R.start", "axis": "z"}],
        "output": {"every": 200},
    }
    data["hinges"] = [{"between": ["L.end", "R.start"], "axis": [0.0, 0.0, 1.0]}]
    return data, a, gap, d


def test_hinge_releases_the_moment_between_two_cantilevers():
    """The hinge passes shear, not moment: the load P at the hinge splits between a cantilever of length
    a + l (left, the hinge bond included) and one of length a (right) in proportion to their Timoshenko
    tip stiffnesses, w = P / (k_left + k_right), exact for bonds (end loads); the hinge bond's moment at
    the pin is zero (member_forces) and the two sides turn differently."""
    data, a, gap, d = _hinged_beam()
    scene = scene_from_dict(data)
    prep = reference.prepare(scene)
    assert len(prep.bonds.a) == 5 and np.allclose(prep.bonds.stiffness[2][11], 0.0)
    summary = reference.run(scene, prepared=prep, progress=False)
    p = S.circle_props(d / 2)
    G = 200e9 / 2.6

    def k_tip(length):
        return 1.0 / (length ** 3 / (3 * p["EI"]) + (10 / 9) * length / (G * p["A"]))

    expected = 1.0 / (k_tip(a + gap) + k_tip(a))
    w = -summary["records"]["w"]["final"]
    print(f"hinged: w = {w:.12g}, closed form {expected:.12g}")
    assert w == pytest.approx(expected, rel=1e-6)
    link = summary["bonds"][2]
    assert (link["i"], link["j"]) == (2, 3)
    assert abs(link["force_local"][11]) < 1e-9 * 1.0 * a  # no moment at the pin
    assert abs(link["force_local"][5]) == pytest.approx(abs(link["force_local"][7]) * gap, rel=1e-6)
    rec = summary["records"]
    assert abs(rec["turn_left"]["final"] - rec["turn_right"]["final"]) > 0.1 * abs(rec["turn_left"]["final"])


def test_hinge_bad_input():
    data, *_ = _hinged_beam()
    data["hinges"][0]["between"] = ["L.end", "R.all"]
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.key == "hinges[0].between" and "one node" in str(err.value)
    data["hinges"][0]["between"] = ["L.end", "R.start"]
    data["hinges"][0]["axis"] = [1.0, 0.0, 0.0]
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.key == "hinges[0].axis"


# --- the lattice section ------------------------------------------------------------------------------------

def _unbreakable_lattice(s: float = 0.1, t: float = 0.01):
    """A 6 x 6 equilateral triangular lattice of spacing s (m) in z = 0, bonded with lattice_section's
    radius and modulus for a plate of thickness t (m), no strength limit: (s, section, nodes, pos, bonds)."""
    from tbbm.reference.bond import create_bonds

    sec = S.lattice_section(200e9, 0.3, t, s)
    nodes, bonds, _ = triangular_lattice_rectangle((6 * s, 6 * s * math.sqrt(3) / 2), s)
    pos = np.column_stack([nodes, np.zeros(len(nodes))])
    params = {"young": sec["young"], "poisson": sec["poisson"], "shear_form_factor": 10 / 9, "radius": sec["radius"],
              "radius_multiplier": 1.0, "tensile_strength": math.inf, "compressive_strength": math.inf,
              "shear_strength": math.inf, "strength_cov": [0, 0, 0], "strength_limit": "truncate",
              "frame_rule": "carried"}
    return s, sec, nodes, pos, create_bonds(bonds, pos, np.full(len(pos), s / 2), params, 1)


@pytest.mark.parametrize("kappa", [(1.0, 0.0, 0.0), (0.3, -0.8, 0.0), (0.0, 0.0, 0.5), (0.2, 0.7, -0.4)])
def test_lattice_bends_with_the_derived_plate_rigidity(kappa):
    """An equilateral triangular lattice of Timoshenko bonds (lattice_section's radius and modulus) under a
    uniform curvature (w = x.kappa.x / 2, nodal rotations the slopes, one increment of the bond law) stores
    per area exactly (D/2)[nu (tr k)^2 + (1 - nu) k:k] with D the plate's and nu = nu_bending: the derivation
    of docs/structures.md checked with the bond law itself (shear terms included), to round-off."""
    from tbbm.reference.bond import bond_energy_modes, bond_step

    s, sec, nodes, pos, state = _unbreakable_lattice()
    kxx, kyy, kxy = (1e-6 * c for c in kappa)
    K = np.array([[kxx, kxy], [kxy, kyy]])
    slope = nodes @ K
    vel = np.zeros_like(pos)
    vel[:, 2] = 0.5 * np.einsum("ki,ij,kj->k", nodes, K, nodes)
    angvel = np.column_stack([slope[:, 1], -slope[:, 0], np.zeros(len(pos))])  # normal tilts with the slope
    bond_step(state, pos, vel, angvel, 1.0, 0.0, breakage=False)
    energy = bond_energy_modes(state.force_local, state.terms).sum(axis=1)
    chord = pos[state.b] - pos[state.a]
    angle = np.round(np.degrees(np.arctan2(chord[:, 1], chord[:, 0])) % 180).astype(int)
    regular = np.isclose(state.length0, s)  # the half bonds closing the odd rows are not lattice bonds
    per_direction = [energy[regular & (angle == d)].mean() for d in (0, 60, 120)]
    density = sum(per_direction) / (math.sqrt(3) / 2 * s * s)
    D, nu = sec["D"], sec["nu_bending"]
    expected = 0.5 * D * (nu * (kxx + kyy) ** 2 + (1 - nu) * (kxx ** 2 + kyy ** 2 + 2 * kxy ** 2))
    assert density == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("strain", [(1.0, 0.0, 0.0), (0.4, -0.9, 0.0), (0.0, 0.0, 0.6)])
def test_lattice_stretches_with_the_derived_membrane_stiffness(strain):
    """The same lattice under a uniform in-plane strain (nodes moved affinely, no rotation: the symmetric
    strain has none) stores (C/2)[nu (tr e)^2 + (1 - nu) e:e] per area with C = (sqrt 3/4)(3 K1 + K2) and
    nu = (K1 - K2)/(3 K1 + K2) (docs/structures.md): to round-off; K2 -> 0 gives nu = 1/3."""
    from tbbm.reference.bond import bond_energy_modes, bond_step

    s, sec, nodes, pos, state = _unbreakable_lattice()
    exx, eyy, exy = (1e-7 * c for c in strain)
    eps = np.array([[exx, exy], [exy, eyy]])
    vel = np.column_stack([nodes @ eps, np.zeros(len(pos))])
    bond_step(state, pos, vel, np.zeros_like(pos), 1.0, 0.0, breakage=False)
    energy = bond_energy_modes(state.force_local, state.terms).sum(axis=1)
    # the sway of a bond is stored in its shear and end moments: the energy of F alone covers it
    chord = pos[state.b] - pos[state.a]
    angle = np.round(np.degrees(np.arctan2(chord[:, 1], chord[:, 0])) % 180).astype(int)
    regular = np.isclose(state.length0, s)
    per_direction = [energy[regular & (angle == d)].mean() for d in (0, 60, 120)]
    density = sum(per_direction) / (math.sqrt(3) / 2 * s * s)
    K1, K2 = state.terms[regular][0, 0], state.terms[regular][0, 1]
    C = math.sqrt(3) / 4 * (3 * K1 + K2)
    nu = (K1 - K2) / (3 * K1 + K2)
    expected = 0.5 * C * (nu * (exx + eyy) ** 2 + (1 - nu) * (exx ** 2 + eyy ** 2 + 2 * exy ** 2))
    assert density == pytest.approx(expected, rel=1e-9)
    assert C == pytest.approx(sec["C"], rel=0.01)  # K2 / K1 ~ 3 (r_b/s)^2 = 0.8 %: the section neglects it


def test_membrane_hencky():
    """Goal 3 % of hencky_membrane_centre with the lattice's in-plane Poisson's ratio, w0/t >= 10, the
    lattice section of lattice_section (no fitted factor), a/6 spacing."""
    r = S.membrane(reference)
    assert r["w0_over_t"] >= 10.0
    check(r)


@pytest.mark.slow
def test_plate_square_simply_supported():
    """Goal 5 % of Navier's centre deflection, lattice a/6, edge bonds at half modulus (half a strip)."""
    check(S.plate(reference, shape="square-ss"))


def test_self_weight_reaction_is_the_whole_weight():
    """Self-weight (m g of every node of the set, ramped over a short time): at rest the clamp holds the
    whole weight, its own node's included (the reaction is minus the applied and internal loads on it)."""
    data = S.cantilever_data(1.0, 0.05, 2)
    data["loads"] = [{"node_set": "beam.all", "kind": "self_weight", "gravity": [0.0, -9.81, 0.0], "ramp": 1e-3}]
    summary = reference.run(scene_from_dict(data), progress=False)
    assert summary["status"] == "static"
    assert summary["records"]["root_force"]["final"] == pytest.approx(3 * 1.0 * 9.81, rel=1e-8)


@pytest.mark.slow
def test_plate_circle_clamped():
    """Goal 5 % of 1/64 (clamped circle), lattice a/10 (a/6 misses: 8 %, the ring lattice's boundary error
    is first order in the spacing); about 40,000 steps, minutes."""
    check(S.plate(reference, shape="circle-clamped", divisions=10))


@pytest.mark.slow
def test_plate_circle_simply_supported():
    """Goal 5 % of (5 + nu)/(64 (1 + nu)) with the lattice's bending Poisson's ratio, lattice a/10 (the case's
    default; a/6 misses: 6.1 %); measured 7.1e-4 in 154,000 steps, about 5-7 minutes on the reference."""
    check(S.plate(reference, shape="circle-ss"))


# --- members with their own contact material -------------------------------------------------------------

def _ball_scene(**member):
    data = S.ball_on_member_data()
    pad = {k: v for k, v in data["members"][0].items() if k not in S.PAD_MATERIAL}
    data["members"] = [{**pad, **member}]
    return data


@pytest.mark.parametrize("key, value", [("friction", -0.1), ("contact_young", 0.0), ("contact_poisson", 0.5),
                                        ("restitution", 0.0), ("rolling_friction", -1.0)])
def test_bad_member_contact_material_names_the_key(key, value):
    data = _ball_scene()
    data["members"].append({**data["members"][0], "name": "pad2", "start": [-0.05, 1.0, 0.0],
                            "end": [0.05, 1.0, 0.0], key: value})
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.key == f"members[1].{key}" and err.value.value == value


def test_member_contact_material_defaults_and_indices():
    """No contact key, or the [particle_material]'s own values: every particle keeps material 0 and the scene
    runs as before (material_of None); two members of one new material share an index."""
    assert scene_from_dict(_ball_scene()).material_of is None
    assert scene_from_dict(_ball_scene(contact_young=1e8, friction=0.5)).material_of is None
    data = _ball_scene(contact_young=1e7)
    data["members"].append({**data["members"][0], "name": "pad2", "start": [-0.05, 1.0, 0.0], "end": [0.05, 1.0, 0.0]})
    data["members"].append({**data["members"][0], "name": "pad3", "start": [-0.05, 2.0, 0.0], "end": [0.05, 2.0, 0.0],
                            "restitution": 0.9})
    scene = scene_from_dict(data)
    assert scene.material_of.tolist() == [0, 1, 1, 1, 1, 1, 1, 2, 2, 2]
    assert scene.contact_materials[1] == {**S.BALL_MATERIAL, "rolling_friction": 0.0, "young": 1e7}
    assert scene.contact_materials[2]["restitution"] == 0.9 and scene.contact_materials[2]["young"] == 1e7


def test_member_contact_material_beside_walls_is_refused():
    data = _ball_scene(contact_poisson=0.4)
    data["walls"] = [{"name": "floor", "normal": "+z", "point": [0.0, 0.0, -0.2]}]
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.key == "members[0].contact_poisson" and "walls" in err.value.why


def test_pair_material_table_rule():
    """Diagonal: the one-material moduli and coefficients; off the diagonal EDEM's summed compliances and the
    smaller friction, rolling friction and restitution; symmetric."""
    from tbbm.reference.contacts import effective_moduli, pair_material_table, restitution_beta

    a = {"young": 1e8, "poisson": 0.3, "friction": 0.5, "rolling_friction": 0.1, "restitution": 0.5}
    b = {"young": 1e7, "poisson": 0.45, "friction": 0.8, "rolling_friction": 0.02, "restitution": 0.3}
    t = pair_material_table([a, b])
    assert (t["e_star"][0, 0], t["g_star"][0, 0]) == effective_moduli(1e8, 0.3)
    assert t["e_star"][0, 1] == pytest.approx(1 / ((1 - 0.09) / 1e8 + (1 - 0.2025) / 1e7), rel=1e-15)
    assert t["g_star"][0, 1] == pytest.approx(1 / (2 * 1.7 * 1.3 / 1e8 + 2 * 1.55 * 1.45 / 1e7), rel=1e-15)
    assert (t["friction"][0, 1], t["rolling_friction"][0, 1]) == (0.5, 0.02)
    assert t["beta"][0, 1] == restitution_beta(0.3)
    for name in t:
        assert np.array_equal(t[name], t[name].T)


def test_ball_rests_on_a_member_of_another_material():
    """The ball's static overlap on the rubber pad is Hertz's with the two materials' E* to 1e-9 (measured
    3.3e-12); one material on both sides would give a third of it, so the pairing is what is tested."""
    result = S.run_case(reference, "ball-on-member")
    print(result)
    assert result["pass"] and result["status"] == "static"
    assert result["one_material_overlap_m"] < 0.4 * result["overlap_m"]


def test_rayleigh_step_is_the_smallest_over_the_materials():
    """With member materials the Rayleigh step is the smallest over the materials, each on its own smallest
    particle (a soft pad takes a longer step than the stiff ball); a scene of members of their own materials
    only has no particle of [particle_material], which then does not count."""
    from tbbm.reference.timestep import rayleigh_time_step

    both = reference.prepare(scene_from_dict(S.ball_on_member_data())).time_steps["rayleigh"]
    ball = rayleigh_time_step(0.04, 2650.0, 1e8, 0.3)
    pad = rayleigh_time_step(0.025, 2650.0, 1e7, 0.45)
    assert both == min(ball, pad) == ball
    data = S.ball_on_member_data()
    data.pop("particles")
    data["node_sets"] = [{"name": "ball", "member": "pad", "indices": [1]}]
    data["records"] = []
    assert reference.prepare(scene_from_dict(data)).time_steps["rayleigh"] == pad
