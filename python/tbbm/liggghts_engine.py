"""The LIGGGHTS engine: runs a Scene in Debian's LIGGGHTS 3.8 with the TBBM fix styles
(liggghts_style/: fix bond/timoshenko on the C++ core, fix tbbm/leapfrog, launcher liggghts-tbbm).

Same interface as tbbm.reference.engine: ``prepare(scene)`` validates everything before any
simulation (bonds, effects and the critical time step come from the reference's prepare, so a bad
scene raises the same SceneError) and checks that the launcher is built; ``run(scene, out=None,
prepared=None, progress=None, np=1)`` writes a LIGGGHTS data file, a particles file (mass,
inertia, blocked DOFs, external loads), a pairs file (the reference's bonds, atom IDs = index + 1)
and an input deck into a work folder, runs

    mpirun -np N liggghts_style/build/liggghts-tbbm -in in.tbbm

and converts the fixes' output (state.txt, bonds.txt, timeseries.csv) into OUT/summary.json and
OUT/timeseries.csv with the reference's keys, columns and rows (engine "liggghts"; extra keys:
``liggghts_np``, ``liggghts_command``, ``process_seconds``).

Integration: LIGGGHTS's own integrator (fix nve/sphere) is velocity Verlet; the reference and
YADE run leap-frog (forces from x_n and v_{n-1/2}, damping, then v and x). The deck therefore uses
fix tbbm/leapfrog, the reference's section 4 step written as a LIGGGHTS fix (non-viscous damping
until damping_until, blocked components keep their velocity, external loads until load_until,
gravity after damping, per-particle mass and inertia), so the comparison is scheme for scheme.

Non-bonded contacts (scene contacts on): LIGGGHTS's own `pair gran model hertz tangential history
[rolling_friction cdt]`. That pair style also acts between bonded particles that overlap; see
liggghts_style/doc/fix_bond_timoshenko.md ("Bonded pairs and the pair style"). The contact
energy column is 0 (the pair style does not report it) and contact dissipation is not counted.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import tempfile
import time as wallclock
from pathlib import Path

import numpy as np

from .engines import EngineUnavailable
from .output import NumericalError, TimeSeries, rotation_vector, write_summary
from .reference import engine as _reference
from .scene import Scene

ROOT = Path(__file__).resolve().parents[2]
STYLE_DIR = ROOT / "liggghts_style"
LAUNCHER = STYLE_DIR / "build" / "liggghts-tbbm"
PRELOAD = STYLE_DIR / "build" / "libtbbm_liggghts_preload.so"
FAILURE = {"none": None, "tensile": "tensile", "compressive": "compressive", "shear": "shear"}


def launcher_available() -> tuple[bool, str]:
    """(True, "") when the launcher is built and mpirun exists."""
    if not LAUNCHER.exists():
        return False, f"LIGGGHTS engine: launcher {LAUNCHER} missing; build it with `make -C liggghts_style`"
    if shutil.which("mpirun") is None:
        return False, "LIGGGHTS engine: mpirun not found; `make -C liggghts_style` installs openmpi-bin"
    return True, ""


def prepare(scene: Scene) -> _reference.Prepared:
    """Validate the scene exactly as the reference does (same SceneError), then the launcher."""
    prep = _reference.prepare(scene)
    ok, why = launcher_available()
    if not ok:
        raise EngineUnavailable(why)
    return prep


# ------------------------------------------------------------------------------------ input files

def _g(v: float) -> str:
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{float(v):.17g}"


def _mpirun(np_: int) -> list[str]:
    cmd = ["mpirun", "-np", str(int(np_))]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        cmd.append("--allow-run-as-root")
    cmd.append("--oversubscribe")
    return cmd


def write_inputs(scene: Scene, prep: _reference.Prepared, work: Path, processors: str | None = None,
                 restart_at: int | None = None, bond_by: str = "pairs") -> Path:
    """Data file, particles file, pairs file and deck for one run; returns the deck's path.

    bond_by "pairs": the bonds the reference's prepare decided (explicit pairs, atom IDs index+1);
    "eta": the fix bonds by contact_radius_multiplier itself (tests the fix's own search).
    restart_at (tests): at that step write_restart, `clear`, read_restart and continue.
    """
    work.mkdir(parents=True, exist_ok=True)
    n = scene.n_particles
    pos, radius = scene.pos, scene.radius
    span = float(radius.max())
    lo = pos.min(axis=0) - 2 * span
    hi = pos.max(axis=0) + 2 * span
    lines = ["LIGGGHTS data file written by tbbm.liggghts_engine", "", f"{n} atoms", "1 atom types"]
    for c, name in enumerate("xyz"):
        lines.append(f"{_g(lo[c])} {_g(hi[c])} {name}lo {name}hi")
    lines += ["", "Atoms", ""]
    for k in range(n):
        density = scene.mass[k] / (4.0 / 3.0 * math.pi * radius[k] ** 3)
        lines.append(f"{k + 1} 1 {_g(2.0 * radius[k])} {_g(density)} {_g(pos[k, 0])} {_g(pos[k, 1])} {_g(pos[k, 2])}")
    lines += ["", "Velocities", ""]
    for k in range(n):
        v, w = scene.velocity[k], scene.angular_velocity[k]
        lines.append(f"{k + 1} " + " ".join(_g(x) for x in (*v, *w)))
    (work / "data.tbbm").write_text("\n".join(lines) + "\n")

    rows = ["# tag mass inertia bx by bz bX bY bZ fx fy fz mx my mz load_until"]
    for k in range(n):
        rows.append(" ".join([str(k + 1), _g(scene.mass[k]), _g(scene.inertia[k])]
                             + [str(int(b)) for b in scene.blocked[k]]
                             + [_g(x) for x in (*scene.force[k], *scene.moment[k])] + [_g(scene.load_until[k])]))
    (work / "particles.txt").write_text("\n".join(rows) + "\n")

    bonds = prep.bonds
    effects = prep.effects
    (work / "pairs.txt").write_text("".join(f"{a + 1} {b + 1}\n" for a, b in zip(bonds.a, bonds.b)))
    longest = float(np.max(bonds.length0)) if len(bonds.a) else 0.0

    sim, bond, mat, out = scene.simulation, scene.bond, scene.material, scene.output
    skin = 0.1 * float(radius.min())
    cutoff = max(2.0 * longest, 4.0 * span) + skin

    def header(restart: bool) -> list[str]:
        d = ["units si", "atom_style sphere", "atom_modify map array sort 0 0.0"]
        d += ["read_restart restart.tbbm"] if restart else []
        d += [f"communicate single cutoff {_g(cutoff)} vel yes", "newton off"]
        if not restart:
            d += ["boundary m m m"]
            if processors:
                d += [f"processors {processors}"]
            d += ["read_data data.tbbm"]
        # no pair style: nothing to bin (bins would be sized from a zero cutoff)
        d += [f"neighbor {_g(skin)} {'bin' if effects['contacts'] else 'nsq'}", "neigh_modify delay 0"]
        if effects["contacts"]:
            e = mat["restitution"]
            # LIGGGHTS refuses E > 1e9 Pa unless told the particles are hard (steel, rock, concrete)
            d += ["hard_particles yes",
                  f"fix m1 all property/global youngsModulus peratomtype {_g(mat['young'])}",
                  f"fix m2 all property/global poissonsRatio peratomtype {_g(mat['poisson'])}",
                  f"fix m3 all property/global coefficientRestitution peratomtypepair 1 {_g(e)}",
                  f"fix m4 all property/global coefficientFriction peratomtypepair 1 {_g(mat['friction'])}"]
            model = "pair_style gran model hertz tangential history"
            if effects["rolling_friction"]:
                d += [f"fix m5 all property/global coefficientRollingFriction peratomtypepair 1 "
                      f"{_g(mat['rolling_friction'])}"]
                model += " rolling_friction cdt"
            d += [model, "pair_coeff * *"]
        else:
            d += ["pair_style none"]
        d += [f"timestep {_g(prep.dt)}"]
        if effects["bonds"]:
            cov = bond["strength_cov"]
            fb = (f"fix b all bond/timoshenko young {_g(bond['young'])} poisson {_g(bond['poisson'])} "
                  f"shear_form_factor {_g(bond['shear_form_factor'])} radius {_g(bond['radius'])} "
                  f"radius_multiplier {_g(bond['radius_multiplier'])} "
                  f"contact_radius_multiplier {_g(bond['contact_radius_multiplier'])} "
                  f"tensile_strength {_g(bond['tensile_strength'])} "
                  f"compressive_strength {_g(bond['compressive_strength'])} "
                  f"shear_strength {_g(bond['shear_strength'])} cov {_g(cov[0])} {_g(cov[1])} {_g(cov[2])} "
                  f"seed {int(sim['seed'])} frame {bond['frame_rule']} "
                  f"strength_limit {bond.get('strength_limit', 'truncate')} id_offset -1 local_every 0")
            # local_every 0: no per-step local array (the deck reads the bonds through fix_modify write)
            # bond slots per atom: the scene's largest coordination (the fix's default of 16 is
            # exceeded by dense packings: 18 in the paper's specimen)
            degree = np.bincount(prep.bonds.a, minlength=scene.n_particles) + \
                np.bincount(prep.bonds.b, minlength=scene.n_particles)
            fb += f" max_bonds {min(64, max(16, int(degree.max())))}"
            if bond_by == "pairs":
                fb += " pairs pairs.txt"
            d += [fb]
        tracked = [k + 1 for k in out["track"]]
        g = sim["gravity"]
        fl = (f"fix lf all tbbm/leapfrog particles particles.txt damping {_g(sim['damping'])} "
              f"damping_until {_g(sim['damping_until'])} gravity {_g(g[0])} {_g(g[1])} {_g(g[2])} "
              f"every {int(out['every'])} steps {int(prep.steps)} static_tolerance {_g(sim['static_tolerance'])} "
              f"timeseries timeseries.csv track {len(tracked)} " + " ".join(str(t) for t in tracked))
        if effects["bonds"]:
            fl += " bonds b"
        d += [fl, "variable halted equal f_lf[1]"]
        thermo = "thermo_style custom step atoms f_lf[4]" + (" f_b[3] f_b[7]" if effects["bonds"] else "")
        d += [thermo, f"thermo {max(int(out['every']), 1000)}"]
        return d

    deck = header(False)
    every = int(out["every"])
    done, first = 0, True
    while done < prep.steps:
        chunk = min(every - done % every, prep.steps - done)
        if restart_at is not None and done < restart_at < done + chunk:
            chunk = restart_at - done
        deck.append(f"run {chunk} pre {'yes' if first else 'no'} post no")
        deck.append('if "${halted} > 0" then "jump SELF finish"')
        first = False
        done += chunk
        if restart_at is not None and done == restart_at and done < prep.steps:
            deck += ["write_restart restart.tbbm", "clear"] + header(True)
            first = True
    if prep.steps == 0:
        deck.append("run 0")
    deck += ["label finish", "fix_modify lf write state.txt"]
    if effects["bonds"]:
        deck.append("fix_modify b write bonds.txt")
    path = work / "in.tbbm"
    path.write_text("\n".join(deck) + "\n")
    return path


# ------------------------------------------------------------------------------------ results

def _read_timeseries(path: Path, tracked: list[int]) -> TimeSeries:
    return TimeSeries.read(path, tracked, "LIGGGHTS")


def _read_state(path: Path) -> tuple[dict, np.ndarray]:
    lines = path.read_text().splitlines()
    words = lines[0].lstrip("# ").split()
    info = {words[k]: words[k + 1] for k in range(0, len(words) - 1, 2)}
    data = np.array([[float(x) for x in line.split()] for line in lines[2:] if line.strip()]).reshape(-1, 20)
    return info, data


def _read_bonds(path: Path) -> list[dict]:
    records = []
    for line in path.read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        w = line.split()
        i, j, intact, mode = int(w[0]) - 1, int(w[1]) - 1, w[2] == "1", FAILURE[w[3]]
        v = [float(x) for x in w[4:]]
        records.append({
            "i": i, "j": j, "intact": intact, "failure": mode,
            "failure_time": None if intact else v[0], "failure_pos": None if intact else v[1:4],
            "force_local": v[4:16], "stress": v[16:19], "strength": v[19:22],
            "energy": v[22] if intact else 0.0, "length0": v[23]})
    return records


def _error_line(text: str) -> str | None:
    for line in text.splitlines():
        if "ERROR" in line:
            return line.strip()
    return None


def run_deck(deck: Path, np_: int = 1, timeout: float | None = None) -> subprocess.CompletedProcess:
    """Run one deck with the launcher in the deck's folder; raise RuntimeError with LIGGGHTS's ERROR line."""
    work = deck.parent
    cmd = _mpirun(np_) + [str(LAUNCHER), "-in", deck.name, "-log", "log.liggghts"]
    env = dict(os.environ, TBBM_LIGGGHTS_QUIET="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    proc = subprocess.run(cmd, capture_output=True, text=True, errors="replace", timeout=timeout,
                          cwd=str(work), env=env)
    (work / "liggghts_stdout.txt").write_text(proc.stdout)
    (work / "liggghts_stderr.txt").write_text(proc.stderr)
    err = _error_line(proc.stdout) or _error_line(proc.stderr)
    if proc.returncode != 0 or err:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:])
        raise RuntimeError(f"LIGGGHTS engine: {err or 'exit status ' + str(proc.returncode)}\n"
                           f"(`{' '.join(cmd)}` in {work})\n{tail}")
    return proc


def run(scene: Scene, out: Path | None = None, prepared: _reference.Prepared | None = None, progress=None, np: int = 1,
        processors: str | None = None, restart_at: int | None = None, bond_by: str = "pairs",
        timeout: float | None = None) -> dict:
    """Run the scene in LIGGGHTS on `np` MPI ranks; write OUT/summary.json and OUT/timeseries.csv
    (a temporary folder when out is None). Returns the summary dict with "_timeseries".
    Raises NumericalError when the run diverged, RuntimeError when LIGGGHTS stopped with an error.
    processors: LIGGGHTS `processors` argument (e.g. "2 1 1"); restart_at, bond_by: see write_inputs.
    """
    if prepared is None:
        prep = prepare(scene)
    else:  # the same decisions as the reference: only check that this engine is built
        ok, why = launcher_available()
        if not ok:
            raise EngineUnavailable(why)
        prep = prepared
    start = wallclock.perf_counter()
    if out is None:
        with tempfile.TemporaryDirectory(prefix="tbbm-liggghts-") as tmp:
            return _run_in(scene, prep, Path(tmp), None, progress, np, processors, restart_at, bond_by, timeout, start)
    out = Path(out)
    return _run_in(scene, prep, out / "liggghts", out, progress, np, processors, restart_at, bond_by, timeout, start)


def _run_in(scene, prep, work, out, progress, np_, processors, restart_at, bond_by, timeout, start):
    work.mkdir(parents=True, exist_ok=True)
    for name in ("state.txt", "bonds.txt", "timeseries.csv", "restart.tbbm"):
        (work / name).unlink(missing_ok=True)
    deck = write_inputs(scene, prep, work, processors, restart_at, bond_by)
    run_deck(deck, np_, timeout)
    series = _read_timeseries(work / "timeseries.csv", scene.output["track"])
    info, state = _read_state(work / "state.txt")
    bonds = _read_bonds(work / "bonds.txt") if prep.effects["bonds"] else []
    status = info["status"]
    steps = int(info["step"])
    if status == "diverged":
        raise NumericalError(f"LIGGGHTS engine: non-finite value near step {steps}")
    if len(state) != scene.n_particles or not np.array_equal(state[:, 0], np.arange(1, scene.n_particles + 1)):
        raise RuntimeError(f"LIGGGHTS engine: state.txt holds {len(state)} atoms, expected {scene.n_particles}")
    rotation = rotation_vector(state[:, 10:14])
    last = series.rows[-1]
    summary = {
        "engine": "liggghts",
        "scene": scene.source,
        "status": status,
        "steps": steps,
        "dt": prep.dt,
        "time": steps * prep.dt,
        "wall_seconds": wallclock.perf_counter() - start,
        "active_effects": prep.effects,
        "critical_time_steps": prep.time_steps,
        "particles": [{"pos": state[k, 1:4].tolist(), "rotation": rotation[k].tolist(),
                       "velocity": state[k, 4:7].tolist(), "angular_velocity": state[k, 7:10].tolist(),
                       "force": state[k, 14:17].tolist(), "moment": state[k, 17:20].tolist()}
                      for k in range(scene.n_particles)],
        "bonds": bonds,
        "energy": {"kinetic": last[2], "bond": last[3], "contact": last[4],
                   "dissipated": float(info["dissipated"]), "external_work": float(info["external_work"])},
        "liggghts_np": int(np_),
        "liggghts_command": " ".join(_mpirun(np_) + [str(LAUNCHER), "-in", "in.tbbm"]),
    }
    summary["process_seconds"] = wallclock.perf_counter() - start
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        write_summary(out / "summary.json", summary)
        shutil.copyfile(work / "timeseries.csv", out / "timeseries.csv")
    if progress is not None:
        progress(steps, prep.steps)
    summary["_timeseries"] = series
    return summary
