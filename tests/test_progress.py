"""Progress of a run (tbbm.harness.progress): the formatter on its own, then the command line with its
output piped, as `make demo` runs it: progress lines must arrive while the engine runs, on stderr
(stdout is for --json), and the same lines must be in OUT/progress.log.

The piped runs use TBBM_PROGRESS_PERIOD=1 (a line every second instead of every 10 s) on a run of about
8 s, so they are cheap: the compression test scenes/uniaxial/case48-tiny.toml cut short (the
reference: 3000 steps; LIGGGHTS on 2 ranks: to strain 0.0015, about 20,000 steps).
"""
from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from tbbm.harness import progress as pg
from tbbm.hosts import liggghts as liggghts_engine

ROOT = Path(__file__).resolve().parents[1]
TBBM = ROOT / ".venv" / "bin" / "tbbm"
SCENE = ROOT / "scenes" / "uniaxial" / "case48-tiny.toml"
PERIOD = 1.0


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_line_per_period_on_the_stream_and_in_the_log(tmp_path):
    clock, stream = Clock(), io.StringIO()
    p = pg.Progress("reference", 1000, out=tmp_path, period=10.0, stream=stream, clock=clock)
    emitted = []
    for step in range(1, 1001):
        clock.now = step * 0.1  # 100 s in all: a line at 10, 20, ... 100 s
        emitted.append(p.update(step, step * 1e-3, broken=3, watched={"strain": 1e-3, "stress": 2.5e7}))
    p.finish(1000, 1.0, broken=3, watched={"strain": 1e-3, "stress": 2.5e7})
    lines = stream.getvalue().splitlines()
    assert sum(emitted) == 10 and len(lines) == 11
    assert lines == (tmp_path / pg.PROGRESS_FILE).read_text().splitlines()
    assert lines[0] == ("tbbm progress [reference]: step 100/1000 (10.0 %), t = 0.1 s, strain = 0.001, "
                        "stress = 2.5e+07, broken bonds 3, wall 10 s, left <= 90 s")
    assert lines[-1].endswith("wall 100 s, done")


def test_a_short_run_stays_silent_but_logs_its_last_line(tmp_path):
    clock, stream = Clock(), io.StringIO()
    p = pg.Progress("liggghts", 50, out=tmp_path, period=10.0, stream=stream, clock=clock)
    clock.now = 3.0
    assert not p.update(50, 0.5)
    p.finish(50, 0.5)
    assert stream.getvalue() == ""
    assert (tmp_path / pg.PROGRESS_FILE).read_text().count("\n") == 1


def test_a_terminal_gets_one_line_rewritten_in_place(tmp_path):
    clock, term = Clock(), Terminal()
    p = pg.Progress("reference", 100, out=tmp_path, period=1.0, stream=term, clock=clock)
    for step in (10, 20):
        clock.now += 1.0
        p.update(step, 0.0)
    p.finish(100, 0.0)
    text = term.getvalue()
    assert text.count("\r") == 3 and text.endswith("\n") and text.count("\n") == 1
    assert len((tmp_path / pg.PROGRESS_FILE).read_text().splitlines()) == 3  # the log: full lines


def test_the_strided_check_reads_the_clock_a_few_times_a_second():
    reads = []

    def clock():
        reads.append(1)
        return len(reads) * 1e-4  # each read 0.1 ms later: 10,000 steps a second if read every step

    p = pg.Progress("reference", 10**6, period=10.0, clock=clock)
    for step in range(1, 200_001):
        p.due(step)
    assert len(reads) < 2000  # read every step this would be 200,000


def test_period_from_the_environment(monkeypatch):
    monkeypatch.setenv(pg.PERIOD_ENV, "2.5")
    assert pg.Progress("reference", 1).period == 2.5
    assert pg.Progress("reference", 1, period=7).period == 7.0  # a given period wins
    monkeypatch.setenv(pg.PERIOD_ENV, "soon")
    with pytest.raises(ValueError, match="TBBM_PROGRESS_PERIOD"):
        pg.default_period()
    monkeypatch.delenv(pg.PERIOD_ENV)
    assert pg.default_period() == 10.0


def test_what_an_engine_progress_argument_means(tmp_path, capsys):
    assert pg.engine_progress(False, "reference", 10, tmp_path) is None
    assert pg.engine_progress(None, "reference", 10, tmp_path) is None
    on = pg.engine_progress(True, "reference", 10, tmp_path)
    on.update(1, 0.0, force=True)
    assert "tbbm progress [reference]" in capsys.readouterr().err
    stream = io.StringIO()
    pg.engine_progress(stream, "reference", 10, None).update(1, 0.0, force=True)
    assert stream.getvalue().startswith("tbbm progress")
    with pytest.raises(TypeError):
        pg.engine_progress("yes", "reference", 10, None)


def _short_scene(tmp_path: Path, replace: dict) -> Path:
    text = SCENE.read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    shutil.copy(SCENE.parent / "packing-tiny.csv", tmp_path / "packing-tiny.csv")
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def _run_piped(scene: Path, out: Path, *args) -> tuple[list[tuple[float, str]], float, str, int]:
    """`tbbm run` with stdout and stderr piped: each stderr line with the second it arrived, the run's
    duration, stdout and the exit status."""
    env = dict(os.environ, TBBM_PROGRESS_PERIOD=str(PERIOD))
    start = time.monotonic()
    proc = subprocess.Popen([str(TBBM), "run", str(scene), "--out", str(out), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, cwd=str(ROOT))
    arrived = [(time.monotonic() - start, line.rstrip("\n")) for line in proc.stderr]
    stdout = proc.stdout.read()
    code = proc.wait(timeout=120)
    return arrived, time.monotonic() - start, stdout, code


def _check_streamed(arrived, duration, stdout, code, out: Path, engine: str):
    assert code == 0, "\n".join(line for _, line in arrived)
    lines = [(t, line) for t, line in arrived if line.startswith(f"tbbm progress [{engine}]")]
    assert len(lines) >= 3, f"{len(lines)} progress lines in a {duration:.1f} s run: {arrived}"
    # streamed, not replayed at the end: the first arrives a period or more before the run ends, and they spread
    assert lines[0][0] < duration - PERIOD, (duration, lines)
    assert lines[-2][0] - lines[0][0] >= PERIOD, lines
    assert re.search(r"step \d+/\d+ .*t = \S+ s, strain = \S+, stress = \S+, broken bonds \d+, wall", lines[0][1])
    assert lines[-1][1].endswith("done")
    assert "tbbm progress" not in stdout  # stdout stays for --json
    assert (out / "progress.log").read_text().splitlines() == [line for _, line in lines]


@pytest.mark.slow
def test_reference_progress_streams_through_a_pipe(tmp_path):
    """About 8 s on a quiet 2-core machine (3000 steps of the 280-particle compression test)."""
    scene = _short_scene(tmp_path, {"duration = 0.02": "steps = 3000"})
    out = tmp_path / "out"
    arrived, duration, stdout, code = _run_piped(scene, out, "--engine", "reference")
    _check_streamed(arrived, duration, stdout, code, out, "reference")


@pytest.mark.slow
@pytest.mark.liggghts
@pytest.mark.skipif(not liggghts_engine.launcher_available()[0], reason=liggghts_engine.launcher_available()[1]
                    or "LIGGGHTS launcher not built (make -C liggghts_style)")
@pytest.mark.two_cores
def test_liggghts_progress_streams_through_a_pipe_on_two_ranks(tmp_path):
    """LIGGGHTS under mpirun on 2 ranks, the compression test stopped at strain 0.004: 5-6 s on a quiet
    2-core machine (at 0.0015 it took 2.1 s there, two progress lines: too short to show the stream);
    the steps come from its thermo lines, strain and stress from the file its [stop] rule writes."""
    scene = _short_scene(tmp_path, {"max_strain = 0.02": "max_strain = 0.004"})
    out = tmp_path / "out"
    arrived, duration, stdout, code = _run_piped(scene, out, "--engine", "liggghts", "--np", "2")
    _check_streamed(arrived, duration, stdout, code, out, "liggghts")
    work = out / "liggghts"
    assert "Step" in (work / "liggghts_stdout.txt").read_text()  # LIGGGHTS's own output, kept whole
    assert (work / "liggghts_stderr.txt").exists()
