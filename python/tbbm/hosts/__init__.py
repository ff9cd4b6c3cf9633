"""Hosts: the engines that run a Scene (the NumPy reference, YADE, LIGGGHTS), found by name.

Each engine module has prepare(scene) (validates, may raise SceneError) and run(scene, out, prepared)
(returns the summary dict and writes the result files)."""
from __future__ import annotations

import importlib

ENGINES = {
    "reference": "tbbm.reference.engine",
    "yade": "tbbm.hosts.yade",
    "liggghts": "tbbm.hosts.liggghts",
}


class EngineUnavailable(RuntimeError):
    """The engine is not built or not installed on this machine."""


class HostFailed(RuntimeError):
    """A host program (yade, LIGGGHTS) crashed, exited non-zero or ran out of time: which engine,
    what happened in one line, and the log file that holds its own messages."""

    def __init__(self, engine: str, message: str, log=None):
        self.engine, self.message, self.log = engine, message, log
        super().__init__(f"{engine} engine: {message}" + (f" (its messages: {log})" if log else ""))


def prepared_for(scene, prepared, available):
    """A host's prepared run: the reference's decisions (its prepare: the same validation, SceneError,
    bonds and dt) unless given, after checking that the host is built (available() -> (ok, why))."""
    from tbbm.reference import engine as reference

    ok, why = available()
    prep = reference.prepare(scene) if prepared is None else prepared
    if not ok:
        raise EngineUnavailable(why)
    return prep


def get_engine(name: str):
    if name not in ENGINES:
        raise EngineUnavailable(f"--engine {name}: unknown (known: {', '.join(ENGINES)})")
    try:
        return importlib.import_module(ENGINES[name])
    except ModuleNotFoundError as err:
        raise EngineUnavailable(f"--engine {name}: not available in this build ({err.name} missing)") from None
