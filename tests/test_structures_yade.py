"""Structures in YADE, what only this host has: the portal frame as a plain YADE script (the committed export,
run by yade), hinges on both of the plugin's routes (TbbmBondEngine.releaseEndMoment and the Law2's). The
structure cases on YADE and on LIGGGHTS are test_structures_hosts.py. Skipped when the plugin is not built.

Tolerance of the cross-engine checks, 1e-9: the same leap-frog, damping, bond law (NumPy against the C++
core) and loads, to the same static stop (ratio 1e-13 for the comparison); round-off apart
(test_structures_hosts.py says more).
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tbbm.hosts import yade as yade_engine
from tbbm.reference import engine as reference
from tbbm.scene import scene_from_dict

ROOT = Path(__file__).resolve().parents[1]
TBBM = [sys.executable, "-m", "tbbm.cli.main"]
CROSS_ENGINE = 1e-9
TIGHT_STATIC = 1e-13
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


@pytest.mark.parametrize("route", ["engine", "law2"])
def test_hinged_cantilevers_agree_across_engines(tmp_path, route):
    """The hinge scene of test_structures (two facing cantilevers joined by a bond whose moment about z is
    released at the pin) on YADE, on either route (TbbmBondEngine.releaseEndMoment or the Law2's), and on
    the reference, both run to an unbalanced ratio of 1e-13: a linear scene, so the final states agree to
    round-off, within CROSS_ENGINE (1e-9) of the size, of the pin's deflection and of the largest bond load
    (the module's tolerance: the same leap-frog, damping and condensed law, NumPy against the core); the
    pin carries no moment on YADE either."""
    from test_structures import _hinged_beam

    data, *_ = _hinged_beam()
    data["simulation"]["static_tolerance"] = TIGHT_STATIC
    scene = scene_from_dict(data, name="hinged")
    y = yade_engine.run(scene, out=tmp_path / "yade", progress=False, route=route)
    r = reference.run(scene, out=tmp_path / "reference", progress=False)
    assert y["status"] == r["status"] == "static"
    py = np.array([p["pos"] for p in y["particles"]])
    pr = np.array([p["pos"] for p in r["particles"]])
    size = float(np.max(np.ptp(pr, axis=0)))
    assert np.max(np.abs(py - pr)) <= CROSS_ENGINE * size, np.max(np.abs(py - pr)) / size
    w_y, w_r = y["records"]["w"]["final"], r["records"]["w"]["final"]
    assert abs(w_y - w_r) <= CROSS_ENGINE * abs(w_r), (w_y, w_r)
    fy = np.array([b["force_local"] for b in y["bonds"]])
    fr = np.array([b["force_local"] for b in r["bonds"]])
    assert np.max(np.abs(fy - fr)) <= CROSS_ENGINE * np.max(np.abs(fr)), np.max(np.abs(fy - fr)) / np.max(np.abs(fr))
    link = y["bonds"][2]
    assert (link["i"], link["j"]) == (2, 3) and link["force_local"][11] == 0.0  # the released moment: never incremented
    assert abs(link["force_local"][5]) > 0.01 * np.max(np.abs(fr))  # the other end carries the link's shear times its length


