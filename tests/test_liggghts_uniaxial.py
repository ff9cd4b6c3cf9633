"""The uniaxial compression test in LIGGGHTS (liggghts_style/examples/in.uniaxial, tbbm.liggghts_uniaxial)
against the YADE run (scripts/uniaxial_compression.py) on the tiny specimen, case 48, xi = 0.3.

Tolerances (measured, see the report / module docstring of tbbm.liggghts_uniaxial):
* same model up to the contact laws: same packing, bonds (880, same ids and seeded strengths: 85
  zero-strength bonds break in the first step in both), same dt (the plugin's dtCrit, xi = 0.3);
* the ascending branch up to 0.7 eps_c agrees within 0.5 % below 0.002 strain and 2.5 % below 0.0045
  (LIGGGHTS stiffer: the Hertz force it adds on intact bonded pairs that overlap, about 1 % of the bond
  compression at 0.0037, and its particle-platen restitution 0.051 instead of 1e-4: LIGGGHTS refuses
  e <= 0.05) -> Ec(0.4) within 3 %, the curve (stress > 0.1 fc') within 3 % up to 0.5 eps_c and within
  7 % up to 0.7 eps_c (from 0.0038 strain the failure cascades give transient ~1 MPa dips, 3-5 %, at
  slightly different strains in the two engines);
* the peak of the tiny specimen sits on a plateau with two nearly equal maxima (docs/uniaxial.md), so
  after localisation the runs depart: YADE itself with e_pg 0.051 instead of 1e-4 moves fc' by -6 %
  and eps_c by -20 % (the other maximum). fc' within 10 %, eps_c within 25 %, nu_c within 10 %.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tbbm import liggghts_uniaxial as L
from tbbm import uniaxial as U

pytestmark = [pytest.mark.liggghts, pytest.mark.yade, pytest.mark.slow]

TOL = {"fc_mpa": 0.10, "Ec_gpa": 0.03, "eps_c": 0.25, "nu_c": 0.10}
CURVE_TOL = 0.03       # up to 0.5 eps_c (measured 1.5 %)
CURVE_TOL_LATE = 0.07  # up to 0.7 eps_c: bond-failure cascades give ~1 MPa dips at slightly different strains (measured 5.1 %)


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    if not U.plugin_built():
        pytest.skip("YADE plugin not built (make -C yade_plugin)")
    if not L.launcher_built():
        pytest.skip("LIGGGHTS launcher not built (make -C liggghts_style)")
    base = tmp_path_factory.mktemp("uniaxial")
    # clipped strengths (not the default): the zero-strength bonds give a first-step failure count to compare
    y = U.run_uniaxial(48, size="tiny", threads=1, xi=0.3, out=base / "yade", quiet=True, plots=False, timeout=240,
                       strength_limit="clip")
    g = L.run_uniaxial_liggghts(48, "tiny", np=1, xi=0.3, out=base / "liggghts", quiet=True, plots=False, timeout=240,
                                strength_limit="clip")
    return y, g, U.load_results(base / "yade")["curves"], U.load_results(base / "liggghts")["curves"]


def test_same_specimen_and_time_step(both):
    y, g, _, _ = both
    assert g["particles"] == y["particles"]
    assert g["bonds"] == y["bonds"]
    assert g["porosity"] == pytest.approx(y["porosity"], rel=1e-12)
    assert g["dt"] == pytest.approx(y["dt"], rel=1e-9)          # same critical step, same xi
    assert g["dt_crit"] == pytest.approx(y["dt_crit"], rel=1e-9)


def test_zero_strength_bonds_identical(both):
    """Same seeded strengths: the same zero-strength bonds break unloaded in both engines, counted
    apart from the failures (none in the broken columns at the first records)."""
    y, g, cy, cg = both
    assert y["zero_strength_bonds"] == g["zero_strength_bonds"] > 0
    assert int(cy["broken"][1]) == int(cg["broken"][1]) == 0

    def zero_pairs(run_out):
        b = U.load_results(run_out)["broken"]
        z = b["zero_strength"] == 1
        return sorted(zip(b["id1"][z].tolist(), b["id2"][z].tolist()))
    assert zero_pairs(y["out"]) == zero_pairs(g["out"])


def test_bulk_properties_agree(both):
    y, g, _, _ = both
    for k, tol in TOL.items():
        assert math.isfinite(g[k]) and g[k] > 0, k
        assert abs(g[k] / y[k] - 1) <= tol, f"{k}: LIGGGHTS {g[k]:.5g} vs YADE {y[k]:.5g} (tol {tol:.0%})"


@pytest.mark.parametrize("upto, tol", [(0.5, CURVE_TOL), (0.7, CURVE_TOL_LATE)])
def test_ascending_branch_agrees(both, upto, tol):
    y, _, cy, cg = both
    e = np.linspace(0, upto * y["eps_c"], 200)[1:]
    sy = np.interp(e, cy["strain"], cy["stress"])
    sg = np.interp(e, cg["strain"], cg["stress"])
    sel = sy > 0.1 * y["fc_mpa"] * 1e6
    worst = float(np.max(np.abs(sg[sel] / sy[sel] - 1)))
    assert worst <= tol, f"largest stress difference {worst:.3%} below {upto} eps_c"


def test_summary_keys_and_bonded_contact_measure(both):
    y, g, _, _ = both
    for k in ("fc_mpa", "Ec_gpa", "eps_c", "nu_c", "particles", "bonds", "porosity", "broken_by_mode", "wall_seconds"):
        assert k in g
    assert set(g["broken_by_mode"]) == set(y["broken_by_mode"])
    rows = [r for r in g["bonded_contact"] if 0 < r["strain"] <= 0.7 * g["eps_c"]]
    assert rows
    # the Hertz force LIGGGHTS adds on intact bonded pairs stays a small fraction of the bond compression
    assert max(r["hertz_over_bond_compression"] for r in rows) < 0.05
