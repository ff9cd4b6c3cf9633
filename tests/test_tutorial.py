"""docs/tutorial.md's YADE script runs as the tutorial says and writes what it promises: the bonds
as a CSV from engine.arrays(), the force-elongation curve and plot, VTK of bonds and spheres, a
saved state. About 15 s. Skipped when the plugin is not built."""
from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import pytest

from tbbm.hosts import yade as yade_engine

ROOT = Path(__file__).resolve().parents[1]
_available, _why = yade_engine.plugin_available()
pytestmark = [pytest.mark.yade, pytest.mark.skipif(not _available, reason=_why or "YADE plugin not built")]


@pytest.mark.two_cores
def test_tutorial_script_runs_and_writes_its_files(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([str(yade_engine.WRAPPER), "-j2", str(ROOT / "scripts" / "yade_tutorial.py"), str(out)],
                          capture_output=True, text=True, cwd=str(tmp_path), timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ("bonds.csv", "bonds.vtk", "force_elongation.csv", "force_elongation.png", "half.yade.gz"):
        assert (out / name).stat().st_size > 0, name
    assert list(out.glob("spheres-spheres-*.vtk"))
    with open(out / "bonds.csv") as f:
        rows = list(csv.DictReader(f))
    broken = sum(r["intact"] == "False" for r in rows)
    last = [line for line in proc.stdout.splitlines() if line.startswith("peak force")][-1]
    # the printed count (engine.nBroken) is the table's, and the pull broke bonds past the peak
    assert f"{broken} of {len(rows)} bonds broken" in last and broken > 0
    assert all(r["mode"] != "none" for r in rows if r["intact"] == "False")
