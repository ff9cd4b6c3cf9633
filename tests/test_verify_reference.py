"""The paper's verification cases on the reference engine (Brown, Chen & Ooi 2014, section 4)."""
from __future__ import annotations

import pytest

import tbbm.reference.engine as reference
from tbbm.cases import verify
@pytest.mark.parametrize("n", [3, 5, 17, 31])
def test_beam_static_reproduces_table_1(n):
    """Table 1 within 1e-4 mm. The DEM values sit below linear theory (28.7169 mm) because the bond
    frame follows the particles (geometric non-linearity); the static run stops at an unbalanced
    force ratio of 1e-8, measured to leave the deflection within 1e-5 mm of converged."""
    result = verify.verify_beam_static(reference, n)
    assert result["status"] == "static"
    assert result["deflection_mm"] == pytest.approx(verify.PAPER_TABLE1_MM[n], abs=1e-4)


def test_beam_static_small_load_approaches_linear_theory():
    """With the load scaled down 1000 times the rotations are negligible: eq 35, 28.7169 mm, within
    1e-4 mm (the geometric effect scales with the load squared: ~2e-3 mm x 1e-3)."""
    result = verify.verify_beam_static(reference, 5, load_scale=1e-3)
    assert result["deflection_mm"] == pytest.approx(verify.beam_theory_deflection() * 1e3, abs=1e-4)
    assert verify.beam_theory_deflection() * 1e3 == pytest.approx(28.7169, abs=1e-4)


def test_beam_vibration_frequency():
    """9.392 Hz (eqs 36-37) within 0.2 %; the support particles' rotary inertia and the ~10 mm
    amplitude shift it by ~2e-4 relative."""
    result = verify.verify_beam_vibration(reference)
    assert verify.beam_theory_frequency() == pytest.approx(9.392, abs=5e-4)
    assert result["frequency_hz"] == pytest.approx(9.392, rel=2e-3)
    assert result["release_mm"] == pytest.approx(10.0, abs=0.01)


def test_single_bond_against_closed_forms():
    """28 directions (26 cube neighbours, 1e-9 rad off +Z and -Z) x 5 load cases; one increment
    in the creation frame is the linear element's response, so round-off is the tolerance (1e-9)."""
    result = verify.verify_single_bond(reference)
    assert result["directions"] == 28
    assert result["max_rel_error_closed_form"] < 1e-9
    assert result["max_rel_net_force"] < 1e-9
    assert result["max_rel_net_moment"] < 1e-9
    assert result["K_asymmetry"] < 1e-9
    assert result["K_zero_eigenvalues"] == 6
