"""Does the paper's stiffness come from its weakest bonds? Case 48, medium specimen, three readings.

    .venv/bin/python validation/experiments/strength_tail.py [--size medium] [--threads 1]

- clip (ours, docs/bond-algorithm.md section 5): S = clip(S_mean (1 + cov N), 0, 2 S_mean);
  10.6 % of bonds get S = 0 and fail in the bonding step;
- truncate (bond.strength_limit = "truncate", TimoshenkoBondMat.strengthLimit): a truncated
  normal instead (N redrawn from the bond's hash chain): no zero-strength bond;
- strict (results.csv only): clipped, but zero-strength bonds fail only once a stress exceeds 0
  (the paper's word "exceeds"); measured once by a post-bonding hook of the YADE script the
  compression scene replaced. The scene format has no hooks, so the row is kept, not rerun.

Writes results.csv next to this file (fc', Ec(0.4) on the platen gap and on the particle gauge,
eps_c, nu_c, broken bonds in the bonding step).
"""
from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

from tbbm.analysis.uniaxial import load_results
from tbbm.studies import uniaxial as u
HERE = Path(__file__).resolve().parent
VARIANTS = {"clip": {"strength_limit": "clip"}, "truncate": {"strength_limit": "truncate"}}
COLUMNS = ["variant", "size", "fc_mpa", "Ec_gpa", "Ec_gauge_gpa", "eps_c", "nu_c", "nu_c_gauge", "broken_at_start",
           "broken_end", "tensile", "shear", "compressive", "wall_seconds"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="medium")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=str(u.ROOT / "out" / "strength_tail"))
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    a = ap.parse_args(argv)
    rows = []
    for name in a.variants:
        out = Path(a.out) / f"{name}_{a.size}"
        s = u.run_uniaxial(48, a.size, threads=a.threads, out=out, quiet=True, plots=False, xi=0.8, **VARIANTS[name])
        cv = load_results(out)["curves"]
        bm = s["broken_by_mode"]
        rows.append({"variant": name, "size": a.size, "fc_mpa": s["fc_mpa"], "Ec_gpa": s["Ec_gpa"],
                     "Ec_gauge_gpa": s["Ec_gauge_gpa"], "eps_c": s["eps_c"], "nu_c": s["nu_c"],
                     "nu_c_gauge": s["nu_c_gauge"], "broken_at_start": int(cv["broken"][0]),
                     "broken_end": sum(bm.values()), "tensile": bm["tensile"], "shear": bm["shear"],
                     "compressive": bm["compressive"], "wall_seconds": s["wall_seconds"]})
        print(json.dumps(rows[-1], default=float), flush=True)
    path = HERE / "results.csv"
    kept = []  # rows of variants not rerun now stay
    if path.is_file():
        with open(path) as f:
            kept = [r for r in csv.DictReader(f) if r["variant"] not in a.variants or r["size"] != a.size]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in kept:
            w.writerow(r)
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
