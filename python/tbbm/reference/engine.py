"""The reference engine: runs a Scene with the NumPy bond and contact laws (docs/bond-algorithm.md)."""
from __future__ import annotations

import copy
import math
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tbbm.scene.effects import active_effects, bond_pairs
from tbbm.harness.output import NumericalError, TimeSeries, rotation_vector, snapshot_steps, write_snapshot, write_summary
from tbbm.scene import Scene, SceneError
from tbbm.reference.bond import (FAILURE_MODES, BondState, bond_energy, bond_energy_modes, bond_step, bond_stresses,
                                 apply_releases, create_section_bonds)
from tbbm.reference.loads import ramp_factor, structural_loads
from tbbm.reference.contacts import (ContactState, PlaneState, candidate_pairs, contact_step, pair_material_table,
                                     plane_contact_step)
from tbbm.harness.progress import engine_progress, watched_columns
from tbbm.harness.dynamics import (kinetic_energy, nonviscous_damping, row_dot as dot, step_work_ahead, turn_orientation,
                                   unbalanced_force_ratio, whole_step_kinetic_energy, whole_step_velocity,
                                   unbalanced_load_ratio)
from tbbm.harness.vtk import write_vtk_series
from tbbm.harness.records import StopWatch, check_expectations, record_plan, sample, summary_entries
from tbbm.reference.timestep import (critical_time_step, damping_time_step_factor, network_bond_time_step, paper_bond_time_step,
                       rayleigh_time_step)


@dataclass
class Prepared:
    """Everything decided before the first step: bonds, effects, time step, step count."""
    scene: Scene
    bonds: BondState
    effects: dict
    time_steps: dict
    dt: float
    steps: int
    records: dict | None = None  # harness.records.record_plan, when the scene has walls or records
    snapshots: list = field(default_factory=list)  # steps of output.snapshots (harness.output.snapshot_steps)


def critical_time_steps(scene: Scene, bonds: BondState, effects: dict) -> dict:
    """Rayleigh (if contacts), the paper's per-bond and the network bound, and their minimum (s)."""
    steps = {"rayleigh": math.inf, "paper_bond": math.inf, "network_bond": math.inf}
    if effects["contacts"]:
        mat = scene.material
        if scene.material_of is None:
            steps["rayleigh"] = rayleigh_time_step(float(scene.radius.min()), mat["density"], mat["young"],
                                                   mat["poisson"])
        else:  # the smallest over the materials, each on its own smallest particle
            steps["rayleigh"] = min(rayleigh_time_step(float(scene.radius[scene.material_of == k].min()),
                                                       m["density"], m["young"], m["poisson"])
                                    for k, m in enumerate(scene.contact_materials)
                                    if np.any(scene.material_of == k))  # [particle_material] may have none
    if effects["bonds"]:
        steps["paper_bond"] = paper_bond_time_step(bonds.a, bonds.b, bonds.terms, scene.mass, scene.inertia)
        steps["network_bond"] = network_bond_time_step(bonds.a, bonds.b, bonds.terms, scene.mass, scene.inertia,
                                                       scene.blocked)
    damping = scene.simulation["damping"] if effects["damping"] else 0.0
    steps["damping_factor"] = damping_time_step_factor(damping)
    steps["critical"] = critical_time_step(steps["paper_bond"], steps["network_bond"], steps["rayleigh"],
                                           bool(effects["contacts"]), damping)
    return steps


def resolve_time_step(simulation: dict, critical: float) -> float:
    """dt = xi x critical (eq 40) for "auto"; an explicit dt above the critical step is refused."""
    if simulation["dt"] == "auto":
        if not math.isfinite(critical):
            raise SceneError("simulation.dt", "auto", "nothing limits the step (no bonds, no contacts): give dt in s")
        return simulation["dt_safety"] * critical
    dt = simulation["dt"]
    if dt > critical:
        raise SceneError("simulation.dt", dt, f"is above the critical time step {critical:.6g} s")
    return dt


def prepare(scene: Scene) -> Prepared:
    """Build bonds and decide effects and dt; raises SceneError before anything runs."""
    pairs = bond_pairs(scene)
    length = np.linalg.norm(scene.pos[pairs[:, 1]] - scene.pos[pairs[:, 0]], axis=1) if len(pairs) else []
    for k, dist in enumerate(length):
        if dist == 0:
            raise SceneError("bond.pairs", pairs[k].tolist(), "joins two particles at the same centre")
    effects = active_effects(scene, pairs)
    bonds = create_section_bonds(pairs, scene.bond_section, scene.pos, scene.radius, scene.sections or [scene.bond],
                                 scene.simulation["seed"])
    if scene.hinges:  # released end moments: the hinge bonds' stiffness condensed (docs/structures.md)
        keys = bonds.a * scene.n_particles + bonds.b
        releases = []
        for i, j, _, node, axis in scene.hinges:
            k = int(np.searchsorted(keys, min(i, j) * scene.n_particles + max(i, j)))
            releases.append((k, "a" if node == bonds.a[k] else "b", axis))
        try:
            apply_releases(bonds, releases)
        except ValueError as err:
            raise SceneError("hinges.axis", [h[4] for h in scene.hinges], str(err)) from None
    time_steps = critical_time_steps(scene, bonds, effects)
    dt = resolve_time_step(scene.simulation, time_steps["critical"])
    sim = scene.simulation
    steps = sim["steps"] if sim["steps"] is not None else int(math.ceil(sim["duration"] / dt - 1e-9))
    plan = record_plan(scene, dt, bonds.strength) if (scene.records or scene.walls) else None
    return Prepared(scene, bonds, effects, time_steps, dt, steps, plan,
                    snapshot_steps(scene.output["snapshots"], dt, steps))


def bond_records(bonds: BondState) -> list[dict]:
    """Per-bond result records of summary.json (same keys for every engine)."""
    if len(bonds.a) == 0:
        return []
    stress = bond_stresses(bonds.force_local, bonds.geometry)
    energy = bond_energy_modes(bonds.force_local, bonds.terms).sum(axis=1)
    records = []
    for k in range(len(bonds.a)):
        f = int(bonds.failure[k])
        records.append({
            "i": int(bonds.a[k]), "j": int(bonds.b[k]), "intact": f == 0, "failure": FAILURE_MODES[f],
            "failure_time": None if f == 0 else float(bonds.failure_time[k]),
            "failure_pos": None if f == 0 else bonds.failure_pos[k].tolist(),
            "force_local": bonds.force_local[k].tolist(), "stress": stress[k].tolist(),
            "strength": bonds.strength[k].tolist(), "energy": float(energy[k]) if f == 0 else 0.0,
            "length0": float(bonds.length0[k])})
    return records


def member_forces(scene: Scene, bonds: BondState) -> list[dict]:
    """Internal forces along each member: per bond of a member, its midpoint's distance s (m) along the
    member's initial bonds from its first node, and the end-b local loads on the bond: N (axial, tension
    positive), V2, V3 (shear, N), T (twist), M2, M3 (bending, N m), in the bond's current frame."""
    rows = []
    if scene.member_of is None:
        return rows
    owner = scene.member_of[bonds.a]
    same = owner == scene.member_of[bonds.b]
    for k, member in enumerate(scene.members):
        idx = np.flatnonzero(same & (owner == k))
        run = np.cumsum(bonds.length0[idx]) - 0.5 * bonds.length0[idx]
        for s, b in zip(run, idx):
            F = bonds.force_local[b]
            rows.append({"member": member["name"], "bond": int(b), "i": int(bonds.a[b]), "j": int(bonds.b[b]),
                         "section": int(bonds.section[b]), "s": float(s), "N": F[6], "V2": F[7], "V3": F[8],
                         "T": F[9], "M2": F[10], "M3": F[11], "intact": bool(bonds.intact[b])})
    return rows


def write_member_forces(path: Path, scene: Scene, bonds: BondState) -> None:
    """OUT/member_forces.csv: member_forces at the end of the run, one line per bond of a member."""
    rows = member_forces(scene, bonds)
    keys = ["member", "bond", "i", "j", "section", "s", "N", "V2", "V3", "T", "M2", "M3", "intact"]
    with open(path, "w") as fh:
        fh.write(",".join(keys) + "\n")
        for r in rows:
            fh.write(",".join(f"{r[k]:.17g}" if isinstance(r[k], float) else str(r[k]) for k in keys) + "\n")


def snapshot_bonds(bonds: BondState) -> dict:
    """The bonds of a snapshot (harness.output.write_snapshot), in the scene's bond order."""
    return {"i": bonds.a, "j": bonds.b, "failure": bonds.failure, "force_local": bonds.force_local}


def wall_velocity_step(wall: dict, force_on_wall: np.ndarray, t: float, dt: float, alpha: float) -> None:
    """The velocity a wall moves with in this step (m/s), in place. A force-driven wall (`force` F until
    `force_until`, ramped from 0 over `force_ramp`: F ramp_factor(t, force_ramp), t the step's start) is a
    rigid body of mass M free along its normal n: with the particles' push P = -(f_w . n) of this step and
    R = F - P, Cundall's damping R (1 - alpha sign(R u')) at the
    predicted speed u' = u + dt R / (2 M), its speed u += dt R / M; after force_until, and for every
    other wall, the prescribed velocity."""
    if wall.get("force") is None:
        return
    if t >= wall["force_until"]:
        wall["velocity"] = wall["prescribed"]
        return
    push = -float(np.dot(force_on_wall, wall["normal"]))
    resultant = wall["force"] * ramp_factor(t, wall["force_ramp"]) - push
    if alpha > 0:
        predicted = wall["speed"] + 0.5 * dt * resultant / wall["mass"]
        resultant = resultant * (1.0 - alpha * float(np.sign(resultant * predicted)))
    wall["speed"] = wall["speed"] + dt * resultant / wall["mass"]
    wall["velocity"] = wall["speed"] * np.asarray(wall["normal"], dtype=float)


def run(scene: Scene, out: Path | None = None, prepared: Prepared | None = None, progress=True) -> dict:
    """Run the scene; write DIR/summary.json and DIR/timeseries.csv when `out` is given.

    progress: True a line on stderr at least every 10 s (step, time, the [stop] rule's records, broken
    bonds, wall time, time left) and all of them in OUT/progress.log; a stream: those lines there; False
    or None: none (tbbm.harness.progress.engine_progress).

    Returns the summary dict; the time series is in summary["_timeseries"] (not written to JSON).
    Raises NumericalError (after writing what it has) if a non-finite value appears.
    """
    prep = prepared or prepare(scene)
    bonds = copy.deepcopy(prep.bonds)  # runs from one Prepared stay independent: the state advances here
    effects, dt = prep.effects, prep.dt
    sim, material = scene.simulation, scene.material
    n = scene.n_particles
    pos, vel, angvel = scene.pos.copy(), scene.velocity.copy(), scene.angular_velocity.copy()
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    inv_mass, inv_inertia = 1.0 / scene.mass, 1.0 / scene.inertia
    free_t, free_r = ~scene.blocked[:, :3], ~scene.blocked[:, 3:]
    gravity = np.array(sim["gravity"])
    contacts = ContactState()
    table = pair_material_table(scene.contact_materials) if scene.material_of is not None else None
    bond_keys = bonds.a * n + bonds.b
    mean_length = float(np.mean(bonds.length0)) if len(bonds.a) else 1.0
    tracked = scene.output["track"]
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    series = TimeSeries(out / "timeseries.csv" if out is not None else None, tracked)
    dissipated = external_work = 0.0
    # the energy columns' instant is that of the last step's forces: the part of that step's work and
    # dissipation booked after it (step_work_ahead) is left out of the rows; row 0 has the given velocities
    work_ahead = dissipated_ahead = 0.0
    kinetic = kinetic_energy(scene.mass, scene.inertia, vel, angvel)
    alpha = sim["damping"]
    walls = [dict(w, point=np.array(w["point"], dtype=float)) for w in scene.walls]
    for w in walls:
        touching = w.get("touching")
        if touching is not None and len(touching) < n:
            w["touch_mask"] = np.zeros(n, dtype=bool)
            w["touch_mask"][touching] = True
        w["prescribed"] = np.array(w["velocity"], dtype=float)
        if w.get("force") is not None:  # force-driven: free along its normal, from rest
            w["speed"] = 0.0
            w["velocity"] = np.zeros(3)
    planes = [PlaneState(np.zeros((n, 3))) for _ in walls]
    wall_force = np.zeros((len(walls), 3))
    plan = prep.records
    watch = StopWatch(plan) if plan is not None else None
    record_rows: list = []
    records_file = None
    if plan is not None and out is not None:
        records_file = open(out / "records.csv", "w")
        records_file.write(",".join(plan["columns"]) + "\n")
    stop_reason = None
    prog = engine_progress(progress, "reference", prep.steps, out)
    watched = watched_columns(plan)

    def report(step_no, final=False):
        shown = {name: record_rows[-1][k] for name, k in watched} if record_rows else None
        broken = int(np.count_nonzero(~bonds.intact)) if effects["bonds"] else None
        if final:
            prog.finish(step_no, step_no * dt, broken, shown)
        else:
            prog.update(step_no, step_no * dt, broken, shown)

    start = wallclock.perf_counter()
    status, step = "completed", 0
    snapshots = set(prep.snapshots) if out is not None else set()
    force = moment = contact_force = np.zeros((n, 3))

    def row(step_no, unbalanced):
        stored = contacts.energy + sum(p.energy for p in planes)  # particle and platen contacts
        values = [step_no, step_no * dt, kinetic, bond_energy(bonds), stored, dissipated - dissipated_ahead,
                  external_work - work_ahead,
                  int(np.sum(~bonds.intact)), unbalanced]
        values += [float(pos[k, c]) for k in tracked for c in range(3)]
        if not all(math.isfinite(v) for v in values[:8]):
            raise NumericalError(f"non-finite value at step {step_no} (time {step_no * dt:.6g} s)")
        series.append(values)

    def record(step_no):
        values = sample(plan, step_no, step_no * dt, pos, np.array([w["point"] for w in walls]).reshape(-1, 3),
                        wall_force, [p.contacts for p in planes], bonds.failure, rotation=rotation_vector(quat),
                        net_force=force + scene.mass[:, None] * gravity, net_moment=moment,
                        contact_force=contact_force)
        if not all(math.isfinite(v) for v in values):
            raise NumericalError(f"non-finite record at step {step_no} (time {step_no * dt:.6g} s)")
        record_rows.append(values)
        if records_file is not None:
            records_file.write(",".join(f"{v:.17g}" if isinstance(v, float) else str(v) for v in values) + "\n")
            records_file.flush()
        return watch.check(values)

    try:
        row(0, math.nan)
        if plan is not None:
            record(0)
        for step in range(1, prep.steps + 1):
            t = (step - 1) * dt
            force = np.zeros((n, 3))
            moment = np.zeros((n, 3))
            scale_sum, scale_count = 0.0, 0  # interaction force magnitudes, for the unbalanced ratio
            if effects["bonds"]:
                fb, mb, newly, mag, cnt = bond_step(bonds, pos, vel, angvel, dt, t, breakage=effects["breakage"])
                scale_sum += mag
                scale_count += cnt
                force += fb
                moment += mb
                if newly.any():  # the strain energy of a broken bond is released, not kept
                    dissipated += float(bond_energy_modes(bonds.force_local[newly], bonds.terms[newly]).sum())
            if effects["contacts"]:
                cand = candidate_pairs(pos, scene.radius)
                keys = cand[:, 0] * n + cand[:, 1]
                intact_keys = bond_keys[bonds.intact]
                cand = cand[~np.isin(keys, intact_keys)]
                if scene.member_of is not None:  # particles of one member are bonded neighbours: no contacts
                    own = scene.member_of[cand[:, 0]]
                    cand = cand[(own < 0) | (own != scene.member_of[cand[:, 1]])]
                keys = cand[:, 0] * n + cand[:, 1]
                overlap0 = np.zeros(len(cand))
                was_bonded = np.isin(keys, bond_keys)
                if was_bonded.any():
                    overlap0[was_bonded] = bonds.overlap0[np.searchsorted(bond_keys, keys[was_bonded])]
                before = contacts.energy
                fc, mc, mag, cnt = contact_step(contacts, cand, overlap0, pos, vel, angvel, scene.radius,
                                                scene.mass, material, dt, effects["rolling_friction"], table,
                                                scene.material_of)
                scale_sum += mag
                scale_count += cnt
                force += fc
                moment += mc
                contact_loads = (fc, mc, contacts.energy - before)
                contact_force = fc
            plane_loads = []
            for k, (wall, plane) in enumerate(zip(walls, planes)):
                before = plane.energy
                fw, mw, wall_force[k] = plane_contact_step(plane, wall, pos, vel, angvel, scene.radius, scene.mass,
                                                           material, dt)
                force += fw
                moment += mw
                scale_sum += float(np.sum(np.sqrt(dot(fw, fw))))
                scale_count += plane.contacts
                plane_loads.append((fw, mw, plane.energy - before))
            for k, wall in enumerate(walls):
                wall_velocity_step(wall, wall_force[k], t, dt, alpha if t < sim["damping_until"] else 0.0)
                carried = wall.get("carried")
                if carried is not None and len(carried):  # sealed to the wall: its normal component is blocked
                    vel[carried, wall["axis"]] = wall["velocity"][wall["axis"]]
            loaded = (t < scene.load_until)[:, None]
            f_ext = np.where(loaded, scene.force, 0.0)
            m_ext = np.where(loaded, scene.moment, 0.0)
            if scene.loads:  # [[loads]]: dead and follower, ramped; their work enters external_work below
                f_struct, m_struct = structural_loads(scene.loads, n, pos, t)
                f_ext = f_ext + f_struct
                m_ext = m_ext + m_struct
            force += f_ext
            moment += m_ext
            loaded_count = int(np.count_nonzero(np.any(f_ext != 0, axis=1)))
            scale_sum += float(np.sum(np.sqrt(dot(f_ext, f_ext))))
            scale_count += loaded_count
            if alpha > 0 and t < sim["damping_until"]:
                damped_f = nonviscous_damping(force, vel, inv_mass, dt, alpha)
                damped_m = nonviscous_damping(moment, angvel, inv_inertia, dt, alpha)
            else:
                damped_f, damped_m = force, moment
            acc = (damped_f * inv_mass[:, None] + gravity) * free_t
            alpha_rot = damped_m * inv_inertia[:, None] * free_r
            vel_new = vel + acc * dt
            angvel_new = angvel + alpha_rot * dt
            v_mid, w_mid = whole_step_velocity(vel, vel_new), whole_step_velocity(angvel, angvel_new)
            kinetic = whole_step_kinetic_energy(scene.mass, scene.inertia, vel, vel_new, angvel, angvel_new)
            weight = scene.mass[:, None] * gravity
            external_work += float(np.sum(f_ext * v_mid) + np.sum(m_ext * w_mid) + np.sum(weight * v_mid)) * dt
            work_ahead = (step_work_ahead(f_ext, vel_new, dt) + step_work_ahead(m_ext, angvel_new, dt)
                          + step_work_ahead(weight, vel_new, dt))
            # damping work on free components only: a blocked one never feels its damped force
            lost_f, lost_m = (damped_f - force) * free_t, (damped_m - moment) * free_r
            dissipated -= float(np.sum(lost_f * v_mid) + np.sum(lost_m * w_mid)) * dt
            dissipated_ahead = -step_work_ahead(lost_f, vel_new, dt) - step_work_ahead(lost_m, angvel_new, dt)
            if effects["contacts"]:
                # what the particles put into the contacts, at the mid-step velocities (the power of
                # leap-frog; v(n-1/2) would bias it by |F|^2 dt^2 / 2m every step), less what they store
                fc, mc, stored = contact_loads
                dissipated += -float(np.sum(fc * v_mid) + np.sum(mc * w_mid)) * dt - stored
                dissipated_ahead -= step_work_ahead(fc, vel_new, dt) + step_work_ahead(mc, angvel_new, dt)
            for wall, (fw, mw, stored) in zip(walls, plane_loads):
                # the wall's push on its prescribed path is external work; what the particles and the wall
                # put into the contact, less what it stores, the dashpot and sliding dissipated
                push = fw.sum(axis=0)
                external_work += float(np.dot(push, wall["velocity"])) * dt
                work_ahead += step_work_ahead(push, wall["velocity"], dt)
                into = -float(np.sum(fw * (v_mid - wall["velocity"])) + np.sum(mw * w_mid)) * dt
                dissipated += into - stored
                dissipated_ahead -= (step_work_ahead(fw, vel_new - wall["velocity"], dt)
                                     + step_work_ahead(mw, angvel_new, dt))
            vel, angvel = vel_new, angvel_new
            pos = pos + vel * dt

            def unbalanced_now():
                net = force + scene.mass[:, None] * gravity
                if scene.member_of is None:
                    return unbalanced_force_ratio(net, free_t, scale_sum, scale_count)
                live = bonds.intact
                moment_scale = float(np.sum(np.linalg.norm(bonds.force_local[live, 3:6], axis=1))
                                     + np.sum(np.sqrt(dot(m_ext, m_ext))))
                return unbalanced_load_ratio(net, moment, free_t, free_r, scale_sum, moment_scale, scale_count,
                                             mean_length)
            quat = turn_orientation(quat, angvel, dt)
            for wall in walls:  # prescribed motion, integrated as the particles are
                wall["point"] = wall["point"] + wall["velocity"] * dt
            if step in snapshots:
                write_snapshot(out, step, step * dt, pos, bonds=snapshot_bonds(bonds))
            if plan is not None and step % plan["every"] == 0:
                stop_reason = record(step)
                if stop_reason is not None:
                    unbalanced = unbalanced_now()
                    row(step, unbalanced)
                    status = "stopped"
                    break
            if step % scene.output["every"] == 0 or step == prep.steps:
                unbalanced = unbalanced_now()
                row(step, unbalanced)
                if 0 < sim["static_tolerance"] and unbalanced < sim["static_tolerance"]:
                    status = "static"
                    break
            if prog is not None and prog.due(step):
                report(step)
    except NumericalError as err:
        if prog is not None:
            report(step, final=True)
        series.close()
        if records_file is not None:
            records_file.close()
        if out is not None:
            write_summary(out / "summary.json", {"engine": "reference", "status": "diverged", "error": str(err),
                                                 "dt": dt, "steps": step, "active_effects": effects})
        raise
    series.close()
    if plan is not None and (not record_rows or record_rows[-1][0] != step):
        record(step)  # the last step is always a row
    if records_file is not None:
        records_file.close()
    if prog is not None:
        report(step, final=True)
    summary = {
        "engine": "reference",
        "scene": scene.source,
        "status": status,
        "steps": step,
        "dt": dt,
        "time": step * dt,
        "wall_seconds": wallclock.perf_counter() - start,
        "active_effects": effects,
        "critical_time_steps": prep.time_steps,
        "particles": [{"pos": pos[k].tolist(), "rotation": r.tolist(), "velocity": vel[k].tolist(),
                       "angular_velocity": angvel[k].tolist(), "force": force[k].tolist(),
                       "moment": moment[k].tolist()}
                      for k, r in enumerate(rotation_vector(quat))],
        "bonds": bond_records(bonds),
        "energy": {"kinetic": series.rows[-1][2], "bond": series.rows[-1][3], "contact": series.rows[-1][4],
                   "dissipated": series.rows[-1][5], "external_work": series.rows[-1][6]},
    }
    if plan is not None:
        summary.update(summary_entries(plan, record_rows, stop_reason, walls, wall_force))
    if scene.expect:
        summary["expect"] = check_expectations(scene.expect, summary)
    if out is not None:
        write_summary(out / "summary.json", summary)
        if scene.members and len(bonds.a):
            write_member_forces(out / "member_forces.csv", scene, bonds)
        if prep.snapshots:
            write_vtk_series(out, scene)
    summary["_timeseries"] = series
    return summary
