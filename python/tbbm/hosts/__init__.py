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


def require_host_features(scene, engine: str = "liggghts") -> None:
    """What a host cannot run yet is refused as unavailable (exit 4) rather than run without it: YADE runs
    third-edition structures ([[members]] with their sections, supports, loads and hinges: the core's
    released end moments); LIGGGHTS runs them but for hinges (docs/structures.md)."""
    if not getattr(scene, "members", None) or engine == "yade":
        return
    if scene.hinges:
        raise EngineUnavailable("[[hinges]] run on the reference and YADE engines only in this build "
                                "(docs/structures.md)")


def prepared_for(scene, prepared, available, engine: str = "liggghts"):
    """A host's prepared run: the reference's decisions (its prepare: the same validation, SceneError,
    bonds and dt) unless given, after checking that the host is built (available() -> (ok, why)) and
    runs what the scene calls for (require_host_features)."""
    from tbbm.reference import engine as reference

    ok, why = available()
    prep = reference.prepare(scene) if prepared is None else prepared
    require_host_features(scene, engine)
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
