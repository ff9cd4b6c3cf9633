"""Scene files: one TOML description of particles, bonds, loads and settings, run by every engine.

The schema below is the single source of the key table in docs/scene-format.md
(``tbbm scene-doc`` prints it). Loading validates every key before anything is simulated or
written; a bad key or value raises :class:`SceneError` naming it.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from tbbm.harness.records import radial_distance
from tbbm.reference.strengths import nominal_cov_for_realised


class SceneError(ValueError):
    """A scene key has a bad value: the message names the key and the value."""

    def __init__(self, key: str, value: Any, why: str):
        self.key, self.value, self.why = key, value, why
        super().__init__(f"{key} = {value!r}: {why}")


@dataclass(frozen=True)
class Key:
    name: str
    kind: str          # float, int, str, bool, vec3, strength, floats, pairs, dt
    default: Any
    unit: str
    meaning: str
    check: Callable[[Any], str | None] | None = None


def _positive(v):
    return None if v > 0 else "must be > 0"


def _non_negative(v):
    return None if v >= 0 else "must be >= 0"


def _all_positive(values):
    return None if all(v > 0 for v in values) else "must all be > 0"


def _poisson(v):
    return None if 0 <= v < 0.5 else "must be in [0, 0.5)"


def _at_least_one(v):
    return None if v >= 1 else "must be >= 1"


def _unit_interval(v):
    return None if 0 <= v < 1 else "must be in [0, 1)"


def _restitution(v):
    return None if 0 < v <= 1 else "must be in (0, 1]"


def _one_of(*choices):
    return lambda v: None if v in choices else f"must be one of {', '.join(choices)}"


def _fixed(v):
    bad = set(v) - set("xyzXYZ")
    return None if not bad else "may only contain the letters x y z X Y Z"


INF = math.inf
PACKING_SIZES = ("tiny", "small", "medium", "paper")
FAILURE_NAMES = ("tensile", "compressive", "shear")
#: record kind -> (meaning, keys it needs, keys it may take)
RECORD_KINDS = {
    "wall_force": ("N: the particles' push on the wall against its normal; with `walls`, the mean of the two",
                   ("wall|walls",), ()),
    "wall_stress": ("Pa: wall_force / area", ("wall|walls", "area"), ()),
    "wall_contacts": ("-: particles touching the wall (with `walls`, the two walls)", ("wall|walls",), ()),
    "wall_gap": ("m: (point_b - point_a) . normal_a", ("walls",), ()),
    "wall_strain": ("-: (gap_0 - gap) / gap_0", ("walls",), ()),
    "group_mean": ("m: mean coordinate of the group along the axis", ("group",), ("axis",)),
    "group_strain": ("-: (d_0 - d) / d_0, d the distance of the two groups' mean coordinates", ("groups",), ("axis",)),
    "lateral_strain": ("-: mean(rho - rho_0) / mean(rho_0), rho the distance from the axis line", ("group",), ("axis",)),
    "lateral_strain_fit": ("-: sum((rho - rho_0) rho_0) / sum(rho_0^2)", ("group",), ("axis",)),
    "broken_bonds": ("-: bonds broken since the start, by mode, without the zero-strength ones", (), ("mode",)),
    "node_displacement": ("m: mean displacement of a node set along the axis (`axis` x, y, z, or \"norm\" of the mean "
                          "displacement vector)", ("node_set",), ("axis",)),
    "node_rotation": ("rad: mean rotation (rotation vector from the start) of a node set about the axis",
                      ("node_set",), ("axis",)),
    "node_distance": ("m: distance between the mean positions of two node sets", ("node_sets",), ()),
    "reaction": ("N (N m for axis X, Y, Z): the support's push on its nodes along the axis: minus the sum of the "
                 "applied and internal forces (moments) on the node set", ("node_set",), ("axis",)),
    "enclosed_volume": ("m^3: the volume inside a lattice member on a cylinder, its two end rings closed by fans to "
                        "their centroids (exact for the triangulated surface)", ("member",), ()),
    "radial_contact_force": ("N: the particle contacts' push on a node set, outward: the sum over its particles of "
                             "their contact forces' components along the outward normal of the line parallel to the "
                             "axis through the node set's current centroid (walls and bonds excluded)",
                             ("node_set",), ("axis",)),
}

SCHEMA: dict[str, list[Key]] = {
    "simulation": [
        Key("duration", "float", None, "s", "simulated time; give this or `steps`", _positive),
        Key("steps", "int", None, "-", "number of time steps; give this or `duration`", _positive),
        Key("dt", "dt", "auto", "s", 'time step, or "auto" for dt_safety x critical step', _positive),
        Key("dt_safety", "float", 0.1, "-", "xi, fraction of the critical step used when dt is auto",
            lambda v: None if 0 < v <= 1 else "must be in (0, 1]"),
        Key("damping", "float", 0.0, "-", "non-viscous (Cundall) damping coefficient alpha", _unit_interval),
        Key("damping_until", "float_or_inf", INF, "s", "damping acts until this time, then stops", _non_negative),
        Key("gravity", "vec3", [0.0, 0.0, 0.0], "m/s^2", "gravitational acceleration"),
        Key("seed", "int", 1, "-", "seed of the bond strengths (with the two particle ids)",
            lambda v: None if 0 <= v < 2 ** 64 else "must be in [0, 2^64)"),
        Key("contacts", "str", "auto", "-",
            'Hertz-Mindlin contacts between particles without an intact bond: "auto" (on when a bond '
            'can break or a non-bonded pair touches at the start), "on" or "off"',
            _one_of("auto", "on", "off")),
        Key("static_tolerance", "float", 0.0, "-",
            "stop when the unbalanced force ratio falls below this (checked every output row); 0: never",
            _non_negative),
    ],
    "bond": [
        Key("young", "float", 200e9, "Pa", "E_b, Young's modulus of the bond", _positive),
        Key("poisson", "float", 0.3, "-", "nu_b, Poisson's ratio of the bond", _poisson),
        Key("shear_form_factor", "float", 10.0 / 9.0, "-", "f_s (10/9 for a circle)", _positive),
        Key("radius", "float", 0.0, "m", "absolute bond radius; 0: radius_multiplier x min(r_i, r_j)",
            _non_negative),
        Key("radius_multiplier", "float", 1.0, "-", "lambda, bond radius over the smaller particle radius",
            _positive),
        Key("contact_radius_multiplier", "float", 1.0, "-",
            "eta: pairs with |x_j - x_i| <= eta (r_i + r_j) are bonded when `pairs` is not given",
            _at_least_one),
        Key("tensile_strength", "float_or_inf", INF, "Pa", 'mean tensile strength S_T, or "inf"', _positive),
        Key("compressive_strength", "float_or_inf", INF, "Pa", 'mean compressive strength S_C, or "inf"',
            _positive),
        Key("shear_strength", "float_or_inf", INF, "Pa", 'mean shear strength S_S, or "inf"', _positive),
        Key("strength_cov", "floats3", [0.0, 0.0, 0.0], "-",
            "coefficients of variation of the compressive, tensile and shear strengths",
            lambda v: None if min(v) >= 0 else "must all be >= 0"),
        Key("strength_cov_meaning", "str", "nominal", "-",
            '"nominal": strength_cov is the normal\'s cov before eq 34\'s limits (the paper\'s reading; at 0.8 the '
            'truncated draw realises 0.52, the clipped one 0.65); "realised": the cov the drawn strengths have, '
            'converted to the nominal one (below 0.577 when truncated, below 1 when clipped)',
            _one_of("nominal", "realised")),
        Key("strength_limit", "str", "truncate", "-",
            'eq 34\'s limits [0, 2 S_mean]: "truncate" the normal (default: N redrawn until in range, no zero '
            'strength) or "clip" the drawn strength (at cov 0.8 a tenth of the bonds get S = 0)', _one_of("clip", "truncate")),
        Key("frame_rule", "str", "carried", "-",
            '"carried": bond frame turned with the bond (default); "paper": eqs 21-22, jumps at +-Z',
            _one_of("carried", "paper")),
        Key("pairs", "pairs", None, "-", "explicit bonds as [i, j] particle indices; omit to bond by eta"),
    ],
    "particle_material": [
        Key("density", "float", 7850.0, "kg/m^3", "density, for masses not given", _positive),
        Key("young", "float", 200e9, "Pa", "Young's modulus (Hertz-Mindlin, Rayleigh step)", _positive),
        Key("poisson", "float", 0.3, "-", "Poisson's ratio (Hertz-Mindlin, Rayleigh step)", _poisson),
        Key("friction", "float", 0.5, "-", "sliding friction coefficient mu_s", _non_negative),
        Key("rolling_friction", "float", 0.0, "-", "rolling friction coefficient mu_r", _non_negative),
        Key("restitution", "float", 0.5, "-", "coefficient of restitution e", _restitution),
    ],
    "particles": [
        Key("pos", "vec3", None, "m", "centre (required)"),
        Key("radius", "float", None, "m", "radius (required)", _positive),
        Key("mass", "float", None, "kg", "mass; default density x 4/3 pi r^3", _positive),
        Key("inertia", "float", None, "kg m^2", "moment of inertia; default 2/5 m r^2", _positive),
        Key("fixed", "str", "", "-", "blocked degrees of freedom, any of x y z (translation) X Y Z (rotation)",
            _fixed),
        Key("velocity", "vec3", [0.0, 0.0, 0.0], "m/s", "initial velocity"),
        Key("angular_velocity", "vec3", [0.0, 0.0, 0.0], "rad/s", "initial angular velocity"),
        Key("force", "vec3", [0.0, 0.0, 0.0], "N", "constant external force"),
        Key("moment", "vec3", [0.0, 0.0, 0.0], "N m", "constant external moment"),
        Key("load_until", "float_or_inf", INF, "s", "the external force and moment act until this time", _non_negative),
    ],
    "output": [
        Key("every", "int", 100, "steps", "steps between rows of timeseries.csv", _positive),
        Key("track", "ints", [], "-", "particle indices whose positions are written to timeseries.csv"),
        Key("record_every", "int", None, "steps", "steps between rows of records.csv (default: `every`)", _positive),
        Key("record_every_time", "float", None, "s", "simulated time between rows of records.csv", _positive),
        Key("record_every_strain", "float", None, "-",
            "strain between rows of records.csv, of the wall_strain record `record_strain` (its walls' "
            "prescribed motion makes it linear in time)", _positive),
        Key("record_strain", "str", None, "-", "the wall_strain record that `record_every_strain` counts"),
        Key("snapshots", "floats", [], "s",
            "times at which every particle's position is written to OUT/snapshots/ (the step nearest each; "
            "the start is the scene itself), for VTK", _all_positive),
    ],
    "packing": [
        Key("file", "str", None, "-",
            "particles from a packing CSV (tbbm.scene.packing: a '# {json meta}' line, then x,y,z,r in m; "
            "gzipped if the name ends in .gz), relative to the scene file; give this or `cylinder`"),
        Key("cylinder", "str", None, "-",
            'particles of a generated cylinder (axis z) of a named size: "tiny", "small", "medium" or "paper" '
            "(tbbm.scene.packing, cached under ~/.cache/tbbm/packings)", _one_of(*PACKING_SIZES)),
        Key("seed", "int", 1, "-", "seed of the generated cylinder", lambda v: None if v >= 0 else "must be >= 0"),
        Key("porosity", "float", 0.37, "-", "porosity of the generated cylinder",
            lambda v: None if 0 < v < 1 else "must be in (0, 1)"),
        Key("seating", "str", "none", "-",
            '"trim": the spheres crossing the end planes (z0 and z0 + height of the packing\'s meta) are cut to '
            'touch them, flat ends for platens; "none": the spheres as read', _one_of("trim", "none")),
        Key("trim_min", "float", 0.5, "-", "with trim: a sphere left smaller than trim_min x the smallest radius is "
            "dropped", _positive),
    ],
    "walls": [
        Key("name", "str", None, "-", "name, for records (required)"),
        Key("normal", "direction", None, "-",
            'unit normal towards the particles: "+x", "-x", "+y", "-y", "+z" or "-z" (required)'),
        Key("point", "point", "touch", "m",
            'a point of the plane, or "touch": the plane touches the particle surface farthest against the normal '
            '(normal +-z of a trimmed packing: its end plane)'),
        Key("velocity", "vec3", [0.0, 0.0, 0.0], "m/s", "prescribed velocity (a wall does not respond to forces)"),
        Key("closing_rate", "float", 0.0, "1/s",
            "adds closing_rate x L/2 along the normal, L the particles' extent along it: two opposite walls with "
            "the same rate close their gap at that strain rate", _non_negative),
        Key("young", "float", 200e9, "Pa", "Young's modulus of the wall", _positive),
        Key("poisson", "float", 0.3, "-", "Poisson's ratio of the wall", _poisson),
        Key("friction", "float", 0.5, "-", "particle-wall friction coefficient mu", _non_negative),
        Key("restitution", "float", 0.5, "-", "particle-wall coefficient of restitution e", _restitution),
        Key("force", "float", None, "N",
            "a force pushing the wall along its normal: the wall is then free along its normal, a rigid body of "
            "`mass` under this force and the particles' push (the scene's damping acting on it as on a particle), "
            "until `force_until`; then it moves with its prescribed velocity (`velocity`, `closing_rate`)",
            _non_negative),
        Key("mass", "float", None, "kg", "mass of a force-driven wall (default: the particles' total mass)", _positive),
        Key("force_until", "float", INF, "s", "the force drives the wall until this time, then its prescribed "
            "velocity does", _non_negative),
        Key("force_ramp", "float", 0.0, "s", "the driving force grows linearly from 0 at the start to `force` at this "
            "time (a load that is not a step: the wall meets the particles without the overshoot of a sudden "
            "force); 0: the whole force from the first step", _non_negative),
        Key("carries", "strs", [], "-",
            "node sets moving with the wall along its normal (sealed to it: that component blocked and given the "
            "wall's velocity every step); they touch no wall"),
        Key("touches", "str", "all", "-",
            '"all" particles, or "grains": only the particles of no member', _one_of("all", "grains")),
    ],
    "groups": [
        Key("name", "str", None, "-", "name, for records (required)"),
        Key("indices", "ints", None, "-", "particle indices; omit to select by the region keys below"),
        Key("axis", "axis", "z", "-", 'axis of the region: "x", "y" or "z"'),
        Key("between", "floats2", [0.0, 1.0], "-",
            "centres strictly between these fractions of the particles' extent along the axis (0: lowest "
            "surface, 1: highest; along z of a trimmed packing: its end planes)", lambda v: None if 0 <= v[0] < v[1] <= 1 else "must be [a, b] with 0 <= a < b <= 1"),
        Key("outer_shell", "float", 0.0, "-",
            "keep only the particles whose distance from the axis line exceeds R_out - outer_shell x r_max "
            "(R_out the largest distance plus radius; the line through the packing's centre); 0: all",
            _non_negative),
    ],
    "records": [
        Key("name", "str", None, "-", "column name in records.csv (required)"),
        Key("kind", "str", None, "-", "what is recorded (required): " + ", ".join(
            f"`{k}` ({v[0]})" for k, v in RECORD_KINDS.items()), _one_of(*RECORD_KINDS)),
        Key("wall", "str", None, "-", "the wall of wall_force, wall_stress, wall_contacts"),
        Key("walls", "strs2", None, "-", "[a, b], the walls of wall_gap and wall_strain (and of a two-wall mean force)"),
        Key("group", "str", None, "-", "the group of group_mean, lateral_strain, lateral_strain_fit"),
        Key("groups", "strs2", None, "-", "[low, high], the groups of group_strain"),
        Key("axis", "record_axis", "z", "-", 'axis of group_mean, group_strain, the lateral strains and '
            'radial_contact_force (x, y, z); of node_displacement also "norm"; of reaction also X, Y, Z (the moment)'),
        Key("area", "float", None, "m^2", "the area wall_stress divides by (needed there)", _positive),
        Key("mode", "str", "all", "-", 'broken_bonds: "all", "tensile", "compressive" or "shear"',
            _one_of("all", *FAILURE_NAMES)),
        Key("node_set", "str", None, "-", "the node set of node_displacement, node_rotation, reaction, "
            "radial_contact_force"),
        Key("node_sets", "strs2", None, "-", "[a, b], the node sets of node_distance"),
        Key("member", "str", None, "-", "the lattice member (surface cylinder) of enclosed_volume"),
    ],
    "stop": [
        Key("stress", "str", None, "-", "the record whose peak the drop rules watch"),
        Key("strain", "str", None, "-", "the record the strain rules read"),
        Key("max_strain", "float_or_inf", INF, "-", "stop when the strain reaches this", _positive),
        Key("drop", "float", 0.0, "-", "after the peak: stop when the stress < drop x peak; 0: never",
            _unit_interval),
        Key("strain_factor", "float_or_inf", INF, "-",
            "after the peak: stop when the strain > strain_factor x the strain at the peak and the stress < 0.95 peak",
            _at_least_one),
        Key("min_strain", "float", 0.0, "-", "the peak rules act only beyond this strain", _non_negative),
    ],
    "expect": [
        Key("quantity", "str", None, "-",
            'a value of summary.json by dotted path (required), e.g. "records.stress.max", "steps", '
            '"energy.kinetic"'),
        Key("value", "float", None, "(its unit)", "the expected value (required)"),
        Key("rel_tol", "float", 0.0, "-", "relative tolerance", _non_negative),
        Key("abs_tol", "float", 0.0, "(its unit)", "absolute tolerance: passes when abs(got - value) <= abs_tol + rel_tol abs(value)",
            _non_negative),
        Key("why", "str", "", "-", "where the value and its tolerance come from"),
    ],
}

SECTION_KEYS = ("young", "poisson", "shear_form_factor", "radius", "radius_multiplier", "tensile_strength",
                "compressive_strength", "shear_strength", "strength_cov", "strength_cov_meaning", "strength_limit",
                "frame_rule")
MEMBER_KINDS = ("chain", "arc", "ring", "polyline", "lattice")
LOAD_KINDS = ("force", "moment", "self_weight", "line", "pressure")
SUPPORT_TYPES = {"clamped": "xyzXYZ", "pinned": "xyz", "free": ""}


def _structure_schema(bond_keys: list) -> dict:
    """The third edition's tables: [[sections]] (the bond keys that describe a section), [[members]],
    [[node_sets]], [[supports]], [[loads]]."""
    section = [Key("name", "str", None, "-", "name, for members (required)")]
    for k in bond_keys:
        if k.name in SECTION_KEYS:
            section.append(Key(k.name, k.kind, None, k.unit, k.meaning + " (default: [bond]'s)", k.check))
    return {
        "sections": section,
        "members": [
            Key("name", "str", None, "-", "name, for node sets `<name>.all`, `.start`, `.end`, ... (required)"),
            Key("kind", "str", None, "-", 'what is generated (required): "chain" (start to end, `bonds` bonds), '
                '"arc" (centre, arc_radius, start_angle to end_angle about axis), "ring" (a closed arc of `bonds` '
                'bonds), "polyline" (points, bonds_per_segment; corners shared: rigid joints), "lattice" (a '
                'triangular lattice of `spacing` on a surface: "rectangle", "disc" or "cylinder")',
                _one_of(*MEMBER_KINDS)),
            Key("section", "str", None, "-", "the [[sections]] name of its bonds (default: the [bond] section)"),
            Key("segment_sections", "strs", None, "-", "polyline: one section name per segment (default: `section`)"),
            Key("edge_section", "str", None, "-", "lattice: the section of the bonds joining two `.edge` nodes (they carry "
                "half a strip: e.g. half the modulus; default: `section`)"),
            Key("particle_radius", "float", None, "m", "radius of its particles (default: half the smallest bond "
                "length)", _positive),
            Key("density", "float", None, "kg/m^3", "density of its particles (default: particle_material's)",
                _positive),
            Key("contact_young", "float", None, "Pa", "Young's modulus of its particles' contact material "
                "(Hertz-Mindlin against other bodies, Rayleigh step; default: particle_material's young)", _positive),
            Key("contact_poisson", "float", None, "-", "Poisson's ratio of its particles' contact material (default: "
                "particle_material's poisson)", _poisson),
            Key("friction", "float", None, "-", "sliding friction coefficient of its particles (default: "
                "particle_material's); a contact of two materials takes the smaller", _non_negative),
            Key("rolling_friction", "float", None, "-", "rolling friction coefficient of its particles (default: "
                "particle_material's); a contact of two materials takes the smaller", _non_negative),
            Key("restitution", "float", None, "-", "coefficient of restitution of its particles (default: "
                "particle_material's); a contact of two materials takes the smaller", _restitution),
            Key("node_mass", "float", None, "kg", "mass of each particle (default: density x 4/3 pi r^3)", _positive),
            Key("node_inertia", "float", None, "kg m^2", "moment of inertia of each particle (default: 2/5 m r^2)",
                _positive),
            Key("start", "vec3", None, "m", "chain: first node"),
            Key("end", "vec3", None, "m", "chain: last node"),
            Key("bonds", "int", None, "-", "chain, arc, ring: number of bonds", _positive),
            Key("centre", "vec3", None, "m", "arc, ring: centre; lattice: centre of the rectangle or disc, centre of "
                "the cylinder's first end"),
            Key("arc_radius", "float", None, "m", "arc, ring: radius of the centre line", _positive),
            Key("start_angle", "float", 0.0, "deg", "arc, ring: angle of the first node, anticlockwise about axis "
                "from x (from y when axis is along x)"),
            Key("end_angle", "float", 180.0, "deg", "arc: angle of the last node"),
            Key("imperfection", "floats2", None, "-", "arc, ring: [a, n], node radii R (1 + a cos(n (angle - start_angle))): "
                "n lobes of relative amplitude a (a buckling imperfection)"),
            Key("axis", "vec3", [0.0, 0.0, 1.0], "-", "normal of the member's plane (chain, arc, ring, polyline: the "
                "line load's normal is axis x tangent), of the rectangle or disc, axis of the cylinder"),
            Key("points", "points", None, "m", "polyline: the corner points in order"),
            Key("bonds_per_segment", "int", None, "-", "polyline: bonds between consecutive points", _positive),
            Key("surface", "str", None, "-", 'lattice: "rectangle", "disc" or "cylinder"',
                _one_of("rectangle", "disc", "cylinder")),
            Key("spacing", "float", None, "m", "lattice: target node spacing", _positive),
            Key("size", "floats2", None, "m", "lattice rectangle: [a, b] side lengths", _all_positive),
            Key("surface_radius", "float", None, "m", "lattice disc or cylinder: radius", _positive),
            Key("length", "float", None, "m", "lattice cylinder: length along axis", _positive),
        ],
        "node_sets": [
            Key("name", "str", None, "-", "name (required); members name theirs `<member>.<set>`"),
            Key("member", "str", None, "-", "the member whose local node `indices` are meant"),
            Key("indices", "ints", None, "-", "node indices: of `member` when given, else global particle indices"),
            Key("box_min", "vec3", None, "m", "with box_max: every particle whose centre lies in the box"),
            Key("box_max", "vec3", None, "m", "with box_min"),
            Key("near", "vec3", None, "m", "the one particle whose centre is nearest this point"),
        ],
        "supports": [
            Key("node_set", "str", None, "-", "the node set held (required)"),
            Key("type", "str", None, "-", '"clamped" (xyzXYZ), "pinned" (xyz) or "free"; or give `fixed`',
                _one_of(*SUPPORT_TYPES)),
            Key("fixed", "str", None, "-", "blocked degrees of freedom, any of x y z X Y Z (rollers: e.g. \"y\")",
                _fixed),
        ],
        "hinges": [
            Key("between", "strs2", None, "-", "[a, b]: two node sets of one node each, joined by a hinge bond from a to "
                "b that carries no bending moment at b about `axis` (required)"),
            Key("axis", "vec3", [0.0, 0.0, 1.0], "-", "the released rotation's axis, perpendicular to the hinge bond (at "
                "creation one of its bending axes e2, e3; it turns with the bond)"),
            Key("section", "str", None, "-", "the section of the hinge bond (default: the [bond] section)"),
        ],
        "loads": [
            Key("node_set", "str", None, "-", "the node set loaded (required); line: a chain, arc, ring or polyline "
                "member's `.all`; pressure: a lattice's `.all`"),
            Key("kind", "str", None, "-", 'what acts (required): "force" and "moment" (dead: fixed direction, the total '
                'shared equally by the nodes), "self_weight" (m g of each node), "line" (follower line load, N/m, along '
                'axis x tangent of the current shape), "pressure" (follower pressure, Pa, along the current normal of '
                'the lattice triangles)', _one_of(*LOAD_KINDS)),
            Key("force", "vec3", None, "N", "force: total force"),
            Key("moment", "vec3", None, "N m", "moment: total moment"),
            Key("gravity", "vec3", None, "m/s^2", "self_weight: acceleration (default: simulation.gravity)"),
            Key("value", "float", None, "N/m or Pa", "line: q (N/m); pressure: p (Pa)"),
            Key("ramp", "float", 0.0, "s", "the load grows linearly from 0 to its value over this time; 0: at once",
                _non_negative),
        ],
    }


SCHEMA.update(_structure_schema(SCHEMA["bond"]))

#: Array-of-tables sections (``[[name]]``); the others are single tables.
ARRAY_SECTIONS = ("particles", "walls", "groups", "records", "expect", "sections", "members", "node_sets", "supports",
                  "hinges", "loads")
DIRECTIONS = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0), "-z": (2, -1.0)}
AXES = {"x": 0, "y": 1, "z": 2}


def _coerce(section: str, key: Key, raw: Any) -> Any:
    """Check the type of one raw TOML value and convert it; raise SceneError naming the key."""
    name = f"{section}.{key.name}"

    def number(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise SceneError(name, raw, "must be a number")
        if not math.isfinite(v):
            raise SceneError(name, raw, "must be finite")
        return float(v)

    kind = key.kind
    if kind == "float":
        value = number(raw)
    elif kind == "int":
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise SceneError(name, raw, "must be a whole number")
        value = raw
    elif kind == "str":
        if not isinstance(raw, str):
            raise SceneError(name, raw, "must be a string")
        value = raw
    elif kind == "dt":
        if raw == "auto":
            return "auto"
        value = number(raw)
    elif kind == "float_or_inf":
        if (isinstance(raw, str) and raw.lower() in ("inf", "infinity")) or raw == INF:
            return INF
        value = number(raw)
    elif kind in ("vec3", "floats3"):
        if not isinstance(raw, list) or len(raw) != 3:
            raise SceneError(name, raw, "must be a list of three numbers")
        value = [number(v) for v in raw]
    elif kind == "direction":
        if raw not in DIRECTIONS:
            raise SceneError(name, raw, f"must be one of {', '.join(DIRECTIONS)}")
        value = raw
    elif kind == "axis":
        if raw not in AXES:
            raise SceneError(name, raw, "must be one of x, y, z")
        value = raw
    elif kind == "record_axis":
        if raw not in ("x", "y", "z", "norm", "X", "Y", "Z"):
            raise SceneError(name, raw, "must be one of x, y, z, norm, X, Y, Z")
        value = raw
    elif kind == "points":
        if not isinstance(raw, list) or any(not isinstance(p, list) or len(p) != 3 for p in raw):
            raise SceneError(name, raw, "must be a list of [x, y, z] points")
        value = [[number(v) for v in p] for p in raw]
    elif kind == "strs":
        if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
            raise SceneError(name, raw, "must be a list of names")
        value = list(raw)
    elif kind == "point":
        if raw == "touch":
            return "touch"
        if not isinstance(raw, list) or len(raw) != 3:
            raise SceneError(name, raw, 'must be "touch" or a list of three numbers')
        value = [number(v) for v in raw]
    elif kind == "floats2":
        if not isinstance(raw, list) or len(raw) != 2:
            raise SceneError(name, raw, "must be a list of two numbers")
        value = [number(v) for v in raw]
    elif kind == "strs2":
        if not isinstance(raw, list) or len(raw) != 2 or not all(isinstance(v, str) for v in raw):
            raise SceneError(name, raw, "must be a list of two names")
        value = list(raw)
    elif kind == "floats":
        if not isinstance(raw, list):
            raise SceneError(name, raw, "must be a list of numbers")
        value = [number(v) for v in raw]
    elif kind == "ints":
        if not isinstance(raw, list) or any(isinstance(v, bool) or not isinstance(v, int) for v in raw):
            raise SceneError(name, raw, "must be a list of whole numbers")
        value = list(raw)
    elif kind == "pairs":
        ok = isinstance(raw, list) and all(
            isinstance(p, list) and len(p) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in p)
            for p in raw)
        if not ok:
            raise SceneError(name, raw, "must be a list of [i, j] pairs of whole numbers")
        value = [list(p) for p in raw]
    else:  # pragma: no cover - schema typo
        raise AssertionError(kind)
    if key.check is not None:
        why = key.check(value)
        if why:
            raise SceneError(name, raw, why)
    return value


def _read_table(section: str, table: Any, label: str | None = None) -> dict:
    """Validate one table of the schema's `section`; errors name keys as `label.key`."""
    label = label or section
    if not isinstance(table, dict):
        raise SceneError(label, table, "must be a table")
    keys = {k.name: k for k in SCHEMA[section]}
    for name in table:
        if name not in keys:
            raise SceneError(f"{label}.{name}", table[name],
                             f"unknown key (known: {', '.join(keys)})")
    return {k.name: (_coerce(label, k, table[k.name]) if k.name in table else k.default)
            for k in SCHEMA[section]}


@dataclass
class Scene:
    """A validated scene: settings as dicts of plain values, particles as NumPy arrays (SI units)."""
    simulation: dict
    bond: dict
    material: dict
    output: dict
    pos: np.ndarray            # (n, 3) m
    radius: np.ndarray         # (n,) m
    mass: np.ndarray           # (n,) kg
    inertia: np.ndarray        # (n,) kg m^2
    blocked: np.ndarray        # (n, 6) bool: x y z X Y Z
    velocity: np.ndarray       # (n, 3) m/s
    angular_velocity: np.ndarray  # (n, 3) rad/s
    force: np.ndarray          # (n, 3) N
    moment: np.ndarray         # (n, 3) N m
    load_until: np.ndarray     # (n,) s
    pairs: np.ndarray | None   # (nb, 2) int, i < j, or None for bonding by eta
    source: str = ""
    name: str = field(default="scene")
    #: walls resolved: name, normal (3,), axis, sense, point (3,) m, velocity (3,) m/s, young, poisson,
    #: friction, restitution
    walls: list = field(default_factory=list)
    groups: dict = field(default_factory=dict)   # name -> (k,) int particle indices
    records: list = field(default_factory=list)  # validated [[records]] tables
    stop: dict = field(default_factory=dict)
    expect: list = field(default_factory=list)
    packing: dict = field(default_factory=dict)  # [packing] as given plus what reading it found (path, seating)
    axis_center: np.ndarray = field(default_factory=lambda: np.zeros(3))  # m, a point of the groups' axis line
    #: third edition: sections[0] is [bond] (named "bond"), then the [[sections]] with [bond]'s defaults filled in
    sections: list = field(default_factory=list)
    bond_section: np.ndarray | None = None  # (nb,) int index into sections per pair of `pairs`; None: all 0
    members: list = field(default_factory=list)   # name, kind, first, count, segments, triangles, axis, ...
    node_sets: dict = field(default_factory=dict)  # name -> (k,) int particle indices
    supports: list = field(default_factory=list)  # node_set, fixed letters, nodes
    loads: list = field(default_factory=list)     # resolved [[loads]] (tbbm.reference.loads.structural_loads)
    member_of: np.ndarray | None = None           # (n,) int member index per particle, -1 explicit; None: no members
    hinges: list = field(default_factory=list)    # (i, j, section, released node, axis (3,)) of each [[hinges]] bond
    #: contact materials: [0] is [particle_material] (density, young, poisson, friction, rolling_friction,
    #: restitution), then the distinct member materials; material_of (n,) int per particle, None: all 0
    contact_materials: list = field(default_factory=list)
    material_of: np.ndarray | None = None

    @property
    def n_particles(self) -> int:
        return len(self.radius)


def _particles_from_packing(table: dict, source: str):
    """(pos, radius, info) of the [packing] section: a file or a generated cylinder, seated."""
    from tbbm.scene import packing as pk
    from tbbm.scene.specimen import seat_packing

    if (table["file"] is None) == (table["cylinder"] is None):
        raise SceneError("packing.file", table["file"], "give exactly one of file and cylinder")
    if table["file"] is not None:
        path = Path(table["file"])
        if not path.is_absolute() and source:
            path = Path(source).parent / path
        if not path.is_file():
            raise SceneError("packing.file", table["file"], f"file not found ({path})")
        try:
            pos, rad, meta = pk.load_packing(path)
        except (ValueError, OSError) as err:  # OSError: a .gz that is not gzip
            raise SceneError("packing.file", table["file"], str(err)) from None
    else:
        diameter, height = pk.SPECIMEN_SIZES[table["cylinder"]]
        pos, rad, meta, path = pk.cached_cylinder_packing(diameter, height, *pk.PAPER_RADII,
                                                          porosity=table["porosity"], seed=table["seed"])
        meta = {k: v for k, v in meta.items() if k != "cache_hit"}
    if len(rad) == 0:
        raise SceneError("packing.file", str(path), "holds no particles")
    pos, rad, seat = seat_packing(pos, rad, meta, "trim" if table["seating"] == "trim" else "touch",
                                  table["trim_min"])
    return pos, rad, {**table, "path": str(path), "meta": meta, "seating_result": seat}


def _extent(pos: np.ndarray, radius: np.ndarray, axis: int, ends: tuple | None = None) -> tuple[float, float]:
    """Lowest and highest particle surface along an axis (m); along z of a trimmed packing its end
    planes (`ends`), which the trimmed spheres touch."""
    if axis == 2 and ends is not None:
        return ends
    return float(np.min(pos[:, axis] - radius)), float(np.max(pos[:, axis] + radius))


def _resolve_walls(tables: list, pos: np.ndarray, radius: np.ndarray, ends: tuple | None, node_sets: dict,
                   member_of: np.ndarray | None, mass: np.ndarray, blocked: np.ndarray) -> list:
    """The [[walls]]: their planes and prescribed velocities, the particles each carries and may touch
    (`touch` and `closing_rate` read the extent of the particles it may touch), a force-driven wall's mass."""
    walls = _read_walls(tables)
    _resolve_wall_particles(walls, node_sets, member_of, mass, blocked)
    for w in walls:
        axis, sense = DIRECTIONS[w["direction"]]
        normal = np.zeros(3)
        normal[axis] = sense
        touching = w["touching"]
        lo, hi = _extent(pos[touching], radius[touching], axis, ends)
        if w["point"] == "touch":
            point = np.zeros(3)
            point[axis] = lo if sense > 0 else hi
        else:
            point = np.array(w["point"], dtype=float)
        velocity = np.array(w["velocity"], dtype=float) + normal * w["closing_rate"] * 0.5 * (hi - lo)
        w.update(normal=normal, axis=axis, sense=sense, point=point, velocity=velocity)
    return walls


def _read_walls(tables: list) -> list:
    walls, names = [], set()
    for idx, raw in enumerate(tables):
        w = _read_table("walls", raw, label=f"walls[{idx}]")
        for required in ("name", "normal"):
            if w[required] is None:
                raise SceneError(f"walls[{idx}].{required}", None, "is required")
        if w["name"] in names:
            raise SceneError(f"walls[{idx}].name", w["name"], "repeats a wall name")
        names.add(w["name"])
        if w["force_ramp"] > 0 and w["force"] is None:
            raise SceneError(f"walls[{idx}].force_ramp", w["force_ramp"], "ramps a force: give the wall `force`")
        axis, _ = DIRECTIONS[w["normal"]]
        walls.append({**w, "axis": axis, "direction": w["normal"], "label": f"walls[{idx}]"})
    return walls


def _resolve_wall_particles(walls: list, node_sets: dict, member_of: np.ndarray | None, mass: np.ndarray,
                            blocked: np.ndarray) -> None:
    """Per wall: the particles it carries (their component along its normal blocked), the particles it
    may touch (`touching`, increasing: all or the grains, less every carried particle) and the mass of a
    force-driven wall; in place."""
    n = len(mass)
    carried_by = np.full(n, -1, dtype=np.int64)
    for k, w in enumerate(walls):
        label = w["label"]
        nodes = []
        for name in w["carries"]:
            if name not in node_sets:
                raise SceneError(f"{label}.carries", name, f"names no node set (known: {_known(node_sets)})")
            nodes.append(node_sets[name])
        carried = np.unique(np.concatenate(nodes)) if nodes else np.zeros(0, dtype=np.int64)
        other = carried_by[carried]
        if np.any((other >= 0) & (other != k)):
            raise SceneError(f"{label}.carries", w["carries"],
                             f"carries particle {int(carried[other >= 0][0])}, carried by another wall already")
        carried_by[carried] = k
        blocked[carried, w["axis"]] = True
        w["carried"] = carried.astype(np.int64)
        if w["mass"] is None and w["force"] is not None:
            w["mass"] = float(np.sum(mass))
    for w in walls:
        keep = carried_by < 0
        if w["touches"] == "grains" and member_of is not None:
            keep &= member_of < 0
        w["touching"] = np.flatnonzero(keep).astype(np.int64)
        if len(w["touching"]) == 0:
            raise SceneError(f"{w['label']}.touches", w["touches"], "leaves the wall no particle to touch")


def _resolve_groups(tables: list, pos: np.ndarray, radius: np.ndarray, center: np.ndarray, ends: tuple | None) -> dict:
    groups = {}
    n = len(radius)
    for idx, raw in enumerate(tables):
        g = _read_table("groups", raw, label=f"groups[{idx}]")
        label = f"groups[{idx}]"
        if g["name"] is None:
            raise SceneError(f"{label}.name", None, "is required")
        if g["name"] in groups:
            raise SceneError(f"{label}.name", g["name"], "repeats a group name")
        if g["indices"] is not None:
            region = [k for k in ("axis", "between", "outer_shell") if k in raw]
            if region:
                raise SceneError(f"{label}.{region[0]}", raw[region[0]], "give either indices or region keys")
            bad = [k for k in g["indices"] if not 0 <= k < n]
            if bad:
                raise SceneError(f"{label}.indices", bad[0], f"names particle {bad[0]}, but there are {n}")
            members = np.array(sorted(set(g["indices"])), dtype=np.int64)
        else:
            axis = AXES[g["axis"]]
            lo, hi = _extent(pos, radius, axis, ends)
            rel = pos[:, axis] - lo
            a, b = g["between"]
            keep = (rel > a * (hi - lo)) & (rel < b * (hi - lo))
            if g["outer_shell"] > 0:
                rho = radial_distance(pos, center, axis)
                keep &= rho > float(np.max(rho + radius)) - g["outer_shell"] * float(radius.max())
            members = np.flatnonzero(keep).astype(np.int64)
        if len(members) == 0:
            raise SceneError(f"{label}.name", g["name"], "selects no particle")
        groups[g["name"]] = members
    return groups


def _resolve_records(tables: list, walls: list, groups: dict, node_sets: dict | None = None,
                     members: list | None = None) -> list:
    records, names = [], {"step", "time"}
    wall_names = {w["name"] for w in walls}
    for idx, raw in enumerate(tables):
        label = f"records[{idx}]"
        r = _read_table("records", raw, label=label)
        for required in ("name", "kind"):
            if r[required] is None:
                raise SceneError(f"{label}.{required}", None, "is required")
        if r["name"] in names:
            raise SceneError(f"{label}.name", r["name"], "repeats a column name (step and time are always there)")
        names.add(r["name"])
        _, needs, may = RECORD_KINDS[r["kind"]]
        if "wall|walls" in needs:  # one wall, or the mean of two
            if (r["wall"] is None) == (r["walls"] is None):
                raise SceneError(f"{label}.wall", r["wall"], f"kind {r['kind']!r} needs exactly one of wall and walls")
            needs = tuple(k for k in needs if k != "wall|walls") + (("wall",) if r["wall"] is not None else ("walls",))
        for key in ("wall", "walls", "group", "groups", "axis", "area", "mode", "node_set", "node_sets", "member"):
            if key in raw and key not in needs and key not in may:
                raise SceneError(f"{label}.{key}", raw[key], f"is not used by kind {r['kind']!r}")
        for key in needs:
            if r[key] is None:
                raise SceneError(f"{label}.{key}", None, f"is required by kind {r['kind']!r}")
        references = {"wall": wall_names, "walls": wall_names, "group": groups, "groups": groups,
                      "node_set": node_sets or {}, "node_sets": node_sets or {}}
        allowed_axes = {"node_displacement": ("x", "y", "z", "norm"),
                        "reaction": ("x", "y", "z", "X", "Y", "Z")}.get(r["kind"], ("x", "y", "z"))
        if r["axis"] not in allowed_axes:
            raise SceneError(f"{label}.axis", r["axis"], f"kind {r['kind']!r} takes an axis of {', '.join(allowed_axes)}")
        for key in needs:  # every name a record needs exists (the required keys are set by now)
            if key in references:
                for ref in (r[key] if key.endswith("s") else [r[key]]):
                    if ref not in references[key]:
                        raise SceneError(f"{label}.{key}", ref, f"names no {key[:-1] if key.endswith('s') else key} (known: "
                                         f"{', '.join(sorted(references[key])) or 'none'})")
        if "member" in needs:
            cylinders = {m["name"] for m in members or [] if m["kind"] == "lattice" and m["surface"] == "cylinder"}
            if r["member"] not in cylinders:
                raise SceneError(f"{label}.member", r["member"], "names no lattice member on a cylinder (known: "
                                 f"{', '.join(sorted(cylinders)) or 'none'})")
        if "walls" in needs:
            a, b = (next(w for w in walls if w["name"] == nm) for nm in r["walls"])
            if r["walls"][0] == r["walls"][1] or a["axis"] != b["axis"] or a["sense"] == b["sense"]:
                raise SceneError(f"{label}.walls", r["walls"], "must name two facing walls (opposite normals)")
        records.append(r)
    return records


def _resolve_sections(tables: list, bond: dict) -> list:
    """sections[0] is [bond] itself (named "bond"); each [[sections]] takes [bond]'s value for a key not given."""
    sections = [dict(bond, name="bond")]
    for idx, raw in enumerate(tables):
        t = _read_table("sections", raw, label=f"sections[{idx}]")
        if t["name"] is None:
            raise SceneError(f"sections[{idx}].name", None, "is required")
        if t["name"] in {sec["name"] for sec in sections}:
            raise SceneError(f"sections[{idx}].name", t["name"], "repeats a section name (\"bond\" is [bond])")
        sec = {k: (t[k] if t[k] is not None else bond[k]) for k in SECTION_KEYS}
        if sec["frame_rule"] != bond["frame_rule"]:
            raise SceneError(f"sections[{idx}].frame_rule", sec["frame_rule"],
                             f"one frame rule per run: must equal bond.frame_rule ({bond['frame_rule']!r})")
        sections.append({**bond, **sec, "name": t["name"]})
    return sections


def _nominal_strength_cov(sec: dict, label: str) -> dict:
    """A section (or [bond]) whose strength_cov is "realised": its covs replaced by the nominal ones that draw
    them (kept as strength_cov_realised); a nominal one unchanged. The engines only ever see nominal covs."""
    if sec["strength_cov_meaning"] != "realised":
        return sec
    mean = [sec["compressive_strength"], sec["tensile_strength"], sec["shear_strength"]]  # strength_cov's order
    try:
        nominal = nominal_cov_for_realised(sec["strength_cov"], sec["strength_limit"], mean)
    except ValueError as err:
        raise SceneError(f"{label}.strength_cov", sec["strength_cov"], f"read as realised: {err}"
                         + ('; strength_limit = "clip" draws realised covs up to 1' if sec["strength_limit"] == "truncate" else "")) from None
    return {**sec, "strength_cov": [float(c) for c in nominal], "strength_cov_realised": list(sec["strength_cov"])}


#: a member's contact keys -> the [particle_material] key each defaults to
MEMBER_CONTACT_KEYS = {"contact_young": "young", "contact_poisson": "poisson", "friction": "friction",
                       "rolling_friction": "rolling_friction", "restitution": "restitution"}
CONTACT_PARAMETERS = ("young", "poisson", "friction", "rolling_friction", "restitution")


def _contact_materials(material: dict, members: list, n: int, walls: list) -> tuple:
    """(materials, material_of) of the contacts: materials[0] is [particle_material], then each distinct
    member contact material (a member whose contact parameters equal [particle_material]'s keeps 0, so
    scenes without member materials run exactly as before); material_of (n,) indexes it per particle,
    None when every particle has [particle_material]."""
    materials = [dict(material)]
    material_of = np.zeros(n, dtype=np.int64)
    for m in members:
        own = m["contact_material"]
        if all(own[k] == material[k] for k in CONTACT_PARAMETERS):
            continue
        if any(w["touches"] != "grains" for w in walls):
            raise SceneError(*m["contact_given"][0], "a member's own contact material meets [[walls]], whose contacts use "
                             "[particle_material]: give one or the other, or let every wall touch only the grains "
                             "(touches = \"grains\")")
        if own not in materials:
            materials.append(own)
        material_of[m["first"]:m["first"] + m["count"]] = materials.index(own)
    if len(materials) == 1:
        return materials, None
    return materials, material_of


def _resolve_members(tables: list, sections: list, material: dict, offset: int) -> tuple:
    """Particles, bonds and node sets of the [[members]], numbered from `offset` on (after the explicit
    particles). Returns (rows, member info list, node_sets, bond triples (i, j, section))."""
    from tbbm.scene.members import MemberError, generate_member

    index = {sec["name"]: k for k, sec in enumerate(sections)}
    rows, members, node_sets, bonds = [], [], {}, []
    for idx, raw in enumerate(tables):
        label = f"members[{idx}]"
        m = _read_table("members", raw, label=label)
        for required in ("name", "kind"):
            if m[required] is None:
                raise SceneError(f"{label}.{required}", None, "is required")
        if m["name"] in {mm["name"] for mm in members} or "." in m["name"]:
            raise SceneError(f"{label}.name", m["name"], "repeats a member name or holds a dot")
        kind_keys = {"chain": {"start", "end", "bonds"}, "arc": {"centre", "arc_radius", "start_angle", "end_angle",
                                                                 "bonds", "axis", "imperfection"},
                     "ring": {"centre", "arc_radius", "start_angle", "bonds", "axis", "imperfection"},
                     "polyline": {"points", "bonds_per_segment", "segment_sections", "axis"},
                     "lattice": {"surface", "spacing", "size", "surface_radius", "length", "centre", "axis", "edge_section"}}
        common = {"name", "kind", "section", "particle_radius", "density", "node_mass", "node_inertia", "axis",
                  *MEMBER_CONTACT_KEYS}
        for key in raw:
            if key not in common and key not in kind_keys[m["kind"]]:
                raise SceneError(f"{label}.{key}", raw[key], f"is not used by kind {m['kind']!r}")
        for key in ("section",):
            if m[key] is not None and m[key] not in index:
                raise SceneError(f"{label}.{key}", m[key], f"names no section (known: {', '.join(index)})")
        for name in (m["segment_sections"] or []) + ([m["edge_section"]] if m["edge_section"] else []):
            if name not in index:
                raise SceneError(f"{label}.segment_sections", name, f"names no section (known: {', '.join(index)})")
        try:
            geo = generate_member(m, label)
        except MemberError as err:
            raise SceneError(err.key, err.value, err.why) from None
        base = offset + len(rows)
        radius = m["particle_radius"] if m["particle_radius"] is not None else 0.5 * geo["spacing"]
        density = m["density"] if m["density"] is not None else material["density"]
        mass = m["node_mass"] if m["node_mass"] is not None else density * 4.0 / 3.0 * math.pi * radius ** 3
        inertia = m["node_inertia"] if m["node_inertia"] is not None else 0.4 * mass * radius ** 2
        for x in geo["nodes"]:
            rows.append({"pos": [float(c) for c in x], "radius": radius, "mass": mass, "inertia": inertia, "fixed": "",
                         "velocity": [0.0] * 3, "angular_velocity": [0.0] * 3, "force": [0.0] * 3,
                         "moment": [0.0] * 3, "load_until": INF, "member": len(members)})
        own = index[m["section"]] if m["section"] is not None else 0
        names = geo["bond_sections"]
        edge = set(geo["sets"].get("edge", [])) if m["edge_section"] is not None else set()
        for k, (i, j) in enumerate(geo["bonds"]):
            sec = index[names[k]] if names is not None else own
            if int(i) in edge and int(j) in edge:
                sec = index[m["edge_section"]]
            bonds.append((base + int(i), base + int(j), sec))
        for suffix, local in geo["sets"].items():
            node_sets[f"{m['name']}.{suffix}"] = base + np.asarray(local, dtype=np.int64)
        own_material = {"density": density, **{mkey: (m[key] if m[key] is not None else material[mkey])
                                                for key, mkey in MEMBER_CONTACT_KEYS.items()}}
        members.append({"name": m["name"], "kind": m["kind"], "first": base, "count": len(geo["nodes"]),
                        "contact_material": own_material,
                        "contact_given": [(f"{label}.{key}", m[key]) for key in MEMBER_CONTACT_KEYS if m[key] is not None],
                        "segments": None if geo["segments"] is None else base + geo["segments"],
                        "triangles": base + geo["triangles"], "axis": geo["axis"],
                        "surface": m["surface"], "spacing": geo["spacing"]})
    return rows, members, node_sets, bonds


def _resolve_node_sets(tables: list, node_sets: dict, members: list, pos: np.ndarray) -> dict:
    """User [[node_sets]]: by member and local index, by global index, by box or nearest a point."""
    n = len(pos)
    sets = dict(node_sets)
    by_name = {m["name"]: m for m in members}
    for idx, raw in enumerate(tables):
        label = f"node_sets[{idx}]"
        t = _read_table("node_sets", raw, label=label)
        if t["name"] is None:
            raise SceneError(f"{label}.name", None, "is required")
        if t["name"] in sets:
            raise SceneError(f"{label}.name", t["name"], "repeats a node set name")
        ways = [k for k in ("indices", "box_min", "near") if t[k] is not None]
        if len(ways) != 1:
            raise SceneError(f"{label}.indices", t["indices"], "give exactly one of indices, box_min/box_max, near")
        if t["member"] is not None and ways != ["indices"]:
            raise SceneError(f"{label}.member", t["member"], "member goes with indices")
        if ways == ["indices"]:
            if t["member"] is not None:
                if t["member"] not in by_name:
                    raise SceneError(f"{label}.member", t["member"],
                                     f"names no member (known: {', '.join(by_name) or 'none'})")
                m = by_name[t["member"]]
                bad = [k for k in t["indices"] if not 0 <= k < m["count"]]
                if bad:
                    raise SceneError(f"{label}.indices", bad[0], f"member {m['name']!r} has nodes 0..{m['count'] - 1}")
                chosen = m["first"] + np.asarray(t["indices"], dtype=np.int64)
            else:
                bad = [k for k in t["indices"] if not 0 <= k < n]
                if bad:
                    raise SceneError(f"{label}.indices", bad[0], f"names particle {bad[0]}, but there are {n}")
                chosen = np.asarray(t["indices"], dtype=np.int64)
        elif ways == ["box_min"]:
            if t["box_max"] is None:
                raise SceneError(f"{label}.box_max", None, "is required with box_min")
            inside = np.all((pos >= np.asarray(t["box_min"])) & (pos <= np.asarray(t["box_max"])), axis=1)
            chosen = np.flatnonzero(inside)
        else:
            chosen = np.array([int(np.argmin(np.linalg.norm(pos - np.asarray(t["near"]), axis=1)))])
        chosen = np.unique(chosen)
        if len(chosen) == 0:
            raise SceneError(f"{label}.name", t["name"], "selects no particle")
        sets[t["name"]] = chosen
    return sets


def _known(sets: dict) -> str:
    names = sorted(sets)
    return ", ".join(names[:12]) + (", ..." if len(names) > 12 else "") if names else "none"


def _resolve_hinges(tables: list, node_sets: dict, sections: list, pos: np.ndarray) -> list:
    """[[hinges]] as (i, j, section index, released end node j, axis): a bond from the node of set a to the
    node of set b whose moment at b about axis is released (tbbm.reference.bond.apply_releases)."""
    index = {sec["name"]: k for k, sec in enumerate(sections)}
    hinges = []
    for idx, raw in enumerate(tables):
        label = f"hinges[{idx}]"
        t = _read_table("hinges", raw, label=label)
        if t["between"] is None:
            raise SceneError(f"{label}.between", None, "is required")
        nodes = []
        for name in t["between"]:
            if name not in node_sets:
                raise SceneError(f"{label}.between", name, f"names no node set (known: {_known(node_sets)})")
            if len(node_sets[name]) != 1:
                raise SceneError(f"{label}.between", name, f"must hold one node, holds {len(node_sets[name])}")
            nodes.append(int(node_sets[name][0]))
        if nodes[0] == nodes[1]:
            raise SceneError(f"{label}.between", t["between"], "joins a node to itself")
        if t["section"] is not None and t["section"] not in index:
            raise SceneError(f"{label}.section", t["section"], f"names no section (known: {', '.join(index)})")
        axis = np.asarray(t["axis"], dtype=float)
        chord = pos[nodes[1]] - pos[nodes[0]]
        if not np.linalg.norm(axis) > 0 or abs(np.dot(axis, chord)) > 1e-9 * np.linalg.norm(axis) * np.linalg.norm(chord):
            raise SceneError(f"{label}.axis", t["axis"], "must be a non-zero direction perpendicular to the hinge bond")
        hinges.append((nodes[0], nodes[1], index[t["section"]] if t["section"] is not None else 0, nodes[1],
                       (axis / np.linalg.norm(axis)).tolist()))
    return hinges


def _apply_supports(tables: list, node_sets: dict, blocked: np.ndarray) -> list:
    supports = []
    for idx, raw in enumerate(tables):
        label = f"supports[{idx}]"
        t = _read_table("supports", raw, label=label)
        if t["node_set"] is None:
            raise SceneError(f"{label}.node_set", None, "is required")
        if t["node_set"] not in node_sets:
            raise SceneError(f"{label}.node_set", t["node_set"], f"names no node set (known: {_known(node_sets)})")
        if (t["type"] is None) == (t["fixed"] is None):
            raise SceneError(f"{label}.type", t["type"], "give exactly one of type and fixed")
        letters = SUPPORT_TYPES[t["type"]] if t["type"] is not None else t["fixed"]
        nodes = node_sets[t["node_set"]]
        for c, letter in enumerate("xyzXYZ"):
            if letter in letters:
                blocked[nodes, c] = True
        supports.append({"node_set": t["node_set"], "fixed": letters, "nodes": nodes})
    return supports


def _resolve_loads(tables: list, node_sets: dict, members: list, mass: np.ndarray, gravity) -> list:
    """Each [[loads]] entry as what the engine evaluates: dead per-node force and moment, or the segments
    (line) or triangles (pressure) of the member whose `.all` set it names."""
    loads = []
    whole = {f"{m['name']}.all": m for m in members}
    for idx, raw in enumerate(tables):
        label = f"loads[{idx}]"
        t = _read_table("loads", raw, label=label)
        for required in ("node_set", "kind"):
            if t[required] is None:
                raise SceneError(f"{label}.{required}", None, "is required")
        if t["node_set"] not in node_sets:
            raise SceneError(f"{label}.node_set", t["node_set"], f"names no node set (known: {_known(node_sets)})")
        kind = t["kind"]
        uses = {"force": ("force",), "moment": ("moment",), "self_weight": ("gravity",), "line": ("value",),
                "pressure": ("value",)}[kind]
        for key in ("force", "moment", "gravity", "value"):
            if key in raw and key not in uses:
                raise SceneError(f"{label}.{key}", raw[key], f"is not used by kind {kind!r}")
        for key in uses:
            if t[key] is None and key != "gravity":
                raise SceneError(f"{label}.{key}", None, f"is required by kind {kind!r}")
        nodes = node_sets[t["node_set"]]
        load = {"kind": kind, "node_set": t["node_set"], "ramp": t["ramp"], "nodes": nodes, "value": t["value"]}
        if kind in ("line", "pressure"):
            member = whole.get(t["node_set"])
            if member is None:
                raise SceneError(f"{label}.node_set", t["node_set"],
                                 f"a {kind} load acts on a whole member: name its `<member>.all` set")
            if kind == "line" and member["segments"] is None:
                raise SceneError(f"{label}.kind", kind, f"member {member['name']!r} is a lattice: it takes a pressure")
            if kind == "pressure" and member["kind"] != "lattice":
                raise SceneError(f"{label}.kind", kind,
                                 f"member {member['name']!r} is a {member['kind']}: it takes a line load (kind \"line\")")
            load.update(segments=member["segments"], triangles=member["triangles"], axis=member["axis"])
        else:
            share = 1.0 / len(nodes)
            f = np.zeros((len(nodes), 3))
            mo = np.zeros((len(nodes), 3))
            if kind == "force":
                f[:] = np.asarray(t["force"]) * share
            elif kind == "moment":
                mo[:] = np.asarray(t["moment"]) * share
            else:
                g = np.asarray(t["gravity"] if t["gravity"] is not None else gravity, dtype=float)
                if not np.any(g != 0):
                    raise SceneError(f"{label}.gravity", g.tolist(), "self_weight needs a non-zero gravity")
                f[:] = mass[nodes, None] * g
            load.update(node_force=f, node_moment=mo)
        loads.append(load)
    return loads


def _check_stop(stop: dict, records: list) -> None:
    kinds = {r["name"]: r["kind"] for r in records}
    for key in ("stress", "strain"):
        if stop[key] is not None and stop[key] not in kinds:
            raise SceneError(f"stop.{key}", stop[key], f"names no record (known: {', '.join(kinds) or 'none'})")
    if (stop["drop"] > 0 or math.isfinite(stop["strain_factor"])) and (stop["stress"] is None or stop["strain"] is None):
        raise SceneError("stop.stress", stop["stress"], "the peak rules (drop, strain_factor) need stress and strain")
    if math.isfinite(stop["max_strain"]) and stop["strain"] is None:
        raise SceneError("stop.strain", None, "max_strain needs the strain record")


def _check_output_records(output: dict, records: list) -> None:
    given = [k for k in ("record_every", "record_every_time", "record_every_strain") if output[k] is not None]
    if len(given) > 1:
        raise SceneError(f"output.{given[1]}", output[given[1]], f"give at most one of {', '.join(given)}")
    if output["record_every_strain"] is not None:
        strain = next((r for r in records if r["name"] == output["record_strain"]), None)
        if strain is None or strain["kind"] != "wall_strain":
            raise SceneError("output.record_strain", output["record_strain"],
                             "record_every_strain needs the name of a wall_strain record")


def _read_expect(tables: list, records: list) -> list:
    names = {r["name"] for r in records}
    out = []
    for idx, raw in enumerate(tables):
        e = _read_table("expect", raw, label=f"expect[{idx}]")
        for required in ("quantity", "value"):
            if e[required] is None:
                raise SceneError(f"expect[{idx}].{required}", None, "is required")
        parts = e["quantity"].split(".")
        if parts[0] == "records" and (len(parts) != 3 or parts[1] not in names
                                      or parts[2] not in ("final", "max", "min")):
            raise SceneError(f"expect[{idx}].quantity", e["quantity"],
                             "records values are records.<name>.final|max|min of a [[records]] name")
        out.append(e)
    return out


def scene_from_dict(data: dict, source: str = "", name: str = "scene") -> Scene:
    """Validate a parsed scene (dict as from TOML) and return a Scene; raise SceneError on bad input."""
    if not isinstance(data, dict):
        raise SceneError("scene", data, "must be a table")
    known = set(SCHEMA)
    for section in data:
        if section not in known:
            raise SceneError(section, data[section], f"unknown section (known: {', '.join(sorted(known))})")
    for section in ARRAY_SECTIONS:
        if section in data and not isinstance(data[section], list):
            raise SceneError(section, data[section], f"must be an array of tables: write [[{section}]]")
    sim = _read_table("simulation", data.get("simulation", {}))
    bond = _read_table("bond", data.get("bond", {}))
    material = _read_table("particle_material", data.get("particle_material", {}))
    output = _read_table("output", data.get("output", {}))
    if (sim["duration"] is None) == (sim["steps"] is None):
        raise SceneError("simulation.duration", sim["duration"], "give exactly one of duration and steps")

    raw_particles = data.get("particles")
    has_members = bool(data.get("members"))
    for section in ("node_sets", "supports", "loads", "hinges"):
        if section in data and not has_members:
            raise SceneError(section, f"[[{section}]]", "needs [[members]] (node sets name member nodes)")
    if data.get("sections") and not has_members:
        first = data["sections"][0]
        raise SceneError("sections[0].name", first.get("name") if isinstance(first, dict) else first,
                         "no bond uses this section (bonds take a section through [[members]])")
    packing_info = {}
    if "packing" in data:
        if raw_particles is not None:
            raise SceneError("particles", "[[particles]]", "give either [packing] or [[particles]], not both")
        pos, radius, packing_info = _particles_from_packing(_read_table("packing", data["packing"]), source)
        rows = [{"pos": None, "radius": None, "mass": None, "inertia": None, "fixed": "", "velocity": [0.0] * 3,
                 "angular_velocity": [0.0] * 3, "force": [0.0] * 3, "moment": [0.0] * 3, "load_until": INF}
                for _ in range(len(radius))]
    else:
        if (not isinstance(raw_particles, list) or not raw_particles) and not has_members:
            raise SceneError("particles", raw_particles, "at least one [[particles]] entry (or a [packing] or "
                             "[[members]]) is needed")
        rows = []
        for idx, p in enumerate(raw_particles or []):
            row = _read_table("particles", p, label=f"particles[{idx}]")
            for required in ("pos", "radius"):
                if row[required] is None:
                    raise SceneError(f"particles[{idx}].{required}", None, "is required")
            rows.append(row)
        pos = np.array([r["pos"] for r in rows], dtype=float).reshape(-1, 3)
        radius = np.array([r["radius"] for r in rows], dtype=float)
    n_explicit = len(rows)
    sections = _resolve_sections(data.get("sections", []), bond)
    bond = _nominal_strength_cov(bond, "bond")
    sections = [_nominal_strength_cov(sec, "bond" if k == 0 else f"sections[{k - 1}]") for k, sec in enumerate(sections)]
    members, node_sets, member_bonds = [], {}, []
    if has_members:
        member_rows, members, node_sets, member_bonds = _resolve_members(data["members"], sections, material, n_explicit)
        pos = np.concatenate([pos, np.array([r["pos"] for r in member_rows], dtype=float).reshape(-1, 3)])
        radius = np.concatenate([radius, np.array([r["radius"] for r in member_rows], dtype=float)])
        rows = rows + member_rows
    n = len(rows)
    density = material["density"]
    mass = np.array([r["mass"] if r["mass"] is not None else density * 4.0 / 3.0 * math.pi * rad ** 3
                     for r, rad in zip(rows, radius)])
    inertia = np.array([r["inertia"] if r["inertia"] is not None else 0.4 * m * rad ** 2
                        for r, m, rad in zip(rows, mass, radius)])
    blocked = np.array([[c in r["fixed"] for c in "xyzXYZ"] for r in rows], dtype=bool).reshape(n, 6)

    pairs = None
    if bond["pairs"] is not None:
        seen = set()
        for k, (i, j) in enumerate(bond["pairs"]):
            for end in (i, j):
                if not 0 <= end < n:
                    raise SceneError(f"bond.pairs[{k}]", [i, j], f"names particle {end}, but there are {n} (0..{n - 1})")
            if i == j:
                raise SceneError(f"bond.pairs[{k}]", [i, j], "bonds a particle to itself")
            key = (min(i, j), max(i, j))
            if key in seen:
                raise SceneError(f"bond.pairs[{k}]", [i, j], "repeats a bond")
            seen.add(key)
        pairs = np.array(sorted(seen), dtype=np.int64).reshape(-1, 2)
    bond_section = None
    hinges = []
    if has_members:
        explicit = pairs
        if explicit is None and n_explicit > 1:  # eta bonds among the explicit particles only
            from tbbm.reference.bond import bond_pairs_by_distance

            explicit = bond_pairs_by_distance(pos[:n_explicit], radius[:n_explicit], bond["contact_radius_multiplier"])
        triples = [(int(i), int(j), 0) for i, j in (explicit if explicit is not None else [])]
        triples += [(min(i, j), max(i, j), sec) for i, j, sec in member_bonds]
        hinges = _resolve_hinges(data.get("hinges", []), node_sets, sections, pos)
        triples += [(min(i, j), max(i, j), sec) for i, j, sec, _, _ in hinges]
        if len({t[:2] for t in triples}) != len(triples):
            raise SceneError("hinges", data.get("hinges"), "a hinge repeats a bond that is already there")
        triples.sort()
        pairs = np.array([t[:2] for t in triples], dtype=np.int64).reshape(-1, 2)
        bond_section = np.array([t[2] for t in triples], dtype=np.int64)
        used = set(bond_section.tolist())
        for k, sec in enumerate(sections[1:], start=1):
            if k not in used:
                raise SceneError(f"sections[{k - 1}].name", sec["name"], "no bond uses this section")
    for k in output["track"]:
        if not 0 <= k < n:
            raise SceneError("output.track", output["track"], f"names particle {k}, but there are {n}")
    _check_coincident(pos, radius)
    center = pos.mean(axis=0)
    seat = packing_info.get("seating_result", {})
    ends = (seat["z_bottom"], seat["z_top"]) if seat.get("platen_seating") == "trim" else None
    groups = _resolve_groups(data.get("groups", []), pos, radius, center, ends)
    node_sets = _resolve_node_sets(data.get("node_sets", []), node_sets, members, pos)
    supports = _apply_supports(data.get("supports", []), node_sets, blocked)
    member_of = np.array([r.get("member", -1) for r in rows], dtype=np.int64) if has_members else None
    walls = _resolve_walls(data.get("walls", []), pos, radius, ends, node_sets, member_of, mass, blocked)
    loads = _resolve_loads(data.get("loads", []), node_sets, members, mass, sim["gravity"])
    records = _resolve_records(data.get("records", []), walls, groups, node_sets, members)
    for idx, r in enumerate(records):
        if r["kind"] == "radial_contact_force" and sim["contacts"] == "off":
            raise SceneError(f"records[{idx}].kind", r["kind"], "reads the particle contacts: simulation.contacts "
                             "is \"off\"")
    stop = _read_table("stop", data.get("stop", {}))
    _check_stop(stop, records)
    _check_output_records(output, records)
    expect = _read_expect(data.get("expect", []), records)
    contact_materials, material_of = _contact_materials(material, members, n, walls)
    return Scene(simulation=sim, bond=bond, material=material, output=output, pos=pos, radius=radius,
                 mass=mass, inertia=inertia, blocked=blocked,
                 velocity=np.array([r["velocity"] for r in rows], dtype=float).reshape(n, 3),
                 angular_velocity=np.array([r["angular_velocity"] for r in rows], dtype=float).reshape(n, 3),
                 force=np.array([r["force"] for r in rows], dtype=float).reshape(n, 3),
                 moment=np.array([r["moment"] for r in rows], dtype=float).reshape(n, 3),
                 load_until=np.array([r["load_until"] for r in rows], dtype=float),
                 pairs=pairs, source=source, name=name, walls=walls, groups=groups, records=records, stop=stop,
                 expect=expect, packing=packing_info, axis_center=center, sections=sections,
                 bond_section=bond_section, hinges=hinges, members=members, node_sets=node_sets, supports=supports, loads=loads,
                 member_of=member_of,
                 contact_materials=contact_materials, material_of=material_of)


def _check_coincident(pos: np.ndarray, radius: np.ndarray) -> None:
    """Two particles at one centre make a bond without a direction, and a particle wholly inside
    another (centre distance < |r_i - r_j|) an overlap larger than its diameter: refuse them by name."""
    order = np.lexsort(pos.T[::-1])
    same = np.all(pos[order[1:]] == pos[order[:-1]], axis=1)
    if same.any():
        k = int(np.argmax(same))
        i, j = sorted((int(order[k]), int(order[k + 1])))
        raise SceneError(f"particles[{j}].pos", pos[j].tolist(), f"coincides with particles[{i}]")
    if len(pos) < 2:
        return
    from scipy.spatial import cKDTree

    pairs = cKDTree(pos).query_pairs(float(radius.max() - radius.min()), output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        inside = np.linalg.norm(pos[j] - pos[i], axis=1) < np.abs(radius[i] - radius[j])
        if inside.any():
            i, j = sorted((int(i[inside][0]), int(j[inside][0])))
            raise SceneError(f"particles[{j}].pos", pos[j].tolist(), f"lies wholly inside or around particles[{i}]")


def load_scene(path: str | Path) -> Scene:
    """Read and validate a TOML scene file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SceneError("scene", str(path), "file not found") from None
    except tomllib.TOMLDecodeError as err:
        raise SceneError("scene", str(path), f"is not valid TOML ({err})") from None
    return scene_from_dict(data, source=str(path), name=path.stem)


def scene_format_markdown() -> str:
    """The key table of docs/scene-format.md, generated from SCHEMA."""
    lines = []
    for section, keys in SCHEMA.items():
        header = f"[[{section}]]" if section in ARRAY_SECTIONS else f"[{section}]"
        lines += [f"### `{header}`", "", "| key | unit | default | meaning |", "| --- | --- | --- | --- |"]
        for k in keys:
            default = "required" if k.default is None and "(required" in k.meaning or k.name in ("pos", "radius") else (
                "-" if k.default is None else (f'"{k.default}"' if isinstance(k.default, str) else k.default))
            if isinstance(default, float) and math.isinf(default):
                default = '"inf"'
            lines.append(f"| `{k.name}` | {k.unit} | {default} | {k.meaning} |")
        lines.append("")
    return "\n".join(lines)
