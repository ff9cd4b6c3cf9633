"""Scenes of the second edition ([[walls]], [[records]], [stop], [[expect]]) on the LIGGGHTS engine
against the reference engine: the compression test scenes/uniaxial/case48-tiny.toml (platens by fix
tbbm/plane, contacts by fix tbbm/contacts, the [stop] rule in the deck, records computed by
tbbm.harness.records.sample from what the deck wrote) and a sphere bouncing on a wall. Skipped when
the launcher is not built (make -C liggghts_style).

Measured (case48-tiny on its committed packing, 280 particles, 882 bonds, dt 7.63e-8 s, a record
row every 131 steps):
- platen stress up to the first bond failure (row 5, step 655): 0 relative difference (the engines
  run the same leap-frog, bond law and plane law; only the summation order of the forces may differ);
- after it the runs drift apart as chaotic DEM runs do: 7e-9 in the wall force at step 2550
  (1.0e-8 in the unbalanced-force ratio), 2.8e-4 at worst up to 0.4 fc' (row 147). The amplifier is the non-viscous damping (alpha 0.5):
  its sign(f (v + dt f / 2m)) switches on round-off once broken bonds leave loosely held
  particles (on another packing of the same statistics: the same scene with damping 0 agreed to 2.5e-16 over
  3300 steps through four failures);
- fc' 34.00 MPa, stop after 79517 steps (stress < 0.7 peak, the reference's rule); the reference's
  whole curve: 32.87 MPa, 78338 steps (REFERENCE_FC below; 454 s on a loaded machine, LIGGGHTS 10 s,
  np 1). The specimen fails brittle: the stresses at the same steps stay within 0.2 % up to
  step 75,000, then a failure cascade drops the stress within a few rows, at step 75,718 on the
  reference, 76,635 on YADE and 78,469 on LIGGGHTS while the curve still rises 0.4 MPa per 655
  steps: which cascade comes first is chaos, and it sets fc' (YADE +1.2 %, LIGGGHTS +3.4 %);
- np 2 gives the np 1 records bit for bit over the whole curve (measured difference 0);
- the bouncing sphere (walls only, restitution 1, friction, spin, a moving second wall that stops
  the run by max_strain): records and time series equal to the reference bit for bit, dissipated
  energy to 1e-20 J of 2.2e-6 J.
"""
from __future__ import annotations

import math
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

import tbbm.reference.engine as reference
from tbbm.cli import main as cli
from tbbm.hosts import liggghts as liggghts_engine
from tbbm.scene import load_scene, scene_from_dict
from tbbm.harness.output import read_summary
from run_tables import read_table, relative_difference

_available, _why = liggghts_engine.launcher_available()
pytestmark = [pytest.mark.liggghts,
              pytest.mark.skipif(not _available, reason=_why or "LIGGGHTS launcher not built (make -C liggghts_style)")]

ROOT = Path(__file__).resolve().parents[1]
CASE48 = ROOT / "scenes" / "uniaxial" / "case48-tiny.toml"
#: the platen stress before any bond has failed: the same model scheme for scheme (measured 8.4e-16)
STRESS_TOL_ELASTIC = 1e-9
#: up to 0.4 fc' (measured 1.4e-4, see the module docstring)
STRESS_TOL_04 = 0.01
#: np 2 against np 1 (measured 0: every fix sums each atom's loads in an order independent of the split;
#: only the platen force is summed over the ranks)
MPI_TOL = 1e-12
#: the reference's whole case48-tiny curve (`tbbm run scenes/uniaxial/case48-tiny.toml --engine reference`,
#: 454 s): fc' 32.87 MPa, stopped by "stress < 0.7 peak" after 78338 steps
REFERENCE_FC = 32.86909763776207e6
REFERENCE_STOP_STEP = 78338
#: fc' is the stress where the brittle collapse starts, and its step is chaotic (above): the curve rises
#: about 2 % in the 2,750 steps over which the three engines' collapses spread, so 5 % (measured 3.4 %)
FC_TOL = 0.05
#: LIGGGHTS stopped after 76635 steps (-3 %; 87770 by the strain rule before the core lost FMA
#: contraction): past the peak failures cascade chaotically and the two rules fire within a few
#: record rows of each other; 20 % still catches a
#: deck that misses its rule (max_strain would run 262032 steps)
STOP_STEP_TOL = 0.2


def _case48(steps: int):
    data = tomllib.loads(CASE48.read_text())
    data["simulation"].pop("duration")
    data["simulation"]["steps"] = steps
    return scene_from_dict(data, source=str(CASE48), name=f"case48-tiny-{steps}")


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """case48-tiny cut to 2550 steps (records every 125 steps, the last row at 2550 off the cadence):
    past the first bond failures."""
    base = tmp_path_factory.mktemp("short")
    scene = _case48(2550)
    ref = reference.run(scene, out=base / "ref")
    lig = liggghts_engine.run(scene, out=base / "lig")
    return scene, ref, lig, base / "ref", base / "lig"


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    """The whole case48-tiny curve through the command line: `tbbm run SCENE --engine liggghts --out OUT`."""
    out = tmp_path_factory.mktemp("full") / "np1"
    t0 = time.perf_counter()
    assert cli.main(["run", str(CASE48), "--engine", "liggghts", "--out", str(out)]) == 0
    return out, time.perf_counter() - t0


def test_compression_files_have_the_reference_layout(short):
    scene, ref, lig, ref_out, lig_out = short
    for name in ("summary.json", "timeseries.csv", "records.csv"):
        assert (lig_out / name).is_file(), name
    cr, rr = read_table(ref_out / "records.csv")
    cl, rl = read_table(lig_out / "records.csv")
    assert cl == cr
    every = liggghts_engine.prepare(scene).records["every"]  # rows by strain: the cadence follows dt
    assert rl[:, 0].tolist() == rr[:, 0].tolist() == list(range(0, 2550, every)) + [2550] and 2550 % every
    tr, sr = read_table(ref_out / "timeseries.csv")
    tl, sl = read_table(lig_out / "timeseries.csv")
    assert tl == tr and sl[:, 0].tolist() == sr[:, 0].tolist()
    summary = read_summary(lig_out / "summary.json")
    assert set(read_summary(ref_out / "summary.json")) <= set(summary)
    for key in ("records", "record_rows", "stop_reason", "zero_strength_bonds", "walls"):
        assert summary[key] is not None or key == "stop_reason", key
    assert summary["record_rows"] == ref["record_rows"] == len(rr)
    assert summary["status"] == ref["status"] == "completed" and summary["stop_reason"] is None
    assert [w["name"] for w in summary["walls"]] == ["bottom", "top"]
    for wl, wr in zip(summary["walls"], ref["walls"]):
        assert wl["point"] == pytest.approx(wr["point"], rel=1e-15, abs=1e-18)
        # the last row is 15 rows past the first failure (step 655): the chaotic drift is 7e-9 there
        assert wl["force"] == pytest.approx(wr["force"], rel=1e-6)
    deck = (lig_out / "liggghts" / "in.tbbm").read_text()
    assert "pair_style none" in deck and "tbbm/contacts" in deck and deck.count("tbbm/plane") == 2
    assert "pair_style gran" not in deck


def test_compression_stress_equals_reference_up_to_first_failure(short):
    """Every row up to the first bond failure (and the other columns over the same rows) to 1e-9."""
    _, _, _, ref_out, lig_out = short
    cols, rr = read_table(ref_out / "records.csv")
    _, rl = read_table(lig_out / "records.csv")
    broken = rr[:, cols.index("broken")]
    assert np.array_equal(broken, rl[:, cols.index("broken")])
    first = int(np.argmax(broken > 0))
    assert broken[-1] > 0 and first >= 4, "the cut run must reach the first failure, after a few elastic rows"
    s = cols.index("stress")
    rel = relative_difference(rr[1:first + 1, s], rl[1:first + 1, s])
    k = int(np.argmax(rel))
    assert rel[k] <= STRESS_TOL_ELASTIC, f"stress row {k + 1}: {rl[k + 1, s]!r} vs {rr[k + 1, s]!r}"
    for c, name in enumerate(cols[2:], start=2):
        scale = np.abs(rr[:first + 1, c]).max()
        assert np.abs(rl[:first + 1, c] - rr[:first + 1, c]).max() <= STRESS_TOL_ELASTIC * max(scale, 1e-300), name


def test_compression_energies_and_time_series_equal_reference(short):
    """The walls' work and dissipation (fix tbbm/plane through fix tbbm/leapfrog) and the rest of the
    time series, at the last row (past the first failures: the energies, sums over the whole run, to
    1e-8; the time-series columns to 1e-7 of their scale: the unbalanced-force ratio, a quotient of
    sums over every particle, drifted by 1.0e-8 there, the wall force by 7e-9)."""
    _, ref, lig, ref_out, lig_out = short
    for key in ("kinetic", "bond", "contact", "dissipated", "external_work"):
        assert lig["energy"][key] == pytest.approx(ref["energy"][key], rel=1e-8, abs=1e-15), key
    assert ref["energy"]["external_work"] > 0 and ref["energy"]["dissipated"] > 0
    cols, sr = read_table(ref_out / "timeseries.csv")
    _, sl = read_table(lig_out / "timeseries.csv")
    for c, name in enumerate(cols[2:], start=2):
        a, b = sr[1:, c], sl[1:, c]
        assert np.abs(b - a).max() <= 1e-7 * max(np.abs(a).max(), 1e-300), name


def test_compression_stops_in_the_deck(full):
    """The whole curve: the deck's [stop] rule ends the run at the record row where the harness's
    StopWatch, replayed on the deck's own records, fires first (one of the softening rules, well
    before max_strain); fc' and the stop step near the reference's (the post-peak branch is chaotic:
    which rule fires first, and when, differs between engines by round-off)."""
    from tbbm.harness.records import StopWatch

    out, seconds = full
    summary = read_summary(out / "summary.json")
    prep = liggghts_engine.prepare(load_scene(CASE48))  # the whole scene: its records and its duration / dt
    cols, rows = read_table(out / "records.csv")
    assert cols == prep.records["columns"]
    assert rows[-1, 0] == summary["steps"] and summary["steps"] % prep.records["every"] == 0
    watch = StopWatch(prep.records)
    fired = [(k, r) for k, r in enumerate(watch.check(list(row)) for row in rows) if r]
    assert fired and fired[0][0] == len(rows) - 1, fired[:3]  # the deck stopped at the first firing row
    assert summary["status"] == "stopped" and summary["stop_reason"] == fired[0][1]
    assert summary["stop_reason"] in ("stress < 0.7 peak", "strain > 1.5 strain at peak")
    assert summary["steps"] < 0.4 * prep.steps  # max_strain 0.02 is never run
    assert summary["steps"] == pytest.approx(REFERENCE_STOP_STEP, rel=STOP_STEP_TOL)
    assert summary["records"]["stress"]["max"] == pytest.approx(REFERENCE_FC, rel=FC_TOL)
    ts = np.genfromtxt(out / "timeseries.csv", delimiter=",", skip_header=1)
    assert ts[-1, 0] == summary["steps"]  # the row of the stop step
    print(f"\nMEASURED case48-tiny LIGGGHTS np 1: {seconds:.1f} s, {summary['steps']} steps, "
          f"fc' {summary['records']['stress']['max'] / 1e6:.3f} MPa")


@pytest.mark.slow
def test_compression_within_1_percent_up_to_0_4_fc(full, tmp_path):
    """The reference cut to 27000 steps (about 70 s) against the whole LIGGGHTS curve: every row up to
    0.4 fc' (fc' of the LIGGGHTS curve, reached at step 25,283 on the reference)."""
    out, _ = full
    cols, rl = read_table(out / "records.csv")
    ref = reference.run(_case48(27000), out=tmp_path / "ref")
    _, rr = read_table(tmp_path / "ref" / "records.csv")
    s = cols.index("stress")
    fc = rl[:, s].max()
    k = int(np.argmax(rr[:, s] >= 0.4 * fc))
    assert k > 100 and rr[k, s] >= 0.4 * fc
    assert np.array_equal(rr[:k + 1, 0], rl[:k + 1, 0])
    rel = relative_difference(rr[1:k + 1, s], rl[1:k + 1, s])
    worst = int(np.argmax(rel))
    print(f"\nMEASURED stress up to 0.4 fc' (row {k}): largest relative difference {rel[worst]:.3e} at row "
          f"{worst + 1}; reference {ref['wall_seconds']:.1f} s for 27000 steps")
    assert rel[worst] <= STRESS_TOL_04


@pytest.mark.two_cores
def test_compression_mpi_two_ranks_equal_serial(full, tmp_path):
    out, _ = full
    t0 = time.perf_counter()
    assert cli.main(["run", str(CASE48), "--engine", "liggghts", "--np", "2", "--out", str(tmp_path)]) == 0
    seconds = time.perf_counter() - t0
    log = (tmp_path / "liggghts" / "log.liggghts").read_text(errors="replace")
    assert "MPI processor grid" in log and " 1 by 1 by 1 " not in log
    assert int(log.split("bonds created")[1].split("),")[1].split()[0]) > 0  # bonds across the processors
    cols, r1 = read_table(out / "records.csv")
    _, r2 = read_table(tmp_path / "records.csv")
    assert r2.shape == r1.shape
    for c, name in enumerate(cols):
        assert np.abs(r2[:, c] - r1[:, c]).max() <= MPI_TOL * max(np.abs(r1[:, c]).max(), 1e-300), name
    s1, s2 = (read_summary(d / "summary.json") for d in (out, tmp_path))
    assert (s2["steps"], s2["stop_reason"], s2["liggghts_np"]) == (s1["steps"], s1["stop_reason"], 2)
    print(f"\nMEASURED np 2 against np 1: largest record difference "
          f"{max(np.abs(r2[:, c] - r1[:, c]).max() for c in range(len(cols))):.3e}; np 2 {seconds:.1f} s")


# ------------------------------------------------------------------------------------- a bouncing sphere

def bounce_data() -> dict:
    """A sphere thrown at a floor (restitution 1, friction 0.5) with spin and a sideways velocity, under
    gravity; a second wall comes down from far above and ends the run by the max_strain rule of the
    closing strain at a record row that is not a time-series row. Soft materials: the impact lasts
    about 1900 steps."""
    wall = {"young": 1e7, "poisson": 0.3, "friction": 0.5, "restitution": 1.0}
    return {
        "simulation": {"steps": 10000, "dt": 1e-6, "gravity": [0.0, 0.0, -9.81]},
        "particle_material": {"density": 1000.0, "young": 1e7, "poisson": 0.3},
        "particles": [{"pos": [0.0, 0.0, 0.011], "radius": 0.01, "velocity": [0.1, 0.0, -0.5],
                       "angular_velocity": [0.0, 20.0, 5.0]}],
        "walls": [{"name": "floor", "normal": "+z", "point": [0.0, 0.0, 0.0], **wall},
                  {"name": "ceiling", "normal": "-z", "point": [0.0, 0.0, 0.2], "velocity": [0.0, 0.0, -1.0], **wall}],
        "groups": [{"name": "ball", "indices": [0]}],
        "records": [{"name": "force", "kind": "wall_force", "wall": "floor"},
                    {"name": "touching", "kind": "wall_contacts", "wall": "floor"},
                    {"name": "z", "kind": "group_mean", "group": "ball", "axis": "z"},
                    {"name": "x", "kind": "group_mean", "group": "ball", "axis": "x"},
                    {"name": "closing", "kind": "wall_strain", "walls": ["floor", "ceiling"]}],
        "output": {"every": 700, "record_every": 250, "track": [0]},
        "stop": {"strain": "closing", "max_strain": 0.03},
        "expect": [{"quantity": "records.force.max", "value": 4.2673, "rel_tol": 1e-3,
                    "why": "Hertz impact at 0.5 m/s, measured on the reference"}],
    }


def test_bouncing_sphere_equals_reference(tmp_path):
    scene = scene_from_dict(bounce_data())
    ref = reference.run(scene, out=tmp_path / "ref")
    lig = liggghts_engine.run(scene, out=tmp_path / "lig")
    assert lig["status"] == ref["status"] == "stopped" and lig["stop_reason"] == ref["stop_reason"] == "max_strain"
    assert lig["steps"] == ref["steps"] == 6000
    cols, rr = read_table(tmp_path / "ref" / "records.csv")
    cl, rl = read_table(tmp_path / "lig" / "records.csv")
    assert cl == cols and rl.shape == rr.shape
    assert rr[:, cols.index("touching")].max() == 1 and rr[-1, cols.index("touching")] == 0  # it bounced off
    assert rr[:, cols.index("force")].max() > 1.0
    for c, name in enumerate(cols):
        assert np.abs(rl[:, c] - rr[:, c]).max() <= 1e-12 * max(np.abs(rr[:, c]).max(), 1e-300), name
    tc, tr = read_table(tmp_path / "ref" / "timeseries.csv")
    tl_cols, tl = read_table(tmp_path / "lig" / "timeseries.csv")
    assert tl_cols == tc and tl[:, 0].tolist() == tr[:, 0].tolist() == [0, 700, 1400, 2100, 2800, 3500, 4200,
                                                                        4900, 5600, 6000]
    for c, name in enumerate(tc[2:], start=2):
        a, b = tr[1:, c], tl[1:, c]
        assert np.abs(b - a).max() <= 1e-12 * max(np.abs(a).max(), 1e-300), name
    assert ref["energy"]["dissipated"] > 0  # sliding friction on the floor
    for key in ("kinetic", "dissipated", "external_work"):
        assert lig["energy"][key] == pytest.approx(ref["energy"][key], rel=1e-12), key
    assert [e["ok"] for e in lig["expect"]] == [e["ok"] for e in ref["expect"]] == [True]
    assert lig["expect"][0]["got"] == pytest.approx(ref["expect"][0]["got"], rel=1e-12)
    assert lig["walls"][1]["point"] == pytest.approx(ref["walls"][1]["point"], rel=1e-15)
    for pl, pr in zip(lig["particles"], ref["particles"]):
        for key in ("pos", "velocity", "angular_velocity", "force", "moment"):
            assert pl[key] == pytest.approx(pr[key], rel=1e-10, abs=1e-15), key


@pytest.mark.parametrize("record", ["strain", "strain_gauge", "eps_lat", "eps_lat_fit", "eps_lat_full", "broken",
                                    "platen_contacts", "stress"])
def test_stop_rule_reads_each_record_kind_in_the_deck(short, record, tmp_path):
    """Each record kind the [stop] rule may read is a deck variable (wall strain, group strain, both
    lateral strains, broken bonds, wall contacts, wall stress): with max_strain set between two rows of
    that record (as strain), the deck stops at the later row, where the harness's StopWatch fires too."""
    _, _, _, _, lig_out = short
    cols, rows = read_table(lig_out / "records.csv")
    col = rows[:, cols.index(record)]
    k = next(k for k in range(3, len(col) - 1) if col[k] > col[k - 1])  # the first rise after row 2
    data = tomllib.loads(CASE48.read_text())
    data["simulation"].pop("duration")
    data["simulation"]["steps"] = 2550
    data["stop"] = {"strain": record, "max_strain": float(0.5 * (col[k - 1] + col[k]))}
    summary = liggghts_engine.run(scene_from_dict(data, source=str(CASE48)), out=tmp_path)
    assert (summary["status"], summary["stop_reason"], summary["steps"]) == ("stopped", "max_strain", rows[k, 0])


def test_stop_rule_on_a_group_mean():
    data = bounce_data()
    data["stop"] = {"strain": "x", "max_strain": 3.4e-4}  # x: 3.25e-4 m at step 3000, 3.62e-4 m at 3250
    summary = liggghts_engine.run(scene_from_dict(data))
    assert (summary["status"], summary["stop_reason"], summary["steps"]) == ("stopped", "max_strain", 3250)
    assert summary["_records"][-2][5] < 3.4e-4 <= summary["_records"][-1][5]


def test_restart_with_walls_and_a_stop_rule_equals_the_straight_run():
    """write_restart / `clear` / read_restart in the middle (planes, contacts, the record dump and the
    [stop] rule's peak carried over), serially and continued on 2 ranks: the straight run's records bit
    for bit, the time series too (to 1e-12 on 2 ranks, whose energy sums round differently). The bounce stops by a drop rule after the restart (the floor force peaks
    at step 3000, 4.27 N, and is below 0.4 of it at 3500; with the peak forgotten at the restart the
    deck would stop at 3750); case48 runs past its first failures."""
    bounce = bounce_data()
    bounce["stop"] = {"stress": "force", "strain": "closing", "drop": 0.4}
    for scene, at, steps in ((scene_from_dict(bounce), 3100, 3500), (_case48(2550), 1300, 2550)):
        straight = liggghts_engine.run(scene)
        assert straight["steps"] == steps
        for np_ in (1, 2):
            again = liggghts_engine.run(scene, restart_at=at, np=np_)
            assert (again["steps"], again["status"], again["stop_reason"]) == \
                (straight["steps"], straight["status"], straight["stop_reason"])
            assert np.array_equal(np.array(again["_records"]), np.array(straight["_records"]))
            ta, ts = (np.array(x["_timeseries"].rows, float) for x in (again, straight))
            if np_ == 1:
                assert np.array_equal(ta, ts, equal_nan=True)
                assert again["energy"] == straight["energy"]
            else:  # the energies are summed per processor, then over the processors: round-off
                assert np.allclose(ta, ts, rtol=1e-12, atol=0, equal_nan=True)
