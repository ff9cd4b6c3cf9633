"""`tbbm uniaxial` and `tbbm calibrate` subcommands (wired into tbbm.cli.main by ``add_subcommands``).

    tbbm uniaxial --case 48 --size small --engine yade --threads 2 [--out DIR] [--xi 0.3] [--json]
    tbbm calibrate --target-fc 48 [--target-eps-c 0.00232] [--size tiny] [--threads 2]

With --json stdout holds one JSON object and nothing else (fc_mpa, Ec_gpa, eps_c, nu_c, particles,
bonds, porosity, broken_by_mode, wall_seconds, ...); every other line goes to stderr. Exit status as
tbbm.cli.main lists it: 0 done, 2 bad input, 3 the run failed (no usable curve), 4 the engine is not
built, 5 the host program failed.
"""
from __future__ import annotations

import sys

from tbbm.analysis.uniaxial import UniaxialError, format_summary
from tbbm.cli import print_json

SIZES = ("tiny", "small", "medium", "paper")


def _overrides(args) -> dict:
    o = {}
    for k in ("xi", "strain_rate", "stop_drop", "stop_strain_factor", "max_strain", "E_b", "S_T", "damping",
              "strength_limit"):
        v = getattr(args, k, None)
        if v is not None:
            o[k] = v
    return o


def _common(p):
    p.add_argument("--size", default="tiny", choices=SIZES,
                   help="specimen size, of %(choices)s (tbbm.scene.packing.SPECIMEN_SIZES) (default: %(default)s)")
    p.add_argument("--engine", default="yade", choices=["yade", "liggghts", "reference"],
                   help="yade (--threads = OpenMP threads), liggghts (--threads = MPI ranks) or the NumPy reference "
                        "(tiny and small sizes: ~2 ms per step on 300 particles) (default: %(default)s)")
    p.add_argument("--threads", type=int, default=1,
                   help="OpenMP threads of yade (-j) or MPI ranks of liggghts (default: %(default)s)")
    p.add_argument("--packing", help="packing CSV instead of the cached packing of --size (default: the cached one)")
    p.add_argument("--xi", type=float, help="dt = xi x critical step, dimensionless (default 0.05, the paper's)")
    p.add_argument("--strain-rate", dest="strain_rate", type=float, help="total strain rate [1/s] (default 1)")
    p.add_argument("--stop-drop", dest="stop_drop", type=float,
                   help="stop when stress < this x peak, dimensionless (default 0.7)")
    p.add_argument("--stop-strain-factor", dest="stop_strain_factor", type=float,
                   help="stop when strain > this x strain at peak, dimensionless (default 1.5)")
    p.add_argument("--max-strain", dest="max_strain", type=float,
                   help="stop at this axial strain, dimensionless (default 0.02)")
    p.add_argument("--damping", type=float, help="non-viscous damping, dimensionless (default 0.5)")
    p.add_argument("--strength-limit", dest="strength_limit", choices=["clip", "truncate"],
                   help="eq 34's [0, 2 S_mean]: truncate the normal or clip the strengths (default: truncate)")


def cmd_uniaxial(args) -> int:
    from tbbm.studies import uniaxial
    if args.engine == "liggghts":
        from tbbm.hosts.liggghts import launcher_available

        ok, why = launcher_available()
        if not ok:
            print(f"tbbm uniaxial: {why}", file=sys.stderr)
            return 4
    elif args.engine == "yade" and not uniaxial.plugin_built():
        print(f"tbbm uniaxial: the YADE plugin is not built; run: make -C {uniaxial.ROOT / 'yade_plugin'}", file=sys.stderr)
        return 4
    try:
        s = uniaxial.run_uniaxial(args.case, size=args.size, engine=args.engine, threads=args.threads, out=args.out,
                                  packing=args.packing, quiet=False, **_overrides(args))
    except UniaxialError as err:
        print(f"tbbm uniaxial: {err}", file=sys.stderr)
        return 3
    if args.json:  # the summary once: as JSON, or as text
        print_json(args, s)
    else:
        print(format_summary(s))
    print(f"tbbm uniaxial: results, plots and VTK in {s['out']}", file=sys.stderr)
    return 0


def cmd_calibrate(args) -> int:
    from tbbm.studies import uniaxial
    if not uniaxial.plugin_built():
        print(f"tbbm calibrate: the YADE plugin is not built; run: make -C {uniaxial.ROOT / 'yade_plugin'}", file=sys.stderr)
        return 4
    import time
    from pathlib import Path

    several = len(args.target_fc) > 1
    if several and args.target_eps_c is not None:
        print("tbbm calibrate: --target-eps-c goes with one --target-fc (several targets use Eurocode's eps_c1)",
              file=sys.stderr)
        return 2
    results, t0 = [], time.perf_counter()
    for fc in args.target_fc:
        out = (Path(args.out) / f"calibrate_{fc:g}") if (args.out and several) else args.out
        try:
            r = uniaxial.calibrate(fc, args.target_eps_c, size=args.size, threads=args.threads, out=out,
                                   max_iter=args.max_iter, packing=args.packing, tol_fc=args.tol, tol_eps=args.tol,
                                   **_overrides(args))
        except UniaxialError as err:
            print(f"tbbm calibrate: {err}", file=sys.stderr)
            return 3
        print(f"target {fc:g} MPa: {'converged' if r['converged'] else 'NOT converged'} after {len(r['history'])} run(s); "
              f"paste into a scene ({r['out']}/calibration.toml):")
        print(r["toml"])
        results.append(r)
    wall = time.perf_counter() - t0
    print(f"calibration wall time: {wall / 60:.1f} min for {sum(len(r['history']) for r in results)} run(s)")
    if args.dest:
        from tbbm.studies import table4
        table4.collect_calibrated(results, Path(args.dest), wall_seconds=wall)
        print(f"written: {Path(args.dest)}/table4.csv, table4.md, calibration.csv, calibration.md and the case plots")
    if args.json:
        slim = [{k: v for k, v in r.items() if k != "toml"} for r in results]
        print_json(args, slim[0] if not several else {"calibrations": slim, "wall_seconds": wall})
    return 0


def cmd_table4(args) -> int:
    from pathlib import Path

    from tbbm.studies import table4

    from tbbm.studies import uniaxial
    if args.seeds is not None or args.packing_seeds is not None:
        return _table4_seeds(args)
    if args.run:
        if not uniaxial.plugin_built():
            print(f"tbbm table4: the YADE plugin is not built; run: make -C {uniaxial.ROOT / 'yade_plugin'}", file=sys.stderr)
            return 4
        packing = Path(args.packing) if args.packing else table4.default_packing(args.size)
        if packing is not None and not packing.is_file():
            print(f"tbbm table4: --packing {args.packing}: file not found", file=sys.stderr)
            return 2
        print(f"tbbm table4: running the missing cases at size {args.size} with {table4.RUN_SETTINGS}, "
              f"{args.threads} thread(s), packing {packing or 'generated (cached)'}, into {args.runs}",
              file=sys.stderr, flush=True)
        try:
            table4.run_missing(Path(args.runs), size=args.size, threads=args.threads, packing=packing,
                               **({"strength_limit": args.strength_limit} if args.strength_limit else {}))
        except UniaxialError as err:
            print(f"tbbm table4: {err}", file=sys.stderr)
            return 3
    rows = table4.collect(Path(args.runs), Path(args.dest))
    if not rows:
        print(f"tbbm table4: no finished case in {args.runs} (case28/, case48/, case68/ with summary.json); "
              "use --run to run them", file=sys.stderr)
        return 3
    print(table4.markdown(rows))
    print(f"written: {Path(args.dest) / 'table4.csv'}, table4.md, stress_strain_cases.png, broken_bonds_cases.png")
    return 0


def _table4_seeds(args) -> int:
    """tbbm table4 --seeds N [--packing-seeds M]: the cases over strength seeds 1..N (and packings 1..M)."""
    import time
    from pathlib import Path

    from tbbm.studies import seeds, uniaxial

    n_s = 1 if args.seeds is None else args.seeds
    n_p = 1 if args.packing_seeds is None else args.packing_seeds
    for key, v in (("--seeds", n_s), ("--packing-seeds", n_p)):
        if v < 1:
            print(f"tbbm table4: {key} = {v}: must be >= 1", file=sys.stderr)
            return 2
    cases = [int(c) for c in args.cases]
    bad = [c for c in cases if c not in (28, 48, 68)]
    if bad:
        print(f"tbbm table4: --cases {bad[0]}: must be 28, 48 or 68 (Table 3)", file=sys.stderr)
        return 2
    if args.engine == "yade" and not uniaxial.plugin_built():
        print(f"tbbm table4: the YADE plugin is not built; run: make -C {uniaxial.ROOT / 'yade_plugin'}", file=sys.stderr)
        return 4
    runs, dest = Path(args.runs) / "seeds", Path(args.dest) / "seeds"
    print(f"tbbm table4: cases {cases} at size {args.size}, strength seeds 1-{n_s}, packing seeds 1-{n_p}, "
          f"{args.engine} with {args.threads} thread(s), settings {seeds.SEED_RUN_SETTINGS}; runs in {runs}",
          file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    try:
        rows = seeds.run_seeds(runs, cases, range(1, n_s + 1), range(1, n_p + 1), size=args.size, engine=args.engine,
                               threads=args.threads, quiet=True)
    except UniaxialError as err:
        print(f"tbbm table4: {err}", file=sys.stderr)
        return 3
    seeds.write(rows, dest)
    print(seeds.markdown(seeds.spread(seeds.read_rows(dest / "seeds.csv"))))
    print(f"written: {dest}/seeds.csv, spread.csv, seeds.md and seeds-<size>.png ({time.perf_counter() - t0:.0f} s)")
    return 0


def add_subcommands(subparsers) -> None:
    """Register `uniaxial` and `calibrate` on an argparse subparsers object."""
    u = subparsers.add_parser("uniaxial", help="uniaxial compression of the concrete cylinder (paper section 4)")
    u.add_argument("--case", default="48",
                   help="target strength [MPa]: 28, 48, 68 (Table 3) or another value (interpolated) (default: %(default)s)")
    _common(u)
    u.add_argument("--E-b", dest="E_b", type=float, help="bond Young's modulus [Pa] (default: Table 3's for --case)")
    u.add_argument("--S-T", dest="S_T", type=float,
                   help="mean bond tensile strength [Pa] (default: Table 3's for --case)")
    u.add_argument("--out", help="output folder (default out/uniaxial_<case>_<size>)")
    u.add_argument("--json", action="store_true",
                   help="print the summary as JSON on stdout, every other line on stderr (default: text)")
    u.set_defaults(func=cmd_uniaxial)
    c = subparsers.add_parser("calibrate", help="find E_b and S_T for a target strength (and strain at peak)")
    c.add_argument("--target-fc", dest="target_fc", type=float, nargs="+", required=True,
                   help="target fc' [MPa]; several (e.g. 28 48 68) run one after the other (required)")
    c.add_argument("--target-eps-c", dest="target_eps_c", type=float,
                   help="target strain at peak (default: Eurocode eps_c1 of the target; 0: strength only)")
    _common(c)
    c.add_argument("--E-b", dest="E_b", type=float, help="starting E_b [Pa] (default: Table 3, interpolated)")
    c.add_argument("--S-T", dest="S_T", type=float, help="starting S_T [Pa] (default: Table 3, interpolated)")
    c.add_argument("--max-iter", dest="max_iter", type=int, default=4,
                   help="most runs per target (default: %(default)s)")
    c.add_argument("--tol", type=float, default=0.02,
                   help="stop when fc' and eps_c are both within this relative distance of the targets "
                        "(default: %(default)s)")
    c.add_argument("--out", help="output folder (default out/calibrate_<fc>_<size>; several targets: <out>/calibrate_<fc>)")
    c.add_argument("--dest", help="also write Table 4 of the calibrated runs here, e.g. validation/results/calibrated "
                                  "(default: not written)")
    c.add_argument("--json", action="store_true",
                   help="print the result as JSON on stdout, every other line on stderr (default: text)")
    c.set_defaults(func=cmd_calibrate)
    t = subparsers.add_parser("table4", help="Table 4 of our own: collect (and --run) the three cases, compare, plot")
    t.add_argument("--runs", default="out/full",
                   help="folder of the run folders case28/ case48/ case68/ (default: %(default)s)")
    t.add_argument("--dest", default="validation/results",
                   help="where table4.csv/.md, plots and light files go (default: %(default)s)")
    t.add_argument("--run", action="store_true", help="run the cases that have no summary.json first (default: collect only)")
    t.add_argument("--size", default="paper", choices=SIZES, help="specimen size for --run, of %(choices)s (default: %(default)s)")
    t.add_argument("--threads", type=int, default=2, help="OpenMP threads of yade for --run (default: %(default)s)")
    t.add_argument("--packing", help="for --run: packing file (CSV or .csv.gz); default at size paper: "
                   "the committed validation/results/packing_paper.csv.gz, else the generated one")
    t.add_argument("--strength-limit", dest="strength_limit", choices=["clip", "truncate"],
                   help="for --run: eq 34 read as truncate or clip (default: truncate)")
    t.add_argument("--seeds", type=int, help="run and collect strength seeds 1..N of each case into <dest>/seeds/ "
                   "(runs in <runs>/seeds/<size>/; default: no seeds, Table 4 itself)")
    t.add_argument("--packing-seeds", dest="packing_seeds", type=int,
                   help="with --seeds: packing generator seeds 1..M at strength seed 1 (default: 1, the committed packing)")
    t.add_argument("--cases", nargs="+", default=["28", "48", "68"], help="with --seeds: the cases (default: %(default)s)")
    t.add_argument("--engine", default="yade", choices=["reference", "yade", "liggghts"],
                   help="with --seeds: the engine (default: %(default)s)")
    t.set_defaults(func=cmd_table4)
