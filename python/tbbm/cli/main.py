"""`tbbm` command line: run scenes on an engine, run the paper's verification cases.

Exit status: 0 success, 1 a verification (or a scene's [[expect]]) missed its tolerance, 2 bad input (nothing written),
3 the run went numerically wrong (what was written before is kept), 4 engine unavailable.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tbbm.hosts import EngineUnavailable, get_engine
from tbbm.harness.output import NumericalError, json_text
from tbbm.scene import SceneError, load_scene, scene_format_markdown


def _active_list(effects: dict) -> str:
    on = [k for k, v in effects.items() if v]
    return ", ".join(on) if on else "none"


def cmd_run(args) -> int:
    engine = get_engine(args.engine)
    scene = load_scene(args.scene)
    prepared = engine.prepare(scene)  # all validation happens here, before anything is written
    print(f"tbbm: {scene.name} on {args.engine}: {scene.n_particles} particles, {len(prepared.bonds.a)} bonds, "
          f"dt = {prepared.dt:.6g} s, {prepared.steps} steps", file=sys.stderr)
    print(f"tbbm: active effects: {_active_list(prepared.effects)}", file=sys.stderr)
    kwargs = {"yade": {"threads": args.threads}, "liggghts": {"np": args.np}}.get(args.engine, {})
    summary = engine.run(scene, out=Path(args.out), prepared=prepared, **kwargs)
    stopped = f" ({summary['stop_reason']})" if summary.get("stop_reason") else ""
    files = "summary.json, timeseries.csv" + (", records.csv" if "records" in summary else "")
    print(f"tbbm: {summary['status']}{stopped} after {summary['steps']} steps ({summary['wall_seconds']:.2f} s); "
          f"results in {args.out}: {files}", file=sys.stderr)
    failed = 0
    for e in summary.get("expect", []):
        got = "missing" if e["got"] is None else f"{e['got']:.10g}"
        verdict = "ok" if e["ok"] else "FAILED"
        failed += not e["ok"]
        print(f"tbbm: expect {e['quantity']} = {e['value']:.10g} +- {e.get('tolerance', 0):.3g}: got {got} {verdict}"
              + (f" ({e['error']})" if e.get("error") else ""), file=sys.stderr)
    return 1 if failed else 0


def cmd_analyse(args) -> int:
    from tbbm.analysis.uniaxial_run import ANALYSIS_FILE, analyse_run
    from tbbm.analysis.uniaxial import format_summary

    result = analyse_run(args.out, target=args.target, plots=not args.no_plots)
    print(json_text(result, indent=1) if args.json else format_summary(result))
    print(f"tbbm: analysis in {args.out}/{ANALYSIS_FILE}", file=sys.stderr)
    return 0


def _check(result: dict) -> bool:
    """Whether a verification result meets its stated tolerance."""
    case = result["case"]
    if case == "beam-static":
        target = result["paper_mm"] if result["paper_mm"] is not None else result["theory_mm"]
        return abs(result["deflection_mm"] - target) <= 1e-4
    if case == "beam-vibration":
        return abs(result["frequency_hz"] / result["theory_hz"] - 1.0) <= 2e-3
    if case == "single-bond":
        tol = result["tolerance"]
        return (result["max_rel_error_closed_form"] <= tol and result["max_rel_net_force"] <= tol
                and result["max_rel_net_moment"] <= tol and result["K_asymmetry"] <= tol
                and result["K_zero_eigenvalues"] == 6)
    raise AssertionError(case)


def cmd_verify(args) -> int:
    from tbbm.cases import verify
    engine = get_engine(args.engine)
    if args.case == "beam-static":
        sizes = [args.particles] if args.particles else [3, 5, 17, 31]
        results = [verify.verify_beam_static(engine, n, load_scale=args.load_scale) for n in sizes]
    elif args.case == "beam-vibration":
        results = [verify.verify_beam_vibration(engine)]
    else:
        results = [verify.verify_single_bond(engine)]
    ok = True
    for r in results:
        r["pass"] = _check(r)
        ok &= r["pass"]
        if not args.json:
            print(verify.format_result(r))
    if args.json:
        print(json_text(results[0] if len(results) == 1 else results))
    return 0 if ok else 1


def cmd_demo(args) -> int:
    """The verification suite on every available engine, as one table of result, theory and paper."""
    from tbbm.cases import verify
    rows = []
    for name in args.engines:
        try:
            engine = get_engine(name)
        except EngineUnavailable as err:
            print(f"tbbm demo: skipping {name}: {err}", file=sys.stderr)
            continue
        print(f"tbbm demo: running the verification cases on {name} ...", file=sys.stderr, flush=True)
        rows.append(verify.verify_single_bond(engine))
        for n in (3, 5, 17, 31):
            rows.append(verify.verify_beam_static(engine, n))
            print(f"  beam-static {n} particles: {rows[-1]['deflection_mm']:.5f} mm", file=sys.stderr, flush=True)
        rows.append(verify.verify_beam_static(engine, 3, load_scale=1e-3))
        rows.append(verify.verify_beam_vibration(engine))
    ok = True
    print()
    print(verify.table_header())
    for r in rows:
        r["pass"] = _check(r)
        ok &= r["pass"]
        print(verify.table_row(r))
    return 0 if ok else 1


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="tbbm", description="Timoshenko Beam Bond Model: scenes, engines, checks")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scene file on an engine")
    run.add_argument("scene")
    run.add_argument("--engine", default="reference")
    run.add_argument("--out", required=True, help="output folder for summary.json and timeseries.csv")
    run.add_argument("--threads", type=int, default=1, help="OpenMP threads (yade)")
    run.add_argument("--np", type=int, default=1, help="MPI ranks (liggghts)")
    run.set_defaults(func=cmd_run)
    ver = sub.add_parser("verify", help="the paper's verification cases")
    ver.add_argument("case", choices=["beam-static", "beam-vibration", "single-bond"])
    ver.add_argument("--engine", default="reference")
    ver.add_argument("--particles", type=int, help="beam-static: 3, 5, 17, 31 or any odd number (default: all four)")
    ver.add_argument("--load-scale", type=float, default=1.0, help="beam-static: scale the 100 kN load")
    ver.add_argument("--json", action="store_true")
    ver.set_defaults(func=cmd_verify)
    demo = sub.add_parser("demo", help="verification table on the available engines")
    demo.add_argument("--engines", nargs="+", default=["reference", "yade", "liggghts"])
    demo.set_defaults(func=cmd_demo)
    ana = sub.add_parser("analyse", help="analyse a run folder of a case's scene (uniaxial: fc', Ec, eps_c, nu_c, plots)")
    ana.add_argument("case", choices=["uniaxial"])
    ana.add_argument("out", help="the folder of `tbbm run SCENE --out OUT`")
    ana.add_argument("--target", type=float, help="target fc' in MPa (default: the number in the scene's name, caseNN)")
    ana.add_argument("--no-plots", action="store_true")
    ana.add_argument("--json", action="store_true", help="print the analysis as JSON")
    ana.set_defaults(func=cmd_analyse)
    doc = sub.add_parser("scene-doc", help="print the scene key table (docs/scene-format.md)")
    doc.set_defaults(func=lambda a: print(scene_format_markdown()) or 0)
    from tbbm.cli.uniaxial import add_subcommands as add_uniaxial_subcommands

    add_uniaxial_subcommands(sub)  # tbbm uniaxial, tbbm calibrate
    from tbbm.cli.study import add_subcommands as add_study_subcommands

    add_study_subcommands(sub)  # tbbm study accuracy-cost, tbbm study effects-cost
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SceneError as err:
        print(f"tbbm: error: {err}", file=sys.stderr)
        return 2
    except NumericalError as err:
        print(f"tbbm: stopped: {err}", file=sys.stderr)
        return 3
    except EngineUnavailable as err:
        print(f"tbbm: {err}", file=sys.stderr)
        return 4
    except ValueError as err:
        print(f"tbbm: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
