"""Structures in YADE, what only this host has: the portal frame as a plain YADE script (the committed export,
run by yade). The structure cases, hinges and members' contact materials on YADE and on LIGGGHTS are
test_structures_hosts.py. Skipped when the plugin is not built.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tbbm.hosts import yade as yade_engine

ROOT = Path(__file__).resolve().parents[1]
TBBM = [sys.executable, "-m", "tbbm.cli.main"]
_available, _why = yade_engine.plugin_available()
pytestmark = [pytest.mark.yade,
              pytest.mark.skipif(not _available, reason=_why or "YADE plugin not built (make -C yade_plugin)")]


# --- the exported script and bad input ------------------------------------------------------------------

def test_portal_script_is_the_export_of_its_scene(tmp_path):
    """scripts/yade_portal.py is `tbbm export yade scenes/structures/portal.toml --script yade_portal.py`;
    run by yade it meets the scene's expectations (sway within 0.5 %, half the storey shear per base)."""
    proc = subprocess.run(TBBM + ["export", "yade", "scenes/structures/portal.toml", "--out", str(tmp_path),
                                  "--script", "yade_portal.py"], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    for path in sorted(tmp_path.iterdir()):
        committed = ROOT / "scripts" / path.name
        assert committed.is_file() and committed.read_text() == path.read_text(), \
            f"{committed} is stale: rewrite it with tbbm export"
    text = (ROOT / "scripts" / "yade_portal.py").read_text()
    assert "createBonds(pairs, materials=" in text and "TbbmStructuralLoad(" in text
    run = tmp_path / "run"
    # the copy just shown equal to the committed script: yade's logs go beside it, not into the checkout
    summary = yade_engine.run_script(tmp_path / "yade_portal.py", run, progress_stream=False)
    assert summary["status"] == "static"
    sway = summary["records"]["sway"]["final"]
    assert abs(sway / 5.952380952380953e-07 - 1.0) < 0.005  # portal_sway_ratio(1) H h^3/(E I_c)
    assert (run / "member_forces.csv").is_file()
