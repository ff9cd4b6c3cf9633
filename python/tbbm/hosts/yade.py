"""The YADE engine: runs a Scene in Debian's yade with the TBBM plugin (yade_plugin/).

Same interface as tbbm.reference.engine: ``prepare(scene)`` validates everything before any
simulation (bonds, effects and the critical time step come from the reference's prepare, so a bad
scene raises the same SceneError) and checks that the plugin is built. ``export(scene, DIR)`` writes
DIR/run.py, a plain YADE script of the scene in YADE's idiom (materials, bodies, engines with their
attributes spelled out, bonds, loads, PyRunners that write the results through tbbm_recorder), the
way the LIGGGHTS host writes its deck. ``run(scene, out=None, prepared=None, progress=True,
threads=1)`` is that export (OUT/yade/run.py) plus

    yade_plugin/tbbm-yade -j<threads> OUT/yade/run.py OUT

with the script's progress lines streamed to stderr while it runs, and reads back OUT/summary.json
and OUT/timeseries.csv (the reference's keys, columns and rows; engine "yade"; extra keys
``yade_engines``, the engine and functor classes in O.engines, ``yade_threads``, ``yade_route``,
``yade_geometry``, ``yade_time_split``, ``yade_bond_phases`` (the bond engine's own split of its share, s per
step), ``yade_critical_time_step``). Returns the summary dict with
"_timeseries" (a TimeSeries).

[[walls]] are Wall bodies (blockedDOFs 'xyzXYZ') whose sphere contacts are TbbmPlaneEngine's, with the
particles they may touch as its ids (one list for every wall: a scene whose walls touch different
particles, touches "all" beside "grains", is refused with EngineUnavailable naming the wall). A prescribed
wall gets its velocity as state.vel; a force-driven one (force) starts from rest and the engine sets its
velocity each step (force, wallMass, forceUntil, thenVel, and the scene's damping and damping_until);
carried particles (their DOF along the wall's axis blocked in scene.blocked) are the engine's carried and
carriedBy, and the engine then runs after TbbmBondEngine, which reads the velocities the step starts with.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time as wallclock
from pathlib import Path

import numpy as np

from tbbm.hosts import EngineUnavailable, HostFailed, prepared_for
from tbbm.harness.records import check_expectations
from tbbm.harness.output import NumericalError, TimeSeries, read_summary, write_summary
from tbbm.harness.progress import PREFIX as PROGRESS_PREFIX
from tbbm.reference import engine as _reference
from tbbm.scene import Scene

ROOT = Path(__file__).resolve().parents[3]
PLUGIN_DIR = ROOT / "yade_plugin"
WRAPPER = PLUGIN_DIR / "tbbm-yade"
RECORDER = PLUGIN_DIR / "py" / "tbbm_recorder.py"
PLUGIN_LIB = PLUGIN_DIR / "build" / "prefix" / "lib" / "x86_64-linux-gnu" / "yade-double" / "libtbbm_yade.so"

# The plugin's messages name its attributes; the scene's keys are what the user wrote.
_ATTRIBUTE_KEYS = {
    "bondYoung": "bond.young", "bondPoisson": "bond.poisson", "shearFormFactor": "bond.shear_form_factor",
    "bondRadius": "bond.radius", "radiusMultiplier": "bond.radius_multiplier",
    "contactRadiusMultiplier": "bond.contact_radius_multiplier", "tensileStrength": "bond.tensile_strength",
    "compressiveStrength": "bond.compressive_strength", "shearStrength": "bond.shear_strength",
    "covTensile": "bond.strength_cov", "covCompressive": "bond.strength_cov", "covShear": "bond.strength_cov",
    "frameRule": "bond.frame_rule", "strengthLimit": "bond.strength_limit", "seed": "simulation.seed", "density": "particle_material.density",
    "young": "particle_material.young", "poisson": "particle_material.poisson",
    "frictionAngle": "particle_material.friction", "rollingFriction": "particle_material.rolling_friction",
    "restitution": "particle_material.restitution",
}


def plugin_available() -> tuple[bool, str]:
    """(True, "") when the wrapper, the runner and the installed plugin library exist."""
    for path, what in ((WRAPPER, "wrapper"), (RECORDER, "recorder"), (PLUGIN_LIB, "plugin library")):
        if not path.exists():
            return False, f"YADE engine: {what} {path} missing; build the plugin with `make -C yade_plugin`"
    yade = os.environ.get("YADE", "/usr/bin/yade")
    if not Path(yade).exists():
        return False, f"YADE engine: {yade} not found; `make -C yade_plugin` installs Debian's yade"
    return True, ""


def prepare(scene: Scene) -> _reference.Prepared:
    """Validate the scene exactly as the reference does (same SceneError), then the plugin."""
    return prepared_for(scene, None, plugin_available)


#: members of a scene with contacts get a mask bit each (YADE's masks are 32-bit integers, bit 0 for all)
MAX_MEMBERS_WITH_CONTACTS = 30
#: scenes with at most this many particles (bonds) spell them out in run.py; larger ones read a file
INLINE_PARTICLES = 40
INLINE_BONDS = 60
SCRIPT = "run.py"


def _r(x) -> str:
    """A float as Python reads it back bit for bit (repr is the shortest round-trip form)."""
    x = float(x)
    return repr(x) if math.isfinite(x) else f"float('{x}')"


def _vec(v) -> str:
    return "(" + ", ".join(_r(c) for c in v) + ")"


def _id_list(ids, n: int) -> str:
    """Python text of an increasing list of particle ids: its runs as ranges (the particles a wall may
    touch are the grains, a few runs, however many)."""
    ids = [int(i) for i in ids]
    if ids == list(range(n)):
        return "list(range(nParticles))"
    runs, start = [], 0
    for k in range(1, len(ids) + 1):
        if k == len(ids) or ids[k] != ids[k - 1] + 1:
            lo, hi = ids[start], ids[k - 1] + 1
            runs.append(str(lo) if hi - lo == 1 else f"*range({lo}, {hi})")
            start = k
    if len(runs) == 1 and runs[0].startswith("*"):
        return f"list({runs[0][1:]})"
    return "[" + ", ".join(runs) + "]"


def _wall_touching(scene: Scene) -> np.ndarray:
    """The particles the walls may touch, one list for all walls (TbbmPlaneEngine has one ids list);
    walls that touch different particles (touches "all" and "grains" in one scene) are refused."""
    n = scene.n_particles
    walls = scene.walls
    touching = [np.asarray(w.get("touching", np.arange(n)), dtype=np.int64) for w in walls]
    for k, t in enumerate(touching[1:], start=1):
        if not np.array_equal(t, touching[0]):
            raise EngineUnavailable(f"YADE engine: walls[{k}].touches = {walls[k].get('touches')!r} ({walls[k]['name']}) "
                                    f"lets that wall touch other particles than walls[0] ({walls[0]['name']}, touches = "
                                    f"{walls[0].get('touches')!r}): TbbmPlaneEngine takes one ids list for every wall; "
                                    "give all walls the same touches")
    return touching[0] if walls else np.arange(n)


def _plane_engine(scene: Scene, alpha: float) -> str:
    """The TbbmPlaneEngine of the scene's [[walls]]: the particles they may touch, their materials, the
    force-driven walls' motion and the particles they carry."""
    walls = scene.walls
    parts = [f"walls=walls, ids={_id_list(_wall_touching(scene), scene.n_particles)}"]
    for key in ("young", "poisson", "friction", "restitution"):
        parts.append(f"{key}=[{', '.join(_r(w[key]) for w in walls)}]")
    if any(w.get("force") is not None for w in walls):
        driven = [w.get("force") is not None for w in walls]
        parts.append(f"force=[{', '.join(_r(w['force'] if d else math.nan) for w, d in zip(walls, driven))}]")
        parts.append(f"wallMass=[{', '.join(_r(w['mass'] if d else math.nan) for w, d in zip(walls, driven))}]")
        parts.append(f"forceUntil=[{', '.join(_r(w['force_until'] if d else math.inf) for w, d in zip(walls, driven))}]")
        if any(w["force_ramp"] > 0 for w in walls):
            parts.append(f"forceRamp=[{', '.join(_r(w['force_ramp']) for w in walls)}]")
        parts.append(f"thenVel=[{', '.join(_vec(w['velocity'] if d else (0.0, 0.0, 0.0)) for w, d in zip(walls, driven))}]")
        parts.append(f"damping={_r(alpha)}, dampingUntil={_r(scene.simulation['damping_until'])}")
    carried = [(int(i), k) for k, w in enumerate(walls) for i in w.get("carried", ())]
    if carried:
        parts.append(f"carried={[i for i, _ in carried]!r}, carriedBy={[k for _, k in carried]!r}")
    return f"TbbmPlaneEngine({', '.join(parts)}, label='planes')"


def _runner_args(first: int, period: int | None = None) -> str:
    """PyRunner keywords (placed after the integrator) that run it once `first` steps are done, then
    every `period` steps: YADE runs such a runner during the step that starts at O.iter = first - 1."""
    args = {"iterPeriod": int(period) if period else 1}
    if first == 1:
        args["initRun"] = True
    else:
        args["firstIterRun"] = int(first) - 1
    if not period:
        args["nDo"] = 1
    return ", ".join(f"{k}={v!r}" for k, v in args.items())


def _half_step_runners(steps: int, row_every: int, record_every: int | None) -> list:
    """The PyRunners that keep v(n-1/2) (recorder.beforeIntegrator) in the steps that end in a timeseries
    row or a record, and in the last step: only there is a whole-step kinetic energy needed, and a runner
    that ran every step cost a Python call per step (76 us of a 167 us step of the 3-particle beam)."""
    periods = [row_every]
    if record_every and record_every % row_every:
        periods.append(record_every)
    lines = []
    for k, period in enumerate(periods):
        label = ", label='halfStep'" if k == 0 else ""
        lines.append(f"PyRunner(command='recorder.beforeIntegrator()', {_runner_args(period, period)}{label}),  "
                     f"# v(n-1/2) every {period} steps, for the kinetic energy at the whole step")
    if steps % row_every and not (record_every and steps % record_every == 0):
        lines.append(f"PyRunner(command='recorder.beforeIntegrator()', {_runner_args(steps)}),  # and in the last step")
    return lines


def _project_path(path: str) -> str:
    """A scene path as the project names it (relative to the checkout when inside it): an exported
    script names no machine's folders."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def _first_iter_at(until: float, dt: float) -> int | None:
    """Smallest step count k with k dt >= until (the reference tests (k - 1) dt < until)."""
    if not math.isfinite(until):
        return None
    k = max(0, int(math.floor(until / dt)) - 2)
    while k * dt < until:
        k += 1
    return k


def _material_attributes(mat: dict, bond: dict, eta: float, seed: int) -> list:
    """(attribute, Python text) of a TimoshenkoBondMat: the particles' contact material `mat` and the bond
    section `bond` ([bond] or one of [[sections]])."""
    cov_c, cov_t, cov_s = bond["strength_cov"]
    return [("young", _r(mat["young"])), ("poisson", _r(mat["poisson"])), ("density", _r(mat["density"])),
            ("frictionAngle", f"math.atan({_r(mat['friction'])})"),
            ("rollingFriction", _r(mat["rolling_friction"])), ("restitution", _r(mat["restitution"])),
            ("bondYoung", _r(bond["young"])), ("bondPoisson", _r(bond["poisson"])),
            ("shearFormFactor", _r(bond["shear_form_factor"])), ("bondRadius", _r(bond["radius"])),
            ("radiusMultiplier", _r(bond["radius_multiplier"])), ("contactRadiusMultiplier", _r(eta)),
            ("tensileStrength", _r(bond["tensile_strength"])),
            ("compressiveStrength", _r(bond["compressive_strength"])),
            ("shearStrength", _r(bond["shear_strength"])), ("covTensile", _r(cov_t)),
            ("covCompressive", _r(cov_c)), ("covShear", _r(cov_s)), ("seed", str(seed)),
            ("frameRule", repr(str(bond["frame_rule"]))),
            ("strengthLimit", repr(str(bond.get("strength_limit", "truncate"))))]


def _structural_load(load: dict, k: int) -> str:
    """A TbbmStructuralLoad engine for one resolved [[loads]] entry (tbbm.reference.loads.structural_loads)."""
    ramp = _r(load["ramp"])
    label = f"load{k}"
    if load["kind"] == "line":
        seg = [int(x) for pair in np.asarray(load["segments"]).reshape(-1, 2) for x in pair]
        return (f"TbbmStructuralLoad(kind='line', segments={seg!r}, intensity={_r(load['value'])}, "
                f"axis={_vec(load['axis'])}, ramp={ramp}, label={label!r}),  # {load['node_set']}: follower line load N/m")
    if load["kind"] == "pressure":
        tri = [int(x) for t in np.asarray(load["triangles"]).reshape(-1, 3) for x in t]
        return (f"TbbmStructuralLoad(kind='pressure', triangles={tri!r}, intensity={_r(load['value'])}, ramp={ramp}, "
                f"label={label!r}),  # {load['node_set']}: follower pressure Pa")
    ids = [int(i) for i in load["nodes"]]
    f = ", ".join(_vec(v) for v in np.asarray(load["node_force"]).reshape(-1, 3))
    m = ", ".join(_vec(v) for v in np.asarray(load["node_moment"]).reshape(-1, 3))
    parts = [f"kind='dead', ids={ids!r}"]
    if np.any(np.asarray(load["node_force"]) != 0):
        parts.append(f"force=[{f}]")
    if np.any(np.asarray(load["node_moment"]) != 0):
        parts.append(f"moment=[{m}]")
    return (f"TbbmStructuralLoad({', '.join(parts)}, ramp={ramp}, label={label!r}),  "
            f"# {load['node_set']}: {load['kind']} (dead: fixed direction)")


def export(scene: Scene, out: Path, prepared: _reference.Prepared | None = None, threads: int = 1,
           route: str = "engine", geometry: str = "lean", save_at: int | None = None,
           script: str = SCRIPT) -> list[Path]:
    """Write OUT/run.py (or OUT/<script>), a plain YADE script of the scene, and the files it reads
    (particles.txt and bonds.txt for large scenes, records.json for the scene's records; prefixed
    with the script's stem when it is not run.py), runnable as
    ``yade_plugin/tbbm-yade -j<threads> OUT/run.py [RESULTS]``. Returns the paths written, the script first.

    route: "engine" (TbbmBondEngine, default) or "law2" (one interaction per bond, the Ip2 bonds the
    pairs); geometry: "lean" (Ig2_Sphere_Sphere_TbbmGeom, default) or "scgeom" (YADE's ScGeom) for the
    sphere-sphere contacts; save_at: O.save and O.load after that many steps, then go on (a check of
    save and load). Bad input raises SceneError (the reference's prepare) before anything is written."""
    if route not in ("engine", "law2"):
        raise ValueError(f"route = {route!r}: must be 'engine' or 'law2'")
    if geometry not in ("lean", "scgeom"):
        raise ValueError(f"geometry = {geometry!r}: must be 'lean' or 'scgeom'")
    prep = prepared_for(scene, prepared, lambda: (True, ""))
    if scene.members and prep.effects["contacts"] and len(scene.members) > MAX_MEMBERS_WITH_CONTACTS:
        raise EngineUnavailable(f"YADE engine: {len(scene.members)} members with contacts: at most "
                                f"{MAX_MEMBERS_WITH_CONTACTS} (one collider mask bit each)")
    _wall_touching(scene)  # refused before anything is written
    if route == "law2" and scene.sections and len(scene.sections) > 1:
        raise EngineUnavailable("YADE engine: --route law2 takes one bond section ([bond]); [[sections]] need the "
                                "engine route (TbbmBondEngine.createBonds with materials)")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    stem = Path(script).stem
    data = (lambda name: name) if script == SCRIPT else (lambda name: f"{stem}.{name}")
    written = [out / script]
    n, sim, bond, mat, effects = scene.n_particles, scene.simulation, scene.bond, scene.material, prep.effects
    dt, steps = prep.dt, prep.steps
    pairs = [(int(i), int(j)) for i, j in zip(prep.bonds.a, prep.bonds.b)]
    alpha = float(sim["damping"]) if effects["damping"] else 0.0
    damping_off = _first_iter_at(float(sim["damping_until"]), dt) if alpha > 0 else None
    # the Ip2 (law2 route) bonds only within eta (r_i + r_j): cover every pair the harness chose
    eta = float(bond["contact_radius_multiplier"])
    for i, j in pairs:
        eta = max(eta, float(np.linalg.norm(scene.pos[j] - scene.pos[i])) / (scene.radius[i] + scene.radius[j])
                  * (1.0 + 1e-9))
    seed = int(sim["seed"])
    if seed >= 2 ** 63:  # the plugin stores a signed long and casts it to uint64: same bits
        seed -= 2 ** 64
    blocked = ["".join(c for c, b in zip("xyzXYZ", row) if b) for row in scene.blocked]
    loads = [(k, scene.force[k], scene.moment[k], scene.load_until[k]) for k in range(n)
             if np.any(scene.force[k] != 0) or np.any(scene.moment[k] != 0)]
    L = []
    add = L.append
    source = _project_path(scene.source) if scene.source else "(a scene built in Python)"
    add("# encoding: utf-8")
    add(f'"""{scene.name}: a TBBM scene in YADE, exported from {source} by `tbbm export yade`.')
    add("")
    add(f"Run:  yade_plugin/tbbm-yade -j{int(threads)} {script} [RESULTS]    (RESULTS: default ./{stem}-out)")
    add("Writes RESULTS/summary.json, timeseries.csv, records.csv (with records), snapshots/ and progress.log")
    add("(docs/results.md). The script is the run: a value edited here changes it.")
    add('"""')
    add("import math")
    add("import os")
    add("import sys")
    add("")
    add("from yade import plot, utils")
    add("import tbbm_recorder")
    add("")
    add("HERE = os.path.dirname(os.path.abspath(__file__))")
    add(f"RESULTS = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else {stem + '-out'!r})")
    add("")
    add("# ---------------------------------------------------------------- materials ([bond], [particle_material])")
    add("# bonds are Timoshenko beams between particle centres (Brown, Chen & Ooi 2014); broken bonds and")
    add("# unbonded pairs touch by Hertz-Mindlin with the particles' young, poisson and friction")
    add("bondMat = TimoshenkoBondMat(")
    for key, value in _material_attributes(mat, bond, eta, seed):
        add(f"    {key}={value},")
    add("    label='tbbm')")
    add("O.materials.append(bondMat)")
    sections = scene.sections[1:] if scene.sections else []
    if sections:
        add("")
        add("# [[sections]]: each a TimoshenkoBondMat whose bond attributes make the section of the bonds that name it")
        add("# (createBonds(pairs, materials) below); the particles' contact attributes as bondMat's")
        add("")
        add("")
        add("def section(label, **bond):")
        add("    \"\"\"A TimoshenkoBondMat that is bondMat but for the bond attributes given (a section).\"\"\"")
        add("    attrs = bondMat.dict()")
        add("    del attrs['id']  # given by O.materials.append")
        add("    attrs.update(bond, label=label)")
        add("    return TimoshenkoBondMat(**attrs)")
        add("")
        add("")
        add("sections = [bondMat]  # [bond] is section 0")
        base = dict(_material_attributes(mat, bond, eta, seed))
        for sec in sections:
            differ = [f"{key}={value}" for key, value in _material_attributes(mat, sec, eta, seed) if base[key] != value]
            add(f"sections.append(section({', '.join([repr(sec['name'])] + differ)}))")
            add("O.materials.append(sections[-1])")
    member_materials = scene.contact_materials[1:] if scene.material_of is not None else []
    if member_materials:
        add("")
        add("# members' own contact materials: each a TimoshenkoBondMat with its young, poisson, friction,")
        add("# rollingFriction, restitution and density (a contact of two materials uses both: E* and G* from the")
        add("# two, the smaller friction angle, rolling friction and restitution); its bond attributes are [bond]'s")
        add("contactMats = [bondMat]  # [particle_material] is contact material 0")
        for k, cm in enumerate(member_materials, start=1):
            names = sorted({scene.members[m]["name"] for m in range(len(scene.members))
                            if scene.material_of[scene.members[m]["first"]] == k})
            add("contactMats.append(TimoshenkoBondMat(")
            for key, value in _material_attributes(cm, bond, eta, seed):
                add(f"    {key}={value},")
            add(f"    label={'contact:' + ','.join(names)!r}))")
            add("O.materials.append(contactMats[-1])")
    add("")
    add("# ---------------------------------------------------------------- particles (bodies 0 .. n-1)")
    add("")
    add("")
    add("def particle(center, radius, mass, inertia, vel=(0, 0, 0), angVel=(0, 0, 0), blocked=''):")
    add("    \"\"\"A sphere of bondMat with the scene's mass (kg) and inertia (kg m^2), velocities and blocked DOFs.\"\"\"")
    add("    b = utils.sphere(center, radius, material=bondMat)")
    add("    b.state.mass = mass")
    add("    b.state.inertia = (inertia, inertia, inertia)")
    add("    O.bodies.append(b)")
    add("    b.state.blockedDOFs = blocked")
    add("    b.state.vel = vel")
    add("    b.state.angVel = angVel")
    add("    return b.id")
    add("")
    add("")
    rows = [(scene.pos[k], scene.radius[k], scene.mass[k], scene.inertia[k], scene.velocity[k],
             scene.angular_velocity[k], blocked[k]) for k in range(n)]
    if n <= INLINE_PARTICLES:
        for (x, r, m, I, v, w, b) in rows:
            extra = ""
            if np.any(v != 0):
                extra += f", vel={_vec(v)}"
            if np.any(w != 0):
                extra += f", angVel={_vec(w)}"
            if b:
                extra += f", blocked={b!r}"
            add(f"particle({_vec(x)}, {_r(r)}, {_r(m)}, {_r(I)}{extra})")
    else:
        path = out / data("particles.txt")
        with open(path, "w") as f:
            f.write(f"# {n} particles of {scene.name}: x y z (m) radius (m) mass (kg) inertia (kg m^2) "
                    "vx vy vz (m/s) wx wy wz (rad/s) blockedDOFs ('-' none)\n")
            for (x, r, m, I, v, w, b) in rows:
                f.write(" ".join(_r(c) for c in (*x, r, m, I, *v, *w)) + " " + (b or "-") + "\n")
        written.append(path)
        add("for (center, radius, mass, inertia, vel, angVel, blocked) in tbbm_recorder.readParticles(")
        add(f"        os.path.join(HERE, {data('particles.txt')!r})):")
        add("    particle(center, radius, mass, inertia, vel, angVel, blocked)")
    add(f"nParticles = {n}")
    avoid = 0
    if scene.members and effects["contacts"]:
        add("")
        add("# particles of one member never touch by contact (bonded neighbours, docs/structures.md): each member's")
        add("# particles share a mask with a bit of the collider's avoidSelfInteractionMask; grains keep mask 1")
        ranges = [(int(m["first"]), int(m["count"]), 1 | (2 << k)) for k, m in enumerate(scene.members)]
        avoid = sum(2 << k for k in range(len(scene.members)))
        add(f"for (first, count, mask) in {ranges!r}:  # {', '.join(m['name'] for m in scene.members)}")
        add("    for i in range(first, first + count):")
        add("        O.bodies[i].mask = mask")
    if member_materials:
        add("")
        add("# the members' particles take their member's contact material (bonds keep their sections' materials)")
        ranges = []
        for m in scene.members:
            k = int(scene.material_of[m["first"]])
            if k:
                ranges.append((int(m["first"]), int(m["count"]), k))
        add(f"for (first, count, k) in {ranges!r}:")
        add("    for i in range(first, first + count):")
        add("        O.bodies[i].material = contactMats[k]")
    wall_names = [w["name"] for w in scene.walls]
    if scene.walls:
        add("")
        add("# ---------------------------------------------------------------- walls ([[walls]]: bodies n, n+1, ...)")
        add("# planes moving at a prescribed velocity (every DOF blocked: NewtonIntegrator moves them); their")
        add("# sphere contacts are TbbmPlaneEngine's (the core's PlaneContact), so they get no bound")
        if any(w.get("force") is not None for w in scene.walls):
            add("# a force-driven wall: TbbmPlaneEngine sets its velocity each step (force, wallMass, forceUntil, thenVel)")
        if any(len(w.get("carried", ())) for w in scene.walls):
            add("# carried particles (their DOF along the wall's axis blocked): TbbmPlaneEngine gives them the wall's velocity")
        add("wallMat = O.materials.append(FrictMat(label='walls'))  # read by nothing: TbbmPlaneEngine has their constants")
        add("walls = []")
        for w in scene.walls:
            add(f"walls.append(O.bodies.append(utils.wall({_vec(w['point'])}, axis={int(w['axis'])}, "
                f"sense={int(w['sense'])}, material=wallMat)))  # {w['name']}")
            add("O.bodies[walls[-1]].state.blockedDOFs = 'xyzXYZ'")
            if w.get("force") is None:
                add(f"O.bodies[walls[-1]].state.vel = {_vec(w['velocity'])}")
            else:  # TbbmPlaneEngine sets its velocity each step
                add(f"O.bodies[walls[-1]].state.vel = (0.0, 0.0, 0.0)  # force-driven ({_r(w['force'])} N): from rest")
    add("")
    add("# ---------------------------------------------------------------- engines")
    contacts = bool(effects["contacts"])
    ig2 = "Ig2_Sphere_Sphere_TbbmGeom" if geometry == "lean" else "Ig2_Sphere_Sphere_ScGeom"
    add(f"# active effects (what the scene calls for): {', '.join(k for k, v in effects.items() if v) or 'none'}")
    add(f"activeEffects = {dict((k, bool(v)) for k, v in effects.items())!r}")
    loop = (f"InteractionLoop([{ig2}()], [Ip2_TimoshenkoBondMat_TimoshenkoBondMat_TimoshenkoBondPhys("
            f"setBonds={route == 'law2'}, label='ip2')], "
            f"[Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam(contacts={contacts}, label='law')])")
    # first, where the velocities are still v(n-1/2) (and not between the bond engine and the integrator)
    engines = _half_step_runners(steps, int(scene.output["every"]), int(prep.records["every"]) if prep.records else None)
    engines.append("ForceResetter()")
    if contacts:
        engines.append("InsertionSortCollider([Bo1_Sphere_Aabb()]" + (f", avoidSelfInteractionMask={avoid}" if avoid else "")
                       + ")")
    for k, load in enumerate(scene.loads):
        engines.append(_structural_load(load, k))
    planes = _plane_engine(scene, alpha) if scene.walls else None
    # the bond engine reads the velocities the step starts with: the carried particles' new ones come after it
    carries = any(len(w.get("carried", ())) for w in scene.walls)
    if route == "engine":
        if contacts:
            engines.append(loop + ",  # pairs without an intact bond")
        if planes and not carries:
            engines.append(planes)
        if carries:
            engines.append(f"TbbmBondEngine(contacts={contacts}, label='bonds'),  # every bond, one pass")
            engines.append(planes + ",  # after the bonds: it gives the carried particles the walls' velocities")
        else:
            engines.append(f"TbbmBondEngine(contacts={contacts}, label='bonds'),  # every bond, one pass; right before "
                           "the integrator")
    else:
        engines.append(loop + ",  # every bond an interaction")
        if planes:
            engines.append(planes)
    g = sim["gravity"]
    engines.append(f"NewtonIntegrator(damping={_r(alpha if damping_off != 0 else 0.0)}, gravity={_vec(g)}, "
                   "dampGravity=False, label='newton')")
    plan = prep.records
    every = int(scene.output["every"])
    runners = ["# after the integrator: the results of the step just done (tbbm_recorder counts it as O.iter + 1)"]
    snapshot_steps = list(prep.snapshots)
    for s in snapshot_steps:
        runners.append(f"PyRunner(command='recorder.snapshot()', {_runner_args(s)}),  # snapshot after {s} steps")
    if plan:
        runners.append(f"PyRunner(command='addRecords()', {_runner_args(int(plan['every']), int(plan['every']))}, "
                       "label='records'),")
    tol = float(sim["static_tolerance"])
    runners.append(f"PyRunner(command='recorder.row(staticTolerance={_r(tol)})', {_runner_args(every, every)}, "
                   "label='rows'),  # timeseries.csv")
    if damping_off is not None and 0 < damping_off < steps:
        runners.append(f"PyRunner(command='newton.damping = 0.0', {_runner_args(damping_off)}),  "
                       f"# damping acts until t = {_r(sim['damping_until'])} s")
    offs = {}
    for (k, f_, m_, until) in loads:
        it = _first_iter_at(float(until), dt)
        if it is not None and 0 < it:
            offs.setdefault(it, []).append(k)
    for it in sorted(offs):
        if it < steps:
            runners.append(f"PyRunner(command='recorder.endLoads({offs[it]!r})', {_runner_args(it)}),  "
                           f"# loads end after {it} steps")
    runners.append("PyRunner(command='recorder.progress()', realPeriod=tbbm_recorder.progressPeriod()),  "
                   "# a progress line every 10 s (TBBM_PROGRESS_PERIOD)")
    add("O.engines = [")
    for e in engines:
        add("    " + e + ("" if e.rstrip().endswith(",") or "#" in e else ","))
    for e in runners:
        add("    " + e)
    add("]")
    add(f"O.dt = {_r(dt)}  # s; the harness's choice: {_r(sim['dt_safety'])} of the critical step "
        f"{_r(prep.time_steps['critical'])} s")
    add("")
    add("# ---------------------------------------------------------------- bonds")
    section_of = [int(k) for k in prep.bonds.section] if sections else None
    if len(pairs) <= INLINE_BONDS:
        add(f"pairs = {pairs!r}")
        if section_of is not None:
            add(f"pairSection = {section_of!r}  # index into sections per pair")
    else:
        path = out / data("bonds.txt")
        with open(path, "w") as f:
            if section_of is None:
                f.write(f"# {len(pairs)} bonded pairs of {scene.name}: i j (particle ids, i < j)\n")
                f.writelines(f"{i} {j}\n" for i, j in pairs)
            else:
                f.write(f"# {len(pairs)} bonded pairs of {scene.name}: i j (particle ids, i < j) section (index)\n")
                f.writelines(f"{i} {j} {k}\n" for (i, j), k in zip(pairs, section_of))
        written.append(path)
        if section_of is None:
            add(f"pairs = tbbm_recorder.readPairs(os.path.join(HERE, {data('bonds.txt')!r}))")
        else:
            add(f"pairs, pairSection = tbbm_recorder.readPairSections(os.path.join(HERE, {data('bonds.txt')!r}))")
    if route == "engine" and section_of is not None:
        add("made = bonds.createBonds(pairs, materials=[sections[k] for k in pairSection])")
    elif route == "engine" and member_materials:
        add("made = bonds.createBonds(pairs, materials=[bondMat] * len(pairs))  # [bond]'s section, whatever the bodies' "
            "materials")
    elif route == "engine":
        add("made = bonds.createBonds(pairs)")
    else:
        add("for (i, j) in pairs:")
        add("    utils.createInteraction(i, j)  # the Ip2 makes each a bond")
        add("ip2.setBonds = False  # the collider's first pairs are contacts, never bonds")
        add("made = sum(1 for I in O.interactions if I.isReal and I.phys.isBonded)")
    add("if made != len(pairs):")
    add("    raise RuntimeError('%d of %d bonds were created' % (made, len(pairs)))")
    if scene.hinges:
        add("# [[hinges]]: the hinge bond carries no bending moment at its end on atBody about axis (which turns with the bond)")
        release = ("bonds.releaseEndMoment" if route == "engine"
                   else "Law2_ScGeom_TimoshenkoBondPhys_TimoshenkoBeam.releaseEndMoment")
        for k, (i, j, _, node, axis) in enumerate(scene.hinges):
            add(f"{release}({min(i, j)}, {max(i, j)}, atBody={int(node)}, axis={_vec(axis)})  # hinges[{k}]")
    add("")
    add("# ---------------------------------------------------------------- external loads")
    add("# (particle, force N, moment N m, until s): O.forces.setPermF / setPermT while t < until")
    add("loads = [" + ", ".join(f"({k}, {_vec(f_)}, {_vec(m_)}, {_r(u)})" for (k, f_, m_, u) in loads) + "]")
    add("")
    add("# ---------------------------------------------------------------- results")
    if plan:
        path = out / data("records.json")
        path.write_text(json.dumps(plan) + "\n")
        written.append(path)
        add(f"# {data('records.json')}: the scene's [[records]] and [stop] as the harness samples them (tbbm.harness.records)")
    add(f"recorder = tbbm_recorder.SceneRecorder(RESULTS, scene={source!r}, nParticles=nParticles, pairs=pairs,")
    add(f"    steps={steps}, tracked={list(scene.output['track'])!r}, loads=loads, "
        f"wallIds={'walls' if scene.walls else '[]'}, wallNames={wall_names!r},")
    add(f"    recordPlan={'tbbm_recorder.loadPlan(os.path.join(HERE, ' + repr(data('records.json')) + '))' if plan else 'None'}, "
        "activeEffects=activeEffects,")
    structure = ""
    if scene.members:
        layout = [{k: r[k] for k in ("member", "bond", "i", "j", "section", "s")}
                  for r in _reference.member_forces(scene, prep.bonds)]
        path = out / data("members.json")
        path.write_text(json.dumps(layout) + "\n")
        written.append(path)
        mean_length = float(np.mean(prep.bonds.length0)) if len(pairs) else 1.0
        structure = (f",\n    structure=True, meanLength={_r(mean_length)}, "
                     f"memberBonds=tbbm_recorder.loadPlan(os.path.join(HERE, {data('members.json')!r}))")
    add("    criticalTimeSteps={" + ", ".join(f"{k!r}: {_r(v)}" for k, v in prep.time_steps.items())
        + f"}}, damping={_r(alpha)}, rowEvery={every}{structure})")
    add("recorder.applyLoads()")
    if plan:
        add("")
        add("")
        add("def addRecords():")
        add("    \"\"\"A records.csv row, also in yade.plot; the [stop] rule pauses the run.\"\"\"")
        add("    plot.addData(**recorder.record())")
        stop = plan["stop"]
        if stop.get("strain") and stop.get("stress"):
            add("    if recorder.pastPeak(0.95):  # the state just past the peak, for a look with O.load")
            add("        O.save(os.path.join(RESULTS, 'past_peak.yade.gz'))")
        add("")
        add("")
        if stop.get("strain") and stop.get("stress"):
            add(f"plot.plots = {{{stop['strain']!r}: ({stop['stress']!r},)}}  # plot.plot() shows the curve")
    add("recorder.row(first=True)")
    if plan:
        add("addRecords()")
    add("")
    add("# ---------------------------------------------------------------- run")
    if save_at is not None and 0 < int(save_at) < steps:
        add(f"O.run({int(save_at)}, True)")
        add("if O.iter < %d:  # a stop rule or the static tolerance ended the run before the save" % int(save_at))
        add("    recorder.finish(route=%r, geometry=%r)" % (route, geometry))
        add("    sys.exit(0)")
        add("saved = os.path.join(RESULTS, 'saved.yade.gz')")
        add("O.save(saved)")
        add("O.load(saved)  # the loaded scene goes on; the force container (permanent loads) is not saved")
        add("recorder.applyLoads()")
        add(f"O.run({steps} - O.iter, True)")
    else:
        add(f"O.run({steps}, True)")
    add(f"recorder.finish(route={route!r}, geometry={geometry!r})")
    (out / script).write_text("\n".join(L) + "\n")
    return written


def _plugin_error(stderr: str) -> str | None:
    """A parameter the plugin (its C++ core) refused, named by the scene key."""
    for line in stderr.splitlines():
        if "TimoshenkoBondMat." in line or "parameter rejected" in line:
            for attr, key in _ATTRIBUTE_KEYS.items():
                if f"TimoshenkoBondMat.{attr}" in line or f"'{attr}'" in line:
                    return f"{key}: {line.strip()}"
            return line.strip()
    return None


def run_script(script: Path, results: Path, threads: int = 1, timeout: float | None = None,
               progress_stream=None) -> dict:
    """Run an exported script with the wrapper (``tbbm-yade -j<threads> SCRIPT RESULTS``), streaming its
    progress lines to `progress_stream` (default stderr; None-like False: silent) while it runs; yade's
    own output goes to SCRIPT's folder (yade_stdout.txt, yade_stderr.txt). Returns summary.json's dict.
    Raises NumericalError when the run diverged, HostFailed when yade failed or ran out of time."""
    script, results = Path(script).resolve(), Path(results).resolve()
    results.mkdir(parents=True, exist_ok=True)
    for name in ("summary.json", "timeseries.csv"):
        (results / name).unlink(missing_ok=True)
    log_out, log_err = script.parent / "yade_stdout.txt", script.parent / "yade_stderr.txt"
    cmd = [str(WRAPPER), f"-j{int(threads)}", str(script), str(results)]
    stream = sys.stderr if progress_stream is None else progress_stream
    deadline = None if timeout is None else wallclock.monotonic() + timeout
    with open(log_out, "w") as out_f, open(log_err, "w") as err_f:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err_f, text=True, errors="replace",
                                cwd=str(results), start_new_session=True)
        timer = None
        if deadline is not None:
            timer = threading.Timer(timeout, lambda: os.killpg(proc.pid, signal.SIGKILL))
            timer.start()
        try:
            for line in proc.stdout:  # streamed: the progress lines reach a pipe while yade runs
                out_f.write(line)
                out_f.flush()
                if stream and line.startswith(PROGRESS_PREFIX):
                    print(line.rstrip("\n"), file=stream, flush=True)
            rc = proc.wait()
        finally:
            if timer is not None:
                timer.cancel()
    if deadline is not None and wallclock.monotonic() >= deadline and rc != 0:
        raise HostFailed("YADE", f"no result within the time limit of {timeout:g} s (killed)", log_err)
    summary_path = results / "summary.json"
    summary = read_summary(summary_path) if summary_path.exists() else None
    if summary is not None and summary.get("status") == "diverged":
        raise NumericalError(f"YADE engine: {summary.get('error', 'non-finite value')}")
    if rc != 0 or summary is None:
        stderr = log_err.read_text(errors="replace")
        named = _plugin_error(stderr)
        if named:
            raise HostFailed("YADE", f"the plugin rejected {named}", log_err)
        last = [ln for ln in stderr.strip().splitlines() if ln.strip()][-1:] or [f"exit status {rc}"]
        raise HostFailed("YADE", f"`tbbm-yade {script.name}` exited with status {rc}: {last[0].strip()}", log_err)
    return summary


def run(scene: Scene, out: Path | None = None, prepared: _reference.Prepared | None = None, progress=True,
        threads: int = 1, save_at: int | None = None, route: str = "engine", geometry: str = "lean",
        timeout: float | None = None) -> dict:
    """Run the scene in YADE: export it (OUT/yade/run.py, see export), run that script with the wrapper,
    read OUT/summary.json and OUT/timeseries.csv (a temporary folder when out is None). Returns the
    summary dict with "_timeseries". Raises NumericalError when the run diverged, HostFailed when
    yade failed. progress: True (default) the script's progress lines on stderr while it runs, a stream
    for them, or False / None for none (OUT/progress.log is written either way)."""
    prep = prepared_for(scene, prepared, plugin_available)
    start = wallclock.perf_counter()
    stream = progress if hasattr(progress, "write") else (None if progress is True else False)

    def _in(folder: Path) -> dict:
        script = export(scene, folder / "yade", prep, threads, route, geometry, save_at)[0]
        summary = run_script(script, folder, threads, timeout, stream)
        summary["_timeseries"] = TimeSeries.read(folder / "timeseries.csv", scene.output["track"], "YADE")
        return summary

    if out is None:
        with tempfile.TemporaryDirectory(prefix="tbbm-yade-") as tmp:
            summary = _in(Path(tmp))
    else:
        summary = _in(Path(out))
    summary["process_seconds"] = wallclock.perf_counter() - start
    if scene.expect:
        series = summary.pop("_timeseries")
        summary["expect"] = check_expectations(scene.expect, summary)
        if out is not None:
            write_summary(Path(out) / "summary.json", summary)
        summary["_timeseries"] = series
    return summary
