"""The uniaxial compression test in LIGGGHTS (liggghts_style/examples/in.uniaxial, tbbm.liggghts_uniaxial)
against the YADE run (scripts/uniaxial_compression.py) on the tiny specimen, case 48, xi = 0.3.

Both engines run the same model: same packing, bonds (880, same ids and seeded strengths), same dt (the
plugin's dtCrit, xi = 0.3), the core's bond law, the core's Hertz-Mindlin contacts with rolling resistance
(none on intact bonded pairs: fix tbbm/contacts in LIGGGHTS, the plugin in YADE), and the same
particle-platen law with the paper's restitution 1e-4 (the core's tbbm::PlaneContact in fix tbbm/plane,
YADE's Mindlin law on its Walls). What is left is round-off: the engines sum forces in different orders and
YADE's hertzian wall has R* = r (1 - 1e-8); a bond near its strength can then break a few steps earlier in
one engine, and from there the runs drift apart as any two DEM runs do.

Measured (default truncated strengths): the platen stress agrees within 0.018 % at every recorded strain
up to 0.4 fc' (before this model: 22 % at the first samples, from the platen restitution 0.051 LIGGGHTS
needed, and 1.2 % above 0.02 fc', from the Hertz force its pair style added on intact bonded pairs that
overlap and its CDT rolling resistance); within 0.035 % up to 0.5 eps_c and 0.31 % up to 0.7 eps_c (platen
strain, stress > 0.1 fc'); then the failure cascades happen at slightly different strains: fc' -2.9 %,
Ec(0.4) -0.01 % (platen -0.7 %), eps_c -5.5 % (platen -2.8 %), nu_c -0.3 %. That is YADE's own sensitivity:
YADE against YADE with dt changed by 1e-10 (relative) differs by 0.004 % up to 0.4 fc' and by fc' -3.1 %,
Ec -0.00 % (platen -0.7 %), eps_c -5.0 %, nu_c -0.3 % (with clipped strengths: 0.86 % up to 0.4 fc' and
fc' +6.3 %, where LIGGGHTS differs by 0.87 % and +5.9 %).
MPI: np 2 gives the np 1 curve bit for bit (fix tbbm/contacts and fix bond/timoshenko sum each atom's loads
in an order independent of the processor split).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from tbbm import liggghts_uniaxial as L
from tbbm import uniaxial as U

pytestmark = [pytest.mark.liggghts, pytest.mark.yade, pytest.mark.slow]

#: platen stress up to 0.4 fc': the acceptance bound of issue #12 item 6. Measured 0.018 % (YADE's own
#: drift under a 1e-10 change of dt: 0.004 %; with clipped strengths 0.86 %), so the bound leaves room for
#: round-off on other machines, and it is still below each of the former model differences it must exclude
#: (1.2 % from the pair style's force on intact bonded pairs, 22 % at the first samples from e_pg = 0.051)
STRESS_TOL_04 = 0.01
#: bulk properties after localisation (chaotic drift, see the module docstring): fc' measured -2.9 %
#: (YADE against itself: -3.1 %, +6.3 % with clipped strengths); Ec(0.4) -0.01 % (it moves with fc': the
#: secant at 0.4 fc'); nu_c -0.3 % (YADE against itself up to 1.4 %); eps_c -5.5 %: the tiny specimen's
#: peak sits on a plateau with two nearly equal maxima (docs/uniaxial.md), so a small drift may pick the
#: other one (-20 % in YADE alone with e_pg 0.051)
TOL = {"fc_mpa": 0.10, "Ec_gpa": 0.01, "eps_c": 0.25, "nu_c": 0.03}
#: the ascending branch (stress > 0.1 fc', platen strain): measured 0.035 % up to 0.5 eps_c, 0.31 % up to
#: 0.7 eps_c, where the failure cascades begin (YADE against itself, dt changed by 1e-10: 0.05 % and 0.09 %;
#: with clipped strengths 1.1 % and 1.2 %, LIGGGHTS against YADE 1.0 % and 2.6 %)
CURVE_TOL = {0.5: 0.005, 0.7: 0.02}
#: np 2 against np 1: the same forces bit for bit; only global sums (platen force over the ranks) round
MPI_TOL = 1e-12


def _needs_both():
    if not U.plugin_built():
        pytest.skip("YADE plugin not built (make -C yade_plugin)")
    if not L.launcher_built():
        pytest.skip("LIGGGHTS launcher not built (make -C liggghts_style)")


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    _needs_both()
    base = tmp_path_factory.mktemp("uniaxial")
    y = U.run_uniaxial(48, size="tiny", threads=1, xi=0.3, out=base / "yade", quiet=True, plots=False, timeout=240)
    g = L.run_uniaxial_liggghts(48, "tiny", np=1, xi=0.3, out=base / "liggghts", quiet=True, plots=False, timeout=240)
    return y, g, U.load_results(base / "yade")["curves"], U.load_results(base / "liggghts")["curves"]


@pytest.fixture(scope="module")
def clipped(tmp_path_factory):
    """The start of a run with clipped strengths (not the default): zero-strength bonds break in the first step."""
    _needs_both()
    base = tmp_path_factory.mktemp("uniaxial_clip")
    kw = dict(xi=0.3, quiet=True, plots=False, timeout=240, strength_limit="clip", max_strain=3e-4)
    y = U.run_uniaxial(48, size="tiny", threads=1, out=base / "yade", **kw)
    g = L.run_uniaxial_liggghts(48, "tiny", np=1, out=base / "liggghts", **kw)
    return y, g, U.load_results(base / "yade")["curves"], U.load_results(base / "liggghts")["curves"]


def _upto_04(y, cy):
    """Indices of YADE's recorded samples from the first step to the first one at or above 0.4 fc'."""
    s = np.asarray(cy["stress"], float)
    k = int(np.argmax(s >= 0.4 * y["fc_mpa"] * 1e6))
    return np.arange(1, k + 1)


def test_same_specimen_and_time_step(both):
    y, g, _, _ = both
    assert g["particles"] == y["particles"]
    assert g["bonds"] == y["bonds"]
    assert g["porosity"] == pytest.approx(y["porosity"], rel=1e-12)
    assert g["dt"] == pytest.approx(y["dt"], rel=1e-9)          # same critical step, same xi
    assert g["dt_crit"] == pytest.approx(y["dt_crit"], rel=1e-9)


def test_zero_strength_bonds_identical(clipped):
    """Same seeded strengths: the same zero-strength bonds break unloaded in both engines, counted
    apart from the failures (none in the broken columns at the first records)."""
    y, g, cy, cg = clipped
    assert y["zero_strength_bonds"] == g["zero_strength_bonds"] > 0
    assert int(cy["broken"][1]) == int(cg["broken"][1]) == 0

    def zero_pairs(run_out):
        b = U.load_results(run_out)["broken"]
        z = b["zero_strength"] == 1
        return sorted(zip(b["id1"][z].tolist(), b["id2"][z].tolist()))
    assert zero_pairs(y["out"]) == zero_pairs(g["out"])


def test_platen_stress_agrees_within_1_percent_up_to_0_4_fc(both):
    """Every recorded sample up to 0.4 fc' (the same steps in both engines: same dt and sampling)."""
    y, _, cy, cg = both
    idx = _upto_04(y, cy)
    assert len(idx) > 100
    ey, eg = np.asarray(cy["strain"], float), np.asarray(cg["strain"], float)
    # same strains: YADE's from the gap of its incrementally moved walls, which rounds at ~1e-12
    assert np.max(np.abs(eg[idx] - ey[idx])) <= 1e-10
    sy, sg = np.asarray(cy["stress"], float)[idx], np.asarray(cg["stress"], float)[idx]
    rel = np.abs(sg / sy - 1)
    k = int(np.argmax(rel))
    assert rel[k] <= STRESS_TOL_04, f"stress {sg[k]:.6g} Pa (LIGGGHTS) vs {sy[k]:.6g} Pa (YADE) at strain {ey[idx[k]]:.5g}"


def test_bulk_properties_agree(both):
    y, g, _, _ = both
    for k, tol in TOL.items():
        assert math.isfinite(g[k]) and g[k] > 0, k
        assert abs(g[k] / y[k] - 1) <= tol, f"{k}: LIGGGHTS {g[k]:.5g} vs YADE {y[k]:.5g} (tol {tol:.0%})"


@pytest.mark.parametrize("upto", sorted(CURVE_TOL))
def test_ascending_branch_agrees(both, upto):
    y, _, cy, cg = both
    e = np.linspace(0, upto * y.get("eps_c_platen", y["eps_c"]), 200)[1:]  # the curves' strain is the platen one
    sy = np.interp(e, cy["strain"], cy["stress"])
    sg = np.interp(e, cg["strain"], cg["stress"])
    sel = sy > 0.1 * y["fc_mpa"] * 1e6
    worst = float(np.max(np.abs(sg[sel] / sy[sel] - 1)))
    assert worst <= CURVE_TOL[upto], f"largest stress difference {worst:.3%} below {upto} eps_c"


def test_summary_keys_and_no_contact_on_intact_bonds(both):
    y, g, _, _ = both
    for k in ("fc_mpa", "Ec_gpa", "eps_c", "nu_c", "particles", "bonds", "porosity", "broken_by_mode", "wall_seconds"):
        assert k in g
    assert set(g["broken_by_mode"]) == set(y["broken_by_mode"])
    rows = [r for r in g["bonded_contact"] if 0 < r["strain"] <= g.get("eps_c_platen", g["eps_c"])]
    assert len(rows) >= 2
    # fix tbbm/contacts skips intact bonded pairs: no contact, no force on them in any snapshot ...
    assert all(r["bonded_contacts"] == 0 and r["Fn_bonded_sum"] == 0 for r in g["bonded_contact"])
    # ... though many of them overlap (what a granular pair style pushed on), and broken bonds do touch
    assert max(r["intact_bonded_overlapping"] for r in rows) > 50
    assert max(r["broken_bond_contacts"] for r in rows) > 0


def test_mpi_two_ranks_equal_serial(both, tmp_path):
    """np 2 up to past 0.4 fc': the np 1 run's curve (bonds and contacts cross the processor boundary)."""
    y, g, _, cg = both
    p = L.run_uniaxial_liggghts(48, "tiny", np=2, xi=0.3, out=tmp_path / "np2", quiet=True, plots=False, timeout=240,
                                max_strain=0.0022)
    assert p["liggghts_np"] == 2
    c2 = U.load_results(tmp_path / "np2")["curves"]
    log = (tmp_path / "np2" / "liggghts" / "liggghts_stdout.txt").read_text(errors="replace")
    assert int(log.split("bonds created")[1].split("),")[1].split()[0]) > 0  # bonds across the processors
    n = len(c2["stress"])
    assert np.max(c2["stress"]) >= 0.4 * y["fc_mpa"] * 1e6
    s1, s2 = np.asarray(cg["stress"], float)[1:n], np.asarray(c2["stress"], float)[1:n]
    assert np.max(np.abs(s2 / s1 - 1)) <= MPI_TOL
    assert np.array_equal(np.asarray(cg["broken"])[:n], np.asarray(c2["broken"]))
