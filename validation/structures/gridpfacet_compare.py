"""Our Timoshenko bond against YADE's own grid elements (yade.gridpfacet) on two structure cases.

    python3 validation/structures/gridpfacet_compare.py [--out DIR]

Cases (the physical data of tbbm.cases.structures): the deep cantilever (L = 1 m, L/d = 1, 2, 5, 20,
10 links, P L^2/EI = 1e-5) and the elastica (P L^2/EI = 10, 20 links, L/d = 40), each clamped at the
root and loaded by a dead tip force. Our bond runs on the reference engine (NumPy, model "tbbm") and on
the YADE plugin (model "tbbm-yade": run_case with tbbm.hosts.yade, the case's scene exported as a YADE
script and run by yade_plugin/tbbm-yade); YADE's grid runs in Debian's `yade` as GridNode/GridConnection
bodies, written by this script to a temporary folder and run in batch mode (`yade -n -x`). Writes
gridpfacet.csv and gridpfacet.md next to this file (or in --out).

`tbbm` is imported as the interpreter finds it (PYTHONPATH, an editable install), from this checkout's
python/ otherwise; "tbbm-yade" uses the plugin built next to that package (make -C yade_plugin).

Cost per step, measured alike for the grid and for tbbm-yade: after the run has reached its static state
the same script switches its PyRunners (stop rule, recording) and YADE's engine timing off and times
O.run over COST_STEPS steps, COST_REPEATS times, the fastest counting. The solve's wall time over its
steps (column wall_seconds) includes the recording; for the reference engine that is the only cost given.

What a grid link is (Debian's yade 2023.02a, py/yade/gridpfacet.py, gridConnection): after the
interaction is created the helper overwrites its stiffnesses with kn = E A/l, ks = 12 E I/l^3,
kr = E I/l, ktw = G J/l (A = pi r^2, I = pi r^4/4, J = 2 I; l the link length, r the grid radius):
Euler-Bernoulli values, no shear modulus in ks. Law2_ScGeom6D_CohFrictPhys_CohesionMoment turns them
into a normal force on the change of length, a bending and a twisting moment on the total relative
rotation, and a shear force on the incremental shear displacement of the contact point, applied there
(the link's midpoint). The shear displacement is ScGeom.getIncidentVel's; with the default
avoidGranularRatcheting = True it is (2 r/l) (delta - (l/2)(theta_1 + theta_2)), so the link is an
Euler-Bernoulli element whose shear-bending stiffness is scaled by 2 r/l: exactly a Timoshenko element
with 1 + Phi = l/(2 r) (grid_phi). With avoidGranularRatcheting = False the branch is l/2 and the link
is the exact Euler-Bernoulli element (Phi = 0). Both are run ("yade-grid" is the default a user gets).
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
try:  # the tbbm the interpreter finds, with the YADE plugin built next to it
    import tbbm  # noqa: F401
except ImportError:
    sys.path.insert(0, str(ROOT / "python"))

from tbbm.analysis import structures as cf  # noqa: E402
from tbbm.cases import structures as S  # noqa: E402

YADE = "/usr/bin/yade"
LENGTH = 1.0                      # m, both cases
CANTILEVER_SLENDERNESS = (1.0, 2.0, 5.0, 20.0)
CANTILEVER_LINKS = 10
CANTILEVER_LOAD = 1e-5            # P L^2/EI
ELASTICA_ALPHA = 10.0             # P L^2/EI
ELASTICA_LINKS = 20
ELASTICA_SLENDERNESS = 40.0
DAMPING = 0.8                     # NewtonIntegrator's non-viscous damping, as our static cases
DT_SAFETY = 0.9                   # fraction of the critical step, as our static cases
UNBALANCED_TOLERANCE = 1e-8       # yade's utils.unbalancedForce()
TIP_TOLERANCE = 1e-9              # relative change of the tip displacement over TIP_WINDOW checks
CHECK_EVERY = 100                 # steps between two checks of the stop rule
TIP_WINDOW = 10                   # checks (1000 steps): the tip must have settled over that many
MAX_STEPS = 3_000_000             # a run that reaches it is reported as "step cap"
COST_STEPS = 100_000              # steps of a timed run on the relaxed structure (about 1 s)
COST_REPEATS = 3                  # timed runs; the fastest is the cost (the machine is shared)
COLUMNS = ["case", "parameter", "quantity", "model", "value", "closed_form", "rel_error", "own_prediction",
           "steps", "wall_seconds", "seconds_per_step", "seconds_per_link_step", "nodes", "status"]
MODELS = {"yade-grid": True, "yade-grid-agr-off": False}   # model -> avoidGranularRatcheting
OURS = ("tbbm", "tbbm-yade")      # our bond: reference engine, YADE plugin


# --- a grid link as gridpfacet builds it ----------------------------------------------------------

def grid_link_stiffness(young: float, poisson: float, radius: float, length: float) -> dict:
    """Stiffnesses gridpfacet.gridConnection gives a link of `radius` and `length` (m), E and nu (Pa, -):
    kn, ks (N/m), kr, ktw (N m/rad)."""
    area, inertia = math.pi * radius ** 2, math.pi * radius ** 4 / 4.0
    shear_modulus = young / (2.0 * (1.0 + poisson))
    return {"kn": young * area / length, "ks": 12.0 * young * inertia / length ** 3,
            "kr": young * inertia / length, "ktw": shear_modulus * 2.0 * inertia / length}


def grid_shear_scale(radius: float, length: float, avoid_ratcheting: bool = True) -> float:
    """Factor (-) on ks of ScGeom's shear increment: 2 r/l with avoidGranularRatcheting (its branch is the
    node radius r, the translation scaled by (r1 + r2)/distance), 1 without (branch l/2)."""
    return 2.0 * radius / length if avoid_ratcheting else 1.0


def grid_phi(radius: float, length: float, avoid_ratcheting: bool = True) -> float:
    """The Timoshenko shear parameter Phi (-) the grid link is equal to: 1 + Phi = 1/(shear scale)."""
    return 1.0 / grid_shear_scale(radius, length, avoid_ratcheting) - 1.0


def grid_cantilever_tip_ratio(slenderness: float, links: int, avoid_ratcheting: bool = True) -> float:
    """Tip deflection over P L^3/(3 E I) (-) of a chain of `links` equal grid links, L/d = slenderness,
    under a tip load: the exact chain of Timoshenko elements of Phi = grid_phi, 1 + Phi/(4 N^2)."""
    length = LENGTH / links
    radius = 0.5 * LENGTH / slenderness
    return 1.0 + grid_phi(radius, length, avoid_ratcheting) / (4.0 * links ** 2)


def chain_stiffness(links: int, length: float, stiffness: dict, shear_scale: float) -> np.ndarray:
    """Planar stiffness (x, y, theta_z per node; N/m, N, N m) of a straight chain of equal grid links
    along x: axial kn, shear ks on w = dy - (l/2)(theta_a + theta_b) times shear_scale, bending kr."""
    n = links + 1
    K = np.zeros((3 * n, 3 * n))
    ks = stiffness["ks"] * shear_scale
    for a in range(links):
        b = a + 1
        axial = np.zeros(3 * n)
        axial[[3 * a, 3 * b]] = -1.0, 1.0
        shear = np.zeros(3 * n)
        shear[[3 * a + 1, 3 * b + 1, 3 * a + 2, 3 * b + 2]] = -1.0, 1.0, -0.5 * length, -0.5 * length
        bend = np.zeros(3 * n)
        bend[[3 * a + 2, 3 * b + 2]] = -1.0, 1.0
        K += stiffness["kn"] * np.outer(axial, axial) + ks * np.outer(shear, shear) \
            + stiffness["kr"] * np.outer(bend, bend)
    return K


def gershgorin_time_step(K: np.ndarray, mass: np.ndarray, free: np.ndarray) -> float:
    """Stable leap-frog step (s) bound 2/omega_max, omega_max^2 <= max row sum of |M^-1/2 K M^-1/2|
    over the free degrees of freedom (the rule of our network bound, scalar rows)."""
    Kf, mf = K[np.ix_(free, free)], mass[free]
    scaled = np.abs(Kf) / np.sqrt(np.outer(mf, mf))
    return float(2.0 / math.sqrt(scaled.sum(axis=1).max()))


def grid_time_step(links: int, radius: float, node_mass: float, node_inertia: float,
                   avoid_ratcheting: bool) -> float:
    """Time step (s) of the clamped grid chain: DT_SAFETY x Gershgorin bound x our damping factor."""
    length = LENGTH / links
    K = chain_stiffness(links, length, grid_link_stiffness(S.E, S.NU, radius, length),
                        grid_shear_scale(radius, length, avoid_ratcheting))
    mass = np.tile([node_mass, node_mass, node_inertia], links + 1)
    free = np.arange(3, 3 * (links + 1))   # node 0 clamped
    return DT_SAFETY * gershgorin_time_step(K, mass, free) / math.sqrt(1.0 + DAMPING)


# --- the YADE script ----------------------------------------------------------------------------

GRID_SCRIPT = r'''
# Written by validation/structures/gridpfacet_compare.py; run as: yade -n -x this.py params.json result.json
import json, sys, time
import yade.config
from yade import utils
from yade.gridpfacet import gridNode, gridConnection

p = json.load(open(sys.argv[1]))
# unbreakable cohesive links: adhesion far above any force of the case
O.materials.append(CohFrictMat(young=p["young"], poisson=p["poisson"], density=1000.0, frictionAngle=0.0,
                               normalCohesion=1e30, shearCohesion=1e30, momentRotationLaw=True, fragile=False,
                               label="link"))
# no collider: the links are created explicitly and there is no other body to detect
O.engines = [
    ForceResetter(),
    InteractionLoop([Ig2_GridNode_GridNode_GridNodeGeom6D(avoidGranularRatcheting=p["avoid_ratcheting"])],
                    [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=True)],
                    [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    NewtonIntegrator(damping=p["damping"], gravity=(0, 0, 0)),
    PyRunner(iterPeriod=p["check_every"], command="check()", label="checker"),
]
n, h, r = p["links"] + 1, p["length"] / p["links"], p["radius"]
nodes = [O.bodies.append(gridNode((k * h, 0, 0), r, material="link")) for k in range(n)]
for a, b in zip(nodes[:-1], nodes[1:]):
    O.bodies.append(gridConnection(a, b, r, material="link"))
for k, i in enumerate(nodes):
    s = O.bodies[i].state
    s.mass, s.inertia = p["node_mass"], Vector3(p["node_inertia"], p["node_inertia"], p["node_inertia"])
    s.blockedDOFs = "xyzXYZ" if k == 0 else "zXY"   # clamped root; planar like our scenes
root, tip = nodes[0], nodes[-1]
O.forces.setPermF(tip, Vector3(0, -p["load"], 0))   # dead load: same vector every step
O.dt = p["dt"]
start = Vector3(O.bodies[tip].state.pos)
history = {"tips": [], "status": "step cap"}


def tip_state():
    s = O.bodies[tip].state
    axis, angle = s.ori.toAxisAngle()
    return s.pos - start, angle * axis[2]


def check():
    disp, _ = tip_state()
    tips = history["tips"]
    tips.append(disp)
    window = p["tip_window"]
    if O.interactions.countReal() == 0 or len(tips) < 2:
        return
    if utils.unbalancedForce() < p["unbalanced_tolerance"]:
        history["status"] = "unbalanced force"
        O.pause()
    elif len(tips) > window and (disp - tips[-1 - window]).norm() <= p["tip_tolerance"] * disp.norm():
        history["status"] = "tip settled"
        O.pause()
    elif O.iter >= p["max_steps"]:
        O.pause()


t0 = time.time()
O.run()
O.wait()
wall = time.time() - t0
steps = O.iter
disp, rotation = tip_state()
result = {"steps": steps, "wall_seconds": wall, "status": history["status"], "tip_x": disp[0], "tip_y": disp[1],
          "tip_rotation": rotation, "unbalanced": utils.unbalancedForce(), "root_force_y": O.forces.f(root)[1],
          "links": O.interactions.countReal(), "nodes": n, "dt": O.dt}
first_link = list(O.interactions)[0].phys
result.update({k: getattr(first_link, k) for k in ("kn", "ks", "kr", "ktw")})
checker.dead = True
times = []
for _ in range(p["cost_repeats"]):   # timed on the relaxed grid: cost per step without the stop-rule checks
    t0 = time.time()
    O.run(p["cost_steps"], True)
    times.append(time.time() - t0)
result["cost_steps"] = p["cost_steps"]
result["cost_seconds"] = min(times)
result["cost_repeats"] = times
result["yade_version"] = yade.config.version
json.dump(result, open(sys.argv[2], "w"))
'''


def grid_parameters(links: int, slenderness: float, load_parameter: float, avoid_ratcheting: bool,
                    cost_steps: int = COST_STEPS, cost_repeats: int = COST_REPEATS) -> dict:
    """Inputs of GRID_SCRIPT for a clamped chain of `links` grid links of L = 1 m, d = L/slenderness, tip
    load P = load_parameter E I/L^2 (N). Nodes: 1 kg and r^2 kg m^2, as our cases' nodes."""
    radius = 0.5 * LENGTH / slenderness
    props = S.circle_props(radius)
    node_mass, node_inertia = 1.0, radius ** 2
    return {"young": S.E, "poisson": S.NU, "links": links, "length": LENGTH, "radius": radius,
            "load": load_parameter * props["EI"] / LENGTH ** 2, "node_mass": node_mass, "node_inertia": node_inertia,
            "dt": grid_time_step(links, radius, node_mass, node_inertia, avoid_ratcheting), "damping": DAMPING,
            "avoid_ratcheting": avoid_ratcheting, "check_every": CHECK_EVERY, "tip_window": TIP_WINDOW,
            "max_steps": MAX_STEPS, "unbalanced_tolerance": UNBALANCED_TOLERANCE, "tip_tolerance": TIP_TOLERANCE,
            "cost_steps": cost_steps, "cost_repeats": cost_repeats}


def run_grid(params: dict, workdir: Path, yade: str = YADE, timeout: float = 600.0) -> dict:
    """Write GRID_SCRIPT and params into workdir, run `yade -n -x` on them (one thread), return its JSON."""
    workdir.mkdir(parents=True, exist_ok=True)
    script, given, result = workdir / "grid_chain.py", workdir / "params.json", workdir / "result.json"
    script.write_text(GRID_SCRIPT)
    given.write_text(json.dumps(params))
    run = subprocess.run([yade, "-n", "-x", "-j", "1", str(script), str(given), str(result)], cwd=workdir,
                         capture_output=True, text=True, timeout=timeout)
    if run.returncode != 0 or not result.exists():
        raise RuntimeError(f"yade failed ({run.returncode}):\n{run.stdout[-2000:]}\n{run.stderr[-2000:]}")
    return json.loads(result.read_text())


# --- values of the two cases --------------------------------------------------------------------

def cantilever_value(tip_y: float, load: float, radius: float) -> float:
    """Tip deflection (m, signed, load along -y) over P L^3/(3 E I) (-)."""
    return -tip_y / (load * LENGTH ** 3 / (3.0 * S.circle_props(radius)["EI"]))


def elastica_values(tip_x: float, tip_y: float, tip_rotation: float) -> list:
    """(drop/L, shortening/L, tip rotation in rad) from the tip displacement (m) and rotation about z."""
    return [-tip_y / LENGTH, -tip_x / LENGTH, -tip_rotation]


def elastica_errors(values, closed) -> list:
    """The project's elastica rule: drop and shortening as |difference| (in L), rotation relative."""
    return [abs(values[0] - closed[0]), abs(values[1] - closed[1]), abs(values[2] / closed[2] - 1.0)]


def elastica_continuum(shear_compliance: float) -> list:
    """Reissner's extensible beam of the elastica's section (axial compliance (d/L)^2/16) with the given
    shear compliance f_s E I/(G A L^2) (-): what a chain of links converges to as the links shorten."""
    d = LENGTH / ELASTICA_SLENDERNESS
    return [float(v) for v in cf.elastica_tip_reissner(ELASTICA_ALPHA, (d / LENGTH) ** 2 / 16.0, shear_compliance)]


def grid_shear_compliance(radius: float, length: float, avoid_ratcheting: bool) -> float:
    """The grid link's Phi as a beam's shear compliance f_s E I/(G A L^2) (-): Phi l^2/(12 L^2)."""
    return grid_phi(radius, length, avoid_ratcheting) * length ** 2 / (12.0 * LENGTH ** 2)


def cost_fields(steps: int, wall: float, seconds_per_step: float, links: int) -> dict:
    """Steps of the solve, its wall time (s), the cost per step and per link and step (s)."""
    return {"steps": steps, "wall_seconds": wall, "seconds_per_step": seconds_per_step,
            "seconds_per_link_step": seconds_per_step / links}


def grid_cantilever_rows(slenderness: float, model: str, workdir: Path, yade: str = YADE) -> list:
    params = grid_parameters(CANTILEVER_LINKS, slenderness, CANTILEVER_LOAD, MODELS[model])
    r = run_grid(params, workdir, yade)
    value = cantilever_value(r["tip_y"], params["load"], params["radius"])
    closed = cf.timoshenko_cantilever_tip_ratio(slenderness, S.NU, S.FS)
    return [{"case": "deep-cantilever", "parameter": f"L/d={slenderness:g}", "quantity": "tip/(PL^3/3EI)",
             "model": model, "value": value, "closed_form": closed, "rel_error": abs(value / closed - 1.0),
             "own_prediction": grid_cantilever_tip_ratio(slenderness, CANTILEVER_LINKS, MODELS[model]),
             **cost_fields(r["steps"], r["wall_seconds"], r["cost_seconds"] / r["cost_steps"], r["links"]),
             "nodes": r["nodes"], "status": r["status"], "raw": r}]


def grid_elastica_rows(model: str, workdir: Path, yade: str = YADE) -> list:
    params = grid_parameters(ELASTICA_LINKS, ELASTICA_SLENDERNESS, ELASTICA_ALPHA, MODELS[model])
    r = run_grid(params, workdir, yade)
    values = elastica_values(r["tip_x"], r["tip_y"], r["tip_rotation"])
    continuum = elastica_continuum(grid_shear_compliance(params["radius"], LENGTH / ELASTICA_LINKS, MODELS[model]))
    cost = cost_fields(r["steps"], r["wall_seconds"], r["cost_seconds"] / r["cost_steps"], r["links"])
    return elastica_rows(model, values, continuum, cost, r["nodes"], r["status"], r)


def elastica_rows(model, values, own, cost, nodes, status, raw) -> list:
    closed = [float(v) for v in cf.elastica_tip(ELASTICA_ALPHA)]
    names = ("drop/L", "shortening/L", "tip rotation (rad)")
    return [{"case": "elastica", "parameter": f"alpha={ELASTICA_ALPHA:g}, L/d={ELASTICA_SLENDERNESS:g}",
             "quantity": q, "model": model, "value": v, "closed_form": c, "rel_error": e, "own_prediction": o,
             **cost, "nodes": nodes, "status": status, "raw": raw}
            for q, v, c, e, o in zip(names, values, closed, elastica_errors(values, closed), own)]


# --- our bond ---------------------------------------------------------------------------------------

COST_TAIL = r'''

# ---------------------------------------------------------------- appended by gridpfacet_compare.py
# cost per step of the relaxed structure, timed as the grid's: no PyRunner (stop rule, recording),
# no engine timing, COST_STEPS steps of the engines alone, COST_REPEATS times (the fastest counts)
import json as _json
import time as _time
for _engine in O.engines:
    if isinstance(_engine, PyRunner):
        _engine.dead = True
O.timingEnabled = False
_before, _times = O.iter, []
for _ in range(COST_REPEATS):
    _t0 = _time.time()
    O.run(COST_STEPS, True)
    _times.append(_time.time() - _t0)
_json.dump({"cost_steps": (O.iter - _before) // COST_REPEATS, "cost_seconds": min(_times), "cost_repeats": _times,
            "steps_before": _before,
            "engines": [type(_e).__name__ for _e in O.engines if not _e.dead]},
           open(os.path.join(RESULTS, "cost.json"), "w"))
'''


class TimedYade:
    """tbbm.hosts.yade for run_case, whose run also times the scene's steps on its static state: it exports
    the scene (tbbm.hosts.yade.export), appends COST_TAIL to the script and runs it with the plugin's
    wrapper (run_script). The solve, its stop rule and its summary are the exported script's own; the
    tail runs after the summary is written. `last` holds the summary and the timing of the last run."""

    def __init__(self, cost_steps: int = COST_STEPS, cost_repeats: int = COST_REPEATS):
        from tbbm.hosts import yade as host

        self.host, self.cost_steps, self.cost_repeats, self.last = host, int(cost_steps), int(cost_repeats), None

    def available(self) -> tuple:
        return self.host.plugin_available()

    def run(self, scene, out=None):
        with tempfile.TemporaryDirectory(prefix="tbbm-yade-cost-") as tmp:
            folder = Path(out) if out is not None else Path(tmp)
            script = self.host.export(scene, folder / "yade")[0]
            script.write_text(script.read_text() + COST_TAIL.replace("COST_STEPS", str(self.cost_steps))
                              .replace("COST_REPEATS", str(self.cost_repeats)))
            summary = self.host.run_script(script, folder, progress_stream=False)
            cost = json.loads((folder / "cost.json").read_text())
        self.last = {"summary": summary, **cost}
        return summary


def tbbm_rows(case: str, model: str = "tbbm", yade_engine: TimedYade | None = None, **params) -> list:
    """Our bond on the reference engine (model "tbbm": cost = the solve's wall time over its steps) or on
    the YADE plugin (model "tbbm-yade", yade_engine: cost = the timed steps on the static state)."""
    if model == "tbbm":
        from tbbm.reference import engine
    else:
        engine = yade_engine
    r = S.run_case(engine, case, **params)
    raw = {k: v for k, v in r.items() if isinstance(v, (int, float, str))}
    if model == "tbbm":
        per_step = r["wall_seconds"] / r["steps"]
    else:
        timing = engine.last
        per_step = timing["cost_seconds"] / timing["cost_steps"]
        raw.update(cost_steps=timing["cost_steps"], cost_seconds=timing["cost_seconds"],
                   cost_repeats=timing["cost_repeats"],
                   steps_before_timing=timing["steps_before"], timed_engines=",".join(timing["engines"]),
                   **{f"split_{k}": v for k, v in timing["summary"]["yade_time_split"].items()})
    cost = cost_fields(r["steps"], r["wall_seconds"], per_step, r["bonds"])
    nodes = r["bonds"] + 1
    if case == "elastica":
        return elastica_rows(model, [float(v) for v in r["value"]], [float(v) for v in r["closed_form_reissner"]],
                             cost, nodes, r["status"], raw)
    s_ = params["slenderness"]
    return [{"case": case, "parameter": f"L/d={s_:g}", "quantity": "tip/(PL^3/3EI)", "model": model,
             "value": r["value"], "closed_form": r["closed_form"], "rel_error": r["rel_error"],
             "own_prediction": r["closed_form"], **cost, "nodes": nodes, "status": r["status"], "raw": raw}]


# --- outputs ---------------------------------------------------------------------------------------

def write_csv(rows: list, path: Path) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in row.items()})


def _g(v, digits=4) -> str:
    return f"{v:.{digits}g}"


def markdown_table(rows: list) -> str:
    head = ("| case | parameter | quantity | model | value | closed form | error | model's own prediction | steps "
            "| wall (s) | s per step | s per link step |\n" + "|---" * 12 + "|\n")
    return head + "".join(
        f"| {r['case']} | {r['parameter']} | {r['quantity']} | {r['model']} | {_g(r['value'], 7)} | "
        f"{_g(r['closed_form'], 7)} | {_g(r['rel_error'], 2)} | {_g(r['own_prediction'], 7)} | {r['steps']:,} | "
        f"{_g(r['wall_seconds'], 3)} | {r['seconds_per_step']:.2e} | {r['seconds_per_link_step']:.2e} |\n"
        for r in rows)


def _pick(rows, case, model, parameter=None, quantity=None) -> list:
    return [r for r in rows if r["case"] == case and r["model"] == model
            and (parameter is None or r["parameter"] == parameter) and (quantity is None or r["quantity"] == quantity)]


def _solves(rows: list) -> list:
    """One row per run (the elastica's three quantities share theirs)."""
    return list({(r["case"], r["parameter"], r["model"]): r for r in rows}.values())


def _ratios(rows: list, key: str, num: str, den: str) -> list:
    """row[key] of model num over model den, run by run (same case and parameter)."""
    by = {(r["case"], r["parameter"], r["model"]): r for r in rows}
    return [by[(c, p, num)][key] / r[key] for (c, p, m), r in by.items() if m == den and (c, p, num) in by]


def _per_step(r: dict, key: str) -> float:
    return r[key] / r["steps"] if key == "wall_seconds" else r["raw"][key]


def findings(rows: list) -> list:
    """Plain sentences, every number taken from rows."""
    out = []
    every = (*OURS, *MODELS)
    cant = {m: _pick(rows, "deep-cantilever", m) for m in every}
    grid_err = ", ".join(f"{r['parameter']}: {100 * r['rel_error']:.3g} %" for r in cant["yade-grid"])
    ours_max = {m: max(r["rel_error"] for r in cant[m]) for m in OURS}
    out.append(f"**Deep cantilever, accuracy: the grid is worse where shear matters.** A grid link has no shear "
               f"deformation, so the grid's tip deflection stays at Euler-Bernoulli's P L^3/3EI while Timoshenko's "
               f"closed form grows as the member gets deeper: its error is {grid_err}. Our bond is within "
               f"{ours_max['tbbm']:.1e} of the closed form at every L/d on the reference engine and within "
               f"{ours_max['tbbm-yade']:.1e} on the YADE plugin (the Timoshenko element is exact for end loads).")
    own = {m: max(abs(r["value"] / r["own_prediction"] - 1.0) for r in cant[m]) for m in MODELS}
    out.append(f"**The reading of the grid's stiffness holds.** With YADE's defaults the grid matches "
               f"1 + Phi/(4 N^2), Phi = l/(2 r) - 1 (the shear-bending stiffness scaled by 2 r/l, "
               f"avoidGranularRatcheting), to {own['yade-grid']:.1e}; with avoidGranularRatcheting = False it "
               f"matches Euler-Bernoulli's 1 to {own['yade-grid-agr-off']:.1e}. The scaling is a small "
               f"(1/(4 N^2)) effect on the tip here: the missing shear compliance is the large one.")
    el = {m: _pick(rows, "elastica", m) for m in every}

    def el_text(m):
        d, s, t = el[m]
        return (f"drop {d['rel_error']:.1e} L, shortening {s['rel_error']:.1e} L, rotation "
                f"{100 * t['rel_error']:.2g} %")
    goal = S.GOALS["elastica"][0]
    within = [m for m in el if all(r["rel_error"] <= goal for r in el[m])]
    verdict = (f"all {len(el)} models are within" if len(within) == len(el)
               else f"within: {', '.join(within) or 'none'} of")
    out.append(f"**Elastica (alpha = {ELASTICA_ALPHA:g}, L/d = {ELASTICA_SLENDERNESS:g}): {verdict} the project's "
               f"goal ({goal:g} L, {100 * goal:g} %).** Against the inextensible elastica: ours "
               f"{el_text('tbbm')} (YADE plugin: {el_text('tbbm-yade')}); the grid {el_text('yade-grid')} "
               f"(agr off: {el_text('yade-grid-agr-off')}). All models follow the large rotation; at this "
               f"slenderness the axial and shear compliances are (d/L)^2 effects, and the column 'own prediction' "
               f"gives Reissner's beam with each model's compliances (the grid's Phi as a shear compliance).")
    solves = _solves(rows)
    per = {m: [r["seconds_per_step"] for r in solves if r["model"] == m] for m in every}
    ratio = _ratios(solves, "seconds_per_step", "tbbm-yade", "yade-grid")
    r_lo, r_hi = min(ratio), max(ratio)
    if r_lo > 1.1:
        verdict = f"YADE's grid is cheaper than our bond on the YADE plugin, by {r_lo:.2f} to {r_hi:.2f} times"
    elif r_hi < 1.0 / 1.1:
        verdict = f"our bond on the YADE plugin is cheaper than YADE's grid, by {1 / r_hi:.2f} to {1 / r_lo:.2f} times"
    else:
        verdict = "our bond on the YADE plugin and YADE's grid cost about the same"
    timed = [r["raw"]["cost_repeats"] for r in solves if r["model"] != "tbbm"]
    spread = max(max(t) / min(t) - 1.0 for t in timed)
    ours_yade = [r for r in solves if r["model"] == "tbbm-yade"]
    split = {k: [_per_step(r, k) for r in ours_yade] for k in ("split_bonds", "split_integration", "split_recording",
                                                             "wall_seconds")}

    def span(values, fmt=".1e"):
        lo, hi = min(values), max(values)
        return f"{lo:{fmt}}" if f"{lo:{fmt}}" == f"{hi:{fmt}}" else f"{lo:{fmt}} to {hi:{fmt}}"
    out.append(f"**Cost per step, timed alike: {verdict}.** Both timed by O.run over {COST_STEPS:,} steps of "
               f"the static state, PyRunners (stop rule, recording) off, one thread, the fastest of {COST_REPEATS} "
               f"runs (the slowest of a run's {COST_REPEATS} was up to {100 * spread:.0f} % slower on this shared "
               f"machine): the grid {span(per['yade-grid'])} "
               f"s per step (agr off: {span(per['yade-grid-agr-off'])}), ours {span(per['tbbm-yade'])} (10 or 20 "
               f"links; ours over the grid's, run by run: {span(ratio, '.2f')}). In our solves YADE's engine timing "
               f"gives TbbmBondEngine {span(split['split_bonds'])} s per step and the rest of the engines "
               f"(ForceResetter, TbbmStructuralLoad, NewtonIntegrator) {span(split['split_integration'])}; the "
               f"solve's wall time over its steps, {span(split['wall_seconds'])} s, includes the recording "
               f"(a timeseries row every 200 steps, the records, the engine timing, the run's set-up: "
               f"{span(split['split_recording'])} s per step).")
    ref_ratio = _ratios([dict(r, solve_per_step=r["wall_seconds"] / r["steps"]) for r in solves],
                        "solve_per_step", "tbbm", "tbbm-yade")
    out.append(f"**Our reference engine** (NumPy, written to be read) costs {span(per['tbbm'])} s per step, its "
               f"solve's wall time over its steps, recording included: {span(ref_ratio, '.0f')} times the plugin's "
               f"solve on the same basis. Its time is Python's per-step overhead, not the bond law.")
    steps = {m: sum(r["steps"] for r in cant[m]) for m in every}
    wall = {m: sum(r["wall_seconds"] for r in solves if r["model"] == m) for m in every}
    first = CANTILEVER_SLENDERNESS[0]
    at_first = {m: _pick(rows, "deep-cantilever", m, f"L/d={first:g}")[0]["steps"] for m in every}
    out.append(f"**Steps to the static state** (same masses, damping 0.8, 0.9 of a Gershgorin critical step; "
               f"different stop rules, above): over the four cantilevers ours took {steps['tbbm']:,} steps on the "
               f"reference engine and {steps['tbbm-yade']:,} on the YADE plugin, the grid {steps['yade-grid']:,} "
               f"(agr off: {steps['yade-grid-agr-off']:,}); at L/d = {first:g} ours {at_first['tbbm-yade']:,}, the "
               f"grid {at_first['yade-grid']:,}: the default grid's step is the shortest at small L/d, where the "
               f"2 r/l scaling stiffens its links. Wall time of the solves, both cases: ours {wall['tbbm']:.3g} s "
               f"(reference) and {wall['tbbm-yade']:.3g} s (YADE plugin, recording included), the grid "
               f"{wall['yade-grid']:.3g} s (agr off: {wall['yade-grid-agr-off']:.3g} s).")
    runs = [r for r in solves if r["model"] in MODELS]
    settled = [r["raw"]["unbalanced"] for r in runs if r["status"] == "tip settled"]
    if settled:
        out.append(f"**Stop rule.** {len(settled)} of the {len(runs)} grid runs stopped on the tip rule, at an "
                   f"unbalanced force of {min(settled):.1e} to {max(settled):.1e}; the others on the unbalanced "
                   f"force.")
    at = {m: _pick(rows, "deep-cantilever", m, f"L/d={first:g}")[0]["rel_error"] for m in ("tbbm-yade", "yade-grid")}
    grid_side, ours_side, even = [], [f"shear deformation (deep cantilever at L/d = {first:g}: error "
                                        f"{at['tbbm-yade']:.1e} against the grid's {100 * at['yade-grid']:.3g} %)"], []
    cost = f"the cost per step (ours {r_lo:.2f} to {r_hi:.2f} of the grid's)"
    (grid_side if r_lo > 1.1 else ours_side if r_hi < 1.0 / 1.1 else even).append(cost)
    if steps["yade-grid"] < steps["tbbm-yade"]:
        grid_side.append(f"fewer steps to the static state ({steps['yade-grid']:,} against {steps['tbbm-yade']:,} "
                         f"over the cantilevers)")
    else:
        ours_side.append(f"fewer steps to the static state ({steps['tbbm-yade']:,} against {steps['yade-grid']:,} "
                         f"over the cantilevers)")
    if wall["yade-grid"] < wall["tbbm-yade"]:
        grid_side.append(f"the shorter solves in wall time ({wall['yade-grid']:.2g} s against our "
                         f"{wall['tbbm-yade']:.2g} s in all: its stop check every {CHECK_EVERY} steps is lighter "
                         f"than our recording)")
    grid_side.append("it ships with YADE (no plugin to build) and its GridConnection cylinders give a member a "
                     "contact surface (not compared here; our structures take contacts on the reference engine "
                     "only in this build)")
    text = f"**Where each is better.** YADE's grid: {'; '.join(grid_side)}. Ours: {'; '.join(ours_side)}."
    if even:
        text += f" About the same: {'; '.join(even)}."
    out.append(text)
    return out


def markdown_report(rows: list, yade_version: str) -> str:
    lines = [
        "# Our Timoshenko bond against YADE's grid elements (yade.gridpfacet)",
        "",
        "Written by `validation/structures/gridpfacet_compare.py` (numbers in `gridpfacet.csv`); "
        "remake with `.venv/bin/python validation/structures/gridpfacet_compare.py` (any python3 with the "
        "project's packages; Debian's `yade`, `--yade` names another; the YADE plugin built, "
        "`make -C yade_plugin`; about two minutes).",
        "",
        f"- **Models.** `tbbm`: our bond on the reference engine (`tbbm.cases.structures`, run_case). "
        "`tbbm-yade`: the same cases on our YADE plugin (run_case with `tbbm.hosts.yade`: the scene exported "
        "as a YADE script, TbbmBondEngine, TbbmStructuralLoad for the dead tip load, NewtonIntegrator, run by "
        "`yade_plugin/tbbm-yade` in the same yade). "
        f"`yade-grid`: Debian's yade {yade_version}, GridNode/GridConnection bodies made with "
        "gridpfacet.gridNode/gridConnection, Ig2_GridNode_GridNode_GridNodeGeom6D, "
        "Ip2_CohFrictMat_CohFrictMat_CohFrictPhys and Law2_ScGeom6D_CohFrictPhys_CohesionMoment at their "
        "defaults (unbreakable cohesion, momentRotationLaw on). `yade-grid-agr-off`: the same with "
        "avoidGranularRatcheting = False.",
        "- **A grid link** (py/yade/gridpfacet.py, gridConnection): kn = EA/l, ks = 12EI/l^3, kr = EI/l, "
        "ktw = GJ/l, Euler-Bernoulli stiffnesses without shear deformation. The shear displacement "
        "(ScGeom.getIncidentVel) is (2r/l)(delta - (l/2)(theta_1 + theta_2)) with the default "
        "avoidGranularRatcheting = True, so a link is a Timoshenko element of Phi = l/(2r) - 1 "
        "(negative, stiffer than Euler-Bernoulli, for l < 2r); with it off the branch is l/2 and the "
        "link is the exact Euler-Bernoulli element.",
        f"- **Same data.** E = {S.E:.3g} Pa, nu = {S.NU}, L = 1 m, grid radius = our bond radius d/2, the same "
        "node count, clamped root (node 0 blocks xyzXYZ), every node planar (zXY, as our scenes), a dead tip "
        "force (the grid: O.forces.setPermF; ours: TbbmStructuralLoad), node mass 1 kg and inertia r^2 kg m^2 "
        "(as ours: statics do not depend on them), non-viscous damping 0.8, time step 0.9 x a Gershgorin bound "
        "of the chain x 1/sqrt(1 + damping).",
        f"- **Stop rules.** Ours: unbalanced load ratio (forces and moments) below {S.STATIC_TOLERANCE:g}. "
        f"The grid: yade's utils.unbalancedForce() below {UNBALANCED_TOLERANCE:g}, or the tip displacement "
        f"changed by at most {TIP_TOLERANCE:g} of itself over the last {TIP_WINDOW * CHECK_EVERY:,} steps "
        f"(checked every {CHECK_EVERY} steps): the round-off of the stiff axial links (kn times 1e-16 m of "
        "position) can hold yade's force ratio above the first limit (column status says which rule "
        "stopped a run).",
        f"- **Cost.** Grid and `tbbm-yade`: once the run is static, the same script switches its PyRunners "
        f"(stop rule, recording) and YADE's engine timing off and times O.run over {COST_STEPS:,} steps, "
        f"{COST_REPEATS} times, the fastest counting: columns "
        "s per step and s per link step. `tbbm`: the solve's wall time over its steps (recording included). "
        "Column wall (s): every model's solve, to its static state, with its recording (ours: a timeseries "
        "row every 200 steps and the records). One thread each, run one after the other on a shared 2-core "
        "machine (other jobs ran beside them).",
        "",
        markdown_table(rows),
        "Errors: the cantilever's is relative; the elastica's drop and shortening are |difference| in L and "
        "its rotation relative (the project's elastica rule). 'Model's own prediction': for the grid, what "
        "its links should give by the reading above (cantilever: 1 + Phi/(4 N^2)); for ours and for the "
        "elastica, Reissner's beam with the model's axial and shear compliances.",
        "",
        "## Findings",
        "",
    ]
    lines += [f"- {text}" for text in findings(rows)]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(HERE), help="folder of gridpfacet.csv and gridpfacet.md")
    ap.add_argument("--yade", default=YADE)
    a = ap.parse_args(argv)
    if shutil.which(a.yade) is None:
        print(f"{a.yade} not found (Debian: apt-get install yade)", file=sys.stderr)
        return 2
    yade_engine = TimedYade()
    ok, why = yade_engine.available()
    if not ok:
        print(f"{why} (model tbbm-yade)", file=sys.stderr)
        return 2
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory(prefix="gridpfacet-") as tmp:
        for s in CANTILEVER_SLENDERNESS:
            for model in OURS:
                rows += tbbm_rows("deep-cantilever", model, yade_engine, slenderness=s)
            for model in MODELS:
                rows += grid_cantilever_rows(s, model, Path(tmp) / f"cantilever-{s:g}-{model}", a.yade)
        for model in OURS:
            rows += tbbm_rows("elastica", model, yade_engine, alpha=ELASTICA_ALPHA)
        for model in MODELS:
            rows += grid_elastica_rows(model, Path(tmp) / f"elastica-{model}", a.yade)
    version = next(r["raw"]["yade_version"] for r in rows if r["model"] in MODELS)
    write_csv(rows, out / "gridpfacet.csv")
    (out / "gridpfacet.md").write_text(markdown_report(rows, version))
    print(markdown_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
