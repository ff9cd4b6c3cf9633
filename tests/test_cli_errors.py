"""The `tbbm` command's failures: a host program that fails is one line and exit 5 (no traceback),
an unknown --engine is bad input (2), every option says what it is and its default, --version, the
exit codes in --help, and `tbbm export`'s checks."""
from __future__ import annotations

import argparse
import re
import shutil
import sys
import tomllib
import types
from pathlib import Path

import pytest

import tbbm
from tbbm.cli import main as cli
from tbbm.hosts import HostFailed
from tbbm.hosts import liggghts as liggghts_engine
from tbbm.reference import engine as reference

ROOT = Path(__file__).resolve().parents[1]
BEAM = ROOT / "scenes" / "beam-3.toml"


def _failing_engine(log):
    """An engine module whose host program always fails."""
    def run(scene, out=None, prepared=None, **kwargs):
        raise HostFailed("YADE", "Segmentation fault (core dumped)\nsecond line of the host's text", log)
    return types.SimpleNamespace(prepare=reference.prepare, run=run)


def _assert_host_message(err: str, engine: str, log: Path):
    assert "Traceback" not in err
    failed = [line for line in err.splitlines() if "failed" in line]
    assert len(failed) == 1, err
    assert err.strip().splitlines()[-1] == failed[0]  # the last word is the failure
    assert failed[0].startswith(f"tbbm: the {engine} engine failed: ")
    assert str(log) in failed[0]


# ------------------------------------------------------------------------------------ exit 5

@pytest.mark.skipif(shutil.which("mpirun") is None, reason="mpirun not installed")
def test_liggghts_that_exits_non_zero_gives_exit_5_and_one_line_naming_its_log(tmp_path, monkeypatch, capsys):
    # `false` as the launcher: LIGGGHTS "runs" and exits with status 1 without a word
    monkeypatch.setattr(liggghts_engine, "LAUNCHER", Path(shutil.which("false")))
    monkeypatch.setattr(liggghts_engine, "_mpirun", lambda np_: [])
    out = tmp_path / "out"
    code = cli.main(["run", str(BEAM), "--engine", "liggghts", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 5
    log = out / "liggghts" / "liggghts_stdout.txt"
    assert log.is_file() and (out / "liggghts" / "liggghts_stderr.txt").is_file()
    _assert_host_message(err, "LIGGGHTS", log)
    assert "exited with status 1" in err


def _fake_launcher_deck(tmp_path, monkeypatch, script: str):
    """A one-line deck in tmp_path and, in place of LIGGGHTS (without mpirun), a shell script with this body."""
    launcher = tmp_path / "fake-liggghts"
    launcher.write_text("#!/bin/sh\n" + script)
    launcher.chmod(0o755)
    monkeypatch.setattr(liggghts_engine, "LAUNCHER", launcher)
    monkeypatch.setattr(liggghts_engine, "_mpirun", lambda np_: [])
    deck = tmp_path / "in.tbbm"
    deck.write_text("run 1\n")
    return deck


def test_liggghts_error_line_becomes_the_message(tmp_path, monkeypatch):
    deck = _fake_launcher_deck(tmp_path, monkeypatch, "echo 'LIGGGHTS (Version 3.8)'\n"
                               "echo 'ERROR: Illegal fix bond/timoshenko command: young -1'\nexit 1\n")
    with pytest.raises(HostFailed) as err:
        liggghts_engine.run_deck(deck)
    assert err.value.engine == "LIGGGHTS"
    assert err.value.message == "ERROR: Illegal fix bond/timoshenko command: young -1"
    assert err.value.log == tmp_path / "liggghts_stdout.txt"
    assert "young -1" in err.value.log.read_text()


def test_liggghts_time_out_is_a_host_failure_with_its_output_kept(tmp_path, monkeypatch):
    deck = _fake_launcher_deck(tmp_path, monkeypatch, "echo started\nexec sleep 30\n")
    with pytest.raises(HostFailed) as err:
        liggghts_engine.run_deck(deck, timeout=1.0)
    assert "timed out after 1 s" in err.value.message
    assert err.value.log == tmp_path / "liggghts_stdout.txt" and err.value.log.is_file()


def _fake_calibrate(*args, **kwargs):
    raise HostFailed("YADE", "killed by signal 9", Path("/nonexistent/yade_stderr.txt"))


@pytest.mark.parametrize("argv", [
    ["run", str(BEAM), "--engine", "reference", "--out", "{tmp}/out"],
    ["verify", "beam-static", "--particles", "3", "--engine", "reference"],
    ["verify", "single-bond", "--engine", "reference", "--json"],
    ["demo", "--engines", "reference"],
    ["uniaxial", "--engine", "reference", "--size", "tiny", "--out", "{tmp}/u", "--json"],
    ["calibrate", "--target-fc", "48"],
    ["table4", "--run", "--runs", "{tmp}/runs", "--dest", "{tmp}/dest"],
    ["study", "third-parameter", "--size", "tiny"],
])
def test_every_subcommand_maps_a_host_failure_to_exit_5(tmp_path, monkeypatch, capsys, argv):
    from tbbm.studies import study, table4
    from tbbm.studies import uniaxial as u

    log = tmp_path / "yade_stderr.txt"
    fake = _failing_engine(log)
    monkeypatch.setattr(cli, "get_engine", lambda name: fake)
    monkeypatch.setattr(u, "get_engine", lambda name: fake)
    monkeypatch.setattr(u, "plugin_built", lambda: True)
    monkeypatch.setattr(u, "calibrate", _fake_calibrate)
    monkeypatch.setattr(table4, "run_missing", _fake_calibrate)
    monkeypatch.setattr(study, "third_parameter", _fake_calibrate)
    if argv[0] == "uniaxial":  # a packing of its own: the test does not generate the cached one
        packing = ROOT / "scenes" / "uniaxial" / "packing-tiny.csv"
        argv = argv + ["--packing", str(packing)]
    code = cli.main([a.format(tmp=tmp_path) for a in argv])
    captured = capsys.readouterr()
    assert code == 5
    through_engine = argv[0] in ("run", "verify", "demo", "uniaxial")
    _assert_host_message(captured.err, "YADE", log if through_engine else Path("/nonexistent/yade_stderr.txt"))
    if through_engine:  # the host's two lines of text joined into the one message
        assert "core dumped) second line of the host's text; read" in captured.err
    assert captured.out == ""


# ------------------------------------------------------------------------------------ exit 2

@pytest.mark.parametrize("argv", [
    ["run", str(BEAM), "--engine", "lammps", "--out", "x"],
    ["verify", "single-bond", "--engine", "lammps"],
    ["uniaxial", "--engine", "lammps"],
    ["calibrate", "--target-fc", "48", "--engine", "lammps"],
    ["demo", "--engines", "reference", "lammps"],
    ["study", "effects-cost", "--engines", "lammps"],
    ["study", "accuracy-cost", "--engines", "lammps"],
    ["export", "lammps", str(BEAM), "--out", "x"],
])
def test_unknown_engine_is_bad_input(argv, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(argv)
    err = capsys.readouterr().err
    assert stop.value.code == 2
    assert "'lammps'" in err and ("--engine" in err or "engine" in err.splitlines()[-1])


def test_a_known_engine_not_built_stays_exit_4(monkeypatch, capsys):
    from tbbm.hosts import EngineUnavailable

    def unavailable(name):
        raise EngineUnavailable(f"--engine {name}: not available in this build (yade missing)")
    monkeypatch.setattr(cli, "get_engine", unavailable)
    assert cli.main(["verify", "single-bond", "--engine", "yade"]) == 4
    assert "not available" in capsys.readouterr().err


# ------------------------------------------------------------------------------------ help, version

def test_version_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"tbbm {tbbm.__version__}"
    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"] == tbbm.__version__


def _parsers(parser, name="tbbm"):
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _parsers(sub, f"{name} {sub_name}")


def test_every_option_has_a_help_text_with_its_default():
    parsers = list(_parsers(cli.build_parser()))
    names = {n for n, _ in parsers}
    assert {"tbbm run", "tbbm export", "tbbm uniaxial", "tbbm study accuracy-cost"} <= names
    missing = []
    for name, parser in parsers:
        parser.format_help()  # every %(default)s and %(choices)s expands
        for action in parser._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            label = f"{name} {'/'.join(action.option_strings) or action.dest}"
            if not (action.help or "").strip():
                missing.append(f"{label}: no help")
                continue
            default = action.default
            if default in (None, False, argparse.SUPPRESS) or action.required:
                continue
            if isinstance(default, list):
                if "default" not in action.help:
                    missing.append(f"{label}: default {default} not named")
            elif "%(default)s" not in action.help:
                missing.append(f"{label}: default {default!r} not in its help")
    assert not missing, "\n".join(missing)


def test_help_lists_the_exit_codes(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    for code, words in [(0, "fine"), (1, "missed"), (2, "bad input"), (3, "numerically wrong"),
                        (4, "engine not available"), (5, "host program")]:
        assert re.search(rf"^\s+{code}\s+.*{words}", out, re.M), (code, out)
    readme = (ROOT / "README.md").read_text()
    paragraph = readme[readme.index("Exit status"):].split("\n\n")[0]
    assert "5 the host program" in " ".join(paragraph.split())


# ------------------------------------------------------------------------------------ tbbm export

def test_export_without_an_export_function_is_exit_4_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(cli, "get_engine", lambda name: types.SimpleNamespace(prepare=reference.prepare))
    out = tmp_path / "exported"
    assert cli.main(["export", "yade", str(BEAM), "--out", str(out)]) == 4
    err = capsys.readouterr().err
    assert "yade engine" in err and "export" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_export_passes_each_engines_options_and_names_what_it_wrote(tmp_path, monkeypatch, capsys):
    calls = []

    def export(scene, out, **options):
        calls.append((scene.name, out, options))
        out.mkdir(parents=True)
        (out / "run.py").write_text("")
        return [out / "run.py", out / "bonds.txt"]
    monkeypatch.setattr(cli, "get_engine", lambda name: types.SimpleNamespace(prepare=reference.prepare, export=export))
    out = tmp_path / "exported"
    argv = ["export", "yade", str(BEAM), "--out", str(out), "--threads", "2", "--route", "law2", "--geometry", "scgeom",
            "--save-at", "100"]
    assert cli.main(argv) == 0
    assert calls[-1][1:] == (out, {"threads": 2, "route": "law2", "geometry": "scgeom", "save_at": 100})
    err = capsys.readouterr().err
    assert str(out / "run.py") in err and str(out / "bonds.txt") in err and "-j2" in err
    assert cli.main(["export", "liggghts", str(BEAM), "--out", str(tmp_path / "deck"), "--np", "3"]) == 0
    assert calls[-1][2] == {"np": 3}
    assert cli.main(["export", "yade", str(BEAM), "--out", str(tmp_path / "plain")]) == 0
    assert calls[-1][2] == {}  # the export function's own defaults


@pytest.mark.parametrize("extra, scene_change", [
    (["--np", "2"], None),                      # a liggghts option for yade
    ([], ("young = 200e9", "young = -1.0")),    # a scene error
    ([], ("young = 200e9", "yung = 200e9")),
])
def test_export_bad_input_is_exit_2_before_anything_is_written(tmp_path, monkeypatch, capsys, extra, scene_change):
    def export(scene, out, **options):
        raise AssertionError("export called on bad input")
    monkeypatch.setattr(cli, "get_engine", lambda name: types.SimpleNamespace(prepare=reference.prepare, export=export))
    scene = BEAM
    if scene_change:
        scene = tmp_path / "scene.toml"
        scene.write_text(BEAM.read_text().replace(*scene_change, 1))
    out = tmp_path / "exported"
    assert cli.main(["export", "yade", str(scene), "--out", str(out)] + extra) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "error" in err
    assert not out.exists()


def test_export_route_choice_is_checked_by_the_parser(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["export", "yade", str(BEAM), "--out", "x", "--route", "fast"])
    assert stop.value.code == 2 and "--route" in capsys.readouterr().err


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))


def test_verify_np_is_for_liggghts_only(capsys):
    """`tbbm verify ... --np N`: MPI ranks exist on the liggghts engine only; elsewhere bad input (exit 2),
    one line naming the option, before anything runs."""
    code = cli.main(["verify", "structure", "--case", "portal", "--engine", "reference", "--np", "2"])
    err = capsys.readouterr().err
    assert code == 2
    assert "--np" in err and "liggghts" in err and "Traceback" not in err


@pytest.mark.parametrize("argv, key", [
    (["table4", "--seeds", "0", "--size", "tiny"], "--seeds = 0"),
    (["table4", "--seeds", "2", "--packing-seeds", "-1"], "--packing-seeds = -1"),
    (["table4", "--seeds", "2", "--cases", "50"], "--cases 50"),
])
def test_table4_seeds_bad_input_names_the_option(argv, key, capsys, tmp_path):
    # refused before any run: exit 2, one line naming the option, nothing written
    assert cli.main(argv + ["--runs", str(tmp_path / "runs"), "--dest", str(tmp_path / "dest")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0]
    assert not (tmp_path / "runs").exists() and not (tmp_path / "dest").exists()
