"""Cost per step of the paper-size compression run on LIGGGHTS (the scene of case 48 that `make demo`
crushes in YADE: the committed packing, truncated strengths, xi 0.8), on 1 and 2 MPI ranks, split by
the project's fixes, over a few hundred steps; the time to strain 0.003 extrapolated.

    .venv/bin/python benchmarks/liggghts_uniaxial_probe.py [--ranks 1 2] [--steps 300] \
        [--out benchmarks/results/liggghts_uniaxial_probe.json]

Each rank count runs the deck the host writes (tbbm.hosts.liggghts.export), cut to --steps steps (the
stop rule never fires this early), and asks fix tbbm/leapfrog for its timing file (`fix_modify lf timing`):
the wall seconds of each fix's per-step hook (bonds: fix bond/timoshenko's post_force, the batch kernel
and the sums; contacts: fix tbbm/contacts; platens: the two fix tbbm/plane; integration: fix
tbbm/leapfrog, the structural loads and the energy sums included), the largest over the ranks. The rest
of LIGGGHTS's loop time (its "Loop time of ..." lines summed) is neighbour lists, communication and
output. Seconds are those of the machine as it was: the load average is recorded before and after.
"""
from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile
import time
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "python"))

from tbbm.cases.uniaxial import uniaxial_scene_text  # noqa: E402
from tbbm.harness.output import json_text  # noqa: E402
from tbbm.hosts import liggghts as liggghts_engine  # noqa: E402
from tbbm.reference import engine as reference  # noqa: E402
from tbbm.scene import scene_from_dict  # noqa: E402

PACKING = ROOT / "validation" / "results" / "packing_paper.csv.gz"
DIAMETER = 0.1  # m, the paper's specimen
PARTS = {"bond/timoshenko": "bonds", "tbbm/contacts": "contacts", "tbbm/plane": "platens", "tbbm/leapfrog": "integration"}


def probe_scene(steps: int, xi: float):
    data = tomllib.loads(uniaxial_scene_text(48, "custom", packing_file=str(PACKING), diameter=DIAMETER, xi=xi,
                                             strength_limit="truncate"))
    data["simulation"].pop("duration", None)
    data["simulation"]["steps"] = steps
    return scene_from_dict(data, source="liggghts_uniaxial_probe", name="case48-paper-probe")


def loop_seconds(log: Path) -> float:
    """The sum of LIGGGHTS's "Loop time of T on ..." lines (s): the time of every run chunk of the deck."""
    return sum(float(m.group(1)) for m in re.finditer(r"Loop time of ([0-9.eE+-]+) on", log.read_text()))


def read_timing(path: Path) -> dict:
    """part -> largest seconds over the ranks, summed over the fixes of that part."""
    parts: dict = {}
    for line in path.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        _fix, style, most, _mean = line.split()
        parts[PARTS[style]] = parts.get(PARTS[style], 0.0) + float(most)
    return parts


def run_ranks(scene, prep, ranks: int) -> dict:
    with tempfile.TemporaryDirectory(prefix="tbbm-liggghts-probe-") as tmp:
        work = Path(tmp)
        deck = liggghts_engine.export(scene, work, ranks, prepared=prep)[0]
        text = deck.read_text()
        deck.write_text(text.replace("label finish\n", "label finish\nfix_modify lf timing timing.txt\n", 1))
        load0 = os.getloadavg()[0]
        start = time.perf_counter()
        liggghts_engine.run_deck(deck, ranks)
        process = time.perf_counter() - start
        loop = loop_seconds(work / "log.liggghts")
        parts = read_timing(work / "timing.txt")
    steps = prep.steps
    split = {k: v / steps for k, v in parts.items()}
    split["neighbours, communication, output"] = max(0.0, loop - sum(parts.values())) / steps
    return {"ranks": ranks, "steps": steps, "loop_seconds": loop, "seconds_per_step": loop / steps,
            "seconds_per_step_by_part": split, "process_seconds": process, "loadavg_before": load0,
            "loadavg_after": os.getloadavg()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--xi", type=float, default=0.8)
    ap.add_argument("--out", default=str(HERE / "results" / "liggghts_uniaxial_probe.json"))
    a = ap.parse_args(argv)
    ok, why = liggghts_engine.launcher_available()
    if not ok:
        print(f"liggghts probe: {why}", file=sys.stderr)
        return 4
    scene = probe_scene(a.steps, a.xi)
    prep = reference.prepare(scene)
    runs = [run_ranks(scene, prep, r) for r in a.ranks]
    rate = scene_strain_rate(scene)
    steps_to = 0.003 / rate / prep.dt
    rec = {"scene": "case 48, paper size, committed packing (validation/results/packing_paper.csv.gz), truncated "
                    "strengths, xi " + f"{a.xi:g}", "particles": scene.n_particles, "bonds": int(len(prep.bonds.a)),
           "dt": prep.dt, "steps_to_strain_0.003": steps_to, "runs": runs}
    for r in runs:
        r["minutes_to_strain_0.003"] = steps_to * r["seconds_per_step"] / 60.0
    text = json_text(rec, indent=1)
    print(text)
    Path(a.out).write_text(text + "\n")
    return 0


def scene_strain_rate(scene) -> float:
    """The platens' closing rate over the specimen's height (1/s): the sum of their speeds along the axis
    over the gap between them at the start."""
    import numpy as np

    a, b = scene.walls[0], scene.walls[1]
    n = np.asarray(a["normal"], dtype=float)
    gap = float(np.dot(np.asarray(b["point"]) - np.asarray(a["point"]), n))
    closing = float(np.dot(np.asarray(a["velocity"]) - np.asarray(b["velocity"]), n))
    return closing / gap


if __name__ == "__main__":
    sys.exit(main())
