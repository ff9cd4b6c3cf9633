"""Scene files and the `tbbm run` command: validation before anything runs, files after."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from tbbm.cli.main import main
from tbbm.scene import SceneError, load_scene, scene_format_markdown
from tbbm.harness.output import read_summary

ROOT = Path(__file__).resolve().parents[1]
BEAM = (ROOT / "scenes" / "beam-3.toml").read_text()


def write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def run_cli(tmp_path, text, capsys):
    out = tmp_path / "out"
    code = main(["run", str(write(tmp_path, text)), "--engine", "reference", "--out", str(out)])
    return code, out, capsys.readouterr().err


def test_beam_scene_runs_and_writes_summary_and_timeseries(tmp_path, capsys):
    code, out, err = run_cli(tmp_path, BEAM, capsys)
    assert code == 0
    summary = read_summary(out / "summary.json")
    assert summary["engine"] == "reference" and summary["status"] == "static"
    assert summary["active_effects"] == {"bonds": True, "breakage": False, "contacts": False,
                                         "rolling_friction": False, "damping": True, "gravity": False,
                                         "external_loads": True, "walls": False}
    assert "active effects: bonds, damping, external_loads" in err
    # deflection of the paper's Table 1 (3 particles), 1e-4 mm
    assert -summary["particles"][1]["pos"][1] * 1e3 == pytest.approx(28.7151, abs=1e-4)
    assert [b["intact"] for b in summary["bonds"]] == [True, True]
    for p in summary["particles"]:
        assert set(p) >= {"pos", "rotation", "velocity", "angular_velocity"}
    # rotation vectors: the supports turn by the beam's end slope, about -z and +z
    assert summary["particles"][0]["rotation"][2] < -0.01 < 0.01 < summary["particles"][2]["rotation"][2]
    assert set(summary["energy"]) >= {"kinetic", "bond", "dissipated"}
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[:9] == ["step", "time", "kinetic_energy", "bond_energy", "contact_energy", "dissipated_energy",
                          "external_work", "broken_bonds", "unbalanced_force"]
    # the load's work = bond energy + dissipated + kinetic; powers are taken with the mid-step
    # velocity of leap-frog, an O(dt^2) approximation: measured 1e-6 relative, tested at 1e-5
    e = summary["energy"]
    assert e["external_work"] == pytest.approx(e["bond"] + e["dissipated"] + e["kinetic"], rel=1e-5)


@pytest.mark.parametrize("change, key", [
    (("young = 200e9", "yung = 200e9"), "bond.yung"),
    (("young = 200e9", "young = -1.0"), "bond.young"),
    (("young = 200e9", 'young = "stiff"'), "bond.young"),
    (("poisson = 0.3", "poisson = 0.5"), "bond.poisson"),
    (("pairs = [[0, 1], [1, 2]]", "pairs = [[0, 1], [1, 3]]"), "bond.pairs[1]"),
    (("pairs = [[0, 1], [1, 2]]", "pairs = [[0, 1], [1, 1]]"), "bond.pairs[1]"),
    (('dt = "auto"', "dt = 1.0"), "simulation.dt"),
    (("radius = 1.5\nfixed = \"zXY\"", "radius = 0.0\nfixed = \"zXY\""), "particles[1].radius"),
    (('fixed = "zXY"', 'fixed = "zXYQ"'), "particles[1].fixed"),
    (("every = 100", "every = 0"), "output.every"),
    (("[output]", "[outptu]"), "outptu"),
    (("pos = [6.0, 0.0, 0.0]", "pos = [3.0, 0.0, 0.0]"), "particles[2].pos"),
    (("young = 200e9", 'young = 200e9\ntensile_strength = 1e9\nstrength_cov = [0.0, 0.6, 0.0]\n'
      'strength_cov_meaning = "realised"'), "bond.strength_cov"),  # above the truncated draw's 1/sqrt(3)
    (("young = 200e9", 'young = 200e9\nstrength_cov_meaning = "drawn"'), "bond.strength_cov_meaning"),
])
def test_bad_input_gets_one_error_naming_the_key_and_nothing_is_written(tmp_path, capsys, change, key):
    text = BEAM.replace(*change, 1)
    assert text != BEAM
    code, out, err = run_cli(tmp_path, text, capsys)
    assert code == 2
    assert f"error: {key} = " in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_realised_strength_cov_reaches_the_engines_as_its_nominal_cov(tmp_path):
    # the scene reader converts once; the engines (and sections that inherit [bond]) see the nominal cov
    text = BEAM.replace("young = 200e9", 'young = 200e9\ntensile_strength = 1e9\nstrength_cov = [0.0, 0.5, 0.0]\n'
                        'strength_cov_meaning = "realised"', 1)
    scene = load_scene(write(tmp_path, text))
    nominal = scene.bond["strength_cov"]
    assert scene.bond["strength_cov_realised"] == [0.0, 0.5, 0.0] and scene.sections[0]["strength_cov"] == nominal
    assert nominal[1] == pytest.approx(0.68895, abs=1e-5)  # realised_cov's inverse at 0.5 (bond-algorithm.md section 5)


def test_mass_zero_is_refused(tmp_path):
    with pytest.raises(SceneError, match=r"particles\[0\].mass = 0.0: must be > 0"):
        load_scene(write(tmp_path, BEAM.replace('radius = 1.5\nfixed = "xyzXY"', 'radius = 1.5\nmass = 0.0\nfixed = "xyzXY"')))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_a_run_that_goes_non_finite_stops_with_a_message_and_keeps_its_rows(tmp_path, capsys):
    # dt at 1.0 of the critical step with the damping factor removed: unstable by construction;
    # explicit dt is refused above critical, so force instability with a huge load instead
    text = BEAM.replace("force = [0.0, -1e5, 0.0]", "force = [0.0, -1e300, 0.0]").replace(
        "static_tolerance = 1e-8", "static_tolerance = 0.0").replace("duration = 20.0", "steps = 3000")
    code, out, err = run_cli(tmp_path, text, capsys)
    assert code == 3
    assert "non-finite value at step" in err
    rows = (out / "timeseries.csv").read_text().splitlines()
    assert len(rows) >= 2  # header and the row at step 0 survive
    assert read_summary(out / "summary.json")["status"] == "diverged"


def test_scene_format_doc_lists_every_key():
    doc = (ROOT / "docs" / "scene-format.md").read_text()
    assert scene_format_markdown() in doc, "docs/scene-format.md is stale: regenerate with `tbbm scene-doc`"


def test_scene_file_shipped_with_the_project_loads():
    scene = load_scene(ROOT / "scenes" / "beam-3.toml")
    assert scene.n_particles == 3 and scene.bond["radius"] == 0.1
    assert math.isinf(scene.bond["tensile_strength"])
