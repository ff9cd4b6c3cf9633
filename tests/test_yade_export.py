"""The YADE host as a YADE user meets it: `tbbm export yade` writes a plain script (run.py) that
`yade_plugin/tbbm-yade run.py` runs; `tbbm run --engine yade` is that export plus that run.

The stored files under tests/expected/yade/ are an earlier run of the same scenes (beam-3, the tiny
case-48 cylinder; 1 and 2 threads give the same bits): first those of the JSON-driven scene runner
this script replaced, rewritten only when the core's rounding or a column's definition changed
(CHANGELOG.md). The exported
script must write them again bit for bit, since it builds the same bodies, engines and bonds in the
same order and records at the same steps. A value edited in the script
must change the run (the script is the run, not a view of it). Skipped when the plugin is not built.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tbbm.hosts import yade as yade_engine
from tbbm.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = ROOT / "tests" / "expected" / "yade"
EXAMPLE = ROOT / "scripts"
_available, _why = yade_engine.plugin_available()
pytestmark = [pytest.mark.yade,
              pytest.mark.skipif(not _available, reason=_why or "YADE plugin not built (make -C yade_plugin)")]


PERIOD = 1.0  # s between progress lines in the pipe test


def _files(stem: str) -> dict[str, Path]:
    return {name: EXPECTED / f"{stem}.{name}" for name in ("timeseries.csv", "records.csv")
            if (EXPECTED / f"{stem}.{name}").exists()}


@pytest.mark.parametrize("threads", [1, 2])
def test_exported_beam_reproduces_the_stored_run(tmp_path, threads):
    """beam-3 (3 particles, damping, static stop): timeseries.csv bit for bit."""
    scene = load_scene(ROOT / "scenes" / "beam-3.toml")
    summary = yade_engine.run(scene, out=tmp_path, threads=threads, progress=False)
    assert summary["status"] == "static" and summary["yade_threads"] == threads
    assert (tmp_path / "yade" / "run.py").exists()
    for name, path in _files("beam-3").items():
        assert (tmp_path / name).read_bytes() == path.read_bytes(), name


@pytest.mark.parametrize("threads", [1, 2])
def test_exported_cylinder_reproduces_the_stored_run_with_progress_on_a_pipe(tmp_path, threads):
    """The tiny case-48 cylinder through the command line, output piped as in a log or CI (5 s to a
    minute, by machine and load): records.csv and timeseries.csv bit for bit; at least 3 progress
    lines reach the pipe while yade runs (a line every second here, TBBM_PROGRESS_PERIOD, so that a
    quiet machine's 5 s run gives several), spread over at least two periods (lines held back to
    the end would arrive together), and the same lines are in OUT/progress.log."""
    out = tmp_path / "c48"
    cmd = [sys.executable, "-m", "tbbm.cli.main", "run", str(ROOT / "scenes" / "uniaxial" / "case48-tiny.toml"),
           "--engine", "yade", "--threads", str(threads), "--out", str(out)]
    start = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=str(ROOT),
                            env=dict(os.environ, PYTHONPATH=str(ROOT / "python"), TBBM_PROGRESS_PERIOD=str(PERIOD)))
    arrivals = []
    for line in proc.stdout:
        if line.startswith("tbbm progress"):
            arrivals.append((time.monotonic() - start, line.strip()))
    assert proc.wait() == 0
    total = time.monotonic() - start
    print(f"MEASURED progress lines at {[round(t, 1) for t, _ in arrivals]} s of {total:.1f} s")
    assert len(arrivals) >= 3, arrivals
    assert arrivals[-1][0] - arrivals[0][0] >= 2 * PERIOD
    logged = (out / "progress.log").read_text().splitlines()
    assert [line for _, line in arrivals] == logged
    for name, path in _files("case48-tiny").items():
        assert (out / name).read_bytes() == path.read_bytes(), name


def _edit(script: Path, old: str, new: str) -> None:
    text = script.read_text()
    assert text.count(old) == 1, old
    script.write_text(text.replace(old, new))


def test_a_value_edited_in_the_script_changes_the_run(tmp_path):
    """The exported beam with NewtonIntegrator's damping edited from 0.8 to 0.5: the run follows
    the script (the rows change, the static stop moves), where the unedited export gives the stored rows."""
    scene = load_scene(ROOT / "scenes" / "beam-3.toml")
    script = yade_engine.export(scene, tmp_path / "script")[0]
    _edit(script, "NewtonIntegrator(damping=0.8,", "NewtonIntegrator(damping=0.5,")
    summary = yade_engine.run_script(script, tmp_path / "edited", progress_stream=False)
    stored = (EXPECTED / "beam-3.timeseries.csv").read_text().splitlines()
    edited = (tmp_path / "edited" / "timeseries.csv").read_text().splitlines()
    assert edited[0] == stored[0] and edited[1] == stored[1]  # header and row 0: the same start
    assert edited != stored and summary["steps"] != int(stored[-1].split(",")[0])
    # still the same beam: static at the paper's deflection (Table 1, 3 particles) to 1e-7 m
    assert summary["particles"][1]["pos"][1] == pytest.approx(-0.0287151, abs=1e-7)


def test_committed_example_is_the_export_of_its_scene(tmp_path):
    """scripts/yade_uniaxial.py and its data files are the export of scenes/uniaxial/case48-tiny.toml
    (regenerate: tbbm export yade scenes/uniaxial/case48-tiny.toml --out scripts --script yade_uniaxial.py)."""
    scene = load_scene(ROOT / "scenes" / "uniaxial" / "case48-tiny.toml")
    written = yade_engine.export(scene, tmp_path, script="yade_uniaxial.py")
    assert written[0].name == "yade_uniaxial.py" and len(written) == 4
    for path in written:
        committed = EXAMPLE / path.name
        assert committed.exists(), f"{committed.relative_to(ROOT)} missing: regenerate it (see this test's docstring)"
        assert committed.read_text() == path.read_text(), f"{committed.relative_to(ROOT)} differs from the export"
    text = written[0].read_text()
    assert str(ROOT) not in text and "/root" not in text and "/home" not in text  # no machine's folders


def test_export_writes_nothing_for_a_bad_scene(tmp_path):
    """Bad input is refused by the harness's checks before a file is written (SceneError, exit 2)."""
    from tbbm.scene import SceneError, scene_from_dict

    data = {"simulation": {"steps": 10, "dt": 1.0}, "bond": {"radius": 0.1, "pairs": [[0, 1]]},
            "particles": [{"pos": [0, 0, 0], "radius": 0.5}, {"pos": [1, 0, 0], "radius": 0.5}]}
    with pytest.raises(SceneError, match=r"simulation\.dt"):
        yade_engine.export(scene_from_dict(data), tmp_path / "bad")
    assert not (tmp_path / "bad").exists()


def test_a_failing_yade_gives_exit_5_and_one_line(tmp_path):
    """yade made to fail (the wrapper pointed at a plugin prefix that does not exist): `tbbm run`
    exits 5 with one message naming the engine and the log to read, no traceback."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python"), TBBM_YADE_PREFIX=str(tmp_path / "no-such-prefix"))
    proc = subprocess.run([sys.executable, "-m", "tbbm.cli.main", "run", str(ROOT / "scenes" / "beam-3.toml"),
                           "--engine", "yade", "--out", str(tmp_path / "out")], capture_output=True, text=True, env=env)
    assert proc.returncode == 5, proc.stderr
    failed = [line for line in proc.stderr.splitlines() if "failed" in line]
    assert len(failed) == 1 and "YADE" in failed[0] and "yade_stderr.txt" in failed[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert "plugin not installed" in (tmp_path / "out" / "yade" / "yade_stderr.txt").read_text()
