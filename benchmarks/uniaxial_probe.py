"""Cost per step of the real compression run (scripts/uniaxial_compression.py, case 48, the paper-size
random packing) measured over a few hundred steps, and the time to strain 0.003 extrapolated.

    .venv/bin/python benchmarks/uniaxial_probe.py [--threads 2] [--xi 0.8] [--steps 500] [--out results/uniaxial_probe.json]

Runs `yade_plugin/tbbm-yade -jN scripts/uniaxial_compression.py params.json` with max_steps (the
script's own setup: platens, seating, bonding, collider, recording) and takes the rate from the
script's PROGRESS lines (steps and wall time), i.e. without the setup.
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
import packings  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("--threads", type=int, default=2)
ap.add_argument("--xi", type=float, default=0.8)
ap.add_argument("--steps", type=int, default=500)
ap.add_argument("--out", default=str(HERE / "results" / "uniaxial_probe.json"))
a = ap.parse_args()
with tempfile.TemporaryDirectory(prefix="tbbm-uniaxial-probe-") as tmp:
    params = {"packing": packings.RANDOM_FILE, "out": str(Path(tmp) / "out"), "case": 48, "E_b": 40e9, "S_T": 105e6,
              "xi": a.xi, "max_steps": a.steps, "progress_every": 2e-5, "vtk_final": False, "vtk_strains": []}
    (Path(tmp) / "params.json").write_text(json.dumps(params))
    t = time.time()
    proc = subprocess.run([str(ROOT / "yade_plugin" / "tbbm-yade"), "-j%d" % a.threads, str(ROOT / "scripts" / "uniaxial_compression.py"),
                           str(Path(tmp) / "params.json")], capture_output=True, text=True, cwd=str(ROOT))
    total = time.time() - t
    prog = [json.loads(l.split(" ", 1)[1]) for l in proc.stdout.splitlines() if l.startswith("PROGRESS ")]
    run = json.loads((Path(tmp) / "out" / "run.json").read_text()) if (Path(tmp) / "out" / "run.json").exists() else {}
if len(prog) < 2:
    print(proc.stdout[-3000:], proc.stderr[-3000:])
    sys.exit("uniaxial probe: fewer than 2 PROGRESS lines")
p0, p1 = prog[0], prog[-1]
rate = (p1["steps"] - p0["steps"]) / (p1["wall"] - p0["wall"])
dt = run.get("dt") or run.get("time_step")
rec = {"threads": a.threads, "xi": a.xi, "steps_measured": p1["steps"] - p0["steps"], "steps_per_s": rate, "dt": dt,
       "particles": run.get("particles"), "bonds": run.get("bonds"), "process_seconds": total,
       "setup_seconds_before_first_progress": p0["wall"] - p0["steps"] / rate,
       "critical": {k: run.get(k) for k in ("dtCrit", "critical_time_steps", "time_steps") if k in run},
       "loadavg": __import__("os").getloadavg()}
if dt:
    n = 0.003 / dt
    rec["steps_to_strain_0.003"] = n
    rec["minutes_to_strain_0.003"] = n / rate / 60
print(json.dumps(rec, indent=1))
Path(a.out).write_text(json.dumps(rec, indent=1) + "\n")
