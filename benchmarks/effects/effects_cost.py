"""Effects benchmark: the beam with contacts off / on on each engine -> results.csv, results.md here.

    .venv/bin/python benchmarks/effects/effects_cost.py [--engines reference yade] [--particles 31]

Same as `tbbm study effects-cost` (tbbm.studies.study.effects_cost; see docs/accuracy-cost.md).
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python"))

from tbbm.cli import study as study_cli
if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(prog="effects_cost")
    study_cli.add_subcommands(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["study", "effects-cost", *sys.argv[1:]])
    sys.exit(args.func(args))
