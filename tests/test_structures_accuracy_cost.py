"""The structures' accuracy-cost study (validation/structures/accuracy_cost.py): one cheap convergence
check on YADE, that the pinched ring converges as O(1/N^2) in its segments. Skipped when the plugin is
not built.

Bounds: a polygon of N straight bonds for the ring's circle errs by c/N^2 + O(1/N^4), so from N = 16 to
32 the error falls by 4 (1 + O(1/N^2)): 3.87 measured (validation/structures/accuracy_cost.csv). The
ratio must lie in [3, 5]: a first-order error would give 2 and a fourth-order one 16, so either
falls outside; [3, 5] leaves room for the 1/N^4 term at N = 16 (which moves it below 4) and no more.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from tbbm.hosts import yade as yade_engine

ROOT = Path(__file__).resolve().parents[1]
_available, _why = yade_engine.plugin_available()
pytestmark = [pytest.mark.yade,
              pytest.mark.skipif(not _available, reason=_why or "YADE plugin not built (make -C yade_plugin)")]


def _study():
    spec = importlib.util.spec_from_file_location("accuracy_cost", ROOT / "validation" / "structures" / "accuracy_cost.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ring_error_falls_as_one_over_n_squared():
    """Ring at N = 16 and 32 on YADE (about 6 s with the start-ups): error ratio in [3, 5] (local order
    1.58 to 2.32), the finer error far above what the static stop leaves, so the ratio measures the
    discretisation."""
    study = _study()
    probe = study.Probe(yade_engine)
    coarse, fine = (study.run_point(probe, "ring", n) for n in (16, 32))
    assert coarse["status"] == fine["status"] == "static"
    ratio = coarse["rel_error"] / fine["rel_error"]
    assert 3.0 <= ratio <= 5.0, (coarse["rel_error"], fine["rel_error"], ratio)
    # the static stop (unbalanced ratio 1e-10) leaves errors of ~1e-9: far below these
    assert fine["rel_error"] > 1e-4, fine["rel_error"]
