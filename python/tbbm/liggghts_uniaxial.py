"""Uniaxial compression of the bonded concrete cylinder in LIGGGHTS (the twin of tbbm.uniaxial's YADE run).

The deck is ``liggghts_style/examples/in.uniaxial`` (generic: every number comes from the include file
``uniaxial_params.in``). :func:`prepare_inputs` writes, into ``<out>/liggghts/``:

* ``data.uniaxial``: the packing CSV (the same file the YADE run reads), trimmed to the platen planes
  exactly as ``scripts/uniaxial_compression.py`` does (``platen_seating = "trim"``), atom ID = YADE body
  id + 1 (so ``id_offset -1`` gives the same per-bond strength draws), one atom type;
* ``uniaxial_params.in``: Table 2 / Table 3 values, dt = xi x the critical step, platen speed, groups.

The model is the YADE run's: particle contacts by ``fix tbbm/contacts`` (the core's Hertz-Mindlin with rolling
resistance, none on intact bonded pairs, a broken bond's from its overlap at bonding), no pair style; the
platens by ``fix tbbm/plane`` (the core's particle-platen law, the one YADE applies to its Walls, with the
paper's restitution e_pg = 1e-4).

dt: the same critical step as the YADE plugin's ``criticalTimeStep(contacts=True)`` and every scene (min
of the paper's per-bond estimate, the network bound and Rayleigh, divided by sqrt(1 + damping)),
computed with the reference's formulas (``tbbm.reference.timestep``) on the bonds by eta; so the same
xi gives the same dt as YADE.

:func:`run_uniaxial_liggghts` runs the deck (``mpirun -np N liggghts-tbbm``), converts the output into
the YADE run's files (``curves.csv``, ``broken_bonds.csv``, ``bonds_final.csv``, ``run.json``) and
analyses them with :func:`tbbm.uniaxial.summarise` (so with :func:`tbbm.uniaxial.analyse`): the summary
has the YADE run's keys, plus ``engine`` = "liggghts" and ``bonded_contact`` (per contact/bond snapshot:
the contacts, and those acting on intact bonded pairs, which fix tbbm/contacts skips, so zero).

Lateral strain: the same two measures as YADE (outer shell of the middle half; slab least-squares
fit), computed in the deck from ``fix store/state`` initial positions and ``compute reduce``; the
shell/slab/gauge groups are built in the deck from the same inequalities on the initial positions.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import eurocode as ec
from . import uniaxial as U
from .liggghts_engine import LAUNCHER, _mpirun, _read_bonds, _read_state, launcher_available
from .specimen import seat_packing

ROOT = Path(__file__).resolve().parents[2]
DECK = ROOT / "liggghts_style" / "examples" / "in.uniaxial"
MODE_ID = {"tensile": 1, "compressive": 2, "shear": 3}

#: keys of the YADE script's DEFAULTS that the deck uses (the rest are host-side)
DECK_DEFAULTS = {
    "platen_young": 70e9, "platen_poisson": 0.25, "seed": 1, "frame_rule": "carried", "strength_limit": "truncate", "dt": None,
    "record_every": None, "record_strain": 1e-5, "stop_drop": 0.7, "stop_strain_factor": 1.5,
    "min_peak_strain": 3e-4, "max_strain": 0.02, "platen_seating": "trim", "trim_min": 0.5,
    "check_every": 10, "shear_form_factor": 10.0 / 9.0,
}


def launcher_built() -> bool:
    return launcher_available()[0] and DECK.is_file()


def _g(v) -> str:
    return f"{float(v):.17g}"


# ------------------------------------------------------------------ packing -> data file

def eta_pairs(pos, rad, eta):
    """Pairs (i < j) with |x_j - x_i| <= eta (r_i + r_j): the bonds the fix (and YADE) create."""
    from scipy.spatial import cKDTree

    tree = cKDTree(pos)
    cand = np.array(sorted(tree.query_pairs(2.0 * eta * float(rad.max()))), dtype=np.int64).reshape(-1, 2)
    if len(cand) == 0:
        return cand
    d = np.linalg.norm(pos[cand[:, 1]] - pos[cand[:, 0]], axis=1)
    return cand[d <= eta * (rad[cand[:, 0]] + rad[cand[:, 1]])]


def critical_steps(pos, rad, pairs, p) -> dict:
    """The YADE plugin's criticalTimeStep(contacts=True) from the reference's formulas (s)."""
    from .reference.bond import create_bonds
    from .reference.timestep import critical_time_step, network_bond_time_step, paper_bond_time_step, rayleigh_time_step

    mass = p["rho"] * 4.0 / 3.0 * math.pi * rad ** 3
    inertia = 0.4 * mass * rad ** 2
    length = np.linalg.norm(pos[pairs[:, 1]] - pos[pairs[:, 0]], axis=1)
    bp = {"young": p["E_b"], "poisson": p["nu_b"], "shear_form_factor": p.get("shear_form_factor", 10.0 / 9.0),
          "radius": 0.0, "radius_multiplier": p["lambda"], "tensile_strength": p["S_T"],
          "compressive_strength": p["S_C_factor"] * p["S_T"], "shear_strength": p["S_S_factor"] * p["S_T"],
          "strength_cov": [p["cov_C"], p["cov_T"], p["cov_S"]], "frame_rule": p.get("frame_rule", "carried"),
          "strength_limit": p.get("strength_limit", "truncate")}
    bs = create_bonds(pairs, pos, rad, bp, int(p.get("seed", 1)))
    # YADE evaluates criticalTimeStep after the bonding step, on the intact bonds: the zero-strength
    # bonds (clipped draws) have broken by then
    ok = np.all(bs.strength > 0, axis=1)
    a, b, terms = bs.a[ok], bs.b[ok], bs.terms[ok]
    ts = {"dtBond": paper_bond_time_step(a, b, terms, mass, inertia),
          "dtNetwork": network_bond_time_step(a, b, terms, mass, inertia, np.zeros((len(rad), 6), bool)),
          "dtRayleigh": rayleigh_time_step(float(rad.min()), p["rho"], p["E_p"], p["nu_p"])}
    ts["dtCrit"] = critical_time_step(ts["dtBond"], ts["dtNetwork"], ts["dtRayleigh"], True, p["damping"])
    ts["damping"] = float(p["damping"])
    ts["longest_bond"] = float(length.max()) if len(length) else 0.0
    ts["zero_strength_bonds"] = int(np.count_nonzero(~ok))
    return ts


def prepare_inputs(params: dict, work) -> dict:
    """Data file and uniaxial_params.in in `work`; returns the geometry/run info (run.json base)."""
    from . import packing as pk

    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    p = dict(DECK_DEFAULTS)
    p.update({k: v for k, v in params.items() if v is not None or k in ("dt", "record_every")})
    if p["mu_r_pg"] != 0:
        print("tbbm.liggghts_uniaxial: mu_r_pg != 0 is not supported for the platens (the YADE run's Mindlin law "
              "without moments); using 0", file=sys.stderr)
    pos0, rad0, meta = pk.load_packing(p["packing"])
    pos0, rad0, seat = seat_packing(pos0, rad0, meta, p["platen_seating"], p["trim_min"])
    n = len(rad0)
    center = meta.get("center")
    cx = float(center[0]) if isinstance(center, list) else float(np.mean(pos0[:, 0]))
    cy = float(center[1]) if isinstance(center, list) else float(np.mean(pos0[:, 1]))
    rho_xy = np.hypot(pos0[:, 0] - cx, pos0[:, 1] - cy)
    R_out = float(np.max(rho_xy + rad0))
    D = float(meta.get("diameter", 2 * R_out))
    area = math.pi * D ** 2 / 4
    zb, zt = seat["z_bottom"], seat["z_top"]
    H0 = zt - zb
    porosity = 1.0 - float(np.sum(4.0 / 3.0 * math.pi * rad0 ** 3)) / (area * H0)

    pairs = eta_pairs(pos0, rad0, p["eta"])
    ts = critical_steps(pos0, rad0, pairs, p)
    dt = float(p["dt"]) if p["dt"] else p["xi"] * ts["dtCrit"]
    rate = float(p["strain_rate"])
    steps_per_strain = 1.0 / (rate * dt)
    rec = int(p["record_every"]) if p["record_every"] else max(1, int(round(p["record_strain"] * steps_per_strain)))
    e1 = ec.eps_c1(float(p["case"])) if p.get("case") not in (None, "") else 0.00232
    snap_every = max(rec, int(round(0.4 * e1 * steps_per_strain / rec)) * rec)
    r_min, r_max = float(rad0.min()), float(rad0.max())
    # initial gaps/overlaps of the bonded pairs (fix tbbm/contacts gives overlapping intact bonded pairs no contact)
    dist = np.linalg.norm(pos0[pairs[:, 1]] - pos0[pairs[:, 0]], axis=1)
    overlap = rad0[pairs[:, 0]] + rad0[pairs[:, 1]] - dist

    # data file: atom-ID type diameter density x y z
    lo = np.array([cx - 2 * D, cy - 2 * D, zb - 0.5 * H0])
    hi = np.array([cx + 2 * D, cy + 2 * D, zt + 0.5 * H0])
    lines = ["LIGGGHTS data file written by tbbm.liggghts_uniaxial", "", f"{n} atoms", "1 atom types"]
    for c, name in enumerate("xyz"):
        lines.append(f"{_g(lo[c])} {_g(hi[c])} {name}lo {name}hi")
    lines += ["", "Atoms", ""]
    lines += [f"{k + 1} 1 {_g(2 * rad0[k])} {_g(p['rho'])} {_g(pos0[k, 0])} {_g(pos0[k, 1])} {_g(pos0[k, 2])}"
              for k in range(n)]
    (work / "data.uniaxial").write_text("\n".join(lines) + "\n")

    skin = 0.1 * r_min
    v = {
        "data_file": "data.uniaxial", "z_top0": _g(zt),
        "comm_cutoff": _g(max(2.0 * ts["longest_bond"], 4.0 * r_max) + skin), "skin": _g(skin),
        "E_p": _g(p["E_p"]), "nu_p": _g(p["nu_p"]), "E_w": _g(p["platen_young"]), "nu_w": _g(p["platen_poisson"]),
        "e_pp": _g(p["e_pp"]), "e_pg": _g(p["e_pg"]), "mu_pp": _g(p["mu_pp"]), "mu_pg": _g(p["mu_pg"]),
        "mu_r_pp": _g(p["mu_r_pp"]), "mu_r_pg": _g(p["mu_r_pg"]), "dt": _g(dt), "v_half": _g(0.5 * rate * H0),
        "E_b": _g(p["E_b"]), "nu_b": _g(p["nu_b"]), "f_s": _g(p["shear_form_factor"]), "lambda": _g(p["lambda"]),
        "eta": _g(p["eta"]), "S_T": _g(p["S_T"]), "S_C": _g(p["S_C_factor"] * p["S_T"]),
        "S_S": _g(p["S_S_factor"] * p["S_T"]), "cov_C": _g(p["cov_C"]), "cov_T": _g(p["cov_T"]),
        "cov_S": _g(p["cov_S"]), "seed": str(int(p["seed"])), "frame_rule": p["frame_rule"],
        "strength_limit": p["strength_limit"],
        "damping": _g(p["damping"]), "rec": str(rec), "z_bot0": _g(zb), "H0": _g(H0), "cx": _g(cx), "cy": _g(cy),
        "rho_shell": _g(R_out - 2.0 * r_max), "rate": _g(rate), "area": _g(area),
        "check_every": str(int(p["check_every"])), "thermo_every": str(100 * rec), "snap_every": str(snap_every),
        "min_peak_strain": _g(p["min_peak_strain"]), "stop_drop": _g(p["stop_drop"]),
        "stop_strain_factor": _g(p["stop_strain_factor"]), "max_strain": _g(p["max_strain"]),
    }
    (work / "uniaxial_params.in").write_text("# written by tbbm.liggghts_uniaxial\n" + "".join(
        f'variable        {k} {"string" if k in ("data_file", "frame_rule", "strength_limit") else "equal"} {val}\n'
        for k, val in v.items()))

    zrel = pos0[:, 2] - zb
    slab = (zrel > 0.25 * H0) & (zrel < 0.75 * H0)
    shell = slab & (rho_xy > R_out - 2.0 * r_max)
    g_lo = (zrel > 0.2 * H0) & (zrel < 0.3 * H0)
    g_hi = (zrel > 0.7 * H0) & (zrel < 0.8 * H0)
    gauge0 = float(np.mean(pos0[g_hi, 2]) - np.mean(pos0[g_lo, 2])) if g_lo.any() and g_hi.any() else float("nan")
    np.save(work / "pos0.npy", pos0)
    return {
        "engine": "liggghts", "case": p.get("case"), "params": p, "packing": os.path.abspath(p["packing"]),
        "packing_meta": meta, "particles": n, "bonds_expected": int(len(pairs)), "diameter": D, "height": H0,
        "area": area, "porosity": porosity, "porosity_meta": meta.get("porosity"), "dt": dt, "timestep": ts,
        "xi_effective": dt / ts["dtCrit"], "platen_velocity": 0.5 * rate * H0, "record_every": rec,
        "snap_every": snap_every, "seating": seat, "e_pg_used": p["e_pg"], "lateral_shell_particles": int(shell.sum()),
        "lateral_slab_particles": int(slab.sum()), "gauge0": gauge0, "center": [cx, cy],
        "bonded_pairs_initial_overlap": {"max_over_r_min": float(overlap.max() / r_min) if len(overlap) else 0.0,
                                         "overlapping": int(np.count_nonzero(overlap > 0))},
        "platen_contact": "fix tbbm/plane x2: the core's tbbm::PlaneContact, the law of the YADE run's Walls (Hertz "
                          "on a plane, incremental tangential force, betan = betas = sqrt(5/6)|beta(e_pg)|, friction "
                          "mu_pg, no rolling resistance)",
        "particle_contact": "fix tbbm/contacts: the core's tbbm::HertzMindlinContact with rolling resistance, none on "
                            "intact bonded pairs, a broken bond's from its overlap at bonding (pair_style none)",
    }


# ------------------------------------------------------------------ running

def run_deck(work, np_: int = 1, quiet: bool = False, timeout: float | None = None) -> float:
    """mpirun -np N liggghts-tbbm -in in.uniaxial in `work`; PROGRESS lines to stderr; returns wall seconds."""
    work = Path(work)
    ok, why = launcher_available()
    if not ok:
        raise U.UniaxialError(why)
    cmd = _mpirun(np_) + [str(LAUNCHER), "-in", str(DECK), "-log", "log.liggghts"]
    env = dict(os.environ, TBBM_LIGGGHTS_QUIET="1", OMPI_MCA_rmaps_base_oversubscribe="1")
    t0 = time.time()
    with open(work / "liggghts_stdout.txt", "w") as log:
        proc = subprocess.Popen(cmd, cwd=str(work), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, errors="replace", bufsize=1)
        assert proc.stdout is not None
        last = -1.0
        for line in proc.stdout:
            log.write(line)
            if line.startswith("PROGRESS ") and not quiet:
                w = line.split()
                e = float(w[1])
                if e - last >= 2e-4:
                    last = e
                    print(f"  strain {e:.5f}  stress {float(w[2]) / 1e6:7.2f} MPa  peak {float(w[3]) / 1e6:7.2f}  "
                          f"broken {int(float(w[4])):7d}  steps {int(float(w[5])):8d}  {time.time() - t0:7.1f} s",
                          file=sys.stderr, flush=True)
            elif "ERROR" in line and not quiet:
                print("  " + line.rstrip(), file=sys.stderr, flush=True)
            if timeout and time.time() - t0 > timeout:
                proc.kill()
                raise U.UniaxialError(f"LIGGGHTS run exceeded {timeout} s; log in {work}")
        rc = proc.wait()
    wall = time.time() - t0
    text = (work / "liggghts_stdout.txt").read_text(errors="replace")
    err = next((ln.strip() for ln in text.splitlines() if "ERROR" in ln), None)
    if rc != 0 or err or "DONE " not in text:
        tail = "\n".join(text.strip().splitlines()[-15:])
        raise U.UniaxialError(f"LIGGGHTS failed ({err or 'exit status %d' % rc}): `{' '.join(cmd)}` in {work}\n{tail}")
    return wall


# ------------------------------------------------------------------ output conversion

def yade_stop_index(strain, stress, p) -> tuple[int, str]:
    """Index of the sample where the YADE script's stop rule (checked at every sample) ends the run."""
    peak_s, peak_e = 0.0, 0.0
    for k in range(len(strain)):
        s, e = stress[k], strain[k]
        if s > peak_s:
            peak_s, peak_e = s, e
        if e > p["min_peak_strain"] and peak_s > 0:
            if s < p["stop_drop"] * peak_s:
                return k, "stress < %.2f peak" % p["stop_drop"]
            if e > p["stop_strain_factor"] * peak_e and s < 0.95 * peak_s:
                return k, "strain > %.2f strain at peak" % p["stop_strain_factor"]
        if e >= p["max_strain"]:
            return k, "max_strain"
    return len(strain) - 1, "end of the LIGGGHTS run"


def _read_local_dump(path):
    """{step: (rows, cols) array} of a LIGGGHTS dump local file."""
    out, step, rows, mode = {}, None, [], None
    if not Path(path).is_file():
        return out
    for line in Path(path).read_text().splitlines():
        if line.startswith("ITEM:"):
            if "TIMESTEP" in line:
                if step is not None:
                    out[step] = np.array(rows, float)
                mode, rows = "step", []
            elif line.startswith("ITEM: ENTRIES"):
                mode = "rows"
            else:
                mode = None
            continue
        if mode == "step":
            step = int(line.split()[0])
        elif mode == "rows" and line.strip():
            rows.append([float(x) for x in line.split()])
    if step is not None:
        out[step] = np.array(rows, float)
    return out


def bonded_contact_effect(work, info) -> list[dict]:
    """Per snapshot: the particle contacts of fix tbbm/contacts, and those acting on intact bonded pairs.

    Returns rows {step, strain, contacts, broken_bond_contacts, bonded_contacts, Fn_bonded_sum (N),
    Fn_all_sum (N), intact_bonds, intact_bonded_overlapping}: ``bonded_contacts`` and ``Fn_bonded_sum`` count
    the contacts (and their normal forces) between pairs whose bond is intact in the same snapshot, which the
    fix skips (the YADE plugin's rule: an intact bond carries its pair alone), so they are zero;
    ``intact_bonded_overlapping`` is how many intact bonded pairs overlap and get no contact force for that
    reason (what a granular pair style would push on).
    """
    work = Path(work)
    cont = _read_local_dump(work / "contacts_snap.txt")
    bonds = _read_local_dump(work / "bonds_snap.txt")
    counts = {}
    path = work / "contacts_counts.txt"
    if path.is_file():  # fix print: a title line, then step contacts broken_bond_contacts intact_bonded_overlapping sliding
        for line in path.read_text().splitlines()[1:]:
            w = line.split()
            if len(w) >= 4:
                counts[int(float(w[0]))] = int(float(w[3]))
    rate, dt = info["params"]["strain_rate"], info["dt"]
    rows = []
    for step in sorted(cont):
        c, b = cont[step], bonds.get(step)
        if b is None or len(b) == 0:
            continue
        intact = {(int(min(i, j)), int(max(i, j))) for i, j, ok in b[:, :3] if ok > 0.5}
        # columns: tag_a tag_b force_on_b(3) overlap normal_force kind (0 never bonded, 1 broken bond)
        live = c if len(c) else np.zeros((0, 8))
        isb = np.array([(int(r[0]), int(r[1])) in intact for r in live], bool)
        fn = live[:, 6] if len(live) else np.zeros(0)
        rows.append({"step": step, "strain": rate * step * dt, "contacts": int(len(live)),
                     "broken_bond_contacts": int(np.count_nonzero(live[:, 7] > 0.5)) if len(live) else 0,
                     "bonded_contacts": int(isb.sum()), "Fn_bonded_sum": float(fn[isb].sum()),
                     "Fn_all_sum": float(fn.sum()), "intact_bonds": len(intact),
                     "intact_bonded_overlapping": counts.get(step)})
    return rows


def convert_outputs(work, out, info, wall, np_) -> dict:
    """curves.csv, broken_bonds.csv, bonds_final.csv and run.json in `out` (the YADE run's formats)."""
    work, out = Path(work), Path(out)
    p = info["params"]
    raw = np.genfromtxt(work / "curves_raw.txt", names=True, comments="#", dtype=float)
    raw = np.atleast_1d(raw)
    # fix print: the title line starts with '#': read the column names from it
    if raw.dtype.names is None or "strain" not in raw.dtype.names:
        with open(work / "curves_raw.txt") as f:
            names = f.readline().lstrip("# ").split()
        data = np.atleast_2d(np.loadtxt(work / "curves_raw.txt", comments="#"))
        raw = {k: data[:, i] for i, k in enumerate(names)}
    else:
        raw = {k: raw[k] for k in raw.dtype.names}
    # the zero row YADE records before the first step
    zero = {"step": 0.0, "strain": 0.0, "stress": 0.0, "stress_top": 0.0, "stress_bottom": 0.0, "lat_d": 0.0,
            "lat_rho0": 1.0, "fit_drr0": 0.0, "fit_r0sq": 1.0, "broken": 0.0, "broken_tensile": 0.0,
            "broken_compressive": 0.0, "broken_shear": 0.0, "z_glo": np.nan, "z_ghi": np.nan, "latf_d": 0.0,
            "latf_rho0": 1.0}
    raw = {k: np.concatenate([[zero[k]], np.asarray(v, float)]) for k, v in raw.items()}
    kstop, reason = yade_stop_index(raw["strain"], raw["stress"], p)
    raw = {k: v[:kstop + 1] for k, v in raw.items()}
    H0, dt = info["height"], info["dt"]
    gauge0 = info["gauge0"]
    gauge = (gauge0 - (raw["z_ghi"] - raw["z_glo"])) / gauge0
    gauge[0] = 0.0
    cols = {"iter": raw["step"], "time": raw["step"] * dt, "strain": raw["strain"], "stress": raw["stress"],
            "stress_top": raw["stress_top"], "stress_bottom": raw["stress_bottom"],
            "eps_lat": raw["lat_d"] / raw["lat_rho0"], "eps_lat_fit": raw["fit_drr0"] / raw["fit_r0sq"],
            "broken": raw["broken"], "broken_tensile": raw["broken_tensile"],
            "broken_compressive": raw["broken_compressive"], "broken_shear": raw["broken_shear"],
            "platen_contacts": np.full(len(raw["step"]), np.nan), "gap": H0 * (1.0 - raw["strain"]),
            "strain_gauge": gauge, "eps_lat_full": raw["latf_d"] / raw["latf_rho0"]}
    t_stop = float(raw["step"][-1]) * dt
    bonds = _read_bonds(work / "bonds_final.txt")
    # a bond drawn with a zero strength breaks in the first step, unloaded: counted apart (as YADE), so the
    # deck's cumulative counts lose those broken by each row's time
    zero = [r for r in bonds if min(r["strength"]) <= 0 and not r["intact"]]
    row_time = raw["step"] * dt + 0.5 * dt
    for key, modes in (("broken", tuple(U.MODES)), ("broken_tensile", ("tensile",)),
                       ("broken_compressive", ("compressive",)), ("broken_shear", ("shear",))):
        tz = np.sort([r["failure_time"] for r in zero if r["failure"] in modes])
        cols[key] = cols[key] - np.searchsorted(tz, row_time, side="right")
    names = list(cols)
    with open(out / "curves.csv", "w") as f:
        f.write(",".join(names) + "\n")
        for k in range(len(raw["step"])):
            f.write(",".join("%.10g" % cols[c][k] for c in names) + "\n")

    # bonds: final file of the fix; failures after the YADE stop time are counted as intact
    _info, state = _read_state(work / "state_final.txt")
    xyz = state[:, 1:4]
    counts = {m: 0 for m in U.MODES}
    brows, frows = [], []
    n_zero = 0
    rate = p["strain_rate"]
    for r in bonds:
        broken = (not r["intact"]) and r["failure_time"] <= t_stop + 0.5 * dt
        if broken:
            is_zero = min(r["strength"]) <= 0
            n_zero += is_zero
            counts[r["failure"]] += 0 if is_zero else 1
            tf = r["failure_time"]
            fp = r["failure_pos"]
            brows.append((int(round(tf / dt)) + 1, tf, rate * tf, fp[0], fp[1], fp[2], MODE_ID[r["failure"]],
                          r["failure"], r["i"], r["j"], int(is_zero)))
        mid = 0.5 * (xyz[r["i"]] + xyz[r["j"]])
        frows.append((r["i"], r["j"], *mid, 0 if broken else 1, MODE_ID[r["failure"]] if broken else 0))
    with open(out / "broken_bonds.csv", "w") as f:
        f.write("iter,time,strain,x,y,z,mode,mode_name,id1,id2,zero_strength\n")
        for r in sorted(brows, key=lambda r: r[1]):
            f.write("%d,%.10g,%.10g,%.9g,%.9g,%.9g,%d,%s,%d,%d,%d\n" % r)
    with open(out / "bonds_final.csv", "w") as f:
        f.write("id1,id2,x,y,z,intact,mode\n")
        for r in frows:
            f.write("%d,%d,%.9g,%.9g,%.9g,%d,%d\n" % r)
    steps = int(raw["step"][-1])
    total_steps = int(float(_info.get("step", steps)))
    run = dict(info)
    k_peak = int(np.argmax(raw["stress"]))
    run.update({
        "bonds": len(bonds), "bonds_per_particle": 2.0 * len(bonds) / info["particles"], "steps": steps,
        "steps_run": total_steps, "stop_reason": reason, "peak_stress": float(raw["stress"][k_peak]),
        "peak_strain": float(raw["strain"][k_peak]), "broken": sum(counts.values()), "broken_by_mode": counts,
        "zero_strength_bonds": n_zero,
        "threads": int(np_), "liggghts_np": int(np_), "wall_seconds": wall,
        "seconds_per_step": wall / max(total_steps, 1),
        "liggghts_command": " ".join(_mpirun(np_) + [str(LAUNCHER), "-in", str(DECK)]),
    })
    run["bonded_contact"] = bonded_contact_effect(work, run)
    (out / "run.json").write_text(json.dumps(run, indent=1, default=float))
    return run


def make_params(case, packing_path, out, **overrides) -> dict:
    """The YADE run's parameters (tbbm.uniaxial.make_params) with this module's deck defaults."""
    p = dict(DECK_DEFAULTS)
    p.update({"xi": 0.05})
    base = U.make_params(case, packing_path, out)
    p.update(base)
    for k, v in overrides.items():
        if v is not None:
            p[k] = v
    return p


def run_uniaxial_liggghts(case=48, size="tiny", np: int = 1, xi: float = 0.05, out=None, packing=None, seed: int = 1,
                          quiet: bool = False, plots: bool = True, timeout: float | None = None,
                          prepare_only: bool = False, **overrides) -> dict:
    """One uniaxial compression test in LIGGGHTS; returns tbbm.uniaxial.summarise's dict (+ engine keys).

    Same arguments as tbbm.uniaxial.run_uniaxial (np = MPI ranks instead of threads); overrides: any
    key of the YADE script's parameters the deck uses (strain_rate, stop_drop, max_strain, E_b, S_T, dt,
    damping, record_strain, ...). Output folder: default out/uniaxial_<case>_<size>_liggghts; the LIGGGHTS
    work files in <out>/liggghts/.
    """
    name = size if isinstance(size, str) else f"{size[0]}x{size[1]}"
    out = Path(out) if out else ROOT / "out" / f"uniaxial_{case}_{name}_liggghts"
    out.mkdir(parents=True, exist_ok=True)
    work = out / "liggghts"
    if work.exists():
        shutil.rmtree(work)
    t0 = time.time()
    pack_path = Path(packing) if packing else U.get_packing(size, seed=seed)
    params = make_params(case, pack_path, out, xi=xi, **overrides)
    info = prepare_inputs(params, work)
    (out / "params.json").write_text(json.dumps(params, indent=1, default=float))
    if not quiet:
        print(f"tbbm uniaxial (LIGGGHTS): case {case}, size {name}, {info['particles']} particles, "
              f"{info['bonds_expected']} bonds by eta, dt = {info['dt']:.4g} s (xi {xi} x dtCrit "
              f"{info['timestep']['dtCrit']:.4g}), np {np} -> {out}", file=sys.stderr, flush=True)
    if prepare_only:
        return {"out": str(out), "work": str(work), "info": info}
    wall = run_deck(work, np, quiet=quiet, timeout=timeout)
    run = convert_outputs(work, out, info, wall, np)
    summary = U.summarise(out, target=float(case))
    summary.update({"engine": "liggghts", "liggghts_np": int(np), "bonded_contact": run["bonded_contact"],
                    "bonds_expected": info["bonds_expected"], "steps_run": run["steps_run"],
                    "wall_seconds_total": time.time() - t0})
    if plots:
        summary["plots"] = U.plot_all(out, summary)
    (out / "summary.json").write_text(json.dumps(summary, indent=1, default=float))
    return summary


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m tbbm.liggghts_uniaxial", description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="48")
    ap.add_argument("--size", default="tiny")
    ap.add_argument("--np", type=int, default=1)
    ap.add_argument("--xi", type=float, default=0.05)
    ap.add_argument("--out")
    ap.add_argument("--packing")
    ap.add_argument("--strain-rate", dest="strain_rate", type=float)
    ap.add_argument("--max-strain", dest="max_strain", type=float)
    ap.add_argument("--prepare-only", action="store_true")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    if not launcher_built():
        print(f"LIGGGHTS launcher not built ({LAUNCHER}); run make -C liggghts_style", file=sys.stderr)
        return 4
    try:
        s = run_uniaxial_liggghts(a.case, a.size, np=a.np, xi=a.xi, out=a.out, packing=a.packing,
                                  prepare_only=a.prepare_only, strain_rate=a.strain_rate, max_strain=a.max_strain)
    except U.UniaxialError as err:
        print(f"tbbm uniaxial (LIGGGHTS): {err}", file=sys.stderr)
        return 3
    if a.prepare_only:
        print(f"inputs in {s['work']}")
        return 0
    print(U.format_summary(s).replace("in YADE", "in LIGGGHTS"))
    if a.json:
        print(json.dumps(s, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
