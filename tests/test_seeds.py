"""tbbm.studies.seeds: the spread over strength seeds and packings, and the committed seed table reproduces."""
from pathlib import Path

import pytest

from tbbm.studies import seeds

ROOT = Path(__file__).resolve().parents[1]
COMMITTED = ROOT / "validation" / "results" / "seeds" / "seeds.csv"


def _row(case, size, s, p, fc):
    return {"case": case, "size": size, "strength_seed": s, "packing_seed": p, "engine": "yade", "threads": 1,
            "fc_mpa": fc, "Ec_gpa": 20.0 + s, "eps_c": 0.002, "nu_c": 0.2, "band_inclination_deg": 10.0 * s,
            "band_shape": "plane"}


def test_spread_groups_strength_seeds_and_packings_apart(tmp_path):
    rows = [_row(48, "medium", s, 1, 40.0 + s) for s in (1, 2, 3)] + [_row(48, "medium", 1, p, 50.0 + p) for p in (2, 3)]
    merged = seeds.write(rows, tmp_path)
    assert len(merged) == 5
    by = {r["varied"]: r for r in seeds.spread(merged)}
    # strength seeds on packing 1: fc 41, 42, 43 -> mean 42, sd 1 (ddof 1); packings at seed 1: 41, 52, 53
    assert by["strength"]["runs"] == 3 and by["strength"]["fc_mpa_mean"] == pytest.approx(42.0)
    assert by["strength"]["fc_mpa_sd"] == pytest.approx(1.0) and by["strength"]["fc_mpa_max"] == 43.0
    assert by["packing"]["runs"] == 3 and by["packing"]["fc_mpa_min"] == 41.0
    # a rerun of one row replaces it, other sizes' rows stay
    again = seeds.write([_row(48, "medium", 2, 1, 99.0), _row(28, "tiny", 1, 1, 30.0)], tmp_path)
    assert len(again) == 6 and [r["size"] for r in again][0] == "tiny"
    assert [r["fc_mpa"] for r in again if r["strength_seed"] == 2 and r["size"] == "medium"] == [99.0]
    assert "| medium | 48 | strength | 3 |" in (tmp_path / "seeds.md").read_text()
    assert (tmp_path / "seeds-medium.png").is_file()


def test_the_runs_are_the_two_spreads_not_the_cross_product():
    """5 strength seeds and 3 packings: 5 runs on packing 1 and 2 more packings at strength seed 1, each
    pair once: the 7 rows the spreads read (the cross product would run 8 that neither reads)."""
    pairs = seeds.seed_pairs(range(1, 6), range(1, 4))
    assert pairs == [(1, 1), (2, 1), (3, 1), (4, 1), (5, 1), (1, 2), (1, 3)]
    assert seeds.seed_pairs([4], [2]) == [(4, 2)]


@pytest.mark.yade
@pytest.mark.skipif(not COMMITTED.is_file(), reason="no committed seed table")
def test_a_committed_tiny_row_reproduces(tmp_path):
    """One tiny row of the committed validation/results/seeds/seeds.csv run again gives its stored values:
    same committed packing, seeds and settings, YADE on one thread, whose run is the same bits on any
    x86-64 machine (the core has no FMA); the CSV keeps 6 significant digits, so 1e-5 relative."""
    from tbbm.studies.uniaxial import plugin_built

    if not plugin_built():
        pytest.skip("TBBM YADE plugin not built")
    stored = [r for r in seeds.read_rows(COMMITTED) if r["size"] == "tiny" and r["engine"] == "yade"]
    assert stored, "the committed seed table has no tiny YADE rows to reproduce"
    r = max(stored, key=lambda r: (r["strength_seed"], -r["case"]))  # a seed other than 1 when there is one
    got = seeds.run_seeds(tmp_path, [r["case"]], [r["strength_seed"]], [r["packing_seed"]], size="tiny",
                          engine="yade", threads=r["threads"])[0]
    for q in ("fc_mpa", "Ec_gpa", "eps_c", "nu_c", "broken_fraction", "band_inclination_deg"):
        assert got[q] == pytest.approx(r[q], rel=1e-5, abs=1e-12), q
    assert got["steps"] == r["steps"] and got["bonds"] == r["bonds"]
