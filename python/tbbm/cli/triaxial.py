"""`tbbm triaxial` (wired into tbbm.cli.main by ``add_subcommands``).

    tbbm triaxial --material sand --confining 50e3 100e3 200e3 --size tiny --engine liggghts [--json]
    tbbm triaxial --confining 50e3 100e3 200e3 --size tiny --out OUT --collect [--dest DIR]   (the runs in OUT again)

With --json stdout holds one JSON object (per pressure: confining_pa, isotropic_axial_stress_pa,
isotropic_radial_stress_pa, isotropic_hoop_share_pa, peak_deviator_pa, axial_strain_at_peak, volumetric_strain_at_peak, membrane_share_pa, ...; over all:
friction_angle_deg, cohesion_pa) and nothing else. Exit status as tbbm.cli.main lists it.
"""
from __future__ import annotations

import sys

from tbbm.cli import print_json


def cmd_concrete(args) -> int:
    """--material concrete: the unconfined run, then each pressure; the ratios against Eurocode 2 and Richart."""
    from tbbm.studies import triaxial_concrete as tc

    for key, value in (("--boundary", args.boundary != "membrane"), ("--compare", args.compare), ("--collect", args.collect)):
        if value:
            print(f"tbbm: error: {key} = {getattr(args, key[2:])!r}: not for --material concrete (the membrane series "
                  "only)", file=sys.stderr)
            return 2
    if args.confining is not None and args.confining_ratio is not None:
        print(f"tbbm: error: --confining-ratio = {args.confining_ratio!r}: give --confining or --confining-ratio, "
              "not both", file=sys.stderr)
        return 2
    ratios = args.confining_ratio if args.confining_ratio is not None else (
        None if args.confining is not None else list(tc.CONCRETE_RATIOS))
    settings = {k: getattr(args, k) for k in ("isotropic_time", "strain_rate", "max_strain", "xi") if getattr(args, k)}
    case = 48 if args.case is None else (int(args.case) if args.case == int(args.case) else args.case)
    report = tc.run_concrete(confining=args.confining, ratios=ratios, size=args.size, case=case,
                             engine=args.engine, threads=args.threads, out=args.out, quiet=False, **settings)
    if args.dest:
        from pathlib import Path

        written = tc.write_concrete_results(report, Path(report["out"]), Path(args.dest))
        print(f"tbbm triaxial: written {', '.join(str(w) for w in written)}", file=sys.stderr)
    if args.json:
        print_json(args, report)
    else:
        print(f"fc(0) = {report['fck_pa'] / 1e6:.3f} MPa at platen strain {report['eps_c0']:.5f}")
        for r in report["pressures"]:
            print(f"sigma_2 / fc(0) {r['sigma_2_over_fck']:.3f} ({r['confining_pa'] / 1e6:6.3f} MPa): "
                  f"fc {r['fck_c_pa'] / 1e6:7.3f} MPa, ratio {r['strength_ratio']:.3f} (Eurocode 2 {r['eurocode_ratio']:.3f}, "
                  f"Richart {r['richart_ratio']:.3f}; {100 * r['strength_vs_eurocode']:+.1f} % of Eurocode), "
                  f"strain ratio {r['strain_ratio']:.3f} (Eurocode {r['eurocode_strain_ratio']:.3f})"
                  + ("" if r["meets_goal"] else "  <- outside the goal"))
        print(f"Mohr-Coulomb: phi = {report['friction_angle_deg']:.2f} deg, c = {report['cohesion_pa'] / 1e6:.3f} MPa")
    return 0


def cmd_triaxial(args) -> int:
    from tbbm.studies import triaxial

    if args.material == "concrete":
        return cmd_concrete(args)
    if args.confining is None:
        print("tbbm: error: --confining is required for --material sand", file=sys.stderr)
        return 2
    if args.size == "paper":
        print("tbbm: error: --size = 'paper': the sand sizes are tiny, small, medium", file=sys.stderr)
        return 2
    for key in ("confining_ratio", "case", "xi"):
        if getattr(args, key) is not None:
            print(f"tbbm: error: --{key.replace('_', '-')} = {getattr(args, key)!r}: only for --material concrete",
                  file=sys.stderr)
            return 2
    bad = [p for p in args.confining if not p > 0]
    if bad:
        print(f"tbbm: error: --confining = {bad[0]!r}: a confining pressure must be > 0 Pa", file=sys.stderr)
        return 2
    settings = {k: getattr(args, k) for k in ("isotropic_time", "strain_rate", "max_strain") if getattr(args, k)}
    if args.compare and not (args.boundary == "walls" and args.dest):
        print(f"tbbm: error: --compare = {args.compare!r}: compares the rigid walls with a membrane series "
              "into --dest (give --boundary walls and --dest)", file=sys.stderr)
        return 2
    if args.boundary == "walls":
        from tbbm.studies import triaxial_walls

        report = triaxial_walls.run_walls(args.confining, size=args.size, engine=args.engine, threads=args.threads,
                                          out=args.out, quiet=False, collect=args.collect, **settings)
    elif args.collect:
        report = triaxial.collect_triaxial(args.confining, size=args.size, out=args.out, **settings)
    else:
        report = triaxial.run_triaxial(args.confining, size=args.size, engine=args.engine, threads=args.threads,
                                       out=args.out, quiet=False, **settings)
    if args.dest:
        from pathlib import Path

        written = triaxial.write_results(report, Path(report["out"]), Path(args.dest))
        if args.compare:
            written += triaxial_walls.compare_boundaries(Path(args.compare), report, Path(report["out"]),
                                                         Path(args.dest))
        print(f"tbbm triaxial: written {', '.join(str(w) for w in written)}", file=sys.stderr)
    if args.json:
        print_json(args, report)
    else:
        for r in report["pressures"]:
            radial = r.get("isotropic_radial_stress_pa")
            lateral = r.get("isotropic_lateral_stress_pa")
            boundary = (f"membrane {r['membrane_share_pa']:.0f} Pa (ASTM {r['membrane_share_astm_pa']:.0f} Pa)"
                        if "membrane_share_pa" in r else f"walls at the peak {r['lateral_stress_at_peak_pa'] / 1e3:.2f} kPa")
            print(f"sigma_3 {r['confining_pa'] / 1e3:7.1f} kPa: isotropic platen {r['isotropic_axial_stress_pa'] / 1e3:7.2f} kPa, "
                  + (f"grains on the membrane {radial / 1e3:7.2f} kPa, " if radial is not None else "")
                  + (f"lateral walls {lateral / 1e3:7.2f} kPa, " if lateral is not None else "")
                  + f"q at 1 % {r['deviator_at_1pct_pa'] / 1e3:8.2f} kPa, "
                  f"peak q {r['peak_deviator_pa'] / 1e3:8.2f} kPa at eps_a {r['axial_strain_at_peak']:.4f}, "
                  f"eps_v {r['volumetric_strain_at_peak']:+.4f}, {boundary}")
            if r.get("bulge"):
                print("    membrane bulge " + ", ".join(f"{100 * b['bulge']:.2f} % at eps_a {b['axial_strain']:.3f}"
                                                      for b in r["bulge"]))
        print(f"Mohr-Coulomb: phi = {report['friction_angle_deg']:.2f} deg, c = {report['cohesion_pa'] / 1e3:.2f} kPa")
    return 0


def add_subcommands(subparsers) -> None:
    """Register `triaxial` on an argparse subparsers object."""
    t = subparsers.add_parser("triaxial", help="drained triaxial test of a specimen inside a TBBM membrane")
    t.add_argument("--material", default="sand", choices=["sand", "concrete"],
                   help="the specimen: an unbonded sand packing (tbbm.cases.triaxial.SAND), or the paper's bonded "
                        "concrete cylinder of a uniaxial case (tbbm.cases.triaxial.concrete_triaxial_data) "
                        "(default: %(default)s)")
    t.add_argument("--confining", type=float, nargs="+",
                   help="confining pressures sigma_3 [Pa], one run each (required for sand; concrete: the "
                        "unconfined run is always made first)")
    t.add_argument("--confining-ratio", dest="confining_ratio", type=float, nargs="+",
                   help="concrete: confining pressures as ratios sigma_2 / fc(0) [-] of the unconfined run's "
                        "strength (default, without --confining: 0 0.05 0.1 0.2)")
    t.add_argument("--case", type=float,
                   help="concrete: the uniaxial test's case, a Table 3 target strength [MPa] (default 48)")
    t.add_argument("--xi", type=float, help="concrete: dt = xi x the critical step [-] (default 0.8)")
    t.add_argument("--size", default="tiny", choices=["tiny", "small", "medium", "paper"],
                   help="specimen size: sand tiny, small, medium (tbbm.cases.triaxial.SAND_SIZES: about 2.5k, "
                        "7.5k, 30k grains); concrete the uniaxial test's (tbbm.scene.packing.SPECIMEN_SIZES: "
                        "tiny 300 ... paper 28k particles) (default: %(default)s)")
    t.add_argument("--engine", default="liggghts", choices=["yade", "liggghts", "reference"],
                   help="engine (the reference: small checks only, about 0.1 s per step here) (default: %(default)s)")
    t.add_argument("--threads", type=int, default=1,
                   help="OpenMP threads of yade or MPI ranks of liggghts (default: %(default)s)")
    t.add_argument("--isotropic-time", dest="isotropic_time", type=float,
                   help="duration of the isotropic stage [s] (default 0.03 sand, 0.002 concrete)")
    t.add_argument("--strain-rate", dest="strain_rate", type=float, help="axial strain rate of the shearing [1/s] (default 1.0)")
    t.add_argument("--max-strain", dest="max_strain", type=float, help="axial strain the shearing ends at [-] (default 0.15 sand; concrete: 0.02, or the uniaxial test's peak rules before it)")
    t.add_argument("--out", help="output folder (default out/triaxial-sand-<size>)")
    t.add_argument("--dest", help="also write the results (CSV, curves, plots) here, e.g. validation/triaxial "
                               "(default: not written)")
    t.add_argument("--boundary", default="membrane", choices=["membrane", "walls"],
                   help="the lateral boundary: the TBBM membrane round the cylinder, or rigid frictionless walls "
                        "force-driven by sigma_3 round a square prism of the same area and grains "
                        "(default: %(default)s)")
    t.add_argument("--compare", help="with --boundary walls and --dest: the membrane series' results folder (a "
                                  "--dest of the membrane runs, e.g. validation/triaxial/sand-tiny) to set beside "
                                  "the walls' (default: none)")
    t.add_argument("--collect", action="store_true",
                   help="run nothing: analyse the runs already in OUT/p<kPa>kPa/run again (the same --size and "
                        "stage options as they were run with) and, with --dest, write the results (default: run)")
    t.add_argument("--json", action="store_true",
                   help="print the summary as JSON on stdout, every other line on stderr (default: text)")
    t.set_defaults(func=cmd_triaxial)
