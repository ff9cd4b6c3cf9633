"""EN 1992-1-1:2004 (Eurocode 2) relations for concrete in uniaxial compression, as used by
Brown, Chen & Ooi (2014), eqs 41-44, and the paper's Table 4 comparison.

Units: stresses and strengths in MPa, moduli in GPa, strains dimensionless (compression positive).

* eq 41 (EN 1992-1-1 eq 3.14): sigma_c / f_cm = (k eta - eta^2) / (1 + (k - 2) eta),
  eta = eps_c / eps_c1, k = 1.05 E_cm eps_c1 / f_cm;
* eq 42: E_f = f_c' / eps_c (secant modulus at failure; k = 1.05 E_cm / E_f);
* eq 43 (Table 3.1): E_cm = 22 (f_cm / 10)^0.3 GPa. The paper prints the exponent as 1/3 (or its
  text lost the digits); its Table 4 modulus deviations (-40.4, -27.6, -20.7 %) come out only with
  1/3 (31.0, 37.1, 41.7 GPa). Both are reported: ``EXPONENT_CODE`` = 0.3 and ``EXPONENT_PAPER`` = 1/3;
* eq 44 (Table 3.1): eps_c1 = 0.7 f_cm^0.31 per mille <= 2.8 per mille;
* eps_cu1 (Table 3.1, end of the curve): 3.5 per mille for f_ck < 50 MPa, otherwise
  2.8 + 27 ((98 - f_cm) / 100)^4 per mille, f_ck = f_cm - 8 MPa.

Which strength goes in: Table 4's targets are reproduced with f_cm = the *target* strength of the case
(28, 48, 68 MPa): eps_c1 = 1.967, 2.324, 2.589 per mille; DEM eps_c 0.001969 / 0.002320 / 0.002586 then
deviate +0.1 / -0.2 / -0.1 % as printed. With f_cm = the DEM strengths (28.4, 48.5, 67.8) the strain
deviations would be -0.3 / -0.5 / +0.0 %, which is not what the table shows.
"""
from __future__ import annotations

import math
from typing import Iterable

import numpy as np

EXPONENT_CODE = 0.3
EXPONENT_PAPER = 1.0 / 3.0

#: Brown, Chen & Ooi (2014) Table 3 (bond parameters) and Table 4 (DEM results), by target strength.
PAPER_CASES = {
    28: {"E_b": 28e9, "S_T": 60e6, "fc_mpa": 28.4, "Ec_gpa": 18.5, "eps_c": 0.001969, "nu_c": 0.193,
         "dev_fc": 1.6, "dev_Ec": -40.4, "dev_eps": 0.1},
    48: {"E_b": 40e9, "S_T": 105e6, "fc_mpa": 48.5, "Ec_gpa": 26.9, "eps_c": 0.002320, "nu_c": 0.191,
         "dev_fc": 1.1, "dev_Ec": -27.6, "dev_eps": -0.2},
    68: {"E_b": 50e9, "S_T": 150e6, "fc_mpa": 67.8, "Ec_gpa": 33.1, "eps_c": 0.002586, "nu_c": 0.193,
         "dev_fc": -0.3, "dev_Ec": -20.7, "dev_eps": -0.1},
}


def eps_c1(f_cm: float) -> float:
    """Strain at peak stress (eq 44): 0.7 f_cm^0.31 per mille, at most 2.8 per mille (returned as a strain)."""
    if not f_cm > 0:
        raise ValueError(f"f_cm = {f_cm!r} MPa: must be > 0")
    return min(0.7 * f_cm ** 0.31, 2.8) * 1e-3


def eps_cu1(f_cm: float) -> float:
    """Nominal ultimate strain (EN 1992-1-1 Table 3.1), as a strain."""
    f_ck = f_cm - 8.0
    if f_ck < 50.0:
        return 3.5e-3
    return (2.8 + 27.0 * ((98.0 - f_cm) / 100.0) ** 4) * 1e-3


def E_cm(f_cm: float, exponent: float = EXPONENT_CODE) -> float:
    """Secant modulus (eq 43) in GPa: 22 (f_cm/10)^exponent; exponent 0.3 (code) or 1/3 (paper's print)."""
    if not f_cm > 0:
        raise ValueError(f"f_cm = {f_cm!r} MPa: must be > 0")
    return 22.0 * (f_cm / 10.0) ** exponent


def k_factor(f_cm: float, E_cm_gpa: float | None = None, eps1: float | None = None, exponent: float = EXPONENT_CODE) -> float:
    """k = 1.05 E_cm eps_c1 / f_cm (= 1.05 E_cm / E_f with E_f = f_cm / eps_c1, eq 42)."""
    E = E_cm(f_cm, exponent) if E_cm_gpa is None else E_cm_gpa
    e1 = eps_c1(f_cm) if eps1 is None else eps1
    return 1.05 * E * 1e3 * e1 / f_cm


def secant_modulus_at_failure(fc_mpa: float, eps_c: float) -> float:
    """E_f = f_c' / eps_c (eq 42), GPa."""
    return fc_mpa / eps_c / 1e3


def stress_ratio(eps, f_cm: float, exponent: float = EXPONENT_CODE, k: float | None = None, eps1: float | None = None):
    """sigma_c / f_cm of eq 41 for strain(s) eps (compression positive). NaN beyond eps_cu1 and for eps < 0."""
    e1 = eps_c1(f_cm) if eps1 is None else eps1
    kk = k_factor(f_cm, eps1=e1, exponent=exponent) if k is None else k
    e = np.asarray(eps, dtype=float)
    eta = e / e1
    with np.errstate(divide="ignore", invalid="ignore"):
        r = (kk * eta - eta ** 2) / (1.0 + (kk - 2.0) * eta)
    r = np.where((e < 0) | (e > eps_cu1(f_cm) * (1 + 1e-12)), np.nan, r)
    return float(r) if np.ndim(r) == 0 else r


def stress(eps, f_cm: float, exponent: float = EXPONENT_CODE):
    """sigma_c (MPa) of eq 41."""
    return stress_ratio(eps, f_cm, exponent) * f_cm


def curve(f_cm: float, exponent: float = EXPONENT_CODE, n: int = 200, eps_max: float | None = None):
    """(eps, sigma_MPa) arrays of eq 41 from 0 to eps_cu1 (or eps_max)."""
    e_end = eps_cu1(f_cm) if eps_max is None else min(eps_max, eps_cu1(f_cm))
    e = np.linspace(0.0, e_end, n)
    return e, stress(e, f_cm, exponent)


def targets(fc_target: float) -> dict:
    """Eurocode targets for a target strength (f_cm = fc_target): both modulus exponents."""
    return {
        "f_cm": fc_target,
        "eps_c1": eps_c1(fc_target),
        "eps_cu1": eps_cu1(fc_target),
        "E_cm_gpa_0.3": E_cm(fc_target, EXPONENT_CODE),
        "E_cm_gpa_1/3": E_cm(fc_target, EXPONENT_PAPER),
        "k_0.3": k_factor(fc_target, exponent=EXPONENT_CODE),
        "k_1/3": k_factor(fc_target, exponent=EXPONENT_PAPER),
    }


def deviation(value: float, target: float) -> float:
    """Percentage deviation 100 (value - target) / target."""
    return 100.0 * (value - target) / target


def compare(fc_mpa: float, Ec_gpa: float, eps_c: float, fc_target: float) -> dict:
    """Table 4 comparison of DEM bulk properties with the Eurocode targets for fc_target (= f_cm)."""
    t = targets(fc_target)
    return {
        "target": t,
        "dev_fc_pct": deviation(fc_mpa, fc_target),
        "dev_eps_c_pct": deviation(eps_c, t["eps_c1"]),
        "dev_Ec_pct_0.3": deviation(Ec_gpa, t["E_cm_gpa_0.3"]),
        "dev_Ec_pct_1/3": deviation(Ec_gpa, t["E_cm_gpa_1/3"]),
    }


def table4(rows: Iterable[tuple[float, dict]] | None = None) -> list[dict]:
    """Table 4 recomputed: for (target, {fc_mpa, Ec_gpa, eps_c}) rows (default: the paper's DEM values)."""
    if rows is None:
        rows = [(t, c) for t, c in PAPER_CASES.items()]
    out = []
    for target, r in rows:
        c = compare(r["fc_mpa"], r["Ec_gpa"], r["eps_c"], target)
        out.append({"target": target, **{k: r[k] for k in ("fc_mpa", "Ec_gpa", "eps_c")}, **c})
    return out


def format_table4(rows: list[dict] | None = None) -> str:
    rows = table4() if rows is None else rows
    lines = ["target  fc' MPa (dev %)   Ec GPa (dev % exp 0.3 | 1/3)   eps_c (target, dev %)"]
    for r in rows:
        t = r["target"]
        lines.append(f"{t['f_cm']:6.0f}  {r['fc_mpa']:6.2f} ({r['dev_fc_pct']:+5.1f})   "
                     f"{r['Ec_gpa']:6.2f} ({r['dev_Ec_pct_0.3']:+6.1f} | {r['dev_Ec_pct_1/3']:+6.1f})   "
                     f"{r['eps_c']:.6f} ({t['eps_c1']:.6f}, {r['dev_eps_c_pct']:+5.2f})")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(format_table4())
