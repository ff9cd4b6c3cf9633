"""`tbbm` command line: run scenes on an engine, run the paper's verification cases.

Exit status (every subcommand):
  0  fine
  1  a verification or a scene's [[expect]] missed its tolerance
  2  bad input: one message naming the option or scene key and its value; nothing written
  3  the run went numerically wrong (what was written before is kept)
  4  engine not available (not built or not installed)
  5  the host program (yade, LIGGGHTS) failed: crashed, exited non-zero or timed out; one
     message names the engine and the log file to read
"""
from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

import tbbm
from tbbm.cli import print_json
from tbbm.hosts import ENGINES, EngineUnavailable, HostFailed, get_engine
from tbbm.harness.output import NumericalError
from tbbm.scene import SceneError, load_scene, scene_format_markdown

#: exit codes, as the module docstring lists them
EXIT_OK, EXIT_MISSED, EXIT_BAD_INPUT, EXIT_NUMERICAL, EXIT_UNAVAILABLE, EXIT_HOST_FAILED = range(6)
EXIT_STATUS = __doc__[__doc__.index("Exit status"):].rstrip()

#: the options `tbbm export` passes on to each engine's export(), by their argparse names
EXPORT_OPTIONS = {"yade": ("threads", "route", "geometry", "save_at", "script"), "liggghts": ("np",)}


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
    if args.json:
        print_json(args, result, indent=1)
    else:
        print(format_summary(result))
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


def _verify_structure(args, engine) -> int:
    """`tbbm verify structure --case C`: one structural case against its closed form (tbbm.cases.structures)."""
    from tbbm.cases import structures

    if args.structure_case is None:
        raise SceneError("--case", None, f"verify structure needs --case, one of {', '.join(structures.CASES)}")
    result = structures.run_case(engine, args.structure_case, alpha=args.alpha, bonds=args.bonds,
                                 slenderness=args.slenderness, k=args.k, segments=args.segments, shape=args.shape,
                                 grains=args.grains)
    if args.json:
        print_json(args, result)
    else:
        print(structures.format_result(result))
    return 0 if result["pass"] else 1


def cmd_verify(args) -> int:
    from tbbm.cases import verify
    engine = get_engine(args.engine)
    if args.np != 1:
        if args.engine != "liggghts" or args.np < 1:
            raise SceneError("--np", args.np, "only the liggghts engine runs on MPI ranks (a whole number >= 1)")
        from tbbm.hosts import liggghts
        engine = liggghts.on_ranks(args.np)
    if args.case == "structure":
        return _verify_structure(args, engine)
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
        print_json(args, results[0] if len(results) == 1 else results)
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
    structure_rows = []
    from tbbm.cases import structures
    for name in args.engines:
        cases = structures.DEMO_CASES.get(name)
        if not cases:
            print(f"tbbm demo: {name} runs no structure yet (docs/structures.md)", file=sys.stderr)
            continue
        try:
            engine = get_engine(name)
        except EngineUnavailable:
            continue
        print(f"tbbm demo: running the structure cases on {name} ...", file=sys.stderr, flush=True)
        for case, params in cases:
            structure_rows.append(structures.run_case(engine, case, **params))
            print(f"  {structures.format_result(structure_rows[-1])}", file=sys.stderr, flush=True)
    ok = True
    print()
    print(verify.table_header())
    for r in rows:
        r["pass"] = _check(r)
        ok &= r["pass"]
        print(verify.table_row(r))
    if structure_rows:
        print()
        print(structures.demo_table_header())
        for r in structure_rows:
            ok &= bool(r["pass"])
            print(structures.demo_table_row(r))
    return 0 if ok else 1


def _export_command(engine: str, script: Path, options: dict) -> str:
    """The command line that runs an exported script or deck."""
    if engine == "yade":
        from tbbm.hosts.yade import WRAPPER
        return f"{WRAPPER} -j{options.get('threads', 1)} {script}"
    from tbbm.hosts.liggghts import LAUNCHER
    return f"cd {script.parent} && mpirun -np {options.get('np', 1)} {LAUNCHER} -in {script.name}"


def cmd_export(args) -> int:
    """Write a scene as a plain script (yade) or deck (liggghts) to run by hand, without running it."""
    wrong = [o for name, opts in EXPORT_OPTIONS.items() if name != args.engine for o in opts
             if getattr(args, o) is not None]
    if wrong:
        flag = "--" + wrong[0].replace("_", "-")
        print(f"tbbm export: error: {flag} {getattr(args, wrong[0])}: not an option of {args.engine} "
              f"(its options: {', '.join('--' + o.replace('_', '-') for o in EXPORT_OPTIONS[args.engine])})",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    engine = get_engine(args.engine)
    scene = load_scene(args.scene)
    from tbbm.reference import engine as reference
    reference.prepare(scene)  # every scene error (SceneError: exit 2) before a file is written
    export = getattr(engine, "export", None)
    if export is None:
        raise EngineUnavailable(f"{args.engine} engine: this build has no scene export "
                                f"({ENGINES[args.engine]}.export missing)")
    options = {o: getattr(args, o) for o in EXPORT_OPTIONS[args.engine] if getattr(args, o) is not None}
    written = [Path(p) for p in export(scene, Path(args.out), **options)]
    print(f"tbbm export: {scene.name} for {args.engine}: wrote {len(written)} file(s) in {args.out}:", file=sys.stderr)
    for path in written:
        print(f"  {path}", file=sys.stderr)
    if written:
        print(f"tbbm export: run it with: {_export_command(args.engine, written[0], options)}", file=sys.stderr)
    return EXIT_OK


def _engine_option(p, default="reference", choices=tuple(ENGINES)):
    p.add_argument("--engine", default=default, choices=list(choices),
                   help="engine: %(choices)s (default: %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    """The `tbbm` parser with every subcommand (tbbm.cli.uniaxial's and tbbm.cli.study's included)."""
    parser = argparse.ArgumentParser(prog="tbbm", description="Timoshenko Beam Bond Model: scenes, engines, checks",
                                     epilog=EXIT_STATUS, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {tbbm.__version__}",
                        help="print the version of tbbm and exit")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a scene file on an engine")
    run.add_argument("scene", help="scene file (TOML, docs/scene-format.md)")
    _engine_option(run)
    run.add_argument("--out", required=True, help="output folder for summary.json and timeseries.csv (required)")
    run.add_argument("--threads", type=int, default=1, help="OpenMP threads of yade (default: %(default)s)")
    run.add_argument("--np", type=int, default=1, help="MPI ranks of liggghts (default: %(default)s)")
    run.set_defaults(func=cmd_run)
    ver = sub.add_parser("verify", help="the paper's verification cases")
    ver.add_argument("case", choices=["beam-static", "beam-vibration", "single-bond", "structure"],
                     help="case: %(choices)s (structure: a member or frame against its closed form, with --case)")
    _engine_option(ver)
    ver.add_argument("--particles", type=int,
                     help="beam-static: particles along the beam, 3, 5, 17, 31 or any odd number (default: all four)")
    ver.add_argument("--load-scale", type=float, default=1.0,
                     help="beam-static: factor on the 100 kN load, dimensionless (default: %(default)s)")
    from tbbm.cases.structures import CASES as STRUCTURE_CASES

    ver.add_argument("--case", dest="structure_case", choices=list(STRUCTURE_CASES),
                     help="structure: the case, of %(choices)s (docs/structures.md)")
    ver.add_argument("--alpha", type=float, help="structure elastica: load parameter P L^2/(E I), dimensionless, in "
                     "[0.5, 20] (default: 2)")
    ver.add_argument("--bonds", type=int, help="structure elastica, roll-up, deep-cantilever, cantilever-vibration: bonds "
                     "along the member (default: 20; deep-cantilever 10)")
    ver.add_argument("--slenderness", type=float, help="structure deep-cantilever, cantilever-vibration, elastica, "
                     "roll-up: L/d, dimensionless (default: 5, 20, 40, 40)")
    ver.add_argument("--k", type=float, help="structure portal: I_b h/(I_c b), dimensionless, in [0.1, 10] (default: 1)")
    ver.add_argument("--segments", type=int, help="structure ring, ring-buckling: bonds round the ring, a multiple "
                     "of 4 (default: 64)")
    ver.add_argument("--grains", type=int, help="structure grains-on-beam: steel balls resting on the beam, in [1, 9] "
                     "(default: 5)")
    ver.add_argument("--shape", help="structure plate: square-ss, circle-clamped or circle-ss (default: square-ss); membrane: circle")
    ver.add_argument("--np", type=int, default=1, help="liggghts: MPI ranks (mpirun -np) (default: %(default)s)")
    ver.add_argument("--json", action="store_true", help="print the result as JSON on stdout (default: text)")
    ver.set_defaults(func=cmd_verify)
    demo = sub.add_parser("demo", help="verification table on the available engines")
    demo.add_argument("--engines", nargs="+", default=list(ENGINES), choices=list(ENGINES),
                      help="engines to run, of %(choices)s; one not built is skipped (default: all)")
    demo.set_defaults(func=cmd_demo)
    ana = sub.add_parser("analyse", help="analyse a run folder of a case's scene (uniaxial: fc', Ec, eps_c, nu_c, plots)")
    ana.add_argument("case", choices=["uniaxial"], help="case: %(choices)s")
    ana.add_argument("out", help="the folder of `tbbm run SCENE --out OUT`")
    ana.add_argument("--target", type=float, help="target fc' [MPa] (default: the number in the scene's name, caseNN)")
    ana.add_argument("--no-plots", action="store_true", help="write no PNG plots (default: write them)")
    ana.add_argument("--json", action="store_true", help="print the analysis as JSON on stdout (default: text)")
    ana.set_defaults(func=cmd_analyse)
    doc = sub.add_parser("scene-doc", help="print the scene key table (docs/scene-format.md)")
    doc.set_defaults(func=lambda a: print(scene_format_markdown()) or 0)
    exp = sub.add_parser("export", help="write a scene as a script (yade) or deck (liggghts) to run by hand",
                         epilog="Bad input (the scene, an option) exits 2 before anything is written.")
    exp.add_argument("engine", choices=list(EXPORT_OPTIONS), help="host to write for: %(choices)s")
    exp.add_argument("scene", help="scene file (TOML, docs/scene-format.md)")
    exp.add_argument("--out", required=True, help="folder for the script or deck and the files it reads (required)")
    exp.add_argument("--threads", type=int, help="yade: OpenMP threads (-j) to run with (default: 1)")
    exp.add_argument("--route", choices=["engine", "law2"],
                     help="yade: bonds in TbbmBondEngine (engine) or one interaction per bond (law2) (default: engine)")
    exp.add_argument("--geometry", choices=["lean", "scgeom"],
                     help="yade: sphere-sphere contact geometry, the plugin's lean one or YADE's ScGeom (default: lean)")
    exp.add_argument("--save-at", dest="save_at", type=int,
                     help="yade: O.save and O.load after this many steps, then go on (default: never)")
    exp.add_argument("--script", help="yade: the script's file name in --out; its data files take its stem "
                     "as prefix (default: run.py)")
    exp.add_argument("--np", type=int, help="liggghts: MPI ranks (mpirun -np) to run with (default: 1)")
    exp.set_defaults(func=cmd_export)
    from tbbm.cli.uniaxial import add_subcommands as add_uniaxial_subcommands

    add_uniaxial_subcommands(sub)  # tbbm uniaxial, tbbm calibrate
    from tbbm.cli.study import add_subcommands as add_study_subcommands

    add_study_subcommands(sub)  # tbbm study accuracy-cost, tbbm study effects-cost
    from tbbm.cli.triaxial import add_subcommands as add_triaxial_subcommands

    add_triaxial_subcommands(sub)  # tbbm triaxial
    return parser


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if getattr(args, "json", False):
            # JSON only on stdout: the JSON goes to the real stdout, every other line to stderr
            args.json_stream = sys.stdout
            with contextlib.redirect_stdout(sys.stderr):
                return args.func(args)
        return args.func(args)
    except SceneError as err:
        print(f"tbbm: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except NumericalError as err:
        print(f"tbbm: stopped: {err}", file=sys.stderr)
        return EXIT_NUMERICAL
    except EngineUnavailable as err:
        print(f"tbbm: {err}", file=sys.stderr)
        return EXIT_UNAVAILABLE
    except HostFailed as err:
        log = f"; read {err.log}" if err.log else ""
        print(f"tbbm: the {err.engine} engine failed: {_one_line(err.message)}{log}", file=sys.stderr)
        return EXIT_HOST_FAILED
    except ValueError as err:
        print(f"tbbm: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
