"""Engines that run a Scene: each has prepare(scene) (validates, may raise SceneError) and
run(scene, out, prepared) (returns the summary dict and writes the result files)."""
from __future__ import annotations

import importlib

ENGINES = {
    "reference": "tbbm.reference.engine",
    "yade": "tbbm.yade_engine",
    "liggghts": "tbbm.liggghts_engine",
}


class EngineUnavailable(RuntimeError):
    """The engine is not built or not installed on this machine."""


def get_engine(name: str):
    if name not in ENGINES:
        raise EngineUnavailable(f"--engine {name}: unknown (known: {', '.join(ENGINES)})")
    try:
        return importlib.import_module(ENGINES[name])
    except ModuleNotFoundError as err:
        raise EngineUnavailable(f"--engine {name}: not available in this build ({err.name} missing)") from None
