"""EN 1992-1-1 eqs 41-44 (tbbm.analysis.eurocode) against the numbers of tbbm-equations.md and Table 4."""
import math

import numpy as np
import pytest

from tbbm.analysis import eurocode as ec
@pytest.mark.parametrize("f_cm, per_mille", [(28, 1.967), (48, 2.324), (68, 2.589)])
def test_eps_c1_targets_use_the_target_strength(f_cm, per_mille):
    # Table 4's strain targets come out with f_cm = the case's target strength (28/48/68 MPa)
    assert ec.eps_c1(f_cm) * 1e3 == pytest.approx(per_mille, abs=5e-4)


def test_eps_c1_with_dem_strengths_does_not_give_table4():
    # with f_cm = the DEM strengths the deviations printed in Table 4 are not reproduced
    dev = ec.deviation(0.001969, ec.eps_c1(28.4))
    assert abs(dev - 0.1) > 0.2


def test_eps_c1_cap():
    assert ec.eps_c1(200.0) == pytest.approx(2.8e-3)
    assert ec.eps_c1(10.0) == pytest.approx(0.7 * 10 ** 0.31 * 1e-3)
    with pytest.raises(ValueError):
        ec.eps_c1(0.0)


@pytest.mark.parametrize("f_cm, e03, e13", [(28, 29.96, 31.01), (48, 35.22, 37.11), (68, 39.10, 41.68)])
def test_E_cm_both_exponents(f_cm, e03, e13):
    assert ec.E_cm(f_cm) == pytest.approx(e03, abs=0.01)
    assert ec.E_cm(f_cm, ec.EXPONENT_PAPER) == pytest.approx(e13, abs=0.01)
    assert ec.E_cm(10.0) == pytest.approx(22.0)


def test_table4_modulus_deviations_only_with_one_third():
    rows = ec.table4()
    for r in rows:
        p = ec.PAPER_CASES[r["target"]["f_cm"]]
        assert r["dev_Ec_pct_1/3"] == pytest.approx(p["dev_Ec"], abs=0.15)
        assert abs(r["dev_Ec_pct_0.3"] - p["dev_Ec"]) > 2.0
        assert r["dev_eps_c_pct"] == pytest.approx(p["dev_eps"], abs=0.05)
    # strength deviations: 1.1 and -0.3 exactly; 28.4 vs 28 gives 1.4 (the paper prints 1.6, from an unrounded fc')
    devs = [r["dev_fc_pct"] for r in rows]
    assert devs[1] == pytest.approx(1.1, abs=0.1) and devs[2] == pytest.approx(-0.3, abs=0.05)
    assert devs[0] == pytest.approx(1.43, abs=0.01)


@pytest.mark.parametrize("f_cm", [28.0, 48.0, 68.0])
@pytest.mark.parametrize("exponent", [ec.EXPONENT_CODE, ec.EXPONENT_PAPER])
def test_curve_peak_and_initial_slope(f_cm, exponent):
    e1 = ec.eps_c1(f_cm)
    assert ec.stress_ratio(e1, f_cm, exponent) == pytest.approx(1.0, rel=1e-12)
    assert ec.stress_ratio(0.0, f_cm, exponent) == 0.0
    # the curve has its maximum at eps_c1
    e = np.linspace(0.2 * e1, min(1.5 * e1, ec.eps_cu1(f_cm)), 2001)
    s = ec.stress_ratio(e, f_cm, exponent)
    assert e[np.nanargmax(s)] == pytest.approx(e1, rel=2e-3)
    # initial tangent: d(sigma)/d(eps) = k f_cm / eps_c1 = 1.05 E_cm
    h = 1e-9
    slope = ec.stress(h, f_cm, exponent) / h / 1e3
    assert slope == pytest.approx(1.05 * ec.E_cm(f_cm, exponent), rel=1e-5)
    # the secant through the point at 0.4 f_cm is E_cm within a few per cent (the code's intent)
    k = ec.k_factor(f_cm, exponent=exponent)
    assert k == pytest.approx(1.05 * ec.E_cm(f_cm, exponent) * 1e3 * e1 / f_cm)


def test_curve_domain():
    assert math.isnan(ec.stress_ratio(-1e-4, 48.0))
    assert math.isnan(ec.stress_ratio(ec.eps_cu1(48.0) * 1.01, 48.0))
    assert ec.eps_cu1(48.0) == pytest.approx(3.5e-3)
    assert ec.eps_cu1(68.0) == pytest.approx((2.8 + 27 * 0.3 ** 4) * 1e-3)
    e, s = ec.curve(48.0, n=50)
    assert len(e) == 50 and np.all(np.isfinite(s)) and s[0] == 0.0


def test_secant_at_failure_and_k():
    # eq 42: E_f = fc / eps_c; k = 1.05 E_cm / E_f
    Ef = ec.secant_modulus_at_failure(48.0, ec.eps_c1(48.0))
    assert ec.k_factor(48.0) == pytest.approx(1.05 * ec.E_cm(48.0) / Ef)
