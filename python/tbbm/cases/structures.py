"""Structures as scenes, checked against continuum closed forms (tbbm.analysis.structures):
`tbbm verify structure --case C`.

Every case builds a third-edition scene ([[members]], [[supports]], [[loads]], [[records]]), runs it
on an engine and turns the records into one dimensionless value beside its closed form. Units SI; the
members are steel-like (E = 200 GPa, nu = 0.3) of length 1 m, so every value is a ratio.

Static cases relax with non-viscous damping (alpha 0.8) until the unbalanced load ratio is below
1e-10 (`simulation.static_tolerance`). Their particle masses do not change the equilibrium: each node
gets 1 kg and a moment of inertia m r_b^2 (r_b the bond radius), which puts the rotational and the
translational bond frequencies side by side and so allows the largest stable step.
"""
from __future__ import annotations

import math

import numpy as np

from tbbm.analysis import structures as cf
from tbbm.scene import scene_from_dict

E, NU, FS = 200e9, 0.3, 10.0 / 9.0
G = E / (2.0 * (1.0 + NU))
STATIC_TOLERANCE = 1e-10
CASES = ("deep-cantilever", "elastica", "portal", "ring", "roll-up", "cantilever-vibration", "ring-buckling", "plate",
         "membrane", "grains-on-beam", "ball-on-member")
#: case -> (relative tolerance of the goal, why)
GOALS = {
    "deep-cantilever": (1e-6, "a Timoshenko bond is the exact element of a straight member under end loads, shear "
                              "included; PL^2/EI = 1e-5 keeps the geometric non-linearity below 1e-9"),
    "elastica": (5e-3, "drop and shortening within 0.005 L of elastica_tip, rotation within 0.5 %"),
    "portal": (5e-3, "members of L/d >= 50: the axial and shear strains the closed form neglects are ~ (d/L)^2"),
    "ring": (5e-3, "a polygon of N >= 64 straight Timoshenko bonds for the curved ring: O(1/N^2)"),
    "roll-up": (1e-2, "tip back at the root within 1 % of L under M = 2 pi EI/L"),
    "cantilever-vibration": (5e-3, "lumped masses and rotary inertias of N bonds: O(1/N^2)"),
    "ring-buckling": (2e-2, "onset of growth of an oval imperfection under a slowly ramped follower load"),
    "plate": (5e-2, "a triangular lattice of a/6 spacing with the section of lattice_section, no fitted factor"),
    "membrane": (3e-2, "the same lattice section, w0/t = 10: Hencky's membrane with the lattice's in-plane nu"),
    "grains-on-beam": (1e-2, "at rest the contacts carry the grains' weight into the beam's supports (static to an "
                             "unbalanced ratio of 1e-5)"),
    "ball-on-member": (1e-9, "the static stop at an unbalanced ratio of 1e-12 leaves the contact force within a few "
                             "1e-12 of the weight, and delta ~ F^(2/3): 1e-9 is a hundred times that"),
}


def circle_props(radius: float) -> dict:
    """A, I (m^2, m^4) of the circular bond section of `radius` (m), EI, EA, G A / f_s."""
    A, I = math.pi * radius ** 2, math.pi * radius ** 4 / 4.0
    return {"A": A, "I": I, "EI": E * I, "EA": E * A, "GA_fs": G * A / FS}


def _static_simulation(tolerance: float = STATIC_TOLERANCE, every: int = 200) -> dict:
    return {"duration": 1e6, "damping": 0.8, "dt_safety": 0.9, "static_tolerance": tolerance}


def _bond(radius: float) -> dict:
    return {"young": E, "poisson": NU, "shear_form_factor": FS, "radius": radius}


def _node(bond_radius: float) -> dict:
    return {"node_mass": 1.0, "node_inertia": bond_radius ** 2}


def cantilever_data(length: float, diameter: float, bonds: int, tip_force=None, tip_moment=None,
                    every: int = 200) -> dict:
    """A planar cantilever along x, clamped at x = 0, loaded at its tip (dead loads, N and N m)."""
    rb = 0.5 * diameter
    loads = []
    if tip_force is not None:
        loads.append({"node_set": "beam.end", "kind": "force", "force": list(tip_force)})
    if tip_moment is not None:
        loads.append({"node_set": "beam.end", "kind": "moment", "moment": list(tip_moment)})
    return {
        "simulation": _static_simulation(),
        "bond": _bond(rb),
        "members": [{"name": "beam", "kind": "chain", "start": [0.0, 0.0, 0.0], "end": [length, 0.0, 0.0],
                     "bonds": bonds, **_node(rb)}],
        "supports": [{"node_set": "beam.start", "type": "clamped"}, {"node_set": "beam.all", "fixed": "zXY"}],
        "loads": loads,
        "records": [{"name": "tip_x", "kind": "node_displacement", "node_set": "beam.end", "axis": "x"},
                    {"name": "tip_y", "kind": "node_displacement", "node_set": "beam.end", "axis": "y"},
                    {"name": "tip_rotation", "kind": "node_rotation", "node_set": "beam.end", "axis": "z"},
                    {"name": "tip_root", "kind": "node_distance", "node_sets": ["beam.start", "beam.end"]},
                    {"name": "root_force", "kind": "reaction", "node_set": "beam.start", "axis": "y"}],
        "output": {"every": every},
    }


def _final(summary: dict, name: str) -> float:
    return summary["records"][name]["final"]


def _result(case: str, params: dict, value, closed_form, summary: dict, rel_error: float, **extra) -> dict:
    goal, why = GOALS[case]
    return {"case": case, **params, "value": value, "closed_form": closed_form, "rel_error": rel_error,
            "goal": goal, "goal_why": why, "pass": bool(rel_error <= goal), "bonds": len(summary["bonds"]),
            "steps": summary["steps"], "status": summary["status"], "wall_seconds": summary["wall_seconds"],
            "engine": summary["engine"], **extra}


# --- deep cantilever ----------------------------------------------------------------------------

def deep_cantilever(engine, slenderness: float = 5.0, bonds: int = 10, load_parameter: float = 1e-5, out=None) -> dict:
    """Tip deflection of a cantilever of L/d = slenderness under a tip load, over P L^3/(3 E I);
    closed form timoshenko_cantilever_tip_ratio (shear included, f_s = 10/9 as the bond's)."""
    L, d = 1.0, 1.0 / slenderness
    p = circle_props(0.5 * d)
    P = load_parameter * p["EI"] / L ** 2
    summary = engine.run(scene_from_dict(cantilever_data(L, d, bonds, tip_force=[0.0, -P, 0.0]),
                                         name="deep-cantilever"), out=out)
    value = -_final(summary, "tip_y") / (P * L ** 3 / (3.0 * p["EI"]))
    closed = cf.timoshenko_cantilever_tip_ratio(slenderness, NU, FS)
    return _result("deep-cantilever", {"slenderness": slenderness, "load_parameter": load_parameter}, value, closed,
                   summary, abs(value / closed - 1.0),
                   reaction_over_load=_final(summary, "root_force") / P)


# --- elastica --------------------------------------------------------------------------------------

def elastica(engine, alpha: float = 2.0, bonds: int = 20, slenderness: float = 40.0, out=None) -> dict:
    """Cantilever under a dead tip load P L^2/EI = alpha perpendicular to it: (drop, shortening) / L and
    tip rotation beside the inextensible elastica (elastica_tip) and Reissner's extensible, shearable
    beam of the same section (elastica_tip_reissner). Goal: drop and shortening within 0.005 L, rotation
    within 0.5 %, of the elastica."""
    L, d = 1.0, 1.0 / slenderness
    p = circle_props(0.5 * d)
    P = alpha * p["EI"] / L ** 2
    summary = engine.run(scene_from_dict(cantilever_data(L, d, bonds, tip_force=[0.0, -P, 0.0]), name="elastica"),
                         out=out)
    value = [-_final(summary, "tip_y") / L, -_final(summary, "tip_x") / L, -_final(summary, "tip_rotation")]
    closed = list(cf.elastica_tip(alpha))
    reissner = list(cf.elastica_tip_reissner(alpha, (d / L) ** 2 / 16.0, FS * (1.0 + NU) * (d / L) ** 2 / 8.0))
    errors = {"drop": abs(value[0] - closed[0]), "shortening": abs(value[1] - closed[1]),
              "rotation": abs(value[2] / closed[2] - 1.0)}
    # the three goals in one number: the L-errors over 0.005, the rotation's over 0.005
    rel = max(errors.values())
    return _result("elastica", {"alpha": alpha, "slenderness": slenderness}, value, closed, summary, rel,
                   errors=errors, closed_form_reissner=reissner,
                   rel_error_reissner=max(abs(value[0] - reissner[0]), abs(value[1] - reissner[1]),
                                          abs(value[2] / reissner[2] - 1.0)))


# --- roll-up ----------------------------------------------------------------------------------------

def roll_up(engine, bonds: int = 20, slenderness: float = 40.0, out=None) -> dict:
    """Cantilever under a tip moment M = 2 pi EI/L: it closes into a circle, the tip returns to the root.
    Value: tip distance from the root / L (closed form 0, rollup_tip(2 pi))."""
    L, d = 1.0, 1.0 / slenderness
    p = circle_props(0.5 * d)
    M = 2.0 * math.pi * p["EI"] / L
    data = cantilever_data(L, d, bonds, tip_moment=[0.0, 0.0, M])
    summary = engine.run(scene_from_dict(data, name="roll-up"), out=out)
    value = _final(summary, "tip_root") / L
    x, y, _ = cf.rollup_tip(2.0 * math.pi)
    closed = math.hypot(x, y)
    return _result("roll-up", {"slenderness": slenderness}, value, closed, summary, abs(value - closed),
                   tip_rotation=_final(summary, "tip_rotation"))


# --- portal frame -------------------------------------------------------------------------------------

def portal_data(k: float, bonds_per_member: int = 1) -> tuple[dict, float, dict]:
    """The portal's scene data, its load H (N) and the column section (circle_props)."""
    h = b = 1.0
    dc = h / 50.0 / max(1.0, k) ** 0.25
    db = dc * k ** 0.25
    pc = circle_props(0.5 * dc)
    H = 1e-5 * pc["EI"] / h ** 2
    data = {
        "simulation": _static_simulation(),
        "bond": _bond(0.5 * dc),
        "sections": [{"name": "beam", "radius": 0.5 * db}],
        "members": [{"name": "frame", "kind": "polyline", "points": [[0, 0, 0], [0, h, 0], [b, h, 0], [b, 0, 0]],
                     "bonds_per_segment": bonds_per_member, "segment_sections": ["bond", "beam", "bond"],
                     "node_mass": 1.0, "node_inertia": (0.5 * max(dc, db)) ** 2}],
        "supports": [{"node_set": "frame.point0", "type": "clamped"}, {"node_set": "frame.point3", "type": "clamped"},
                     {"node_set": "frame.all", "fixed": "zXY"}],
        "loads": [{"node_set": "frame.point1", "kind": "force", "force": [H, 0.0, 0.0]}],
        "records": [{"name": "sway", "kind": "node_displacement", "node_set": "frame.corners", "axis": "x"},
                    {"name": "base_left", "kind": "reaction", "node_set": "frame.point0", "axis": "x"},
                    {"name": "base_right", "kind": "reaction", "node_set": "frame.point3", "axis": "x"}],
        "output": {"every": 200},
    }
    return data, H, pc


def portal(engine, k: float = 1.0, bonds_per_member: int = 1, out=None) -> dict:
    """Fixed-base portal, columns h = 1 m, beam b = 1 m, I_b / I_c = k (so k = I_b h/(I_c b)), a horizontal
    force H at a top corner; sway (mean of the two top corners) over H h^3/(E I_c), closed form
    portal_sway_ratio(k). Members of L/d >= 50: the thicker of the two sections has d = 1/50 m."""
    data, H, pc = portal_data(k, bonds_per_member)
    h = 1.0
    summary = engine.run(scene_from_dict(data, name="portal"), out=out)
    value = _final(summary, "sway") / (H * h ** 3 / pc["EI"])
    closed = cf.portal_sway_ratio(k)
    return _result("portal", {"k": k}, value, closed, summary, abs(value / closed - 1.0),
                   base_shear_over_load=-(_final(summary, "base_left") + _final(summary, "base_right")) / H)


# --- pinched ring --------------------------------------------------------------------------------------

def ring_data(segments: int, R: float, d: float) -> dict:
    rb = 0.5 * d
    return {
        "simulation": _static_simulation(),
        "bond": _bond(rb),
        "members": [{"name": "ring", "kind": "ring", "centre": [0.0, 0.0, 0.0], "arc_radius": R, "bonds": segments,
                     **_node(rb)}],
        "supports": [{"node_set": "ring.all", "fixed": "zXY"}],
        "output": {"every": 200},
    }


def pinched_ring_data(segments: int, R: float, d: float, P: float) -> dict:
    """The ring pinched along x by two opposite forces P (N) at 0 and 180 deg, held by its symmetry
    (y fixed there, x at 90 and 270 deg), with the two diameters as records (m)."""
    data = ring_data(segments, R, d)
    data["supports"] += [{"node_set": "ring.start", "fixed": "y"}, {"node_set": "ring.half", "fixed": "y"},
                         {"node_set": "ring.quarter", "fixed": "x"}, {"node_set": "ring.three_quarter", "fixed": "x"}]
    data["loads"] = [{"node_set": "ring.start", "kind": "force", "force": [-P, 0.0, 0.0]},
                     {"node_set": "ring.half", "kind": "force", "force": [P, 0.0, 0.0]}]
    data["records"] = [{"name": "loaded", "kind": "node_distance", "node_sets": ["ring.start", "ring.half"]},
                       {"name": "across", "kind": "node_distance", "node_sets": ["ring.quarter", "ring.three_quarter"]}]
    return data


def ring(engine, segments: int = 64, radius_over_diameter: float = 10.0, out=None) -> dict:
    """Ring of N straight bonds pinched by two opposite loads P at angles 0 and 180 deg: (shortening of the
    loaded diameter, widening of the other) / (P R^3/EI), closed form ring_pinched with the axial and
    shear terms of the bond section. Symmetry supports: the loaded nodes roll along x, the nodes at 90 and
    270 deg along y (the ring's rigid motions, which the loads leave free, are held without a reaction)."""
    if segments % 4:
        raise ValueError(f"segments = {segments}: must be a multiple of 4 (nodes at 0, 90, 180, 270 deg)")
    R = 1.0
    d = R / radius_over_diameter
    p = circle_props(0.5 * d)
    P = 1e-5 * p["EI"] / R ** 2
    data = pinched_ring_data(segments, R, d, P)
    summary = engine.run(scene_from_dict(data, name="ring"), out=out)
    scale = P * R ** 3 / p["EI"]
    value = [(2.0 * R - _final(summary, "loaded")) / scale, (_final(summary, "across") - 2.0 * R) / scale]
    closed = list(cf.ring_pinched(R, p["EI"], p["EA"], p["GA_fs"]))
    rel = max(abs(v / c - 1.0) for v, c in zip(value, closed))
    return _result("ring", {"segments": segments, "radius_over_diameter": radius_over_diameter}, value, closed,
                   summary, rel)


# --- ring buckling under a follower line load ---------------------------------------------------------------

BUCKLING_LEVELS = (0.3, 0.45, 0.6)  # load levels q R^3/EI of the static solves of the Southwell plot
IMPERFECTION = 1e-3                 # relative amplitude of the oval (n = 2) imperfection of the node radii


def southwell_critical_load(load: np.ndarray, growth: np.ndarray) -> float:
    """Critical load from a Southwell plot: growth / load against growth is a line of slope 1 / q_cr
    (growth = a0 q/(q_cr - q) for an imperfection a0 of the buckling mode); least squares. Same unit as load."""
    load, growth = np.asarray(load, dtype=float), np.asarray(growth, dtype=float)
    slope, _ = np.polyfit(growth, growth / load, 1)
    return float(1.0 / slope)


def ring_buckling(engine, segments: int = 64, radius_over_diameter: float = 20.0, out=None) -> dict:
    """Critical follower line load of a ring over E I/R^3 (closed form 3, Levy 1884), by a stated rule: a
    ring with an oval imperfection (node radii R (1 + 1e-3 cos 2 theta)) is solved statically under the
    follower load q (N/m along the current normal, tbbm.reference.loads.follower_line_load_forces) at
    q R^3/EI = 0.3, 0.45, 0.6; the oval amplitude's growth (loaded minus the other diameter, less its
    initial value) against q gives q_cr by a Southwell plot (southwell_critical_load)."""
    R = 1.0
    d = R / radius_over_diameter
    p = circle_props(0.5 * d)
    growth, steps, wall = [], 0, 0.0
    summary = None
    for level in BUCKLING_LEVELS:
        data = ring_data(segments, R, d)
        data["members"][0]["imperfection"] = [IMPERFECTION, 2]
        data["supports"] += [{"node_set": "ring.start", "fixed": "y"}, {"node_set": "ring.half", "fixed": "y"},
                             {"node_set": "ring.quarter", "fixed": "x"},
                             {"node_set": "ring.three_quarter", "fixed": "x"}]
        data["loads"] = [{"node_set": "ring.all", "kind": "line", "value": level * p["EI"] / R ** 3}]
        data["records"] = [{"name": "a", "kind": "node_distance", "node_sets": ["ring.start", "ring.half"]},
                           {"name": "b", "kind": "node_distance", "node_sets": ["ring.quarter", "ring.three_quarter"]}]
        scene = scene_from_dict(data, name="ring-buckling")
        summary = engine.run(scene, out=None if out is None else f"{out}/q{level:g}")
        oval0 = 4.0 * IMPERFECTION * R
        growth.append(_final(summary, "a") - _final(summary, "b") - oval0)
        steps += summary["steps"]
        wall += summary["wall_seconds"]
    value = southwell_critical_load(np.array(BUCKLING_LEVELS), np.array(growth))
    closed = cf.ring_buckling_load(R, p["EI"], "follower") * R ** 3 / p["EI"]
    summary = dict(summary, steps=steps, wall_seconds=wall)
    return _result("ring-buckling", {"segments": segments, "radius_over_diameter": radius_over_diameter}, value,
                   closed, summary, abs(value / closed - 1.0), levels=list(BUCKLING_LEVELS),
                   oval_growth_over_R=[g / R for g in growth],
                   rule="Southwell plot of the oval growth of a 1e-3 imperfection at q R^3/EI = 0.3, 0.45, 0.6")


# --- cantilever vibration ---------------------------------------------------------------------------------

def cantilever_vibration(engine, slenderness: float = 20.0, bonds: int = 20, periods: float = 10.0, out=None) -> dict:
    """First bending frequency of a clamped-free beam, over timoshenko_cantilever_frequency.

    Mass model: node k carries the mass rho A h and the rotary inertia rho I h of its length of beam
    (h the bond length; half of each at the free tip; I the section's second moment, so the particle's
    moment of inertia is the slice's about the bending axis: rotary inertia included as in Timoshenko's
    beam). Started straight with a velocity field in the shape of a tip load's static deflection (its
    closed form, timoshenko_cantilever_tip_load_deflection: mostly the first mode), free, undamped; the
    frequency from the zero crossings of the tip deflection over `periods` periods (the time
    series every 10 steps: some 800 rows a period at L/d = 20, where a linearly interpolated crossing of a
    sine errs by far less than the goal)."""
    from tbbm.cases.verify import oscillation_frequency

    L, d, rho = 1.0, 1.0 / slenderness, 7850.0
    rb = 0.5 * d
    p = circle_props(rb)
    h = L / bonds
    f_ref = cf.timoshenko_cantilever_frequency(L, E, G, rho, p["A"], p["I"], 1.0 / FS)
    P = 1e-5 * p["EI"] / L ** 2
    data = cantilever_data(L, d, bonds)
    data["members"][0].update(node_mass=rho * p["A"] * h, node_inertia=rho * p["I"] * h)
    data["simulation"] = {"duration": periods / f_ref, "dt_safety": 0.5}
    data["output"] = {"every": 10, "track": [bonds]}
    data["records"] = []  # the static case's tip records: nothing here reads them
    scene = scene_from_dict(data, name="cantilever-vibration")
    # the nodes' static deflection under the tip load P in -y (exact at a chain's nodes, as the deep
    # cantilever's tip shows to 2e-9)
    shape = np.zeros_like(scene.pos)
    shape[:, 1] = -cf.timoshenko_cantilever_tip_load_deflection(scene.pos[:, 0], L, P, p["EI"], p["GA_fs"])
    scene.mass[-1] *= 0.5  # the free tip carries half a bond length of beam
    scene.inertia[-1] *= 0.5
    # bonds are created stress-free at the start positions, so the first-mode content comes as a
    # velocity field in the shape of the static deflection, from the straight beam
    omega = 2.0 * math.pi * f_ref
    scene.velocity = shape * omega
    summary = engine.run(scene, out=out)
    series = summary["_timeseries"]
    frequency = oscillation_frequency(series.column("time"), series.column(f"y_{bonds}"))
    return _result("cantilever-vibration", {"slenderness": slenderness}, frequency / f_ref, 1.0, summary,
                   abs(frequency / f_ref - 1.0), frequency_hz=frequency, closed_form_hz=f_ref,
                   mass_model="node mass rho A h, rotary inertia rho I h (half at the tip)")


# --- grains on a beam ---------------------------------------------------------------------------------------

#: the grains' and the beam's data of grains_on_beam_data (SI units): steel balls on a steel beam
GRAIN_RADIUS, DENSITY, GRAVITY = 0.04, 7850.0, 9.81


def grains_on_beam_data(grains: int = 5, bonds: int = 20) -> dict:
    """A steel beam clamped at both ends (L = 1 m along x, section radius 0.01 m, `bonds` bonds, node
    particles touching their neighbours) with a row of `grains` unbonded steel balls of radius 0.04 m
    touching each other above its middle, 1 mm above it; everything under its weight (9.81 m/s^2 down z,
    a self_weight load on every particle); motion in the xz plane (y and the rotations about x and z
    blocked). Contacts on: the balls touch the beam's particles and each other by Hertz-Mindlin (none
    inside the beam); non-viscous damping 0.8 until static (unbalanced ratio 1e-5). Records: the two
    supports' vertical reactions (each and summed) and the beam's mid-span deflection."""
    L, rb = 1.0, 0.01
    h = L / bonds
    r, gap = GRAIN_RADIUS, 1e-3
    particles = [{"pos": [0.5 * L + (k - 0.5 * (grains - 1)) * 2.0 * r, 0.0, 0.5 * h + r + gap], "radius": r,
                  "fixed": "yXZ"} for k in range(grains)]
    return {
        "simulation": {"duration": 1e6, "damping": 0.8, "dt_safety": 0.5, "static_tolerance": 1e-5,
                       "contacts": "on"},
        "bond": {**_bond(rb), "pairs": []},  # the balls are not bonded to each other
        "particle_material": {"young": 1e8, "poisson": 0.3, "density": DENSITY, "friction": 0.5,
                              "restitution": 0.5},
        "particles": particles,
        "members": [{"name": "beam", "kind": "chain", "start": [0.0, 0.0, 0.0], "end": [L, 0.0, 0.0], "bonds": bonds,
                     "particle_radius": 0.5 * h}],
        "node_sets": [{"name": "mid", "member": "beam", "indices": [bonds // 2]},
                      {"name": "ends", "member": "beam", "indices": [0, bonds]},
                      {"name": "everything", "box_min": [-1.0, -1.0, -1.0], "box_max": [2.0, 1.0, 2.0]}],
        # the weight as a dead load, damped with the other loads: gravity left out of the damping (YADE's
        # dampGravity=False) leaves the damped bond forces that carry it ringing, never static
        "loads": [{"node_set": "everything", "kind": "self_weight", "gravity": [0.0, 0.0, -GRAVITY]}],
        "supports": [{"node_set": "beam.start", "type": "clamped"}, {"node_set": "beam.end", "type": "clamped"},
                     {"node_set": "beam.all", "fixed": "yXZ"}],
        "records": [{"name": "left", "kind": "reaction", "node_set": "beam.start", "axis": "z"},
                    {"name": "right", "kind": "reaction", "node_set": "beam.end", "axis": "z"},
                    {"name": "supports", "kind": "reaction", "node_set": "ends", "axis": "z"},
                    {"name": "sag", "kind": "node_displacement", "node_set": "mid", "axis": "z"}],
        "output": {"every": 500},
    }


def grains_on_beam(engine, grains: int = 5, out=None) -> dict:
    """The grains' weight as the supports feel it: (sum of the supports' vertical reactions - the beam's
    own weight) / the grains' weight, 1 once the balls rest on the beam and their contacts carry their
    weight into the structure (the beam's weight includes its support nodes'). Extras: both weights (N),
    the mid-span sag (m), whether every ball ended above the beam."""
    scene = scene_from_dict(grains_on_beam_data(grains), name="grains-on-beam")
    summary = engine.run(scene, out=out)
    grain_weight = float(np.sum(scene.mass[:grains])) * GRAVITY
    beam_weight = float(np.sum(scene.mass[grains:])) * GRAVITY
    carried = _final(summary, "supports") - beam_weight
    heights = [p["pos"][2] for p in summary["particles"][:grains]]
    return _result("grains-on-beam", {"grains": grains}, carried / grain_weight, 1.0, summary,
                   abs(carried / grain_weight - 1.0), grain_weight_newton=grain_weight,
                   beam_weight_newton=beam_weight, sag_m=_final(summary, "sag"),
                   grains_above_beam=bool(min(heights) > 0.0))


# --- a ball on a member of another contact material -----------------------------------------------------

#: the ball's [particle_material] and the pad member's own contact material of ball_on_member_data
BALL_MATERIAL = {"young": 1e8, "poisson": 0.3, "density": 2650.0, "friction": 0.5, "restitution": 0.5}
PAD_MATERIAL = {"contact_young": 1e7, "contact_poisson": 0.45, "friction": 0.8, "restitution": 0.3}


def ball_on_member_data(ball_radius: float = 0.04, node_radius: float = 0.025) -> dict:
    """A ball of [particle_material] (a stiff grain, E = 1e8 Pa, nu = 0.3) resting under its weight on the
    middle node of a clamped three-node member with its own contact material (a rubber pad, E = 1e7 Pa,
    nu = 0.45): the ball starts 0.1 mm above it, only its vertical motion free (x, y and the rotations
    blocked), damped until static (unbalanced ratio 1e-12). Records: the distance of the two centres."""
    h = 2.0 * node_radius  # the member's nodes touch their neighbours, never the ball
    return {
        "simulation": {"duration": 1e6, "damping": 0.8, "dt_safety": 0.5, "static_tolerance": 1e-12,
                       "contacts": "on"},
        "bond": {**_bond(0.01), "pairs": []},
        "particle_material": dict(BALL_MATERIAL),
        "particles": [{"pos": [0.0, 0.0, node_radius + ball_radius + 1e-4], "radius": ball_radius,
                       "fixed": "xyXYZ"}],
        "members": [{"name": "pad", "kind": "chain", "start": [-h, 0.0, 0.0], "end": [h, 0.0, 0.0], "bonds": 2,
                     "particle_radius": node_radius, **_node(0.01), **PAD_MATERIAL}],
        "node_sets": [{"name": "ball", "indices": [0]}],
        "loads": [{"node_set": "ball", "kind": "self_weight", "gravity": [0.0, 0.0, -GRAVITY]}],
        "supports": [{"node_set": "pad.all", "type": "clamped"}],
        "records": [{"name": "distance", "kind": "node_distance", "node_sets": ["ball", "pad.centre"]}],
        "output": {"every": 200},
    }


def ball_on_member_impact_data() -> dict:
    """The ball of ball_on_member_data thrown at the pad (1.5 m/s along x, 0.2 m/s down, spin about y free),
    undamped, weightless, 1000 steps: it slides over the middle node while it bounces, so the pair's friction,
    restitution and rolling friction (the pad's 0.05 against the ball's 0.1) all act; for the engines' comparison."""
    d = ball_on_member_data()
    d["simulation"] = {"steps": 1000, "dt_safety": 0.5, "contacts": "on"}
    d["particle_material"]["rolling_friction"] = 0.1
    d["members"][0]["rolling_friction"] = 0.05
    d["particles"][0]["pos"][0] = -0.009  # mid-impact above the node, clear of its neighbours
    d["particles"][0].update({"fixed": "yXZ", "velocity": [1.5, 0.0, -0.2]})
    for key in ("loads", "node_sets", "records"):
        del d[key]
    return d


def ball_on_member_closed_form(scene) -> dict:
    """Hertz's static overlap of the ball (particle 0) on the pad's middle node: delta = (3 W/(4 E* sqrt(R*)))^(2/3),
    E* of the two materials (1/E* = (1 - nu_b^2)/E_b + (1 - nu_p^2)/E_p) and, for comparison, what one
    material (the ball's, on both sides) would give."""
    b, p = BALL_MATERIAL, PAD_MATERIAL
    e_mixed = 1.0 / ((1.0 - b["poisson"] ** 2) / b["young"] + (1.0 - p["contact_poisson"] ** 2) / p["contact_young"])
    e_one = b["young"] / (2.0 * (1.0 - b["poisson"] ** 2))
    ball, node = float(scene.radius[0]), float(scene.radius[1])
    r_star = ball * node / (ball + node)
    weight = float(scene.mass[0]) * GRAVITY
    delta = lambda e_star: (3.0 * weight / (4.0 * e_star * math.sqrt(r_star))) ** (2.0 / 3.0)  # noqa: E731
    return {"weight": weight, "e_star": e_mixed, "r_star": r_star, "delta": delta(e_mixed),
            "delta_one_material": delta(e_one), "touch": ball + node}


def ball_on_member(engine, out=None) -> dict:
    """The ball's static overlap on a member of another contact material, over Hertz's with the two-material
    E* (1 in closed form). Extras: the overlap (m), E* (Pa), and the overlap one material would give."""
    scene = scene_from_dict(ball_on_member_data(), name="ball-on-member")
    summary = engine.run(scene, out=out)
    cf_ = ball_on_member_closed_form(scene)
    delta = cf_["touch"] - _final(summary, "distance")
    return _result("ball-on-member", {}, delta / cf_["delta"], 1.0, summary, abs(delta / cf_["delta"] - 1.0),
                   overlap_m=delta, closed_form_overlap_m=cf_["delta"], e_star_pa=cf_["e_star"],
                   one_material_overlap_m=cf_["delta_one_material"])


# --- running a case by name ------------------------------------------------------------------------------

#: case -> (function, {parameter: (default, lowest, highest or None)}) for `tbbm verify structure`
PARAMETERS = {
    "deep-cantilever": {"slenderness": (5.0, 0.5, None), "bonds": (10, 10, None)},
    "elastica": {"alpha": (2.0, 0.5, 20.0), "bonds": (20, 20, None), "slenderness": (40.0, 40.0, None)},
    "portal": {"k": (1.0, 0.1, 10.0)},
    "ring": {"segments": (64, 64, None)},
    "roll-up": {"bonds": (20, 4, None), "slenderness": (40.0, 10.0, None)},
    "cantilever-vibration": {"slenderness": (20.0, 2.0, None), "bonds": (20, 20, None)},
    "ring-buckling": {"segments": (64, 64, None)},
    "plate": {"shape": ("square-ss", None, None)},
    "membrane": {"shape": ("circle", None, None)},
    "grains-on-beam": {"grains": (5, 1, 9)},
    "ball-on-member": {},
}


def run_case(engine, case: str, out=None, **given) -> dict:
    """Run one case with the parameters given (None: the default); a parameter the case does not take, or
    out of its range, raises SceneError naming the option."""
    from tbbm.scene import SceneError

    if case not in PARAMETERS:
        raise SceneError("--case", case, f"must be one of {', '.join(CASES)}")
    known = PARAMETERS[case]
    params = {}
    for name, value in given.items():
        if value is None:
            continue
        if name not in known:
            raise SceneError(f"--{name}", value, f"is not a parameter of case {case!r} (its: "
                             f"{', '.join('--' + k for k in known) or 'none'})")
        default, low, high = known[name]
        if name == "shape":
            shapes = PLATE_SHAPES if case == "plate" else ("circle",)
            if value not in shapes:
                raise SceneError("--shape", value, f"case {case!r} takes one of {', '.join(shapes)}")
        elif value < low or (high is not None and value > high):
            span = f">= {low}" if high is None else f"in [{low}, {high}]"
            raise SceneError(f"--{name}", value, f"case {case!r} takes {span} (its goal holds there)")
        params[name] = value
    if case == "ring" or case == "ring-buckling":
        if params.get("segments", 64) % 4:
            raise SceneError("--segments", params["segments"], "must be a multiple of 4")
    function = {"deep-cantilever": deep_cantilever, "elastica": elastica, "portal": portal, "ring": ring,
                "roll-up": roll_up, "cantilever-vibration": cantilever_vibration,
                "ring-buckling": ring_buckling, "plate": plate, "membrane": membrane,
                "grains-on-beam": grains_on_beam, "ball-on-member": ball_on_member}[case]
    return function(engine, out=out, **params)


def format_result(r: dict) -> str:
    """One line: case, parameters, value against the closed form, error against the goal."""
    skip = {"case", "value", "closed_form", "rel_error", "goal", "goal_why", "pass", "bonds", "steps", "status",
            "wall_seconds", "engine"}
    params = ", ".join(f"{k} = {v:g}" if not isinstance(v, str) else f"{k} = {v}" for k, v in r.items()
                       if k not in skip and isinstance(v, (int, float, str)) and not isinstance(v, bool)
                       and k not in ("rule", "mass_model"))

    def show(v):
        return "[" + ", ".join(f"{x:.6g}" for x in v) + "]" if isinstance(v, list) else f"{v:.8g}"

    return (f"{r['engine']}: structure {r['case']} ({params}): {show(r['value'])} against {show(r['closed_form'])}, "
            f"error {r['rel_error']:.3g} (goal {r['goal']:g}), {r['bonds']} bonds, {r['steps']} steps, "
            f"{r['wall_seconds']:.1f} s: {'pass' if r['pass'] else 'FAIL'}")


#: the structure cases of `tbbm demo`, per engine that runs structures: every case on YADE and on LIGGGHTS
#: (seconds each); on the NumPy reference the quick ones
#: (about 1 ms a step: the others take minutes each)
DEMO_CASES = {
    "yade": [(c, {}) for c in CASES] + [("plate", {"shape": "circle-clamped"}), ("plate", {"shape": "circle-ss"})],
    "liggghts": [(c, {}) for c in CASES] + [("plate", {"shape": "circle-clamped"}), ("plate", {"shape": "circle-ss"})],
    "reference": [("deep-cantilever", {}), ("portal", {}), ("ring", {}), ("plate", {}), ("membrane", {})],
}


def demo_table_header() -> str:
    return f"{'engine':<10} {'structure':<34} {'value':<27} {'closed form':<27} {'error':<9} {'goal':<7} pass"


def demo_table_row(r: dict) -> str:
    """One row of the demo's structures table."""
    label = r["case"] + "".join(f" {k}={r[k]:g}" if not isinstance(r[k], str) else f" {k}={r[k]}"
                                for k in PARAMETERS[r["case"]] if k in r and k not in ("bonds",))

    def show(v):
        return ", ".join(f"{x:.5g}" for x in v) if isinstance(v, list) else f"{v:.6g}"

    return (f"{r['engine']:<10} {label:<34} {show(r['value']):<27} {show(r['closed_form']):<27} "
            f"{r['rel_error']:<9.2g} {r['goal']:<7g} {'yes' if r['pass'] else 'NO'}")


# --- scene files -------------------------------------------------------------------------------------------

def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(float(v))
    return str(v)


def scene_text(data: dict, comment: str) -> str:
    """TOML text of a scene dict (tables, then arrays of tables), with a comment block on top."""
    lines = [f"# {ln}" if ln else "#" for ln in comment.splitlines()] + [""]
    for section, body in data.items():
        tables = body if isinstance(body, list) else [body]
        for table in tables:
            lines.append(f"[[{section}]]" if isinstance(body, list) else f"[{section}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
            lines.append("")
    return "\n".join(lines)


def structure_scenes() -> dict:
    """name -> TOML text of scenes/structures/: each working static case at its table parameters, with
    [[expect]] entries on its records from the closed form and the goal's tolerance."""
    scenes = {}
    # deep cantilever, L/d = 5
    L, d = 1.0, 0.2
    p = circle_props(0.5 * d)
    P = 1e-5 * p["EI"]
    data = cantilever_data(L, d, 10, tip_force=[0.0, -P, 0.0])
    ratio = cf.timoshenko_cantilever_tip_ratio(5.0, NU, FS)
    data["expect"] = [{"quantity": "records.tip_y.final", "value": -ratio * P * L ** 3 / (3 * p["EI"]),
                       "rel_tol": 1e-6, "why": "timoshenko_cantilever_tip_ratio(5, 0.3, 10/9) x P L^3/3EI: a Timoshenko "
                       "bond is exact for a straight member under end loads, shear included"},
                      {"quantity": "records.root_force.final", "value": P, "rel_tol": 1e-6,
                       "why": "the clamp's reaction balances the tip load"}]
    scenes["deep-cantilever"] = scene_text(data, "Deep cantilever, L/d = 5, 10 bonds, tip load P L^2/EI = 1e-5 "
                                           "(tbbm verify structure --case deep-cantilever --slenderness 5).")
    # elastica, alpha = 2
    d = 1.0 / 40.0
    p = circle_props(0.5 * d)
    alpha = 2.0
    data = cantilever_data(1.0, d, 20, tip_force=[0.0, -alpha * p["EI"], 0.0])
    drop, shortening, rotation = cf.elastica_tip(alpha)
    data["expect"] = [{"quantity": "records.tip_y.final", "value": -drop, "abs_tol": 0.005,
                       "why": "elastica_tip(2): drop within 0.005 L"},
                      {"quantity": "records.tip_x.final", "value": -shortening, "abs_tol": 0.005,
                       "why": "elastica_tip(2): shortening within 0.005 L"},
                      {"quantity": "records.tip_rotation.final", "value": -rotation, "rel_tol": 0.005,
                       "why": "elastica_tip(2): tip rotation within 0.5 %"}]
    scenes["elastica"] = scene_text(data, "Elastica: cantilever, L/d = 40, 20 bonds, dead tip load P L^2/EI = 2 "
                                    "(tbbm verify structure --case elastica --alpha 2).\nslow: 85,000 steps, 1.5 min on the reference")
    # roll-up
    data = cantilever_data(1.0, d, 20, tip_moment=[0.0, 0.0, 2.0 * math.pi * p["EI"]])
    data["expect"] = [{"quantity": "records.tip_root.final", "value": 0.0, "abs_tol": 0.01,
                       "why": "rollup_tip(2 pi): the tip closes the circle on the root, within 1 % of L"}]
    scenes["roll-up"] = scene_text(data, "Roll-up: cantilever, L/d = 40, 20 bonds, tip moment 2 pi EI/L "
                                   "(tbbm verify structure --case roll-up).\nslow: 28,000 steps, 40 s on the reference")
    # portal, k = 1
    data, H, pc = portal_data(1.0)
    data["expect"] = [{"quantity": "records.sway.final", "value": cf.portal_sway_ratio(1.0) * H / pc["EI"],
                       "rel_tol": 0.005, "why": "portal_sway_ratio(1) x H h^3/(E I_c): members of L/d >= 50"},
                      {"quantity": "records.base_left.final", "value": -0.5 * H, "rel_tol": 0.01,
                       "why": "each base takes half the storey shear (antisymmetry), within the axial strains"}]
    scenes["portal"] = scene_text(data, "Portal frame, k = I_b h/(I_c b) = 1, fixed bases, horizontal force at a "
                                  "top corner (tbbm verify structure --case portal --k 1).")
    # pinched ring
    R, d = 1.0, 0.1
    p = circle_props(0.5 * d)
    P = 1e-5 * p["EI"]
    data = pinched_ring_data(64, R, d, P)
    short, wide = cf.ring_pinched(R, p["EI"], p["EA"], p["GA_fs"])
    scale = P * R ** 3 / p["EI"]
    data["expect"] = [{"quantity": "records.loaded.final", "value": 2 * R - short * scale, "abs_tol": 0.005 * short * scale,
                       "why": "ring_pinched with axial and shear terms: shortening within 0.5 %"},
                      {"quantity": "records.across.final", "value": 2 * R + wide * scale, "abs_tol": 0.005 * wide * scale,
                       "why": "ring_pinched with axial and shear terms: widening within 0.5 %"}]
    pdata, q, sec = plate_data("square-ss")
    w = cf.plate_centre_deflection("square_simply_supported", sec["nu_bending"]) * q / sec["D"]
    pdata["expect"] = [{"quantity": "records.w.final", "value": -w, "rel_tol": 0.05,
                        "why": "Navier's centre deflection x q a^4/D, D of the lattice section (docs/structures.md): "
                        "within 5 %"}]
    scenes["plate-square-ss"] = scene_text(pdata, "Simply supported square plate: a triangular lattice of a/6 spacing, "
                                           "t = a/100, uniform pressure\n(tbbm verify structure --case plate --shape "
                                           "square-ss).\nslow: 22,000 steps, 70 s on the reference")
    mdata, q, Et, nu_l = membrane_data()
    w0 = cf.hencky_membrane_centre(nu_l) * (q / Et) ** (1.0 / 3.0)
    mdata["expect"] = [{"quantity": "records.w.final", "value": -w0, "rel_tol": 0.03,
                        "why": "hencky_membrane_centre(nu of the lattice) x a (q a/E t)^(1/3), E t and nu of the lattice "
                        "(docs/structures.md), w0/t = 10.5: within 3 %"}]
    scenes["membrane"] = scene_text(mdata, "Clamped circular membrane (Hencky): a triangular lattice of a/6 spacing, "
                                    "t = a/100, w0/t = 10.5\n(tbbm verify structure --case membrane).")
    gdata = grains_on_beam_data(5)
    probe = scene_from_dict(gdata)
    grain_weight, total = float(np.sum(probe.mass[:5])) * GRAVITY, float(np.sum(probe.mass)) * GRAVITY
    gdata["expect"] = [{"quantity": "records.supports.final", "value": total, "abs_tol": 0.01 * grain_weight,
                        "why": "at rest the supports carry the beam's weight and, through the contacts, the balls' "
                        "(within 1 % of the balls' weight)"}]
    scenes["grains-on-beam"] = scene_text(gdata, "Five steel balls resting on a clamped-clamped steel beam: the "
                                          "structure next to grains\n(tbbm verify structure --case grains-on-beam).")
    # ring under a follower line load (hydrostatic), far below buckling: the discrete model's exact answer
    R, d, n = 1.0, 0.1, 16
    p = circle_props(0.5 * d)
    q = 1e-5 * p["EA"] / R
    hdata = ring_data(n, R, d)
    hdata["supports"] += [{"node_set": "ring.start", "fixed": "y"}, {"node_set": "ring.half", "fixed": "y"},
                          {"node_set": "ring.quarter", "fixed": "x"}, {"node_set": "ring.three_quarter", "fixed": "x"}]
    hdata["loads"] = [{"node_set": "ring.all", "kind": "line", "value": q}]
    hdata["records"] = [{"name": "diameter", "kind": "node_distance", "node_sets": ["ring.start", "ring.half"]}]
    shrunk = 2 * cf.polygon_ring_radius_under_pressure(R, q, p["EA"], n)
    hdata["expect"] = [{"quantity": "records.diameter.final", "value": shrunk, "abs_tol": 1e-6 * (2 * R - shrunk),
                        "why": "polygon_ring_radius_under_pressure: the sides shorten by the hoop force q R' cos(pi/N); "
                        "exact for the discrete ring, held to 1e-6 of the shrinkage (measured 2.4e-9: the round-off of 1 m coordinates "
                        "and the static stop)"}]
    scenes["ring-pressure"] = scene_text(hdata, "Ring of 16 bonds under a follower line load q R/(E A) = 1e-5 "
                                         "(hydrostatic pressure, about 1/190 of buckling):\nthe diameter shrinks by exactly "
                                         "the hoop strain of the discrete ring.")
    bdata = ball_on_member_data()
    bcf = ball_on_member_closed_form(scene_from_dict(bdata))
    bdata["expect"] = [{"quantity": "records.distance.final", "value": bcf["touch"] - bcf["delta"],
                        "abs_tol": 1e-9 * bcf["delta"],
                        "why": "Hertz's static overlap (3 W/(4 E* sqrt(R*)))^(2/3) with the two materials' E* "
                        "(1/E* = (1 - nu_b^2)/E_b + (1 - nu_p^2)/E_p), within 1e-9 of it (static to 1e-12)"}]
    scenes["ball-on-member"] = scene_text(bdata, "A ball resting on a clamped member of another contact material "
                                          "(a grain on a rubber pad):\nthe member's own contact material "
                                          "(tbbm verify structure --case ball-on-member).")
    scenes["ring"] = scene_text(data, "Pinched ring, 64 bonds, R/d = 10, two opposite loads "
                                "(tbbm verify structure --case ring).\nslow: 18,600 steps, 40 s on the reference")
    return scenes


# --- plates: the lattice section ---------------------------------------------------------------------------

def lattice_section(E_plate: float, nu_plate: float, t: float, spacing: float, nu_bond: float = NU) -> dict:
    """Bond section of a triangular lattice of spacing s (m) that bends with the plate's D = E t^3/(12 (1 - nu^2))
    and stretches with its C = E t/(1 - nu^2) (docs/structures.md, "Lattice section", derived for slender
    bonds). Under a uniform curvature kappa (strain eps) the lattice deforms affinely (a Bravais lattice; nodal
    rotations the slopes), each bond bends at n.kappa.n and twists at t.kappa.n with no shear force, and with
    sum over the three directions n n n n = (3/8)(dd + dd + dd):
        bending: D = (sqrt 3/(4 s)) (3 E_b I + G_b J),  nu_bending = (E_b I - G_b J)/(3 E_b I + G_b J),
        in-plane (K2 << K1): C = (3 sqrt 3/4) E_b A/s,  nu_in-plane = 1/3.
    D/C = t^2/12 fixes the radius, r_b = t / sqrt(3 + 1/(1 + nu_b)) (J = 2 I, G_b J = E_b I/(1 + nu_b)), and C the
    modulus E_b. Returns radius, young (E_b), poisson (nu_b), D, C and the lattice's own Poisson's ratios."""
    D = E_plate * t ** 3 / (12.0 * (1.0 - nu_plate ** 2))
    C = E_plate * t / (1.0 - nu_plate ** 2)
    gj_over_ei = 1.0 / (1.0 + nu_bond)
    r = t / math.sqrt(3.0 + gj_over_ei)
    A = math.pi * r * r
    E_b = 4.0 * C * spacing / (3.0 * math.sqrt(3.0) * A)
    return {"radius": r, "young": E_b, "poisson": nu_bond, "D": D, "C": C,
            "nu_bending": (1.0 - gj_over_ei) / (3.0 + gj_over_ei), "nu_in_plane": 1.0 / 3.0}


PLATE_SHAPES = {"square-ss": "square_simply_supported", "circle-clamped": "circle_clamped",
                "circle-ss": "circle_simply_supported"}


def plate_data(shape: str = "square-ss", divisions: int = 6, a_over_t: float = 100.0) -> tuple:
    """The plate's scene data, its pressure q (Pa) and the lattice section (lattice_section)."""
    a = 1.0
    t = a / a_over_t
    s = a / divisions
    sec = lattice_section(E, NU, t, s)
    q = 1e-3 * t * sec["D"] / a ** 4 / 0.01  # w ~ 1e-3 t: small deflection
    if shape == "square-ss":
        member = {"surface": "rectangle", "size": [a, a]}
        support = {"node_set": "plate.edge", "type": "pinned"}
    else:
        member = {"surface": "disc", "surface_radius": a}
        support = {"node_set": "plate.edge", "type": "clamped" if shape == "circle-clamped" else "pinned"}
    data = {
        "simulation": _static_simulation(),
        "bond": {"young": sec["young"], "poisson": sec["poisson"], "shear_form_factor": FS, "radius": sec["radius"]},
        # a bond along the edge stands for half a strip of plate: half the modulus (half of K1..K6)
        "sections": [{"name": "edge", "young": 0.5 * sec["young"]}],
        "members": [{"name": "plate", "kind": "lattice", "spacing": s, "centre": [0.0, 0.0, 0.0], **member,
                     "edge_section": "edge",
                     "node_mass": 1.0, "node_inertia": sec["radius"] ** 2}],
        "supports": [support],
        "loads": [{"node_set": "plate.all", "kind": "pressure", "value": -q}],
        "records": [{"name": "w", "kind": "node_displacement", "node_set": "plate.centre", "axis": "z"}],
        "output": {"every": 200},
    }
    return data, q, sec


def plate(engine, shape: str = "square-ss", divisions: int | None = None, a_over_t: float = 100.0, out=None) -> dict:
    """Centre deflection of a plate under a uniform (follower) pressure q, over q a^4/D, against
    plate_centre_deflection(shape, the lattice's bending Poisson's ratio); a = side (square) or radius
    (circle); a triangular lattice of spacing a/divisions with lattice_section's bonds (default 6 for the
    square, 10 for the circles, whose ring lattice needs it for the goal)."""
    a = 1.0
    if divisions is None:
        divisions = 6 if shape == "square-ss" else 10
    data, q, sec = plate_data(shape, divisions, a_over_t)
    summary = engine.run(scene_from_dict(data, name=f"plate-{shape}"), out=out)
    value = -_final(summary, "w") / (q * a ** 4 / sec["D"])
    closed = cf.plate_centre_deflection(PLATE_SHAPES[shape], sec["nu_bending"])
    return _result("plate", {"shape": shape, "divisions": divisions, "a_over_t": a_over_t}, value, closed, summary,
                   abs(value / closed - 1.0), lattice=sec)


def lattice_in_plane(young: float, poisson: float, radius: float, spacing: float,
                     shear_form_factor: float = FS) -> dict:
    """The in-plane constants of a regular triangular lattice of one bond section (docs/structures.md,
    "Lattice section", K2 kept): C = (sqrt 3/4)(3 K1 + K2) (N/m), nu = (K1 - K2)/(3 K1 + K2) and the
    membrane stiffness E t = C (1 - nu^2) (N/m)."""
    from tbbm.reference.bond import bond_stiffness_terms

    K1, K2 = bond_stiffness_terms(young, poisson, shear_form_factor, np.array([radius]), np.array([spacing]))[0, :2]
    C = math.sqrt(3.0) / 4.0 * (3.0 * K1 + K2)
    nu = (K1 - K2) / (3.0 * K1 + K2)
    return {"C": float(C), "nu": float(nu), "Et": float(C * (1.0 - nu ** 2))}


def membrane_data(divisions: int = 6, a_over_t: float = 100.0, w0_over_t: float = 10.5) -> tuple:
    """The membrane's scene data, its pressure q (Pa), the lattice's E t (N/m) and in-plane Poisson's ratio."""
    a = 1.0
    t = a / a_over_t
    s = a / divisions
    sec = lattice_section(E, NU, t, s)
    lat = lattice_in_plane(sec["young"], sec["poisson"], sec["radius"], s)
    nu_l, Et = lat["nu"], lat["Et"]
    w_target = w0_over_t * t
    q = Et / a * (w_target / (a * cf.hencky_membrane_centre(nu_l))) ** 3
    data = {
        "simulation": _static_simulation(),
        "bond": {"young": sec["young"], "poisson": sec["poisson"], "shear_form_factor": FS, "radius": sec["radius"]},
        "sections": [{"name": "edge", "young": 0.5 * sec["young"]}],
        "members": [{"name": "plate", "kind": "lattice", "surface": "disc", "surface_radius": a, "spacing": s,
                     "centre": [0.0, 0.0, 0.0], "edge_section": "edge", "node_mass": 1.0,
                     "node_inertia": sec["radius"] ** 2}],
        "supports": [{"node_set": "plate.edge", "type": "clamped"}],
        "loads": [{"node_set": "plate.all", "kind": "pressure", "value": -q}],
        "records": [{"name": "w", "kind": "node_displacement", "node_set": "plate.centre", "axis": "z"}],
        "output": {"every": 200},
    }
    return data, q, Et, nu_l


def membrane(engine, shape: str = "circle", divisions: int = 6, a_over_t: float = 100.0, w0_over_t: float = 10.5,
             out=None) -> dict:
    """Centre deflection of a clamped circular lattice under a large follower pressure, over
    a (q a/(E t))^(1/3), against hencky_membrane_centre(nu of the lattice in plane); E t of the lattice
    C (1 - nu^2) with C = (sqrt 3/4)(3 K1 + K2) and nu = (K1 - K2)/(3 K1 + K2) (docs/structures.md). The
    pressure is chosen for w0/t = w0_over_t by Hencky's value (dead at once; damped relaxation)."""
    if shape != "circle":
        raise ValueError(f"shape = {shape!r}: the membrane case is a circle")
    a = 1.0
    data, q, Et, nu_l = membrane_data(divisions, a_over_t, w0_over_t)
    summary = engine.run(scene_from_dict(data, name="membrane"), out=out)
    value = -_final(summary, "w") / (a * (q * a / Et) ** (1.0 / 3.0))
    t = a / a_over_t
    closed = cf.hencky_membrane_centre(nu_l)
    return _result("membrane", {"shape": shape, "divisions": divisions, "a_over_t": a_over_t,
                                "w0_over_t": -_final(summary, "w") / t}, value, closed, summary,
                   abs(value / closed - 1.0), nu_lattice=nu_l, Et_lattice=Et)
