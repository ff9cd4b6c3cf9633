"""The LIGGGHTS engine: runs a Scene in Debian's LIGGGHTS 3.8 with the TBBM fix styles
(liggghts_style/: fix bond/timoshenko on the C++ core, fix tbbm/leapfrog, fix tbbm/contacts,
fix tbbm/plane, launcher liggghts-tbbm).

Same interface as tbbm.reference.engine: ``prepare(scene)`` validates everything before any
simulation (bonds, effects, the critical time step and the record plan come from the reference's
prepare, so a bad scene raises the same SceneError) and checks that the launcher is built;
``run(scene, out=None, prepared=None, progress=True, np=1)`` writes (with ``export``) a LIGGGHTS
data file, a particles file (mass, inertia, blocked DOFs, external loads), a pairs file (the
reference's bonds, atom IDs = index + 1) and an input deck into a work folder, runs

    mpirun -np N liggghts_style/build/liggghts-tbbm -in in.tbbm

and converts the fixes' output into OUT/summary.json, OUT/timeseries.csv, (with walls or
records) OUT/records.csv and (with output.snapshots) OUT/snapshots/ and OUT/vtk/ with the
reference's keys, columns and rows (engine "liggghts"; extra keys: ``liggghts_np``,
``liggghts_command``, ``process_seconds``). At each snapshot step the deck writes every atom's
state (``fix_modify lf write snapshots/state_N.txt``) and every bond's
(``fix_modify b write snapshots/bonds_N.txt``).
LIGGGHTS's screen output is read
line by line while it runs (kept in liggghts_stdout.txt, its stderr in liggghts_stderr.txt): a
progress line (tbbm.harness.progress) at least every 10 s on stderr and in OUT/progress.log, the
step from the thermo lines, strain and stress from the [stop] rule's watch.txt.

Integration: LIGGGHTS's own integrator (fix nve/sphere) is velocity Verlet; the reference and
YADE run leap-frog (forces from x_n and v_{n-1/2}, damping, then v and x). The deck therefore uses
fix tbbm/leapfrog, the reference's section 4 step written as a LIGGGHTS fix (non-viscous damping
until damping_until, blocked components keep their velocity, external loads until load_until,
gravity after damping, per-particle mass and inertia), so the comparison is scheme for scheme.

Contacts (scene contacts on): fix tbbm/contacts, the core's Hertz-Mindlin with rolling resistance
(none on intact bonded pairs, a broken bond's from its overlap at bonding), with `pair_style none`:
the contacts of the reference and of YADE (LIGGGHTS's granular pair style also pushes on
overlapping bonded pairs). One timing differs from the reference: a bond that breaks in step n
gets its contact from step n + 1 (as in YADE), the reference's already in step n.

Walls: one fix tbbm/plane per [[walls]] entry (the core's tbbm::PlaneContact, the law the
reference mirrors; the wall's young, poisson, friction, restitution; the particle side from
[particle_material]), after the bonds in the deck, so each particle's loads add up in the
reference's order. The fix's group is the particles the wall may touch (the resolved `touching`:
`all`, or a group `touch<k>` shared by the walls with the same set, for touches = "grains" or
carried particles). A force-driven wall (`force`) gets the fix's keywords force, mass, force_until and
the scene's damping and damping_until: after the step's contacts the fix sets its velocity from the
particles' push summed over the ranks, as the reference's wall_velocity_step, and from force_until on
the prescribed `velocity`. A wall that `carries` node sets gets `carry carry<k>` (a group of the
carried particles): each step, before fix tbbm/leapfrog moves them, their velocity component along the
wall's axis (blocked in the particles file) is set to the wall's, so they move with it exactly.

Records ([[records]], walls): the deck writes what the records read at every record row
(prep.records["every"] steps): the positions of the particles of the record groups
(positions.dump, a LIGGGHTS dump in full precision), each wall's force, contacts and point
(wall<k>.txt, fix tbbm/plane), and at the end each bond's failure step (bonds.txt) and every
position (state.txt); the rows are then computed by tbbm.harness.records.sample, the reference's
formulas. The [stop] rule is evaluated in the deck at each record row (its stress and strain
records as LIGGGHTS variables, StopWatch's rules as equal-style conditions), so
a run ends at the row where it fires; the harness's StopWatch on the sampled rows then gives
stop_reason (and must agree on the row).

Structures (scenes with [[members]], docs/structures.md): several bond sections through fix
bond/timoshenko's sections file (NAME_sections.txt, section k = scene.sections[k], each pair's section
in the pairs file's third column); supports as the particles file's blocked components; each [[loads]]
entry as a fix tbbm/load (dead forces and moments, self-weight, follower line loads and pressures,
ramped; NAME_load<k>.txt) that fix tbbm/leapfrog adds to the particles' external loads; the static
stop on the structures' unbalanced-load ratio (moment_length = the mean bond length); one atom type
per member (2 + k) with fix tbbm/contacts's member_types, so a member's own particles never touch;
rotation and reaction records from fix tbbm/leapfrog's per-atom orientation and loads (dumped with the
positions); OUT/member_forces.csv as the reference writes it; a [[hinges]] bond's released end and axis in
its pairs line (fix bond/timoshenko releases that end moment through the core).

A deck runs in chunks (the time-series and record rows, where it checks its stop rules); the chunks
repeat with a period of lcm(every, record every) steps, which the deck runs as a LIGGGHTS loop, so a
static scene allowed 1e10 steps is a short deck.

Energies: the time series and summary count what the reference counts: the walls' push on their
paths (at the velocity each moves with in the step: a force-driven wall's after its update) in
external_work (the carriers' work on carried particles nowhere, as in the reference), the elastic
energy of the particle and platen contacts in contact_energy, and the contacts' and the walls'
dissipation in dissipated (fix tbbm/leapfrog collects them from fix tbbm/contacts and fix tbbm/plane).
"""
from __future__ import annotations

import copy
import json
import math
import os
import queue
import shutil
import signal
import subprocess
import tempfile
import textwrap
import threading
import time as wallclock
from pathlib import Path

import numpy as np

from tbbm.hosts import EngineUnavailable, HostFailed, prepared_for
from tbbm.harness.output import SNAPSHOT_DIR, NumericalError, TimeSeries, rotation_vector, write_snapshot, write_summary
from tbbm.harness.vtk import write_vtk_series
from tbbm.reference import engine as _reference
from tbbm.harness.progress import engine_progress, watched_columns
from tbbm.harness.records import FAILURE_CODES, StopWatch, check_expectations, sample, summary_entries
from tbbm.scene import Scene

ROOT = Path(__file__).resolve().parents[3]
STYLE_DIR = ROOT / "liggghts_style"
LAUNCHER = STYLE_DIR / "build" / "liggghts-tbbm"
PRELOAD = STYLE_DIR / "build" / "libtbbm_liggghts_preload.so"
FAILURE = {"none": None, "tensile": "tensile", "compressive": "compressive", "shear": "shear"}


def launcher_available() -> tuple[bool, str]:
    """(True, "") when the launcher is built and mpirun exists."""
    if not LAUNCHER.exists():
        return False, f"LIGGGHTS engine: launcher {LAUNCHER} missing; build it with `make -C liggghts_style`"
    if shutil.which("mpirun") is None:
        return False, "LIGGGHTS engine: mpirun not found; `make -C liggghts_style` installs openmpi-bin"
    return True, ""


def prepare(scene: Scene) -> _reference.Prepared:
    """Validate the scene exactly as the reference does (same SceneError), then the launcher."""
    return prepared_for(scene, None, launcher_available)


# ------------------------------------------------------------------------------------ input files

def _g(v: float) -> str:
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{float(v):.17g}"


def _mpirun(np_: int) -> list[str]:
    cmd = ["mpirun", "-np", str(int(np_))]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    cmd.append("--oversubscribe")
    return cmd


#: what the deck's [stop] rule prints at every record row: step and the rule's strain and stress records
WATCH_FILE = "watch.txt"
#: a progress line is checked for this often (s) while LIGGGHTS runs
POLL = 0.25

#: contact records per atom of fix tbbm/contacts (polydisperse dense packings reach about 16)
MAX_CONTACTS = 32


def _id_group(name: str, indices) -> list[str]:
    """`group NAME id ...` lines (atom IDs = index + 1), 200 IDs a line (group adds to an existing group)."""
    ids = [str(int(k) + 1) for k in indices]
    return [f"group {name} id " + " ".join(ids[k:k + 200]) for k in range(0, len(ids), 200)]


def _record_members(plan: dict) -> list[int]:
    """The particles whose positions the records read (group_mean, group_strain, lateral strains, node
    records, and every node of an enclosed_volume's surface)."""
    members = set()
    for it in plan["items"]:
        for key in ("members", "low", "high"):
            members.update(it.get(key, []))
        for tri in it.get("triangles", []):
            members.update(int(k) for k in tri)
        for ring in it.get("rings", []):
            members.update(int(k) for k in ring)
    return sorted(members)


def _stop_rules_active(stop: dict) -> bool:
    inf = ("inf", math.inf)
    return (stop.get("max_strain") not in inf or stop.get("drop", 0) > 0 or stop.get("strain_factor") not in inf)


def _record_variable(plan: dict, name: str, tag: str, zero_strength: int, bonds: bool) -> tuple[list[str], str]:
    """Deck lines and an equal-style formula of one record column, for the [stop] rule in the deck (the
    records themselves are computed afterwards by tbbm.harness.records.sample from the dumped state)."""
    it = next(i for i in plan["items"] if i["name"] == name)
    kind, lines = it["kind"], []
    normals = [w["normal"] for w in plan["walls"]]

    def push(k):  # the particles' push on wall k against its normal: -(f . n), f the force on the wall
        return "(-(" + "+".join(f"f_w{k}[{c + 1}]*({_g(normals[k][c])})" for c in range(3)) + "))"

    def point_along(k, normal):  # point of wall k (after the step) . normal
        return "(" + "+".join(f"f_w{k}[{8 + c}]*({_g(normal[c])})" for c in range(3)) + ")"

    axis = "xyz"[it.get("axis", 2)]
    if kind in ("wall_force", "wall_stress"):
        ws = it["walls"]
        total = push(ws[0]) if len(ws) == 1 else f"0.5*({push(ws[0])}+{push(ws[1])})"
        return lines, f"({total}/({_g(it['area'])}))"
    if kind == "wall_contacts":
        return lines, "(" + "+".join(f"f_w{k}[4]" for k in it["walls"]) + ")"
    if kind in ("wall_gap", "wall_strain"):
        a, b = it["walls"]
        gap = f"({point_along(b, normals[a])}-{point_along(a, normals[a])})"
        return lines, gap if kind == "wall_gap" else f"(({_g(it['gap0'])}-{gap})/({_g(it['gap0'])}))"
    if kind == "group_mean":
        lines += _id_group(f"g_{tag}", it["members"]) + [f"compute c_{tag} g_{tag} reduce ave {axis}"]
        return lines, f"c_c_{tag}"
    if kind == "group_strain":
        lines += _id_group(f"glo_{tag}", it["low"]) + _id_group(f"ghi_{tag}", it["high"])
        lines += [f"compute clo_{tag} glo_{tag} reduce ave {axis}", f"compute chi_{tag} ghi_{tag} reduce ave {axis}"]
        return lines, f"(({_g(it['d0'])}-(c_chi_{tag}-c_clo_{tag}))/({_g(it['d0'])}))"
    if kind in ("lateral_strain", "lateral_strain_fit"):
        a, b = [c for c in range(3) if c != it["axis"]]
        ca, cb = plan["center"][a], plan["center"][b]
        lines += _id_group(f"g_{tag}", it["members"])
        lines += [f"fix x0_{tag} all store/state 0 x y z",
                  f"variable rho_{tag} atom sqrt(({'xyz'[a]}-({_g(ca)}))^2+({'xyz'[b]}-({_g(cb)}))^2)",
                  f"variable rho0_{tag} atom sqrt((f_x0_{tag}[{a + 1}]-({_g(ca)}))^2+(f_x0_{tag}[{b + 1}]-({_g(cb)}))^2)",
                  f"variable d_{tag} atom v_rho_{tag}-v_rho0_{tag}"]
        if kind == "lateral_strain":
            lines += [f"compute c_{tag} g_{tag} reduce sum v_d_{tag} v_rho0_{tag}"]
        else:
            lines += [f"variable dr_{tag} atom v_d_{tag}*v_rho0_{tag}", f"variable rr_{tag} atom v_rho0_{tag}*v_rho0_{tag}",
                      f"compute c_{tag} g_{tag} reduce sum v_dr_{tag} v_rr_{tag}"]
        return lines, f"(c_c_{tag}[1]/c_c_{tag}[2])"
    if kind == "broken_bonds":
        if not bonds:
            return lines, "0"
        if it["mode"] == "all":
            return lines, f"(f_b[3]-{zero_strength})"
        if zero_strength:
            raise EngineUnavailable(f"LIGGGHTS engine: a [stop] rule on broken_bonds by mode ({name!r}) with "
                                    f"{zero_strength} zero-strength bonds is not supported (their failure mode is not "
                                    "known before they break)")
        return lines, f"f_b[{3 + {'tensile': 1, 'compressive': 2, 'shear': 3}[it['mode']]}]"
    raise AssertionError(kind)  # pragma: no cover - the schema knows every kind


def _stop_deck(plan: dict, bonds: bool) -> tuple[list[str], list[str], list[str]]:
    """The [stop] rule in the deck (tbbm.harness.records.StopWatch's rules on equal-style variables):
    definitions, the rule's state (the peak so far: defined once, variables outlive `clear`), and the
    lines checked at each record row."""
    stop = {k: (math.inf if v == "inf" else v) for k, v in plan["stop"].items()}
    zero = len(plan["zero_strength"])
    defs, rules = [], []
    if stop.get("stress"):
        lines, expr = _record_variable(plan, stop["stress"], "s", zero, bonds)
        defs += lines + [f"variable rs equal {expr}"]
    if stop.get("strain"):
        lines, expr = _record_variable(plan, stop["strain"], "e", zero, bonds)
        defs += lines + [f"variable re equal {expr}"]
    if math.isfinite(stop["max_strain"]):
        rules.append(f"(v_cur_e>={_g(stop['max_strain'])})")
    peak = f"(v_cur_e>{_g(stop['min_strain'])})&&(v_peak>0)"
    if stop.get("drop", 0) > 0:
        rules.append(f"({peak}&&(v_cur_s<{_g(stop['drop'])}*v_peak))")
    if math.isfinite(stop["strain_factor"]):
        rules.append(f"({peak}&&(v_cur_e>{_g(stop['strain_factor'])}*v_epeak)&&(v_cur_s<0.95*v_peak))")
    # LIGGGHTS's `if` compares numbers only in a simple form: the comparisons live in equal-style variables
    # LIGGGHTS refuses a compute between runs unless something used it in the run's last step: a silent
    # fix print evaluates the two records at every record row (the chunks end there); its file is what the
    # host's progress lines show while the deck runs
    watched = [(v, stop[key]) for v, key in (("${re}", "strain"), ("${rs}", "stress")) if stop.get(key)]
    used = " ".join(["${istep}"] + [v for v, _ in watched])
    title = " ".join(["# step"] + [name for _, name in watched])
    defs += [f'fix rv all print {int(plan["every"])} "{used}" screen no file {WATCH_FILE} title "{title}"']
    state = ["variable cur_s equal 0", "variable cur_e equal 0", "variable peak equal -1e300", "variable epeak equal 0"]
    defs += ["variable is_new equal v_cur_s>v_peak", "variable stop equal " + "||".join(rules)]
    check = []
    if stop.get("stress"):
        check.append("variable cur_s equal ${rs}")
    if stop.get("strain"):
        check.append("variable cur_e equal ${re}")
    if stop.get("stress"):
        check.append('if "${is_new} == 1" then "variable peak equal ${cur_s}" "variable epeak equal ${cur_e}"')
    check.append('if "${stop} == 1" then "jump SELF finish"')
    return defs, state, check


#: fix tbbm/leapfrog's per-atom columns a structure's records read: the orientation (w x y z) and the force and
#: moment of the step before damping (its record's Q, FORCE and MOMENT entries, 1-based)
STATE_COLUMNS = ["f_lf[1]", "f_lf[2]", "f_lf[3]", "f_lf[4]"] + [f"f_lf[{k}]" for k in range(15, 21)]
#: fix tbbm/leapfrog's state file: tag x(3) v(3) omega(3) quaternion(4) force(3) moment(3) contact force(3)
STATE_FILE_COLUMNS = 23
#: the records' dump columns of fix tbbm/contacts (ID c): each atom's contact force of the step (N)
CONTACT_COLUMNS = ["f_c[1]", "f_c[2]", "f_c[3]"]
#: the [[sections]] keys fix bond/timoshenko's sections file takes (frame_rule is one per fix: the [bond]'s)
SECTION_FILE_KEYS = ("young", "poisson", "shear_form_factor", "radius", "radius_multiplier", "tensile_strength",
                     "compressive_strength", "shear_strength")


def _type_material(atom_type: int, m: dict) -> str:
    """fix tbbm/contacts's keyword for a member's own contact material (atom type 2 + k of member k)."""
    return (f" type_material {atom_type} young {_g(m['young'])} poisson {_g(m['poisson'])} "
            f"friction {_g(m['friction'])} rolling_friction {_g(m['rolling_friction'])} "
            f"restitution {_g(m['restitution'])}")


def atom_types(scene: Scene) -> np.ndarray:
    """LIGGGHTS atom type of each particle: 1 outside members, 2 + k for member k (fix tbbm/contacts's
    member_types: no contacts between two particles of one member, bonded neighbours)."""
    if scene.member_of is None:
        return np.ones(scene.n_particles, dtype=np.int64)
    return np.where(scene.member_of >= 0, scene.member_of + 2, 1).astype(np.int64)


def _mean_bond_length(bonds) -> float:
    """The length of the structures' unbalanced-load ratio (m): the mean bond length, 1 without bonds (as the
    reference)."""
    return float(np.mean(bonds.length0)) if len(bonds.a) else 1.0


def _sections_text(sections: list) -> str:
    """fix bond/timoshenko's sections file: line k (k >= 1) sets every parameter of scene.sections[k]."""
    lines = ["# section keyword value ... (section 0: the fix's own keywords, the scene's [bond])"]
    for k, sec in enumerate(sections[1:], start=1):
        words = [str(k)] + [f"{key} {_g(sec[key])}" for key in SECTION_FILE_KEYS]
        cov = sec["strength_cov"]
        words += [f"cov {_g(cov[0])} {_g(cov[1])} {_g(cov[2])}", f"strength_limit {sec.get('strength_limit', 'truncate')}"]
        lines.append(" ".join(words) + f"  # {sec.get('name', '')}")
    return "\n".join(lines) + "\n"


def _load_text(load: dict) -> str:
    """fix tbbm/load's file of one resolved [[loads]] entry (atom IDs = index + 1): a dead load's force and
    moment per node at full load, a line load's segments, a pressure's triangles."""
    if load["kind"] == "line":
        rows = ["# ID_i ID_j: segments along the member"]
        rows += [f"{i + 1} {j + 1}" for i, j in np.asarray(load["segments"]).reshape(-1, 2)]
    elif load["kind"] == "pressure":
        rows = ["# ID_a ID_b ID_c: triangles, right-handed towards the side the pressure pushes"]
        rows += [f"{a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(load["triangles"]).reshape(-1, 3)]
    else:
        rows = [f"# ID fx fy fz (N) mx my mz (N m) at full load: {load['kind']} on {load['node_set']}"]
        for node, f, m in zip(load["nodes"], load["node_force"], load["node_moment"]):
            rows.append(f"{int(node) + 1} " + " ".join(_g(v) for v in (*f, *m)))
    return "\n".join(rows) + "\n"


def _pairs_text(scene: Scene, bonds, sectioned: bool) -> str:
    """fix bond/timoshenko's pairs file (atom IDs = index + 1): each bond, with several sections its section
    (0 the [bond] keywords of the fix, k line k of the sections file), and a hinge bond's released end and
    axis (fix bond/timoshenko's Hinges)."""
    hinge = {}
    for i, j, _, node, axis in scene.hinges:
        hinge[(min(i, j), max(i, j))] = f" {int(node) + 1} " + " ".join(_g(c) for c in axis)
    rows = []
    for a, b, k in zip(bonds.a, bonds.b, bonds.section):
        release = hinge.get((int(a), int(b)), "")
        rows.append(f"{a + 1} {b + 1}" + (f" {int(k)}" if sectioned or release else "") + release)
    return "\n".join(rows) + ("\n" if rows else "")


def _records_state(plan: dict) -> bool:
    """The records read rotations or reactions (so the dump carries fix tbbm/leapfrog's columns)."""
    return any(it["kind"] in ("node_rotation", "reaction") for it in plan["items"])


def _records_contacts(plan: dict, effects: dict) -> bool:
    """The records read the particle contacts' force (so the dump carries fix tbbm/contacts's columns)."""
    return bool(effects["contacts"]) and any(it["kind"] == "radial_contact_force" for it in plan["items"])


def input_names(name: str = "tbbm") -> dict:
    """The files of a deck called `name`: in.NAME, data.NAME, NAME_particles.txt, NAME_pairs.txt."""
    return {"deck": f"in.{name}", "data": f"data.{name}", "particles": f"{name}_particles.txt",
            "pairs": f"{name}_pairs.txt"}


def _scene_label(scene: Scene) -> str:
    """The scene file as a deck's comment names it: relative to the checkout, else its file name (no
    machine paths in a deck that may be committed or sent)."""
    if not scene.source:
        return scene.name
    path = Path(scene.source).resolve()
    try:
        return path.relative_to(ROOT).as_posix()
    except ValueError:
        return path.name


def _deck_header(scene: Scene, prep: _reference.Prepared, names: dict, np_: int, outputs: list[str]) -> list[str]:
    deck = names["deck"]
    inputs = [file for key, file in names.items() if key != "deck"]  # data, particles, pairs, sections, loads
    lines = [f"# TBBM scene {_scene_label(scene)} ({scene.name}) as a LIGGGHTS deck, written by",
             "# tbbm.hosts.liggghts.export (`tbbm run --engine liggghts` runs the same deck):",
             f"# {scene.n_particles} particles, {len(prep.bonds.a)} bonds, dt = {prep.dt:.6g} s, {prep.steps} steps.",
             "#",
             "# Run it from this folder with the launcher of liggghts_style/ (it registers the fix styles):",
             f"#   LAUNCHER -in {deck}",
             f"#   mpirun -np {max(int(np_), 2)} LAUNCHER -in {deck}",
             "# LAUNCHER: liggghts_style/build/liggghts-tbbm of the tbbm checkout (make -C liggghts_style).",
             "# Reads " + ", ".join(inputs) + "."]
    writes = ("Writes " + ", ".join(outputs) + " (tbbm.hosts.liggghts turns them into summary.json, "
              "timeseries.csv and records.csv).")
    return lines + ["# " + line for line in textwrap.wrap(writes, 96)] + [""]


def export(scene: Scene, out: Path, np: int = 1, *, prepared: _reference.Prepared | None = None,
           processors: str | None = None, restart_at: int | None = None, bond_by: str = "pairs",
           name: str = "tbbm") -> list[Path]:
    """Write the scene's LIGGGHTS deck and the files it reads into `out` without running them (what
    `run` runs); return the written paths, the deck first. The deck names only files in its own folder,
    so it runs by hand there (`liggghts-tbbm -in in.NAME`, or under `mpirun -np N`); np only goes into its
    header's instructions. Needs no LIGGGHTS: the decisions are the reference's prepare (SceneError).
    name: the files' names (input_names). processors, restart_at, bond_by: see write_inputs."""
    prep = prepared if prepared is not None else _reference.prepare(scene)
    return write_inputs(scene, prep, Path(out), processors, restart_at, bond_by, name=name, np_=np)


def write_inputs(scene: Scene, prep: _reference.Prepared, work: Path, processors: str | None = None,
                 restart_at: int | None = None, bond_by: str = "pairs", name: str = "tbbm",
                 np_: int = 1) -> list[Path]:
    """Deck, data file, particles file and (with bonds by pairs) pairs file of one run; returns their
    paths, the deck first.

    bond_by "pairs": the bonds the reference's prepare decided (explicit pairs, atom IDs index+1);
    "eta": the fix bonds by contact_radius_multiplier itself (tests the fix's own search).
    restart_at (tests): at that step write_restart, `clear`, read_restart and continue.
    """
    work.mkdir(parents=True, exist_ok=True)
    names = input_names(name)
    n = scene.n_particles
    pos, radius = scene.pos, scene.radius
    span = float(radius.max())
    lo = pos.min(axis=0) - 2 * span
    hi = pos.max(axis=0) + 2 * span
    types = atom_types(scene)
    lines = ["LIGGGHTS data file written by tbbm.hosts.liggghts", "", f"{n} atoms", f"{int(types.max())} atom types"]
    for c, axis in enumerate("xyz"):
        lines.append(f"{_g(lo[c])} {_g(hi[c])} {axis}lo {axis}hi")
    lines += ["", "Atoms", ""]
    for k in range(n):
        density = scene.mass[k] / (4.0 / 3.0 * math.pi * radius[k] ** 3)
        lines.append(f"{k + 1} {int(types[k])} {_g(2.0 * radius[k])} {_g(density)} {_g(pos[k, 0])} {_g(pos[k, 1])} "
                     f"{_g(pos[k, 2])}")
    lines += ["", "Velocities", ""]
    for k in range(n):
        v, w = scene.velocity[k], scene.angular_velocity[k]
        lines.append(f"{k + 1} " + " ".join(_g(x) for x in (*v, *w)))
    (work / names["data"]).write_text("\n".join(lines) + "\n")

    rows = ["# tag mass inertia bx by bz bX bY bZ fx fy fz mx my mz load_until"]
    for k in range(n):
        rows.append(" ".join([str(k + 1), _g(scene.mass[k]), _g(scene.inertia[k])]
                             + [str(int(b)) for b in scene.blocked[k]]
                             + [_g(x) for x in (*scene.force[k], *scene.moment[k])] + [_g(scene.load_until[k])]))
    (work / names["particles"]).write_text("\n".join(rows) + "\n")

    bonds = prep.bonds
    effects = prep.effects
    plan = prep.records
    sections = scene.sections or [scene.bond]
    if effects["bonds"] and bond_by == "pairs":
        (work / names["pairs"]).write_text(_pairs_text(scene, bonds, len(sections) > 1))
    else:
        del names["pairs"]
    if effects["bonds"] and len(sections) > 1:
        names["sections"] = f"{name}_sections.txt"
        (work / names["sections"]).write_text(_sections_text(sections))
    load_files = []
    for k, load in enumerate(scene.loads):
        names[f"load{k}"] = f"{name}_load{k}.txt"
        load_files.append(names[f"load{k}"])
        (work / load_files[-1]).write_text(_load_text(load))
    longest = float(np.max(bonds.length0)) if len(bonds.a) else 0.0

    sim, bond, mat, out = scene.simulation, scene.bond, scene.material, scene.output
    skin = 0.1 * float(radius.min())
    cutoff = max(2.0 * longest, 4.0 * span) + skin
    rec_every = int(plan["every"]) if plan is not None else 0
    stop_defs, stop_state, stop_check = (_stop_deck(plan, effects["bonds"]) if plan is not None and _stop_rules_active(plan["stop"])
                                         else ([], [], []))

    def header(restart: bool) -> list[str]:
        d = ["units si", "atom_style sphere", "atom_modify map array sort 0 0.0"]
        d += ["read_restart restart.tbbm"] if restart else []
        d += [f"communicate single cutoff {_g(cutoff)} vel yes", "newton off"]
        if not restart:
            d += ["boundary m m m"]
            if processors:
                d += [f"processors {processors}"]
            d += [f"read_data {names['data']}"]
        # no pair style: nothing to bin (bins would be sized from a zero cutoff)
        d += [f"neighbor {_g(skin)} {'bin' if effects['contacts'] else 'nsq'}", "neigh_modify delay 0"]
        d += ["pair_style none", f"timestep {_g(prep.dt)}"]
        if effects["contacts"]:
            # the core's Hertz-Mindlin with rolling resistance (the reference's and YADE's contacts), none on
            # intact bonded pairs, a broken bond's from its overlap at bonding; it runs in pre_force and
            # sees the bonds as the previous step left them
            mu_r = mat["rolling_friction"] if effects["rolling_friction"] else 0.0
            d += [f"fix c all tbbm/contacts young {_g(mat['young'])} poisson {_g(mat['poisson'])} "
                  f"friction {_g(mat['friction'])} rolling_friction {_g(mu_r)} restitution {_g(mat['restitution'])}"
                  + (" bonds b" if effects["bonds"] else "") + f" max_contacts {MAX_CONTACTS}"
                  + (f" member_types {len(scene.members)} " + " ".join(str(k + 2) for k in range(len(scene.members)))
                     if scene.members else "")
                  + "".join(_type_material(k + 2, scene.contact_materials[int(scene.material_of[m["first"]])])
                            for k, m in enumerate(scene.members)
                            if scene.material_of is not None and scene.material_of[m["first"]] > 0)]
        if effects["bonds"]:
            cov = bond["strength_cov"]
            fb = (f"fix b all bond/timoshenko young {_g(bond['young'])} poisson {_g(bond['poisson'])} "
                  f"shear_form_factor {_g(bond['shear_form_factor'])} radius {_g(bond['radius'])} "
                  f"radius_multiplier {_g(bond['radius_multiplier'])} "
                  f"contact_radius_multiplier {_g(bond['contact_radius_multiplier'])} "
                  f"tensile_strength {_g(bond['tensile_strength'])} "
                  f"compressive_strength {_g(bond['compressive_strength'])} "
                  f"shear_strength {_g(bond['shear_strength'])} cov {_g(cov[0])} {_g(cov[1])} {_g(cov[2])} "
                  f"seed {int(sim['seed'])} frame {bond['frame_rule']} "
                  f"strength_limit {bond.get('strength_limit', 'truncate')} id_offset -1 local_every 0")
            # local_every 0: no per-step local array (the deck reads the bonds through fix_modify write)
            # bond slots per atom: the scene's largest coordination (the fix's default of 16 is
            # exceeded by dense packings: 18 in the paper's specimen)
            degree = np.bincount(prep.bonds.a, minlength=scene.n_particles) + \
                np.bincount(prep.bonds.b, minlength=scene.n_particles)
            fb += f" max_bonds {min(64, max(16, int(degree.max())))}"
            if bond_by == "pairs":
                fb += f" pairs {names['pairs']}"
            if "sections" in names:
                fb += f" sections {names['sections']}"
            d += [fb]
        for k, load in enumerate(scene.loads):
            # [[loads]] in scene order: fix tbbm/leapfrog adds them to each particle's external load, in this order
            kind = load["kind"] if load["kind"] in ("line", "pressure") else "dead"
            line = f"fix L{k} all tbbm/load {kind} file {load_files[k]} ramp {_g(load['ramp'])}"
            if kind != "dead":
                line += f" intensity {_g(load['value'])}"
            if kind == "line":
                line += " axis " + " ".join(_g(c) for c in load["axis"])
            d += [line]
        touch_groups: dict[bytes, str] = {}  # walls that may touch the same particles share a group
        for k, w in enumerate(scene.walls):
            # the core's tbbm::PlaneContact (the law the reference mirrors); after the bonds, so each
            # particle's loads add up as in the reference (bonds, contacts, walls in scene order)
            p, nrm, v = w["point"], w["normal"], w["velocity"]
            group = "all"
            touching = w.get("touching")
            if touching is not None and len(touching) < n:  # touches = "grains" or carried particles left out
                key = np.asarray(touching, dtype=np.int64).tobytes()
                if key not in touch_groups:
                    touch_groups[key] = f"touch{k}"
                    d += _id_group(touch_groups[key], touching)
                group = touch_groups[key]
            line = (f"fix w{k} {group} tbbm/plane point {_g(p[0])} {_g(p[1])} {_g(p[2])} "
                    f"normal {_g(nrm[0])} {_g(nrm[1])} {_g(nrm[2])} velocity {_g(v[0])} {_g(v[1])} {_g(v[2])} "
                    f"young {_g(w['young'])} poisson {_g(w['poisson'])} particle_young {_g(mat['young'])} "
                    f"particle_poisson {_g(mat['poisson'])} friction {_g(w['friction'])} "
                    f"restitution {_g(w['restitution'])}")
            if w.get("force") is not None:
                # free along its normal under the force and the particles' push, damped as the particles
                # are; `velocity` is then the prescribed velocity after force_until
                line += (f" force {_g(w['force'])} mass {_g(w['mass'])} force_until {_g(w['force_until'])} "
                         f"damping {_g(sim['damping'])} damping_until {_g(sim['damping_until'])}")
                if w["force_ramp"] > 0:
                    line += f" force_ramp {_g(w['force_ramp'])}"
            carried = w.get("carried")
            if carried is not None and len(carried):  # their component along the normal is blocked
                d += _id_group(f"carry{k}", carried)
                line += f" carry carry{k}"
            if plan is not None:
                line += f" file wall{k}.txt every {rec_every}"
            d += [line]
        tracked = [k + 1 for k in out["track"]]
        g = sim["gravity"]
        fl = (f"fix lf all tbbm/leapfrog particles {names['particles']} damping {_g(sim['damping'])} "
              f"damping_until {_g(sim['damping_until'])} gravity {_g(g[0])} {_g(g[1])} {_g(g[2])} "
              f"every {int(out['every'])} steps {int(prep.steps)} static_tolerance {_g(sim['static_tolerance'])} "
              f"timeseries timeseries.csv track {len(tracked)} " + " ".join(str(t) for t in tracked))
        if effects["bonds"]:
            fl += " bonds b"
        if scene.member_of is not None:  # structures: the unbalanced ratio with moments over the mean bond length
            fl += f" moment_length {_g(_mean_bond_length(bonds))}"
        if plan is not None:
            fl += f" stop_every {rec_every}"
        d += [fl, "variable halted equal f_lf[1]", "variable istep equal step"]
        if plan is not None:
            members = _record_members(plan)
            if members:
                # the positions the records read, at every record row, in full precision (structures: also the
                # orientation and the load before damping, fix tbbm/leapfrog's columns, for rotations and reactions)
                columns = (["id", "x", "y", "z"] + (STATE_COLUMNS if _records_state(plan) else [])
                           + (CONTACT_COLUMNS if _records_contacts(plan, effects) else []))
                d += _id_group("recorded", members)
                d += [f"dump rp recorded custom {rec_every} positions.dump " + " ".join(columns),
                      'dump_modify rp format "%d' + " %.17g" * (len(columns) - 1) + '" sort id'
                      + (" append yes" if restart else "")]
            d += stop_defs + ([] if restart else stop_state)
        thermo = "thermo_style custom step atoms f_lf[4]" + (" f_b[3] f_b[7]" if effects["bonds"] else "")
        # flushed: the host reads the step from these lines while the run goes on (a pipe is block-buffered)
        d += [thermo, "thermo_modify flush yes", "thermo 1000"]
        return d

    deck = header(False)
    if prep.snapshots:  # fix tbbm/leapfrog writes into it; a deck run by hand makes it itself
        deck.insert(0, f"shell mkdir {SNAPSHOT_DIR}")
    every = int(out["every"])
    # chunk ends: the time-series rows (static and divergence checks), the record rows ([stop] checks), the
    # snapshots, a restart and the end; the regular ends repeat with a period of lcm(every, rec_every) steps,
    # which the deck runs as a LIGGGHTS loop (a static scene may allow 1e10 steps and stop after 1e4)
    period = math.lcm(every, rec_every) if stop_check else every
    regular = sorted(set(range(every, period + 1, every)) | (set(range(rec_every, period + 1, rec_every))
                                                             if stop_check else set()))
    special = {prep.steps} | {e for e in prep.snapshots if 0 < e < prep.steps}
    if restart_at is not None and 0 < restart_at < prep.steps:
        special.add(restart_at)
    state = {"done": 0, "first": True, "loops": 0}

    def after(end: int) -> list[str]:
        """The deck's lines after the run that ends at step `end`."""
        lines = []
        if end % every == 0 or end == prep.steps:
            lines.append('if "${halted} > 0" then "jump SELF finish"')
        if end in prep.snapshots:
            lines.append(f"fix_modify lf write {SNAPSHOT_DIR}/state_{end}.txt")
            if effects["bonds"]:  # and every bond's state at the same step
                lines.append(f"fix_modify b write {SNAPSHOT_DIR}/bonds_{end}.txt")
        if stop_check and end % rec_every == 0:
            lines += stop_check
        if restart_at is not None and end == restart_at and end < prep.steps:
            lines += ["write_restart restart.tbbm", "clear"] + header(True)
        return lines

    def run_to(end: int) -> None:
        deck.append(f"run {end - state['done']} pre {'yes' if state['first'] else 'no'} post no")
        state["first"] = restart_at is not None and end == restart_at and end < prep.steps
        state["done"] = end
        deck.extend(after(end))

    def regular_ends(lo: int, hi: int) -> list[int]:
        """The regular chunk ends e with lo < e <= hi."""
        base = lo - lo % period
        out_ = []
        while base < hi:
            out_ += [base + e for e in regular if lo < base + e <= hi]
            base += period
        return out_

    def next_regular(lo: int) -> int:
        """The first regular chunk end after step lo."""
        base = lo - lo % period
        return next((base + e for e in regular if base + e > lo), base + period + regular[0])

    for stop_at in sorted(special):
        if state["first"]:
            run_to(min(stop_at, next_regular(state["done"])))  # pre yes: never inside a loop
            if state["done"] == stop_at:
                continue
        q0 = -(-state["done"] // period) * period  # the next period boundary
        periods = (stop_at - 1 - q0) // period if q0 < stop_at else 0  # whole periods that end before stop_at
        if periods >= 2:
            for end in regular_ends(state["done"], q0):
                run_to(end)
            while periods > 0:  # LIGGGHTS loop variables are ints
                count = min(periods, 1_000_000_000)
                state["loops"] += 1
                label = f"chunks{state['loops']}"
                deck += [f"variable {label} loop {count}", f"label {label}"]
                done = state["done"]
                for end in regular_ends(done, done + period):
                    deck.append(f"run {end - state['done']} pre no post no")
                    state["done"] = end
                    deck.extend(after(end))
                deck += [f"next {label}", f"jump SELF {label}"]
                state["done"] = done + count * period
                periods -= count
        for end in regular_ends(state["done"], stop_at - 1) + [stop_at]:
            run_to(end)
    if prep.steps == 0:
        deck.append("run 0")
    # the row of the last step (a [stop] rule may end the run between time-series rows)
    deck += ["label finish", "fix_modify lf row"]
    if plan is not None:
        deck += [f"fix_modify w{k} row" for k in range(len(scene.walls))]
    deck += ["fix_modify lf write state.txt"]
    if effects["bonds"]:
        deck.append("fix_modify b write bonds.txt")
    outputs = ["log.liggghts", "timeseries.csv", "state.txt"] + (["bonds.txt"] if effects["bonds"] else [])
    if plan is not None:
        outputs += [f"wall{k}.txt" for k in range(len(scene.walls))]
        outputs += ["positions.dump"] if _record_members(plan) else []
        outputs += [WATCH_FILE] if stop_defs else []
    if prep.snapshots:
        outputs.append(f"{SNAPSHOT_DIR}/state_STEP.txt")
    if restart_at is not None:
        outputs.append("restart.tbbm")
    path = work / names["deck"]
    path.write_text("\n".join(_deck_header(scene, prep, names, np_, outputs) + deck) + "\n")
    return [path] + [work / file for key, file in names.items() if key != "deck"]


# ------------------------------------------------------------------------------------ results

def _read_timeseries(path: Path, tracked: list[int]) -> TimeSeries:
    return TimeSeries.read(path, tracked, "LIGGGHTS")


def _read_state(path: Path) -> tuple[dict, np.ndarray]:
    lines = path.read_text().splitlines()
    words = lines[0].lstrip("# ").split()
    info = {words[k]: words[k + 1] for k in range(0, len(words) - 1, 2)}
    data = np.array([[float(x) for x in line.split()] for line in lines[2:] if line.strip()])
    return info, data.reshape(-1, STATE_FILE_COLUMNS)


def _read_bonds(path: Path) -> list[dict]:
    records = []
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        w = line.split()
        i, j, intact, mode = int(w[0]) - 1, int(w[1]) - 1, w[2] == "1", FAILURE[w[3]]
        v = [float(x) for x in w[4:]]
        records.append({
            "i": i, "j": j, "intact": intact, "failure": mode,
            "failure_time": None if intact else v[0], "failure_pos": None if intact else v[1:4],
            "force_local": v[4:16], "stress": v[16:19], "strength": v[19:22],
            "energy": v[22] if intact else 0.0, "length0": v[23]})
    return records


def _snapshot_bonds(prep: _reference.Prepared, path: Path) -> dict:
    """A snapshot's bonds (tbbm.harness.output.write_snapshot) in the scene's bond order, from the bond
    file fix bond/timoshenko wrote at that step (none without bonds: every array empty)."""
    nb = len(prep.bonds.a)
    failure, loads = np.zeros(nb, dtype=np.int64), np.zeros((nb, 12))
    if nb:
        index = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(prep.bonds.a, prep.bonds.b))}
        records = _read_bonds(path)
        if len(records) != nb:
            raise RuntimeError(f"LIGGGHTS engine: {path} holds {len(records)} bonds, expected {nb}")
        for rec in records:
            k = index[(rec["i"], rec["j"])]
            failure[k] = 0 if rec["intact"] else FAILURE_CODES[rec["failure"]]
            loads[k] = rec["force_local"]
    return {"i": prep.bonds.a, "j": prep.bonds.b, "failure": failure, "force_local": loads}


def _error_line(text: str) -> str | None:
    for line in text.splitlines():
        if "ERROR" in line:
            return line.strip()
    return None


class _Follow:
    """A running deck seen from outside, for progress lines: the step and the broken bonds of LIGGGHTS's
    thermo lines (f_b[3]), the step and the [stop] rule's records of the deck's watch file (its last line)."""

    def __init__(self, progress, dt: float, watch: Path):
        self.progress, self.dt, self.watch = progress, dt, watch
        self.step, self.broken, self.columns, self.names = 0, None, None, None

    def line(self, text: str) -> None:
        words = text.split()
        if not words:
            return
        if words[0] == "Step":  # a thermo header: every run of the deck prints one
            self.columns = words
        elif self.columns and len(words) == len(self.columns) and words[0].isdigit():
            self.step = max(self.step, int(words[0]))
            for name in ("f_b[3]", "b[3]"):  # LIGGGHTS heads the column without its f_
                if name in self.columns:
                    try:
                        self.broken = int(float(words[self.columns.index(name)]))
                    except ValueError:
                        pass
        else:
            self.columns = None  # anything else ends the thermo table

    def _watched(self) -> dict:
        try:
            with open(self.watch, "rb") as f:
                if self.names is None:
                    self.names = f.readline().decode(errors="replace").lstrip("#").split()[1:]
                size = f.seek(0, os.SEEK_END)
                f.seek(max(0, size - 4096))
                tail = f.read().decode(errors="replace")
        except OSError:  # not written yet, or a deck without a [stop] rule
            return {}
        lines = [line for line in tail.split("\n")[:-1] if line and not line.startswith("#")]
        if not lines:
            return {}
        words = lines[-1].split()  # the last complete line: fix print writes whole lines
        try:
            self.step = max(self.step, int(words[0]))
            return {name: float(v) for name, v in zip(self.names, words[1:])}
        except (ValueError, IndexError):
            return {}

    def report(self) -> None:
        if self.progress.due():
            watched = self._watched()
            self.progress.update(self.step, self.step * self.dt, self.broken, watched)


def _pump(stream, lines: queue.Queue) -> None:
    for line in stream:
        lines.put(line)
    lines.put(None)


def _stop_group(proc: subprocess.Popen) -> None:
    """End mpirun and its ranks: the whole process group, politely first."""
    for sig, grace in ((signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=grace)
            return
        except subprocess.TimeoutExpired:
            continue


def run_deck(deck: Path, np_: int = 1, timeout: float | None = None, follow: _Follow | None = None
             ) -> subprocess.CompletedProcess:
    """Run one deck with the launcher in the deck's folder, reading its screen output as it comes (kept in
    liggghts_stdout.txt, its stderr in liggghts_stderr.txt; follow gets each line and a call about every
    POLL s). Raises HostFailed("LIGGGHTS", LIGGGHTS's ERROR line or the exit status, the log) on an error,
    a non-zero exit or after `timeout` s (the process group is ended)."""
    work = deck.parent
    cmd = _mpirun(np_) + [str(LAUNCHER), "-in", deck.name, "-log", "log.liggghts"]
    env = dict(os.environ, TBBM_LIGGGHTS_QUIET="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    out_log, err_log = work / "liggghts_stdout.txt", work / "liggghts_stderr.txt"
    deadline = None if timeout is None else wallclock.monotonic() + timeout
    chunks, timed_out, ended = [], False, False
    with open(out_log, "w") as out_file, open(err_log, "w") as err_file:
        # its own session: a time-out ends mpirun and every rank, nothing else
        try:
            proc = subprocess.Popen(cmd, cwd=str(work), env=env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                    stderr=err_file, text=True, errors="replace", bufsize=1, start_new_session=True)
        except OSError as err:  # mpirun itself could not be started
            raise HostFailed("LIGGGHTS", f"`{' '.join(cmd)}` could not start: {err}", None) from None
        lines: queue.Queue = queue.Queue()
        reader = threading.Thread(target=_pump, args=(proc.stdout, lines), daemon=True)
        reader.start()
        try:
            while True:
                wait = POLL if deadline is None else max(0.0, min(POLL, deadline - wallclock.monotonic()))
                try:
                    line = lines.get(timeout=wait)
                except queue.Empty:
                    line = ""
                if line is None:  # end of its output
                    ended = True
                    break
                if line:
                    chunks.append(line)
                    out_file.write(line)
                    out_file.flush()
                    if follow is not None:
                        follow.line(line)
                if deadline is not None and wallclock.monotonic() >= deadline:
                    timed_out = True
                    break
                if follow is not None:
                    follow.report()
        finally:
            if ended:
                proc.wait()
            else:  # the time-out, or an exception here (an interrupt): LIGGGHTS must not outlive it
                _stop_group(proc)
            reader.join(timeout=5.0)
            while not lines.empty():  # what came after the loop stopped reading
                line = lines.get()
                if line:
                    chunks.append(line)
                    out_file.write(line)
    stdout = "".join(chunks)
    stderr = err_log.read_text(errors="replace")
    if timed_out:
        raise HostFailed("LIGGGHTS", f"timed out after {timeout:g} s (`{' '.join(cmd)}` in {work})",
                         out_log)
    err = _error_line(stdout) or _error_line(stderr)
    if proc.returncode != 0 or err:
        log = out_log if _error_line(stdout) or not _error_line(stderr) else err_log
        raise HostFailed("LIGGGHTS", err or f"`{' '.join(cmd)}` exited with status {proc.returncode} (in {work})", log)
    return subprocess.CompletedProcess(cmd, proc.returncode, stdout, stderr)


def run(scene: Scene, out: Path | None = None, prepared: _reference.Prepared | None = None, progress=True, np: int = 1,
        processors: str | None = None, restart_at: int | None = None, bond_by: str = "pairs",
        timeout: float | None = None) -> dict:
    """Run the scene in LIGGGHTS on `np` MPI ranks: the deck of export, run in a work folder (OUT/liggghts,
    or a temporary folder when out is None); write OUT/summary.json and OUT/timeseries.csv. Returns the
    summary dict with "_timeseries". Raises NumericalError when the run diverged, HostFailed when
    LIGGGHTS stopped with an error or ran out of time. progress: as the reference's (True: a line on
    stderr at least every 10 s while LIGGGHTS runs, and OUT/progress.log).
    processors: LIGGGHTS `processors` argument (e.g. "2 1 1"); restart_at, bond_by: see write_inputs.
    """
    prep = prepared_for(scene, prepared, launcher_available)
    start = wallclock.perf_counter()
    if out is None:
        with tempfile.TemporaryDirectory(prefix="tbbm-liggghts-") as tmp:
            return _run_in(scene, prep, Path(tmp), None, progress, np, processors, restart_at, bond_by, timeout, start)
    out = Path(out)
    return _run_in(scene, prep, out / "liggghts", out, progress, np, processors, restart_at, bond_by, timeout, start)


def on_ranks(np_: int):
    """This engine on np_ MPI ranks behind the engine interface (prepare, run) that tbbm.cases call."""
    from types import SimpleNamespace

    def run_on_ranks(scene: Scene, out: Path | None = None, prepared: _reference.Prepared | None = None,
                     progress=True) -> dict:
        return run(scene, out=out, prepared=prepared, progress=progress, np=np_)
    return SimpleNamespace(name="liggghts", prepare=prepare, run=run_on_ranks)


def _read_positions(path: Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """{step: (atom IDs, columns (k, c))} of the records' position dump (dump custom id x y z [STATE_COLUMNS]):
    positions (m), then with structures' records the orientation (w x y z), force (N) and moment (N m)."""
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    if not path.is_file():
        return out
    lines = path.read_text().splitlines()
    k = 0
    while k < len(lines):
        if lines[k].startswith("ITEM: TIMESTEP"):
            step = int(lines[k + 1])
            count = int(lines[k + 3])
            k += 4
            while not lines[k].startswith("ITEM: ATOMS"):
                k += 1
            rows = [[float(x) for x in line.split()] for line in lines[k + 1:k + 1 + count]]
            data = np.array(rows).reshape(count, -1)
            out[step] = (data[:, 0].astype(np.int64), data[:, 1:])
            k += 1 + count
        else:
            k += 1
    return out


def _read_wall_rows(path: Path) -> dict[int, tuple[np.ndarray, int, np.ndarray]]:
    """{step: (force on the wall (3) N, particles touching it, point after the step (3) m)} of fix tbbm/plane."""
    out = {}
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        w = line.split()
        out[int(w[0])] = (np.array([float(x) for x in w[1:4]]), int(w[4]), np.array([float(x) for x in w[5:8]]))
    return out


def record_rows(scene: Scene, prep: _reference.Prepared, work: Path, steps: int, final_state: np.ndarray,
                bonds: list[dict]) -> tuple[list[list], list, list]:
    """The rows of records.csv, computed by tbbm.harness.records.sample (the reference's formulas) from
    what the deck wrote: the positions of the recorded particles (positions.dump, state.txt at the last
    step; with rotation or reaction records also their orientations and loads before damping), each wall's
    force, contacts and point (wall<k>.txt) and each bond's failure step (bonds.txt).
    Row steps: 0, every plan["every"] steps, the last step. Returns (rows, wall points, wall forces) of the
    last row."""
    plan, dt, n = prep.records, prep.dt, scene.n_particles
    every = int(plan["every"])
    row_steps = list(range(0, steps + 1, every))
    if row_steps[-1] != steps:
        row_steps.append(steps)
    dumped = _read_positions(work / "positions.dump")
    walls = [_read_wall_rows(work / f"wall{k}.txt") for k in range(len(scene.walls))]
    # failure per bond in the harness's bond order: broken in step round(t / dt) + 1 (fix bond/timoshenko
    # keeps the start of the step, (step - 1) dt), so in every row from that step on
    index = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(prep.bonds.a, prep.bonds.b))}
    code = np.zeros(len(index), dtype=np.int64)
    fail_step = np.full(len(index), np.iinfo(np.int64).max)
    for rec in bonds:
        k = index[(rec["i"], rec["j"])]
        if not rec["intact"]:
            code[k] = FAILURE_CODES[rec["failure"]]
            fail_step[k] = int(round(rec["failure_time"] / dt)) + 1
    pos = scene.pos.copy()
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    load = np.zeros((n, 6))  # force and moment of the step, before damping
    contact = np.zeros((n, 3))  # the particle contacts' part of that force (row 0: no step yet, as the reference)
    state_columns = 10 if _records_state(plan) else 0
    weight = scene.mass[:, None] * np.asarray(scene.simulation["gravity"], dtype=float)
    points = np.array([w["point"] for w in scene.walls], dtype=float).reshape(-1, 3)
    forces = np.zeros((len(scene.walls), 3))
    contacts = np.zeros(len(scene.walls), dtype=np.int64)
    rows = []
    for step in row_steps:
        if step > 0:
            if step == steps:
                pos, quat, load = final_state[:, 1:4], final_state[:, 10:14], final_state[:, 14:20]
                contact = final_state[:, 20:23]
            elif step in dumped:
                ids, columns = dumped[step]
                pos = pos.copy()
                pos[ids - 1] = columns[:, 0:3]
                if state_columns:
                    quat, load = quat.copy(), load.copy()
                    quat[ids - 1] = columns[:, 3:7]
                    load[ids - 1] = columns[:, 7:13]
                if columns.shape[1] > 3 + state_columns:
                    contact = contact.copy()
                    contact[ids - 1] = columns[:, 3 + state_columns:6 + state_columns]
            elif _record_members(plan):
                raise RuntimeError(f"LIGGGHTS engine: positions.dump has no record row at step {step}")
            for k, table in enumerate(walls):
                if step not in table:
                    raise RuntimeError(f"LIGGGHTS engine: wall{k}.txt has no row at step {step}")
                forces[k], contacts[k], points[k] = table[step]
        failure = np.where(fail_step <= step, code, 0)
        rows.append(sample(plan, step, step * dt, pos, points, forces, contacts, failure, rotation=rotation_vector(quat),
                           net_force=load[:, 0:3] + weight, net_moment=load[:, 3:6], contact_force=contact))
    return rows, points, forces


def _bond_state(prep: _reference.Prepared, bonds: list[dict]):
    """The prepared bonds with the run's end loads and failures (for member_forces.csv)."""
    state = copy.copy(prep.bonds)
    index = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(prep.bonds.a, prep.bonds.b))}
    state.force_local = np.zeros((len(index), 12))
    state.failure = np.zeros(len(index), dtype=np.int64)
    for rec in bonds:
        k = index[(rec["i"], rec["j"])]
        state.force_local[k] = rec["force_local"]
        state.failure[k] = 0 if rec["intact"] else FAILURE_CODES[rec["failure"]]
    return state


def _write_records(path: Path, columns: list, rows: list) -> None:
    with open(path, "w") as f:  # the reference's format
        f.write(",".join(columns) + "\n")
        for values in rows:
            f.write(",".join(f"{v:.17g}" if isinstance(v, float) else str(v) for v in values) + "\n")


def _run_in(scene, prep, work, out, progress, np_, processors, restart_at, bond_by, timeout, start):
    work.mkdir(parents=True, exist_ok=True)
    for name in ("state.txt", "bonds.txt", "timeseries.csv", "restart.tbbm", "positions.dump", WATCH_FILE):
        (work / name).unlink(missing_ok=True)
    for old in list(work.glob("wall*.txt")) + list(work.glob(f"{SNAPSHOT_DIR}/*_*.txt")):
        old.unlink()
    (work / SNAPSHOT_DIR).mkdir(exist_ok=True)
    deck = export(scene, work, np_, prepared=prep, processors=processors, restart_at=restart_at, bond_by=bond_by)[0]
    prog = engine_progress(progress, "liggghts", prep.steps, out)
    try:
        run_deck(deck, np_, timeout, _Follow(prog, prep.dt, work / WATCH_FILE) if prog is not None else None)
    except BaseException:
        if prog is not None:  # the error starts on a line of its own, not after a terminal's progress line
            prog.close()
        raise
    series = _read_timeseries(work / "timeseries.csv", scene.output["track"])
    info, state = _read_state(work / "state.txt")
    bonds = _read_bonds(work / "bonds.txt") if prep.effects["bonds"] else []
    status = info["status"]
    steps = int(info["step"])
    if status == "diverged":
        raise NumericalError(f"LIGGGHTS engine: non-finite value near step {steps}")
    if len(state) != scene.n_particles or not np.array_equal(state[:, 0], np.arange(1, scene.n_particles + 1)):
        raise RuntimeError(f"LIGGGHTS engine: state.txt holds {len(state)} atoms, expected {scene.n_particles}")
    plan = prep.records
    stop_reason = None
    if plan is not None:
        rows, points, forces = record_rows(scene, prep, work, steps, state, bonds)
        if status == "completed" and steps < prep.steps:
            status = "stopped"  # the deck's [stop] rule ended the run at this record row
        watch = StopWatch(plan)
        for k, values in enumerate(rows):
            if not all(math.isfinite(v) for v in values):
                raise NumericalError(f"LIGGGHTS engine: non-finite record at step {values[0]}")
            reason = watch.check(values)
            if reason is not None:
                stop_reason = reason
                if k < len(rows) - 1:  # the same rule on the harness's numbers fired a row earlier
                    raise RuntimeError(f"LIGGGHTS engine: the [stop] rule fires at step {values[0]} on the records "
                                       f"but the deck ran to step {steps}")
                break
        if status == "stopped" and stop_reason is None:
            stop_reason = "stop rule (deck)"  # the deck's rule at the rounding edge of the harness's
        if status != "stopped":
            stop_reason = None
    if out is not None:  # the snapshots the run reached, in the engines' common layout
        for step in prep.snapshots:
            path = work / SNAPSHOT_DIR / f"state_{step}.txt"
            if path.exists():
                write_snapshot(out, step, step * prep.dt, _read_state(path)[1][:, 1:4],
                               bonds=_snapshot_bonds(prep, work / SNAPSHOT_DIR / f"bonds_{step}.txt"))
    rotation = rotation_vector(state[:, 10:14])
    last = series.rows[-1]
    summary = {
        "engine": "liggghts",
        "scene": scene.source,
        "status": status,
        "steps": steps,
        "dt": prep.dt,
        "time": steps * prep.dt,
        "wall_seconds": wallclock.perf_counter() - start,
        "active_effects": prep.effects,
        "critical_time_steps": prep.time_steps,
        "particles": [{"pos": state[k, 1:4].tolist(), "rotation": rotation[k].tolist(),
                       "velocity": state[k, 4:7].tolist(), "angular_velocity": state[k, 7:10].tolist(),
                       "force": state[k, 14:17].tolist(), "moment": state[k, 17:20].tolist()}
                      for k in range(scene.n_particles)],
        "bonds": bonds,
        "energy": {"kinetic": last[2], "bond": last[3], "contact": last[4],
                   "dissipated": float(info["dissipated"]), "external_work": float(info["external_work"])},
    }
    if plan is not None:
        walls = [{"name": w["name"], "point": points[k]} for k, w in enumerate(scene.walls)]
        summary.update(summary_entries(plan, rows, stop_reason, walls, forces))
    if scene.expect:
        summary["expect"] = check_expectations(scene.expect, summary)
    summary.update({"liggghts_np": int(np_),
                    "liggghts_command": " ".join(_mpirun(np_) + [str(LAUNCHER), "-in", "in.tbbm"])})
    summary["process_seconds"] = wallclock.perf_counter() - start
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_summary(out / "summary.json", summary)
        shutil.copyfile(work / "timeseries.csv", out / "timeseries.csv")
        if plan is not None:
            _write_records(out / "records.csv", plan["columns"], rows)
        if prep.snapshots:
            write_vtk_series(out, scene)
        if scene.members and bonds:
            _reference.write_member_forces(out / "member_forces.csv", scene, _bond_state(prep, bonds))
    if prog is not None:
        shown = {name: rows[-1][k] for name, k in watched_columns(plan)} if plan is not None else None
        prog.finish(steps, steps * prep.dt, sum(not b["intact"] for b in bonds) if prep.effects["bonds"] else None,
                    shown)
    summary["_timeseries"] = series
    if plan is not None:
        summary["_records"] = rows
    return summary
