"""Records, stop rules and expectations of a scene: planned once by the harness, sampled by every engine.

NumPy only (Debian's yade interpreter imports it too). :func:`record_plan` turns a Scene's
``[[records]]``, ``[[groups]]``, ``[[walls]]``, ``[stop]`` and record cadence into a JSON-able plan;
an engine calls :func:`sample` at each record row with its current state, and a :class:`StopWatch`
on the values. Units: SI; strains compression positive, lateral expansion positive.
"""
from __future__ import annotations

import math

import numpy as np

FAILURE_CODES = {"tensile": 1, "compressive": 2, "shear": 3}


def radial_distance(pos: np.ndarray, center, axis: int) -> np.ndarray:
    """Distance (m) of points (n, 3) from the line through `center` along coordinate axis `axis`."""
    a, b = [c for c in range(3) if c != axis]
    return np.hypot(pos[:, a] - center[a], pos[:, b] - center[b])


def radial_force(pos: np.ndarray, force: np.ndarray, axis: int) -> float:
    """N: the sum of the forces (k, 3) on the points pos (k, 3) along each point's outward unit normal from
    the line parallel to `axis` (0-2) through the points' centroid; a point on that line adds nothing."""
    offset = pos - pos.mean(axis=0)
    offset[:, axis] = 0.0
    rho = np.sqrt(np.sum(offset * offset, axis=1))
    on_line = rho == 0.0
    rho[on_line] = 1.0
    return float(np.sum(np.sum(offset * force, axis=1) / rho * ~on_line))


def wall_gap(point_a, normal_a, point_b) -> float:
    """Gap (m) between two facing planes: (p_b - p_a) . n_a."""
    return float(np.dot(np.asarray(point_b) - np.asarray(point_a), normal_a))


def zero_strength_bonds(strength: np.ndarray) -> np.ndarray:
    """Bonds drawn with a zero strength in some mode (eq 34 clipped): they break unloaded in the first
    step, so records count them apart. strength (nb, 3) Pa -> (k,) bond indices."""
    strength = np.asarray(strength, dtype=float).reshape(-1, 3)
    return np.flatnonzero(np.any(strength <= 0.0, axis=1))


def wall_closing(record: dict, walls: list) -> tuple[float, float]:
    """Initial gap (m) of a wall_gap / wall_strain record's two walls and the speed (m/s) at which
    their prescribed motion closes it (its strain is closing t / gap)."""
    a, b = (next(w for w in walls if w["name"] == nm) for nm in record["walls"])
    gap0 = wall_gap(a["point"], a["normal"], b["point"])
    return gap0, -float(np.dot(np.asarray(b["velocity"]) - np.asarray(a["velocity"]), a["normal"]))


def enclosed_volume(pos: np.ndarray, triangles: np.ndarray, rings: list) -> float:
    """Volume (m^3) of the closed surface made of triangles (k, 3) of particle indices, oriented outward,
    and a fan from each ring's current centroid over its nodes (rings: index lists in the order that
    makes the fan outward, as :func:`closed_surface` returns them): the divergence theorem,
    V = (1/6) sum det(a, b, c) over the triangles, taken about the first ring's centroid for round-off."""
    pos = np.asarray(pos, dtype=float)
    origin = pos[rings[0]].mean(axis=0)
    p = pos - origin
    tri = np.asarray(triangles, dtype=np.int64)
    volume = float(np.sum(np.einsum("ij,ij->i", p[tri[:, 0]], np.cross(p[tri[:, 1]], p[tri[:, 2]]))))
    for ring in rings:
        c = p[ring].mean(axis=0)
        a, b = p[ring], p[np.roll(ring, -1)]
        volume += float(np.sum(np.einsum("j,ij->i", c, np.cross(a, b))))
    return volume / 6.0


def closed_surface(pos0: np.ndarray, triangles: np.ndarray, start: list, end: list) -> tuple[np.ndarray, list]:
    """A cylinder lattice's triangles turned outward (their normal away from the axis through the two end
    rings' centroids at the start) and its end rings ordered so that their centroid fans point out of the
    ends: (triangles, [start ring, end ring]) for :func:`enclosed_volume`."""
    pos0 = np.asarray(pos0, dtype=float)
    tri = np.array(triangles, dtype=np.int64)
    c0, c1 = pos0[start].mean(axis=0), pos0[end].mean(axis=0)
    axis = (c1 - c0) / np.linalg.norm(c1 - c0)
    centre = pos0[tri].mean(axis=1)
    radial = (centre - c0) - np.outer((centre - c0) @ axis, axis)
    normal = np.cross(pos0[tri[:, 1]] - pos0[tri[:, 0]], pos0[tri[:, 2]] - pos0[tri[:, 0]])
    inward = np.einsum("ij,ij->i", normal, radial) < 0
    tri[inward] = tri[inward][:, ::-1]
    rings = []
    for ring, out in ((list(start), -axis), (list(end), axis)):
        a, b = pos0[ring[0]] - pos0[ring].mean(axis=0), pos0[ring[1]] - pos0[ring].mean(axis=0)
        rings.append(ring if float(np.cross(a, b) @ out) > 0 else ring[::-1])
    return tri, rings


def record_every_steps(output: dict, records: list, walls: list, dt: float) -> int:
    """Steps between record rows: record_every, or a time or a strain of a wall_strain record turned into
    steps (that strain is linear in time: the walls move at prescribed velocities), else output.every."""
    if output.get("record_every") is not None:
        return int(output["record_every"])
    if output.get("record_every_time") is not None:
        return max(1, int(round(output["record_every_time"] / dt)))
    if output.get("record_every_strain") is not None:
        rec = next(r for r in records if r["name"] == output["record_strain"])
        gap0, closing = wall_closing(rec, walls)
        if closing <= 0:
            raise ValueError(f"output.record_every_strain: the walls of {rec['name']} do not close")
        return max(1, int(round(output["record_every_strain"] * gap0 / (closing * dt))))
    return int(output["every"])


def record_plan(scene, dt: float, strength: np.ndarray) -> dict:
    """The JSON-able plan an engine samples: columns, cadence, what each column reads and its start value."""
    walls = {w["name"]: k for k, w in enumerate(scene.walls)}
    pos0 = np.asarray(scene.pos, dtype=float)
    center = [float(c) for c in scene.axis_center]
    items = []
    for r in scene.records:
        item = {"name": r["name"], "kind": r["kind"]}
        axis = {"x": 0, "y": 1, "z": 2, "X": 3, "Y": 4, "Z": 5, "norm": -1}[r["axis"]]
        if r["kind"] in ("wall_force", "wall_stress", "wall_contacts"):
            item["walls"] = [walls[r["wall"]]] if r["wall"] is not None else [walls[nm] for nm in r["walls"]]
            item["area"] = r["area"] if r["kind"] == "wall_stress" else 1.0
            item["mean"] = r["kind"] != "wall_contacts"  # forces: the mean of two walls; contacts: the sum
        elif r["kind"] in ("wall_gap", "wall_strain"):
            item["walls"] = [walls[nm] for nm in r["walls"]]
            a, b = (scene.walls[k] for k in item["walls"])
            item["gap0"] = wall_gap(a["point"], a["normal"], b["point"])
        elif r["kind"] == "group_mean":
            item.update(axis=axis, members=scene.groups[r["group"]].tolist())
        elif r["kind"] == "group_strain":
            lo, hi = (scene.groups[g] for g in r["groups"])
            item.update(axis=axis, low=lo.tolist(), high=hi.tolist(),
                        d0=float(np.mean(pos0[hi, axis]) - np.mean(pos0[lo, axis])))
        elif r["kind"] in ("lateral_strain", "lateral_strain_fit"):
            members = scene.groups[r["group"]]
            item.update(axis=axis, members=members.tolist(),
                        rho0=radial_distance(pos0[members], center, axis).tolist())
        elif r["kind"] == "broken_bonds":
            item["mode"] = r["mode"]
        elif r["kind"] in ("node_displacement", "node_rotation", "reaction"):
            members = scene.node_sets[r["node_set"]]
            item.update(axis=axis, members=members.tolist(),
                        start=np.mean(pos0[members], axis=0).tolist())
        elif r["kind"] == "radial_contact_force":
            item.update(axis=axis, members=scene.node_sets[r["node_set"]].tolist())
        elif r["kind"] == "node_distance":
            item.update(low=scene.node_sets[r["node_sets"][0]].tolist(), high=scene.node_sets[r["node_sets"][1]].tolist())
        elif r["kind"] == "enclosed_volume":
            member = next(m for m in scene.members if m["name"] == r["member"])
            tri, rings = closed_surface(pos0, member["triangles"], scene.node_sets[r["member"] + ".start"].tolist(),
                                        scene.node_sets[r["member"] + ".end"].tolist())
            item.update(triangles=tri.tolist(), rings=[[int(k) for k in ring] for ring in rings])
        items.append(item)
    return {
        "columns": ["step", "time"] + [r["name"] for r in scene.records],
        "every": record_every_steps(scene.output, scene.records, scene.walls, dt),
        "items": items,
        "center": center,
        "zero_strength": zero_strength_bonds(strength).tolist(),
        "stop": {k: (v if not (isinstance(v, float) and math.isinf(v)) else "inf") for k, v in scene.stop.items()},
        "walls": [{"name": w["name"], "normal": [float(c) for c in w["normal"]]} for w in scene.walls],
    }


def sample(plan: dict, step: int, time: float, pos: np.ndarray, wall_point: np.ndarray, wall_force: np.ndarray,
           wall_contacts, failure: np.ndarray, rotation: np.ndarray | None = None, net_force: np.ndarray | None = None,
           net_moment: np.ndarray | None = None, contact_force: np.ndarray | None = None) -> list:
    """One row of records.csv. pos (n, 3) m now; wall_point (nw, 3) m; wall_force (nw, 3) N, the force ON
    each wall; wall_contacts (nw,) particles touching each wall; failure (nb,) per bond 0 intact,
    1 tensile, 2 compressive, 3 shear (bond order of the harness). Structures' records also read
    rotation (n, 3) rad, the rotation vectors from the start, and net_force (N) and net_moment (N m),
    (n, 3): the sum of the applied (gravity included) and internal loads on each particle in the step,
    before damping (a support's reaction is minus that sum over its nodes). radial_contact_force reads
    contact_force (N, (n, 3)): each particle's load from its particle contacts in the step (walls and
    bonds not in it)."""
    pos = np.asarray(pos, dtype=float)
    normals = [np.asarray(w["normal"]) for w in plan["walls"]]
    failure = np.asarray(failure, dtype=np.int64)
    loaded = failure.copy()
    if plan["zero_strength"]:
        loaded[np.asarray(plan["zero_strength"], dtype=np.int64)] = 0
    row = [int(step), float(time)]
    for it in plan["items"]:
        kind = it["kind"]
        if kind in ("wall_force", "wall_stress"):
            push = [-float(np.dot(wall_force[k], normals[k])) for k in it["walls"]]
            row.append(0.5 * (push[0] + push[1]) / it["area"] if len(push) == 2 else push[0] / it["area"])
        elif kind == "wall_contacts":
            row.append(float(sum(int(wall_contacts[k]) for k in it["walls"])))
        elif kind in ("wall_gap", "wall_strain"):
            a, b = it["walls"]
            gap = wall_gap(wall_point[a], normals[a], wall_point[b])
            row.append(gap if kind == "wall_gap" else (it["gap0"] - gap) / it["gap0"])
        elif kind == "group_mean":
            row.append(float(np.mean(pos[it["members"], it["axis"]])))
        elif kind == "group_strain":
            d = float(np.mean(pos[it["high"], it["axis"]]) - np.mean(pos[it["low"], it["axis"]]))
            row.append((it["d0"] - d) / it["d0"])
        elif kind in ("lateral_strain", "lateral_strain_fit"):
            rho0 = np.asarray(it["rho0"])
            d_rho = radial_distance(pos[it["members"]], plan["center"], it["axis"]) - rho0
            row.append(float(np.mean(d_rho) / np.mean(rho0)) if kind == "lateral_strain"
                       else float(np.sum(d_rho * rho0) / np.sum(rho0 * rho0)))
        elif kind == "node_displacement":
            shift = np.mean(pos[it["members"]], axis=0) - np.asarray(it["start"])
            row.append(float(np.linalg.norm(shift)) if it["axis"] < 0 else float(shift[it["axis"]]))
        elif kind == "node_rotation":
            row.append(float(np.mean(np.asarray(rotation)[it["members"], it["axis"] % 3])))
        elif kind == "reaction":
            loads = net_force if it["axis"] < 3 else net_moment
            row.append(-float(np.sum(np.asarray(loads)[it["members"], it["axis"] % 3])))
        elif kind == "radial_contact_force":
            row.append(radial_force(pos[it["members"]], np.asarray(contact_force)[it["members"]], it["axis"]))
        elif kind == "node_distance":
            row.append(float(np.linalg.norm(np.mean(pos[it["high"]], axis=0) - np.mean(pos[it["low"]], axis=0))))
        elif kind == "enclosed_volume":
            row.append(enclosed_volume(pos, it["triangles"], it["rings"]))
        elif kind == "broken_bonds":
            mode = it["mode"]
            row.append(float(np.count_nonzero(loaded > 0) if mode == "all"
                             else np.count_nonzero(loaded == FAILURE_CODES[mode])))
        else:  # pragma: no cover - the schema knows every kind
            raise AssertionError(kind)
    return row


class StopWatch:
    """The [stop] rules, checked at each record row: max_strain; after the peak of the stress record,
    stress < drop x peak, or strain > strain_factor x strain at peak with stress < 0.95 peak (both only
    beyond min_strain). ``check(row)`` returns the reason to stop, or None."""

    def __init__(self, plan: dict):
        stop = {k: (math.inf if v == "inf" else v) for k, v in plan["stop"].items()}
        self.stop = stop
        cols = plan["columns"]
        self.k_stress = cols.index(stop["stress"]) if stop.get("stress") else None
        self.k_strain = cols.index(stop["strain"]) if stop.get("strain") else None
        self.peak = {"stress": -math.inf, "strain": 0.0, "step": 0}

    def check(self, row: list):
        s = row[self.k_stress] if self.k_stress is not None else None
        e = row[self.k_strain] if self.k_strain is not None else None
        if s is not None and s > self.peak["stress"]:
            self.peak = {"stress": s, "strain": e if e is not None else 0.0, "step": row[0]}
        stop = self.stop
        if e is not None and e >= stop["max_strain"]:
            return "max_strain"
        if s is None or e is None or not e > stop["min_strain"] or not self.peak["stress"] > 0:
            return None
        if stop["drop"] > 0 and s < stop["drop"] * self.peak["stress"]:
            return f"stress < {stop['drop']:g} peak"
        if e > stop["strain_factor"] * self.peak["strain"] and s < 0.95 * self.peak["stress"]:
            return f"strain > {stop['strain_factor']:g} strain at peak"
        return None


def records_summary(columns: list, rows: list) -> dict:
    """Per record column: final, max and min (summary.json's "records"; [[expect]] reads them)."""
    out = {}
    if not rows:
        return out
    data = np.asarray(rows, dtype=float)
    for k, name in enumerate(columns[2:], start=2):
        col = data[:, k]
        out[name] = {"final": float(col[-1]), "max": float(np.max(col)), "min": float(np.min(col))}
    return out


def lookup(summary: dict, path: str):
    """The value at a dotted path of summary.json, or raise KeyError naming the missing part."""
    value = summary
    for part in path.split("."):
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and part.lstrip("-").isdigit() and -len(value) <= int(part) < len(value):
            value = value[int(part)]
        else:
            raise KeyError(f"{path}: no {part!r} in the summary")
    return value


def check_expectations(expect: list, summary: dict) -> list:
    """One dict per [[expect]] entry: quantity, value, got, tolerance, ok (and why)."""
    results = []
    for e in expect:
        try:
            got = float(lookup(summary, e["quantity"]))
        except (KeyError, TypeError, ValueError) as err:
            results.append({**e, "got": None, "ok": False, "error": str(err)})
            continue
        tol = e["abs_tol"] + e["rel_tol"] * abs(e["value"])
        results.append({**e, "got": got, "tolerance": tol, "ok": bool(abs(got - e["value"]) <= tol)})
    return results


def summary_entries(plan: dict, rows: list, stop_reason, walls: list, wall_force) -> dict:
    """The summary.json keys of a run with records or walls, the same for every engine. walls: dicts
    with name and point (m, now); wall_force (nw, 3) N, on each wall in the last step."""
    return {"records": records_summary(plan["columns"], rows), "record_rows": len(rows),
            "stop_reason": stop_reason, "zero_strength_bonds": len(plan["zero_strength"]),
            "walls": [{"name": w["name"], "point": [float(c) for c in w["point"]],
                       "force": [float(c) for c in f]} for w, f in zip(walls, wall_force)]}
