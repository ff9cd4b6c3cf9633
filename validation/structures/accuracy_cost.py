"""What accuracy costs for structures: error against bonds per member and against wall time.

    python3 validation/structures/accuracy_cost.py [--engines yade liggghts reference] [--out DIR]

Three cases of tbbm.cases.structures, each swept over its discretisation (the case functions are
called directly, so the sweep goes below the bond counts `run_case` enforces for the goals):

- elastica: cantilever, L/d = 40, dead tip load P L^2/EI = 10, N = 2, 4, 8, 16, 32, 64 bonds;
- ring: pinched ring, R/d = 10 (the case's default), N = 8, 16, 32, 64 segments (multiples of 4);
- plate: simply supported square, a/t = 100, a triangular lattice of spacing a/divisions,
  divisions = 2, 4, 6, 8, 10.

Every point runs on YADE and on LIGGGHTS (one rank); the reference engine (NumPy, some 10-40 times YADE's cost per step) runs the
points it is expected to finish within REFERENCE_BUDGET_S (YADE's steps times the reference's seconds per
step at the case's previous point) and leaves the rest as rows with an empty value.

Writes DIR/accuracy_cost.csv, .png and .md (DIR: this folder). Errors are each case's own `rel_error`
(dimensionless); `rel_error_discrete` is the error against the closed form of exactly what the discrete
model stands for (elastica: Reissner's extensible, shearable beam of the same section; ring: the case's
own closed form, which already has the axial and shear terms; plate: Navier's series at the recorded
node, which is off the plate's centre unless the lattice has a node there). Seconds are the engine's
time loop (`wall_seconds`); `process_seconds` adds the engine's start-up (YADE: about 2.5 s).
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time
from pathlib import Path

try:
    import tbbm  # noqa: F401  (a checkout's own package wins only if none is importable: YADE finds its plugin there)
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python"))

import numpy as np

from tbbm.analysis import structures as cf
from tbbm.cases import structures as S

HERE = Path(__file__).resolve().parent
#: case -> (name of the discretisation knob, its values)
SWEEPS = {"elastica": ("bonds", (2, 4, 8, 16, 32, 64)),
          "ring": ("segments", (8, 16, 32, 64)),
          "plate": ("divisions", (2, 4, 6, 8, 10))}
ELASTICA_ALPHA, ELASTICA_SLENDERNESS = 10.0, 40.0
#: the longest reference run (s) the study starts
REFERENCE_BUDGET_S = 60.0
QUANTITIES = {"elastica": "drop/L;shortening/L;tip rotation (rad)",
              "ring": "loaded-diameter shortening;other-diameter widening (over P R^3/EI)",
              "plate": "centre deflection over q a^4/D"}
COLUMNS = ["case", "engine", "knob", "n", "nodes", "bonds", "quantities", "value", "closed_form", "rel_error",
           "rel_error_discrete", "record_offset", "lattice_stretch", "steps", "status", "wall_seconds", "seconds_per_step",
           "process_seconds", "note"]


class Probe:
    """An engine that runs quietly and remembers the last scene's particle count and the process seconds."""

    def __init__(self, engine):
        self.engine, self.nodes, self.process_seconds, self.scene = engine, None, None, None

    def run(self, scene, out=None):
        self.scene, self.nodes = scene, len(scene.pos)
        t0 = time.perf_counter()
        summary = self.engine.run(scene, out=out, progress=False)
        self.process_seconds = time.perf_counter() - t0
        return summary


def run_point(engine, case: str, n: int) -> dict:
    """One case at discretisation n on `engine` (a Probe): the case's result dict."""
    if case == "elastica":
        return S.elastica(engine, alpha=ELASTICA_ALPHA, bonds=n, slenderness=ELASTICA_SLENDERNESS)
    if case == "ring":
        return S.ring(engine, segments=n)
    if case == "plate":
        return S.plate(engine, shape="square-ss", divisions=n)
    raise ValueError(f"case = {case!r}: one of {', '.join(SWEEPS)}")


def plate_node_offset(scene) -> tuple[float, float]:
    """(x/a, y/a) of the plate's recorded node from the plate's centre (a = 1 m in the case)."""
    i = scene.node_sets["plate.centre"][0]
    return float(scene.pos[i, 0]), float(scene.pos[i, 1])


def lattice_row_stretch(scene) -> float:
    """Row pitch of a rectangle lattice over the equilateral one (spacing sqrt 3/2), minus 1: the lattice
    rounds its rows to fit the side, so it is equilateral (0) only when the side is a multiple of the pitch."""
    ys = np.unique(np.round(scene.pos[:, 1], 12))
    first = scene.pos[np.abs(scene.pos[:, 1] - ys[0]) < 1e-12, 0]
    hx = float(np.ptp(first)) / (len(first) - 1)
    hy = float(ys[-1] - ys[0]) / (len(ys) - 1)
    return hy / (hx * math.sqrt(3.0) / 2.0) - 1.0


def plate_error_at_node(value: float, offset: tuple[float, float]) -> float:
    """|value / Navier's deflection over q a^4/D at the node (x/a, y/a from the centre) - 1|; value is the
    deflection over q a^4/D too (Navier's, so scaled, does not depend on Poisson's ratio)."""
    navier = float(cf.plate_rectangle_ss_deflection(0.5 + offset[0], 0.5 + offset[1], 1.0, rtol=1e-10))
    return abs(value / navier - 1.0)


def discrete_error(case: str, result: dict, scene) -> tuple[float, float]:
    """(rel_error_discrete, distance of the recorded node from the plate's centre over a; 0 off the plate)
    of a case's result (see the module docstring)."""
    if case == "elastica":
        return result["rel_error_reissner"], 0.0
    if case == "plate":
        off = plate_node_offset(scene)
        return plate_error_at_node(result["value"], off), math.hypot(*off)
    return result["rel_error"], 0.0


def _join(v) -> str:
    return ";".join(f"{x:.10g}" for x in (v if isinstance(v, list) else [v]))


def result_row(case: str, engine: str, n: int, result: dict, probe: Probe) -> dict:
    """A CSV row of one run."""
    err_d, offset = discrete_error(case, result, probe.scene)
    return {"case": case, "engine": engine, "knob": SWEEPS[case][0], "n": n, "nodes": probe.nodes,
            "bonds": result["bonds"], "quantities": QUANTITIES[case], "value": _join(result["value"]),
            "closed_form": _join(result["closed_form"]), "rel_error": result["rel_error"],
            "rel_error_discrete": err_d, "record_offset": offset,
            "lattice_stretch": lattice_row_stretch(probe.scene) if case == "plate" else "", "steps": result["steps"],
            "status": result["status"], "wall_seconds": result["wall_seconds"],
            "seconds_per_step": result["wall_seconds"] / max(result["steps"], 1),
            "process_seconds": probe.process_seconds, "note": ""}


def skipped_row(case: str, engine: str, n: int, estimate_s: float) -> dict:
    """A CSV row of a point not run: empty values, the estimate (s) in the note."""
    row = {c: "" for c in COLUMNS}
    row.update(case=case, engine=engine, knob=SWEEPS[case][0], n=n, quantities=QUANTITIES[case],
               note=f"not run: estimated {estimate_s:.0f} s on this engine (> {REFERENCE_BUDGET_S:.0f} s)")
    return row


def estimated_seconds(steps: float, seconds_per_step: float) -> float:
    """Wall seconds of a run of `steps` steps at `seconds_per_step` (s)."""
    return steps * seconds_per_step


def expected_steps(case: str, n: int, done: list) -> float | None:
    """Steps a point should take: YADE's steps for it (same integrator and static stop: the counts agree
    within about 20 %), else the last run of the case scaled linearly in n; None if nothing ran."""
    same = [r for r in done if r["case"] == case and r["n"] == n and r["engine"] == "yade" and r["steps"] != ""]
    if same:
        return float(same[0]["steps"])
    before = [r for r in done if r["case"] == case and r["steps"] != "" and r["n"] < n]
    if not before:
        return None
    last = max(before, key=lambda r: r["n"])
    return float(last["steps"]) * n / last["n"]


def local_orders(ns, errors) -> list:
    """Observed orders p between consecutive points, error ~ n^-p: log(e_k/e_k+1) / log(n_k+1/n_k)."""
    out = []
    for (n0, e0), (n1, e1) in zip(zip(ns, errors), zip(ns[1:], errors[1:])):
        out.append(math.log(e0 / e1) / math.log(n1 / n0) if e0 > 0 and e1 > 0 else math.nan)
    return out


def sweep(engines: dict, log=print) -> list:
    """Every case and knob value on every engine (YADE first: its steps price the reference's points)."""
    rows = []
    order = sorted(engines, key=lambda e: e != "yade")
    for name in order:
        probe = Probe(engines[name])
        for case, (_, values) in SWEEPS.items():
            for n in values:
                if name != "yade":
                    steps = expected_steps(case, n, rows)
                    per_step = [r["seconds_per_step"] for r in rows if r["engine"] == name and r["case"] == case
                                and r["steps"] != ""]
                    if steps is not None and per_step:
                        estimate = estimated_seconds(steps, per_step[-1])
                        if estimate > REFERENCE_BUDGET_S:
                            rows.append(skipped_row(case, name, n, estimate))
                            log(f"{name} {case} n={n}: skipped, estimated {estimate:.0f} s")
                            continue
                result = run_point(probe, case, n)
                rows.append(result_row(case, name, n, result, probe))
                r = rows[-1]
                log(f"{name} {case} n={n}: error {r['rel_error']:.3g} ({r['rel_error_discrete']:.3g}), "
                    f"{r['steps']} steps, {r['wall_seconds']:.2f} s, {r['status']}")
    return rows


def write_csv(rows: list, path: Path) -> None:
    """The rows as CSV (COLUMNS; floats to 6 significant digits, values and closed forms to 10)."""
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def read_csv(path: Path) -> list:
    """Rows of a written CSV, numbers as numbers ("" where a point was not run)."""
    def num(v):
        try:
            return int(v)
        except ValueError:
            try:
                return float(v)
            except ValueError:
                return v
    with open(path) as f:
        return [{k: (num(v) if k not in ("value", "closed_form") else v) for k, v in r.items()}
                for r in csv.DictReader(f)]


def _series(rows: list, case: str, engine: str, key: str = "rel_error") -> tuple:
    ran = [r for r in rows if r["case"] == case and r["engine"] == engine and r["steps"] != ""]
    return ([r["n"] for r in ran], [float(r[key]) for r in ran], [float(r["wall_seconds"]) for r in ran])


def plot(rows: list, path: Path) -> None:
    """Error against n and against wall seconds, log-log, one line per case and engine."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(12.0, 5.0), layout="constrained")
    colours = {"elastica": "tab:blue", "ring": "tab:orange", "plate": "tab:green"}
    styles = {"yade": ("-", "o"), "liggghts": (":", "^"), "reference": ("--", "s")}
    for case in SWEEPS:
        for engine in sorted({r["engine"] for r in rows}):
            ns, errs, secs = _series(rows, case, engine)
            if not ns:
                continue
            ls, mk = styles.get(engine, (":", "^"))
            label = f"{case} ({SWEEPS[case][0]}), {engine}"
            a.loglog(ns, errs, ls=ls, marker=mk, color=colours[case], label=label, mfc="none" if engine != "yade" else None)
            b.loglog(secs, errs, ls=ls, marker=mk, color=colours[case], label=label, mfc="none" if engine != "yade" else None)
    ns = np.array([8.0, 64.0])
    a.loglog(ns, 0.01 * (ns / 16.0) ** -2, color="grey", lw=0.8, ls=":", label="slope -2 (O(1/N^2))")
    a.set_xticks([2, 4, 6, 8, 10, 16, 32, 64], ["2", "4", "6", "8", "10", "16", "32", "64"])
    a.set_xlabel("bonds per member N (elastica: bonds, ring: segments; plate: divisions per side)")
    a.set_ylabel("case's rel_error")
    b.set_xlabel("wall seconds (engine time loop)")
    b.set_ylabel("case's rel_error")
    for ax in (a, b):
        ax.grid(True, which="both", alpha=0.3)
    a.legend(fontsize=7)
    fig.suptitle("Structures: what accuracy costs (elastica P L^2/EI = 10, L/d = 40; pinched ring R/d = 10; "
                 "square simply supported plate a/t = 100)", fontsize=9)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _fmt(v, spec: str) -> str:
    return "-" if v == "" or v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _ran(rows: list, case: str, engine: str) -> list:
    return [r for r in rows if r["case"] == case and r["engine"] == engine and r["steps"] != ""]


def goal_point(rows: list, case: str, engine: str):
    """The smallest-n run of a case meeting its goal (tbbm.cases.structures.GOALS), or None."""
    goal = S.GOALS[case][0]
    met = [r for r in _ran(rows, case, engine) if float(r["rel_error"]) <= goal]
    return min(met, key=lambda r: r["n"]) if met else None


def largest_change(a: str, b: str) -> float:
    """Largest |difference| of two ';'-joined lists of values (the values' unit)."""
    return max(abs(float(x) - float(y)) for x, y in zip(a.split(";"), b.split(";")))


def case_words(rows: list, case: str) -> list:
    """Plain words on one case's convergence, every number from the YADE rows."""
    ran = _ran(rows, case, "yade")
    if len(ran) < 2:
        return []
    ns = [r["n"] for r in ran]
    err = [float(r["rel_error"]) for r in ran]
    disc = [float(r["rel_error_discrete"]) for r in ran]
    orders = local_orders(ns, disc)
    span = f"{ns[0]} -> {ns[-1]}"
    if case == "ring":
        p = orders[-1]
        return [f"- **ring**: the error falls from {err[0]:.3g} to {err[-1]:.3g} over N = {span} segments, local "
                f"orders {', '.join(f'{o:.2f}' for o in orders)}: O(1/N^{round(p)}), the polygon of straight bonds "
                f"standing for the circle (each halving of the bond length divides the error by "
                f"{disc[-2] / disc[-1]:.2f} at the finest pair)."]
    if case == "elastica":
        move = largest_change(ran[-2]["value"], ran[-1]["value"])
        steady = [n1 for n1, o in zip(ns[1:], orders) if o >= 1.5]
        upto = max(steady) if steady else ns[0]
        return [f"- **elastica**: the case's error (against the inextensible elastica) falls from {err[0]:.3g} "
                f"(N = {ns[0]}) to {err[-1]:.3g} (N = {ns[-1]}). Against Reissner's beam of the same section the "
                f"local orders are {', '.join(f'{o:.2f}' for o in orders)}: about O(1/N^2) up to N = {upto}, then "
                f"the error levels off at {disc[-1]:.2g} (N = {ns[-1]}); from N = {ns[-2]} to {ns[-1]} the three tip "
                f"values move by at most {move:.2g}, so the last doubling buys little accuracy."]
    if case == "plate":
        pairs = ", ".join(f"{r['n']}: {float(r['lattice_stretch']):+.1%} / {float(r['rel_error_discrete']):.2g}"
                          for r in ran)
        offsets = ", ".join(format(float(r["record_offset"]), ".3g") for r in ran)
        best = min(ran, key=lambda r: float(r["rel_error_discrete"]))
        straightest = min(ran, key=lambda r: abs(float(r["lattice_stretch"])))
        words = (f"- **plate**: no steady order. The case's error ({', '.join(f'{e:.2g}' for e in err)} for "
                 f"divisions {', '.join(str(n) for n in ns)}) mixes in two things the divisions do not control "
                 f"smoothly: the recorded node sits off the centre unless the lattice has a node there (distance "
                 f"{offsets} a), and the rectangle lattice stretches its rows to fit the side, so it is "
                 f"equilateral (what lattice_section assumes) only where the side is a multiple of the row pitch. "
                 f"Row stretch / error against Navier at the recorded node, by divisions: {pairs}.")
        if best is straightest:
            words += (f" The smallest error is at divisions = {best['n']}, the lattice nearest to equilateral "
                      f"({float(best['lattice_stretch']):+.1%}).")
        lucky = [r for r in ran if float(r["rel_error"]) < 0.5 * float(r["rel_error_discrete"])]
        if lucky:
            words += (" Where the case's error is well below the error at the node ("
                      + ", ".join(f"divisions = {r['n']}: {float(r['rel_error']):.2g} against "
                                  f"{float(r['rel_error_discrete']):.2g}" for r in lucky)
                      + "), the off-centre node's smaller deflection and the lattice's own error cancel: luck, not accuracy.")
        return [words]
    return []


def cost_words(rows: list) -> list:
    """Plain words on the cost: per engine, the totals, the cost per step and the cost of each case's goal."""
    lines = []
    for engine in ("yade", "liggghts", "reference"):
        ran = [r for r in rows if r["engine"] == engine and r["steps"] != ""]
        if not ran:
            continue
        per = [1e6 * float(r["seconds_per_step"]) for r in ran]
        skipped = [f"{r['case']} n = {r['n']}" for r in rows if r["engine"] == engine and r["steps"] == ""]
        lines.append(f"- {engine}: {len(ran)} points, {sum(r['steps'] for r in ran):,d} steps in "
                     f"{sum(r['wall_seconds'] for r in ran):.1f} s of time loop "
                     f"({sum(r['process_seconds'] for r in ran):.1f} s with start-up), "
                     f"{min(per):.0f} to {max(per):.0f} us per step"
                     + (f"; not run (estimated over {REFERENCE_BUDGET_S:.0f} s each): {', '.join(skipped)}"
                        if skipped else "") + ".")
    ratios = [float(r["seconds_per_step"]) / float(y["seconds_per_step"]) for r in rows if r["engine"] == "reference"
              and r["steps"] != "" for y in _ran(rows, r["case"], "yade") if y["n"] == r["n"]]
    if ratios:
        lines.append(f"- A reference step costs {min(ratios):.0f} to {max(ratios):.0f} times a YADE step here "
                     f"(median {float(np.median(ratios)):.0f}).")
    lig = [float(r["seconds_per_step"]) / float(y["seconds_per_step"]) for r in rows if r["engine"] == "liggghts"
           and r["steps"] != "" for y in _ran(rows, r["case"], "yade") if y["n"] == r["n"]]
    if lig:
        lines.append(f"- A LIGGGHTS step (fix tbbm/leapfrog, one rank) costs {min(lig):.2g} to {max(lig):.2g} times a "
                     f"YADE step here (median {float(np.median(lig)):.2g}).")
    ys = [r for r in rows if r["engine"] == "yade" and r["steps"] != ""]
    if ys:
        start = float(np.median([r["process_seconds"] - r["wall_seconds"] for r in ys]))
        longer = sum(r["wall_seconds"] > start for r in ys)
        lines.append(f"- YADE's start-up (process seconds less the time loop) is about {start:.1f} s a run; "
                     f"{longer} of its {len(ys)} time loops take longer than that.")
    for case in SWEEPS:
        goal = S.GOALS[case][0]
        y = goal_point(rows, case, "yade")
        if y is None:
            lines.append(f"- {case}: no point of the sweep meets the goal {goal:g} on YADE.")
            continue
        ref = [r for r in _ran(rows, case, "reference") if r["n"] == y["n"]]
        on_ref = (f", on the reference {float(ref[0]['wall_seconds']):.3g} s" if ref else
                  ", not run on the reference")
        lig = [r for r in _ran(rows, case, "liggghts") if r["n"] == y["n"]]
        on_ref += f", on LIGGGHTS {float(lig[0]['wall_seconds']):.3g} s" if lig else ""
        lines.append(f"- {case}: the goal {goal:g} first met at {SWEEPS[case][0]} = {y['n']} "
                     f"(error {float(y['rel_error']):.3g}): {y['steps']:,d} steps, {float(y['wall_seconds']):.3g} s "
                     f"on YADE{on_ref}.")
    el = _ran(rows, "elastica", "yade")
    if len(el) >= 2:
        q = math.log(el[-1]["steps"] / el[-2]["steps"]) / math.log(el[-1]["n"] / el[-2]["n"])
        lines.append(f"- The static relaxations' steps grow with N (elastica, N = {el[-2]['n']} -> {el[-1]['n']}: "
                     f"{el[-2]['steps']:,d} -> {el[-1]['steps']:,d} steps, as N^{q:.1f}), on top of the cost per "
                     f"step, which grows with the bonds.")
    return lines


def engine_gaps(rows: list, case: str) -> tuple[float, float]:
    """(largest |rel_error_discrete| gap, largest relative gap in steps) between YADE and the reference
    over a case's points run on both (nan if none)."""
    ref = {r["n"]: r for r in _ran(rows, case, "reference")}
    pairs = [(y, ref[y["n"]]) for y in _ran(rows, case, "yade") if y["n"] in ref]
    if not pairs:
        return math.nan, math.nan
    return (max(abs(float(y["rel_error_discrete"]) - float(r["rel_error_discrete"])) for y, r in pairs),
            max(abs(y["steps"] / r["steps"] - 1.0) for y, r in pairs))


def agreement_words(rows: list) -> list:
    """One paragraph on how far the two engines' errors and steps are apart, per case."""
    gaps = {case: engine_gaps(rows, case) for case in SWEEPS}
    if all(math.isnan(g[0]) for g in gaps.values()):
        return []
    parts = [f"{case} {g[0]:.1g} in the error, {g[1]:.0%} in the steps" for case, g in gaps.items()
             if not math.isnan(g[0])]
    return ["YADE and the reference run the same integrator, bond law and static stop; their round-off differs, "
            "which the non-viscous damping turns into different paths to the static state (different step counts) "
            "and, through the incremental bond law, slightly different static states under large rotations. "
            f"Largest gaps over the points run on both: {'; '.join(parts)}."]


def summary_markdown(rows: list, load: tuple) -> str:
    """The table and the plain words, every number from `rows`; load = (load average before, after)."""
    lines = ["# Structures: what accuracy costs", "",
             "    python3 validation/structures/accuracy_cost.py [--engines yade liggghts reference] [--out DIR]", "",
             "Error against the discretisation and against wall time for three structure cases "
             "(`tbbm.cases.structures`, case functions called directly): the elastica (L/d = 40, P L^2/EI = 10), "
             "the pinched ring (R/d = 10) and the simply supported square plate (a/t = 100, triangular lattice of "
             "spacing a/divisions). Data: `accuracy_cost.csv`; chart: `accuracy_cost.png`.", "",
             "| case | knob | n | nodes | engine | rel_error | rel_error_discrete | steps | wall s | us/step | note |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        per = r["seconds_per_step"] * 1e6 if r["seconds_per_step"] != "" else ""
        lines.append(f"| {r['case']} | {r['knob']} | {r['n']} | {_fmt(r['nodes'], 'd')} | {r['engine']} | "
                     f"{_fmt(r['rel_error'], '.3g')} | {_fmt(r['rel_error_discrete'], '.3g')} | "
                     f"{_fmt(r['steps'], ',d')} | {_fmt(r['wall_seconds'], '.3g')} | {_fmt(per, '.0f')} | "
                     f"{r['note']} |")
    lines += ["", "`rel_error` is the case's own measure: elastica, the largest of |drop - elastica| / L, "
              "|shortening - elastica| / L and |rotation / elastica - 1| (inextensible elastica); ring, the larger "
              "relative error of the two diameters against the closed form with axial and shear terms; plate, "
              "|w / Navier's centre value - 1|. `rel_error_discrete`: elastica against Reissner's extensible, "
              "shearable beam of the same section, plate against Navier's series at the recorded node "
              "(the lattice's node nearest the centre), ring the same as `rel_error`.", ""]
    lines += agreement_words(rows) + ["", "## Convergence", ""]
    for case in SWEEPS:
        lines += case_words(rows, case)
    lines += ["", "## Cost", ""] + cost_words(rows)
    lines += ["", f"Machine: a shared 2-core machine (load average {load[0]:.2f} before the run, {load[1]:.2f} "
              "after: shared with other jobs), one run at a time, YADE on one thread. The seconds "
              "are noisy; the steps (deterministic) give the cost ratios.", ""]
    return "\n".join(lines)


def engines_by_name(names) -> dict:
    """name -> engine module of the engines asked for (YADE's plugin must be built)."""
    out = {}
    for name in names:
        if name == "yade":
            from tbbm.hosts import yade as yade_engine
            ok, why = yade_engine.plugin_available()
            if not ok:
                raise SystemExit(f"YADE engine unavailable: {why}")
            out[name] = yade_engine
        elif name == "reference":
            from tbbm.reference import engine as reference
            out[name] = reference
        elif name == "liggghts":
            from tbbm.hosts import liggghts as liggghts_engine
            ok, why = liggghts_engine.launcher_available()
            if not ok:
                raise SystemExit(f"LIGGGHTS engine unavailable: {why}")
            out[name] = liggghts_engine
        else:
            raise SystemExit(f"engine {name!r}: one of yade, liggghts, reference")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--engines", nargs="+", default=["yade", "liggghts", "reference"],
                    choices=["yade", "liggghts", "reference"])
    ap.add_argument("--out", default=str(HERE), help="folder of the CSV, PNG and MD (default: this folder)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    engines = engines_by_name(a.engines)
    before = os.getloadavg()[0]
    rows = sweep(engines, log=lambda s: print(s, flush=True))
    after = os.getloadavg()[0]
    write_csv(rows, out / "accuracy_cost.csv")
    rows = read_csv(out / "accuracy_cost.csv")
    plot(rows, out / "accuracy_cost.png")
    (out / "accuracy_cost.md").write_text(summary_markdown(rows, (before, after)))
    print(f"wrote {out / 'accuracy_cost.csv'}, .png, .md", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
