"""Each case's scene, run on every built engine, against stored expected values.

The stored values (tests/expected/) are the NumPy reference engine's own records of the scene
(regenerate with ``TBBM_REGEN_EXPECTED=1 pytest tests/test_cases.py -k reference``); every other
engine is held to them, so cross-engine agreement is this one file. An engine that is not built
is skipped with the reason.
"""
from __future__ import annotations

import csv
import os
import tomllib
from pathlib import Path

import numpy as np
import pytest

from tbbm.hosts import EngineUnavailable, get_engine
from tbbm.scene import scene_from_dict

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = ROOT / "tests" / "expected"
ENGINES = ("reference", "yade", "liggghts")
#: The compression test cut at 26,000 steps, past 0.4 fc' (step 24,497 on the reference), so that
#: the check covers the elastic start and the first failures (step 655) at about a minute.
UNIAXIAL_STEPS = 26000


def scene_cut(path: Path, steps: int):
    data = tomllib.loads(path.read_text())
    data["simulation"].pop("duration", None)
    data["simulation"]["steps"] = steps
    return scene_from_dict(data, source=str(path), name=path.stem)


def run_engine(name: str, scene, out: Path) -> dict:
    try:
        engine = get_engine(name)
        prepared = engine.prepare(scene)
    except EngineUnavailable as err:
        pytest.skip(str(err))
    return engine.run(scene, out=out, prepared=prepared)


def scenes_with_expectations() -> list:
    """Scenes with [[expect]]; one whose text says `# slow:` (its run time) is marked slow."""
    paths = sorted(p for p in (ROOT / "scenes").rglob("*.toml") if "[[expect]]" in p.read_text())
    return [pytest.param(p, marks=pytest.mark.slow) if "# slow:" in p.read_text() else p for p in paths]


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("path", scenes_with_expectations(), ids=lambda p: getattr(p, "stem", p))
def test_scene_expectations_hold_on_every_engine(path, engine, tmp_path):
    # each [[expect]] entry states its value, tolerance and source in the scene file itself
    from tbbm.scene import load_scene

    scene = load_scene(path)
    summary = run_engine(engine, scene, tmp_path)
    assert summary["expect"] and all(e["ok"] for e in summary["expect"]), summary["expect"]


def read_records(path: Path) -> tuple[list, np.ndarray]:
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.parametrize("engine", ENGINES)
def test_uniaxial_case48_tiny_matches_the_stored_reference(engine, tmp_path):
    scene = scene_cut(ROOT / "scenes" / "uniaxial" / "case48-tiny.toml", UNIAXIAL_STEPS)
    expected_path = EXPECTED / "uniaxial-case48-tiny.records.csv"
    summary = run_engine(engine, scene, tmp_path)
    if engine == "reference" and os.environ.get("TBBM_REGEN_EXPECTED"):
        expected_path.write_text((tmp_path / "records.csv").read_text())
    columns, expected = read_records(expected_path)
    got_columns, got = read_records(tmp_path / "records.csv")
    assert got_columns == columns
    assert summary["active_effects"]["walls"] and summary["active_effects"]["contacts"]
    assert got[:, 0].tolist() == expected[:, 0].tolist()  # the same row steps
    k = columns.index("stress")
    broken = expected[:, columns.index("broken")]
    first = int(np.argmax(broken > 0))  # the row of the first failure of a bond of non-zero strength
    fc_low = 0.4 * 32.87e6  # 0.4 fc' of the full reference curve (fc' 32.87 MPa, tbbm analyse uniaxial)
    upto = int(np.argmax(expected[:, k] > fc_low))
    assert upto > 0, "the stored rows end before 0.4 fc': cut the scene later (UNIAXIAL_STEPS)"
    rel = np.abs(got[:, k] - expected[:, k]) / np.maximum(np.abs(expected[:, k]), 1e-300)
    if engine == "reference":
        # The same code, but NumPy picks its vector kernels by processor at run time (AVX2 or AVX-512):
        # the last bits may differ. Up to the first failure that is all (1e-12 of each column's scale;
        # measured 3e-19 between an AVX2 and an AVX-512 machine); after it, which bond fails next can
        # flip, and the curves drift apart as between the hosts (measured 2.9e-4 in stress up to
        # 0.4 fc', the 1 % bound below).
        scale = np.maximum(np.abs(expected).max(axis=0), 1e-300)
        assert np.all(np.abs(got[:first] - expected[:first]) <= 1e-12 * scale)
        assert rel[1:upto + 1].max() <= 0.01, f"reference: {rel[1:upto + 1].max():.3g} up to 0.4 fc'"
        return
    # Before any failure the run is elastic and damped: differences stay at the round-off of
    # summation order (YADE: 5e-16 measured in stress, 7e-13 in the lateral strains); 1e-9 leaves
    # room for another host's operation order, and a wrong law or wall motion misses it by far.
    print(f"MEASURED {engine}: platen stress vs reference {rel[1:first].max():.3g} before the first failure, "
          f"{rel[1:upto + 1].max():.3g} up to 0.4 fc'")
    assert rel[1:first].max() <= 1e-9, f"{engine}: {rel[1:first].max():.3g} before the first failure"
    # After failures the chaotic part starts: which bond fails first can flip at round-off. Up to
    # 0.4 fc' (Ec's point) the curves must stay within 1 % (YADE: 4.3e-4 measured).
    assert rel[1:upto + 1].max() <= 0.01, f"{engine}: {rel[1:upto + 1].max():.3g} up to 0.4 fc'"
