"""The uniaxial compression test of the bonded concrete cylinder as a scene (Brown, Chen & Ooi 2014,
section 4; Tables 2 and 3): :func:`uniaxial_scene_text` writes it, every engine runs it.

The scene holds the specimen (a generated or given packing, trimmed flat at the platens), two
platens closing at the strain rate, the groups and records of the test (platen stress and strain,
the particle gauge, lateral strains of the middle and the whole height, broken bonds by mode) and
its stop rule. tbbm.analysis of the records gives fc', Ec(0.4), eps_c and nu_c.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tbbm.analysis import eurocode as ec
from tbbm.scene import packing as pk

#: the paper's particle radii (m), uniform in [R_MIN, R_MAX]
R_MIN, R_MAX = 1.15e-3, 2.71e-3


#: Table 2 of the paper (SI units), the keys the scene writer below reads.
TABLE2 = {
    "rho": 2700.0, "E_p": 70e9, "nu_p": 0.25, "mu_pp": 0.5, "mu_pg": 1.0, "mu_r_pp": 0.5, "mu_r_pg": 0.0,
    "e_pp": 0.5, "e_pg": 1e-4, "nu_b": 0.2, "S_C_factor": 5.0, "S_S_factor": 1.0, "cov_C": 0.0, "cov_T": 0.8,
    "cov_S": 0.8, "eta": 1.1, "lambda": 1.0,
    # eq 34's limits: "truncate" (default, docs/bond-algorithm.md section 5) or "clip"
    "strength_limit": "truncate",
}

#: Table 3: target f_c' (MPa) -> E_b, S_T (Pa).
TABLE3 = {t: {"E_b": c["E_b"], "S_T": c["S_T"]} for t, c in ec.PAPER_CASES.items()}

LOADING = {"strain_rate": 1.0, "damping": 0.5, "xi": 0.05}


def specimen_size(size) -> tuple[float, float]:
    """(D, H) in m for a size name of ``tbbm.scene.packing.SPECIMEN_SIZES`` or a (D, H) pair."""
    if isinstance(size, (tuple, list)):
        return float(size[0]), float(size[1])
    try:
        return pk.SPECIMEN_SIZES[size]
    except KeyError:
        raise ValueError(f"size {size!r}: one of {sorted(pk.SPECIMEN_SIZES)} or (D, H)") from None


def get_packing(size="tiny", seed: int = 1, porosity: float = 0.37, quiet: bool = True):
    """Path of the cached packing CSV of a specimen size (``tbbm.scene.packing.cached_cylinder_packing``);
    unless quiet, says so when it has to be generated (the paper size takes about 1.5 min) and shows
    the generator's progress."""
    D, H = specimen_size(size)
    target = pk.cached_packing_path(D, H, R_MIN, R_MAX, porosity, seed)
    if not quiet and not target.exists():
        print(f"tbbm uniaxial: generating the {size} packing (seed {seed}, porosity {porosity}; cached in {target.parent})",
              flush=True)
    progress = None if quiet else (lambda m: print("  packing: " + m, flush=True))
    _pos, _rad, _meta, path = pk.cached_cylinder_packing(D, H, R_MIN, R_MAX, porosity=porosity, seed=seed,
                                                              progress=progress)
    return Path(path)


def case_parameters(case) -> dict:
    """E_b, S_T of a Table 3 case (28, 48, 68), or of an interpolated/extrapolated target strength."""
    t = float(case)
    if int(t) in TABLE3 and t == int(t):
        return dict(TABLE3[int(t)])
    xs = sorted(TABLE3)
    Eb = np.interp(t, xs, [TABLE3[x]["E_b"] for x in xs], left=None, right=None)
    St = np.interp(t, xs, [TABLE3[x]["S_T"] for x in xs])
    if t < xs[0] or t > xs[-1]:  # linear extrapolation from the nearest two cases
        a, b = (xs[0], xs[1]) if t < xs[0] else (xs[-2], xs[-1])
        f = (t - a) / (b - a)
        Eb = TABLE3[a]["E_b"] + f * (TABLE3[b]["E_b"] - TABLE3[a]["E_b"])
        St = TABLE3[a]["S_T"] + f * (TABLE3[b]["S_T"] - TABLE3[a]["S_T"])
    return {"E_b": float(Eb), "S_T": float(St)}


#: The test's stop rule and recording: stop 0.7 below the peak, or at
#: 1.5x the strain at peak once 5 % below it, beyond 3e-4 of strain; at most 2 % strain; a row every
#: 1e-5 of strain.
STOP = {"drop": 0.7, "strain_factor": 1.5, "min_strain": 3e-4, "max_strain": 0.02}
RECORD_STRAIN = 1e-5


def specimen_tables(p: dict) -> dict:
    """The scene tables of the bonded specimen from Table 2 and 3 keys (TABLE2 with E_b, S_T): "bond" (the
    [bond] section, bonds by eta), "particle_material" and "platen" (a wall's contact keys)."""
    return {
        "bond": {"young": p["E_b"], "poisson": p["nu_b"], "radius_multiplier": p["lambda"],
                 "contact_radius_multiplier": p["eta"], "tensile_strength": p["S_T"],
                 "compressive_strength": p["S_C_factor"] * p["S_T"], "shear_strength": p["S_S_factor"] * p["S_T"],
                 "strength_cov": [p["cov_C"], p["cov_T"], p["cov_S"]], "strength_limit": p["strength_limit"]},
        "particle_material": {"density": p["rho"], "young": p["E_p"], "poisson": p["nu_p"], "friction": p["mu_pp"],
                              "rolling_friction": p["mu_r_pp"], "restitution": p["e_pp"]},
        # the paper gives the platens no elastic constants: the particles' (as the YADE script did)
        "platen": {"young": p["E_p"], "poisson": p["nu_p"], "friction": p["mu_pg"], "restitution": p["e_pg"]},
    }


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, float) and math.isinf(value):
        return '"inf"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(value)


def _table(header: str, values: dict) -> list[str]:
    return [header] + [f"{k} = {_toml(v)}" for k, v in values.items()] + [""]


def uniaxial_scene_text(case=48, size: str = "tiny", packing_file: str | None = None, diameter: float | None = None,
                        xi: float | None = None, strain_rate: float | None = None, damping: float | None = None,
                        seed: int = 1, packing_seed: int = 1, strength_limit: str | None = None, stop: dict | None = None,
                        record_strain: float = RECORD_STRAIN, E_b: float | None = None, S_T: float | None = None,
                        expect: list | None = None, table2: dict | None = None,
                        snapshot_strains: list | None = None) -> str:
    """The TOML text of one compression test. case: a Table 3 target strength (28, 48, 68) or any target
    (E_b, S_T interpolated); size: a generated cylinder ("tiny" ... "paper") unless packing_file (then
    diameter, m, is needed for the stress area); table2: Table 2 keys (cov_T, S_C_factor, lambda, ...);
    snapshot_strains: platen strains at which every particle's position is written (VTK; the start is
    always written); the other keys override Table 3 and the loading."""
    p = dict(TABLE2)
    for key, value in (table2 or {}).items():
        if key not in p:
            raise ValueError(f"{key} = {value!r}: not a Table 2 parameter (known: {', '.join(p)})")
        p[key] = value
    p.update(LOADING)
    p.update(case_parameters(case))
    for key, value in (("xi", xi), ("strain_rate", strain_rate), ("damping", damping),
                       ("strength_limit", strength_limit), ("E_b", E_b), ("S_T", S_T)):
        if value is not None:
            p[key] = value
    rules = dict(STOP, **(stop or {}))
    if packing_file is None:
        diameter = pk.SPECIMEN_SIZES[size][0]
        packing = {"cylinder": size, "seed": packing_seed, "porosity": 0.37, "seating": "trim"}
    else:
        if diameter is None:
            raise ValueError("packing_file needs the specimen diameter (m) for the stress area")
        packing = {"file": packing_file, "seating": "trim"}
    area = math.pi * diameter ** 2 / 4.0
    rate = float(p["strain_rate"])
    platen = specimen_tables(p)["platen"]
    lines = [f"# Uniaxial compression of the bonded concrete cylinder, case {case} (Brown, Chen & Ooi 2014, section 4):",
             f"# Table 2 with Table 3's E_b, S_T; {size} specimen{'' if packing_file is None else f' ({packing_file})'}, D = {diameter} m.",
             "# Written by tbbm.cases.uniaxial.uniaxial_scene_text; run: tbbm run THIS.toml --engine reference|yade|liggghts",
             ""]
    lines += _table("[simulation]", {"duration": rules["max_strain"] / rate, "dt": "auto", "dt_safety": p["xi"],
                                     "damping": p["damping"], "seed": seed, "contacts": "on"})
    tables = specimen_tables(p)
    lines += _table("[bond]", tables["bond"])
    lines += _table("[particle_material]", tables["particle_material"])
    lines += _table("[packing]", packing)
    lines += ["# the platens: touching the trimmed ends, each closing at half the strain rate"]
    lines += _table("[[walls]]", {"name": "bottom", "normal": "+z", "closing_rate": rate, **platen})
    lines += _table("[[walls]]", {"name": "top", "normal": "-z", "closing_rate": rate, **platen})
    lines += ["# gauge slabs (an extensometer on the particles), the middle half and the outer shell (2 r_max)"]
    for name, between, shell in (("gauge_low", [0.2, 0.3], 0.0), ("gauge_high", [0.7, 0.8], 0.0),
                                 ("middle", [0.25, 0.75], 0.0), ("middle_shell", [0.25, 0.75], 2.0),
                                 ("shell", [0.0, 1.0], 2.0)):
        lines += _table("[[groups]]", {"name": name, "axis": "z", "between": between, "outer_shell": shell})
    records = [
        {"name": "strain", "kind": "wall_strain", "walls": ["bottom", "top"]},
        {"name": "stress", "kind": "wall_stress", "walls": ["top", "bottom"], "area": area},
        {"name": "stress_top", "kind": "wall_stress", "wall": "top", "area": area},
        {"name": "stress_bottom", "kind": "wall_stress", "wall": "bottom", "area": area},
        {"name": "eps_lat", "kind": "lateral_strain", "group": "middle_shell"},
        {"name": "eps_lat_fit", "kind": "lateral_strain_fit", "group": "middle"},
        {"name": "broken", "kind": "broken_bonds"},
        {"name": "broken_tensile", "kind": "broken_bonds", "mode": "tensile"},
        {"name": "broken_compressive", "kind": "broken_bonds", "mode": "compressive"},
        {"name": "broken_shear", "kind": "broken_bonds", "mode": "shear"},
        {"name": "platen_contacts", "kind": "wall_contacts", "walls": ["bottom", "top"]},
        {"name": "gap", "kind": "wall_gap", "walls": ["bottom", "top"]},
        {"name": "strain_gauge", "kind": "group_strain", "groups": ["gauge_low", "gauge_high"]},
        {"name": "eps_lat_full", "kind": "lateral_strain", "group": "shell"},
    ]
    for r in records:
        lines += _table("[[records]]", r)
    output = {"every": 100000, "record_every_strain": record_strain, "record_strain": "strain"}
    if snapshot_strains:  # the platens close at a constant rate: the strain is rate x time from the start
        output["snapshots"] = [float(s) / rate for s in snapshot_strains if s > 0]
    lines += _table("[output]", output)
    lines += _table("[stop]", {"stress": "stress", "strain": "strain", **rules})
    for e in expect or []:
        lines += _table("[[expect]]", e)
    return "\n".join(lines).rstrip() + "\n"
