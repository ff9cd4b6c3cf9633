"""The engines a test may run a scene on, as pytest parameters: one that is not built here is skipped, saying why."""
from __future__ import annotations

import pytest

from tbbm.hosts import liggghts as liggghts_engine
from tbbm.hosts import yade as yade_engine
from tbbm.reference import engine as reference_engine

YADE_BUILT, YADE_WHY = yade_engine.plugin_available()
LIGGGHTS_BUILT, LIGGGHTS_WHY = liggghts_engine.launcher_available()
MODULES = {"reference": reference_engine, "yade": yade_engine, "liggghts": liggghts_engine}
HOSTS = ("yade", "liggghts")


def engine_marks(name: str) -> list:
    """The marks of a test on engine `name`: its pytest marker, and a skip when its build is missing."""
    if name == "yade":
        return [pytest.mark.yade, pytest.mark.skipif(not YADE_BUILT, reason=YADE_WHY or
                                                     "YADE plugin not built (make -C yade_plugin)")]
    if name == "liggghts":
        return [pytest.mark.liggghts, pytest.mark.skipif(not LIGGGHTS_BUILT, reason=LIGGGHTS_WHY or
                                                         "LIGGGHTS launcher not built (make -C liggghts_style)")]
    return []


def engine_params(*names: str, modules: bool = True) -> list:
    """One pytest.param per engine (default: the reference and both hosts), its id the engine's name: the
    engine's module, or with modules=False its name."""
    return [pytest.param(MODULES[n] if modules else n, id=n, marks=engine_marks(n))
            for n in (names or ("reference", *HOSTS))]
