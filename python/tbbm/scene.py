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
    ],
}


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

    @property
    def n_particles(self) -> int:
        return len(self.radius)


def scene_from_dict(data: dict, source: str = "", name: str = "scene") -> Scene:
    """Validate a parsed scene (dict as from TOML) and return a Scene; raise SceneError on bad input."""
    if not isinstance(data, dict):
        raise SceneError("scene", data, "must be a table")
    known = set(SCHEMA)
    for section in data:
        if section not in known:
            raise SceneError(section, data[section], f"unknown section (known: {', '.join(sorted(known))})")
    sim = _read_table("simulation", data.get("simulation", {}))
    bond = _read_table("bond", data.get("bond", {}))
    material = _read_table("particle_material", data.get("particle_material", {}))
    output = _read_table("output", data.get("output", {}))
    if (sim["duration"] is None) == (sim["steps"] is None):
        raise SceneError("simulation.duration", sim["duration"], "give exactly one of duration and steps")

    raw_particles = data.get("particles")
    if not isinstance(raw_particles, list) or not raw_particles:
        raise SceneError("particles", raw_particles, "at least one [[particles]] entry is needed")
    rows = []
    for idx, p in enumerate(raw_particles):
        row = _read_table("particles", p, label=f"particles[{idx}]")
        for required in ("pos", "radius"):
            if row[required] is None:
                raise SceneError(f"particles[{idx}].{required}", None, "is required")
        rows.append(row)
    n = len(rows)
    radius = np.array([r["radius"] for r in rows])
    density = material["density"]
    mass = np.array([r["mass"] if r["mass"] is not None else density * 4.0 / 3.0 * math.pi * r["radius"] ** 3
                     for r in rows])
    inertia = np.array([r["inertia"] if r["inertia"] is not None else 0.4 * m * r["radius"] ** 2
                        for r, m in zip(rows, mass)])
    blocked = np.array([[c in r["fixed"] for c in "xyzXYZ"] for r in rows], dtype=bool)
    pos = np.array([r["pos"] for r in rows], dtype=float)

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
    for k in output["track"]:
        if not 0 <= k < n:
            raise SceneError("output.track", output["track"], f"names particle {k}, but there are {n}")
    _check_coincident(pos, radius)
    return Scene(simulation=sim, bond=bond, material=material, output=output, pos=pos, radius=radius,
                 mass=mass, inertia=inertia, blocked=blocked,
                 velocity=np.array([r["velocity"] for r in rows], dtype=float),
                 angular_velocity=np.array([r["angular_velocity"] for r in rows], dtype=float),
                 force=np.array([r["force"] for r in rows], dtype=float),
                 moment=np.array([r["moment"] for r in rows], dtype=float),
                 load_until=np.array([r["load_until"] for r in rows], dtype=float),
                 pairs=pairs, source=source, name=name)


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
        header = f"[[{section}]]" if section == "particles" else f"[{section}]"
        lines += [f"### `{header}`", "", "| key | unit | default | meaning |", "| --- | --- | --- | --- |"]
        for k in keys:
            default = "required" if k.default is None and k.name in ("pos", "radius") else (
                "-" if k.default is None else (f'"{k.default}"' if isinstance(k.default, str) else k.default))
            if isinstance(default, float) and math.isinf(default):
                default = '"inf"'
            lines.append(f"| `{k.name}` | {k.unit} | {default} | {k.meaning} |")
        lines.append("")
    return "\n".join(lines)
