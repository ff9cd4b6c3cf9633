"""Cost per step of the real compression run (the scene of case 48 on the committed paper-size packing
of Table 4, validation/results/packing_paper.csv.gz, run in YADE by tbbm.hosts.yade) over a few
hundred steps, and the time to strain 0.003 extrapolated.

    .venv/bin/python benchmarks/uniaxial_probe.py [--threads 2] [--xi 0.8] [--steps 500] [--out results/uniaxial_probe.json]

The scene is the one `tbbm uniaxial` writes (tbbm.cases.uniaxial: platens, contacts, collider,
records), cut to --steps steps. The rate is the run's steps over its wall time from the first step
(the summary's wall_seconds: without the set-up), split by part with YADE's engine timing, and the
bond engine's share by its own phases (gather, bonds: the kernel and the broken bonds' contacts, sum).
"""
import argparse
import os
import sys
import tempfile
import time
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import packings  # noqa: E402

from tbbm.harness.output import json_text  # noqa: E402
from tbbm.hosts import yade as yade_engine
from tbbm.cases.uniaxial import uniaxial_scene_text  # noqa: E402
from tbbm.scene import scene_from_dict  # noqa: E402
from tbbm.studies.table4 import PAPER_PACKING  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--xi", type=float, default=0.8)
ap.add_argument("--steps", type=int, default=500)
ap.add_argument("--out", default=str(HERE / "results" / "uniaxial_probe.json"))
a = ap.parse_args()
data = tomllib.loads(uniaxial_scene_text(48, "custom", packing_file=str(PAPER_PACKING), diameter=packings.DIAMETER,
                                         xi=a.xi))
data["simulation"].pop("duration", None)
data["simulation"]["steps"] = a.steps  # the probe's cut: the stop rule never fires this early
scene = scene_from_dict(data, source="uniaxial_probe", name="case48-paper-probe")
with tempfile.TemporaryDirectory(prefix="tbbm-uniaxial-probe-") as tmp:
    t = time.time()
    s = yade_engine.run(scene, out=Path(tmp), threads=a.threads)
    total = time.time() - t
rate = s["steps"] / s["wall_seconds"]
rec = {"threads": a.threads, "xi": a.xi, "steps_measured": s["steps"], "steps_per_s": rate, "dt": s["dt"],
       "particles": s["particles"], "bonds": s["bonds"], "process_seconds": total,
       "setup_seconds": total - s["wall_seconds"], "seconds_per_step_by_part": s["yade_time_split"],
       "bond_engine_seconds_per_step_by_phase": s.get("yade_bond_phases", {}),
       "critical_time_steps": s["critical_time_steps"], "active_effects": s["active_effects"],
       "loadavg": os.getloadavg()}
n = 0.003 / s["dt"]
rec["steps_to_strain_0.003"] = n
rec["minutes_to_strain_0.003"] = n / rate / 60
print(json_text(rec, indent=1))
Path(a.out).write_text(json_text(rec, indent=1) + "\n")
