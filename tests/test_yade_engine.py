"""What only the YADE engine has (tbbm.hosts.yade: an exported script run by yade_plugin/tbbm-yade): its two
bond routes and sphere geometries, threads, save/load, its own errors, against the reference engine.
The checks every engine shares are per case in test_engines_agree.py and test_cases.py. Skipped when
the plugin is not built.

Run: /usr/bin/python3 -m pytest tests/test_yade_engine.py -q   (about 2 minutes on 2 cores)
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import tbbm.reference.engine as reference
from tbbm.hosts import yade as yade_engine
from tbbm.harness.output import NumericalError, read_summary
from tbbm.hosts import HostFailed
from tbbm.scene import SceneError, scene_from_dict
from test_engines_agree import array_of, breaking_cluster_data
from test_engines_agree import chain_data as shared_chain_data

_available, _why = yade_engine.plugin_available()
pytestmark = [pytest.mark.yade,
              pytest.mark.skipif(not _available, reason=_why or "YADE plugin not built (make -C yade_plugin)")]


# ------------------------------------------------------------------------------------------ scenes

def chain_data(steps=400, **sections):
    """The shared chain of 5 particles (test_engines_agree.chain_data)."""
    return shared_chain_data(n=5, steps=steps, **sections)


def _same_bond_records(a, b):
    keys = ("i", "j", "intact", "failure", "failure_time", "failure_pos", "strength", "length0")
    return [{k: x[k] for k in keys} for x in a["bonds"]] == [{k: x[k] for k in keys} for x in b["bonds"]]


# ------------------------------------------------------------------------------------------ tests

ROUTES = ["engine", "law2"]  # TbbmBondEngine (flat bond array, default) and one interaction per bond


def test_loads_gravity_damping_match_reference():
    """External force and moment until load_until, gravity, damping until damping_until, one
    particle pinned: the same trajectory to round-off (1e-10 relative; measured 1e-15), the
    external work to 1e-6 relative (leap-frog identity; moment work via the rotation vector,
    measured 3e-8), the damping loss to 2e-3 of the kinetic energy (YADE's from the energy balance,
    the reference's summed directly: they differ by the leap-frog energy error, which compares
    kinetic energy at half steps with bond energy at whole steps; measured 1e-3)."""
    data = chain_data(simulation={"gravity": [0.0, 0.0, -9.81], "damping": 0.3, "damping_until": 1e-4})
    data["particles"][2].update(force=[0.1, 0.2, -0.3], moment=[1e-4, 0.0, 2e-4], load_until=2e-4)
    data["particles"][0].update(fixed="xyz", velocity=[0.0, 0.0, 0.0])  # pinned at rest: no constraint work
    scene = scene_from_dict(data)
    ref, yade = reference.run(scene), yade_engine.run(scene)
    for key in ("pos", "velocity", "angular_velocity", "force", "moment"):
        a, b = array_of(ref, "particles", key), array_of(yade, "particles", key)
        assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max(), key
    assert yade["energy"]["external_work"] == pytest.approx(ref["energy"]["external_work"], rel=1e-6)
    assert abs(yade["energy"]["dissipated"] - ref["energy"]["dissipated"]) <= 2e-3 * ref["energy"]["kinetic"]
    assert yade["energy"]["kinetic"] == pytest.approx(ref["energy"]["kinetic"], rel=1e-10)


def test_rows_off_the_period_get_the_whole_step_kinetic_energy(tmp_path):
    """The script keeps v(n-1/2) only in the steps that end in a row (every 7th) and in the last one
    (31, off the period), so no Python runs before the integrator in the other steps; each row's
    kinetic energy is still that of the whole-step velocities: the reference's to 1e-10 relative
    (round-off; a row that missed them would take v(n+1/2): 3e-3 off here, measured)."""
    scene = scene_from_dict(chain_data(steps=31, output={"every": 7}))
    text = yade_engine.export(scene, tmp_path)[0].read_text()
    runners = [line.strip() for line in text.splitlines() if "recorder.beforeIntegrator()" in line and "PyRunner" in line]
    assert len(runners) == 2, runners
    assert "iterPeriod=7, firstIterRun=6" in runners[0] and "firstIterRun=30, nDo=1" in runners[1]
    ref, got = reference.run(scene), yade_engine.run(scene)
    rows_ref, rows_got = ref["_timeseries"], got["_timeseries"]
    assert rows_got.column("step").tolist() == rows_ref.column("step").tolist() == [0, 7, 14, 21, 28, 31]
    a, b = rows_ref.column("kinetic_energy"), rows_got.column("kinetic_energy")
    assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max()


@pytest.mark.parametrize("damping", [0.0, 0.5])
def test_one_critical_time_step(damping):
    """The plugin's criticalTimeStep (core) and the harness's (NumPy) on the same scene: bonds,
    network, Rayleigh (contacts on) and the damping factor 1/sqrt(1 + alpha). Written twice from one
    definition (docs/bond-algorithm.md section 3), so they agree to round-off (1e-12 relative)."""
    data = breaking_cluster_data(steps=5)
    data["simulation"]["damping"] = damping
    scene = scene_from_dict(data)
    yade = yade_engine.run(scene)
    crit = yade["critical_time_steps"]["critical"]
    assert yade["active_effects"]["contacts"] and yade["active_effects"]["damping"] == (damping > 0)
    assert yade["yade_critical_time_step"] == pytest.approx(crit, rel=1e-12)
    plain = min(yade["critical_time_steps"][k] for k in ("rayleigh", "paper_bond", "network_bond"))
    assert crit == pytest.approx(plain / math.sqrt(1.0 + damping), rel=1e-14)


@pytest.mark.two_cores
def test_one_and_two_threads_agree():
    """1 and 2 OpenMP threads on the breaking cluster (bonds, failures, contacts). Tolerance
    1e-12 relative: the plugin's forces go through YADE's per-thread force buffers, summed in
    thread order, so a body whose interactions are split between threads may in principle sum them
    in another order (not bit-identical by construction). Measured: bit-identical (here and on an
    8x8x8 cluster, 1344 bonds, 1500 steps); the test reports it."""
    scene = scene_from_dict(breaking_cluster_data())
    one, two = yade_engine.run(scene, threads=1), yade_engine.run(scene, threads=2)
    assert (one["yade_threads"], two["yade_threads"]) == (1, 2)
    for key in ("pos", "velocity", "angular_velocity", "force", "moment"):
        a, b = array_of(one, "particles", key), array_of(two, "particles", key)
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max(), key
    assert _same_bond_records(one, two)
    print("1 vs 2 threads bit-identical:", array_of(one, "particles", "pos").tolist() == array_of(two, "particles", "pos").tolist())


@pytest.mark.parametrize("route,contacts", [("law2", "auto"), ("engine", "auto"), ("engine", "off")])
def test_save_load_continues_the_same_run(route, contacts):
    """O.save at iteration 300, O.load, continue to 2000 (single thread, deterministic; the save keeps
    every double exactly): bit-identical to the uninterrupted run on both routes, with contacts (on
    the engine route the engine computes the contacts of broken bonds) and without, with bonds broken
    both before and after the save (strengths, failure records and broken state survive the file)."""
    data = breaking_cluster_data()
    data["simulation"]["contacts"] = contacts
    scene = scene_from_dict(data)
    plain = yade_engine.run(scene, route=route)
    resumed = yade_engine.run(scene, save_at=300, route=route)
    dt = plain["dt"]
    times = [b["failure_time"] for b in plain["bonds"] if not b["intact"]]
    assert any(t < 300 * dt for t in times) and any(t >= 300 * dt for t in times)
    assert any(b["intact"] for b in plain["bonds"])
    assert _same_bond_records(plain, resumed)
    for key in ("pos", "velocity", "angular_velocity", "rotation", "force", "moment"):
        assert array_of(plain, "particles", key).tolist() == array_of(resumed, "particles", key).tolist(), key
    assert array_of(plain, "bonds", "force_local").tolist() == array_of(resumed, "bonds", "force_local").tolist()
    assert np.array_equal(np.array(plain["_timeseries"].rows, dtype=float),
                          np.array(resumed["_timeseries"].rows, dtype=float), equal_nan=True)  # row 0: nan


@pytest.mark.parametrize("route", ROUTES)
def test_breaking_cluster_matches_reference(route):
    """On both routes: breakage and Hertz-Mindlin contacts: the same bonds fail in the same step, in the same mode,
    with the same strengths (to 1e-14: last-bit differences of log/cos); trajectories to 1e-10 relative (measured 2e-13); contact energy
    to 1e-8 relative; the dissipated energy (energy balance with contacts) to 5 % (measured 2.6 %)."""
    scene = scene_from_dict(breaking_cluster_data())
    ref, yade = reference.run(scene), yade_engine.run(scene, route=route)
    # strengths: the same generator; numpy's and libm's log/cos may differ in the last bit
    np.testing.assert_allclose(array_of(yade, "bonds", "strength"), array_of(ref, "bonds", "strength"), rtol=1e-14)
    assert [(b["intact"], b["failure"], b["failure_time"]) for b in ref["bonds"]] == \
           [(b["intact"], b["failure"], b["failure_time"]) for b in yade["bonds"]]
    for key in ("pos", "velocity"):
        a, b = array_of(ref, "particles", key), array_of(yade, "particles", key)
        assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max(), key
    assert yade["energy"]["contact"] == pytest.approx(ref["energy"]["contact"], rel=1e-8)
    assert yade["energy"]["dissipated"] == pytest.approx(ref["energy"]["dissipated"], rel=5e-2)
    engines = [e for e in yade["yade_engines"] if e != "PyRunner"]  # the recorder's runners aside (one comes first)
    assert engines[:3] == ["ForceResetter", "InsertionSortCollider", "Bo1_Sphere_Aabb"]


def test_engine_and_law2_routes_agree_on_the_breaking_cluster():
    """The bond engine and the Law2 route on the breaking cluster (bonds, failures, Hertz-Mindlin
    after breakage), 1 thread: the same bonds fail in the same steps and modes, and particles end at
    the same places to 1e-12 relative (the routes sum a body's loads in another order: round-off,
    measured ~1e-16; a failure one step apart would move them by ~1e-6)."""
    scene = scene_from_dict(breaking_cluster_data())
    eng, law2 = yade_engine.run(scene, route="engine"), yade_engine.run(scene, route="law2")
    assert (eng["yade_route"], law2["yade_route"]) == ("engine", "law2")
    assert "TbbmBondEngine" in eng["yade_engines"] and "TbbmBondEngine" not in law2["yade_engines"]
    keys = ("i", "j", "intact", "failure", "failure_time", "strength", "length0")
    assert [{k: x[k] for k in keys} for x in eng["bonds"]] == [{k: x[k] for k in keys} for x in law2["bonds"]]
    for x, y in zip(eng["bonds"], law2["bonds"]):  # midpoints of positions that differ by round-off
        if not x["intact"]:
            assert np.allclose(x["failure_pos"], y["failure_pos"], rtol=0, atol=1e-15)
    assert sum(not b["intact"] for b in eng["bonds"]) > 10
    for key in ("pos", "velocity", "angular_velocity"):
        a, b = array_of(eng, "particles", key), array_of(law2, "particles", key)
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max(), key


@pytest.mark.two_cores
def test_engine_route_is_bit_identical_on_one_and_two_threads():
    """Bonds alone (contacts off, so YADE's InteractionLoop adds nothing): the engine sums each
    body's bond loads in bond order whatever the thread split, so 1 and 2 threads give the same
    bits, breakage included."""
    data = breaking_cluster_data()
    data["simulation"]["contacts"] = "off"
    scene = scene_from_dict(data)
    one, two = yade_engine.run(scene, threads=1), yade_engine.run(scene, threads=2)
    assert (one["yade_threads"], two["yade_threads"]) == (1, 2)
    assert sum(not b["intact"] for b in one["bonds"]) > 10
    for key in ("pos", "velocity", "angular_velocity", "force", "moment"):
        assert array_of(one, "particles", key).tolist() == array_of(two, "particles", key).tolist(), key
    assert array_of(one, "bonds", "force_local").tolist() == array_of(two, "bonds", "force_local").tolist()
    assert _same_bond_records(one, two)


def test_bad_parameters_fail_before_the_first_step(tmp_path):
    """Bad input is refused before yade starts, by the harness's own checks (same SceneError as
    the reference); a value the harness schema lets through but the engines cannot hold
    (simulation.seed >= 2^64) is refused by the schema too. The C++ core checks only a
    subset of the scene schema, so no scene value reaches the plugin's checks; an exported script
    edited by hand to bondYoung = 0 shows that the plugin's refusal is reported by the scene key."""
    data = chain_data()
    data["bond"]["young"] = -1.0
    with pytest.raises(SceneError, match=r"bond\.young"):
        scene_from_dict(data)
    data = chain_data(simulation={"dt": 1.0})
    scene = scene_from_dict(data)
    with pytest.raises(SceneError, match=r"simulation\.dt") as from_yade:
        yade_engine.run(scene, out=tmp_path / "dt")
    with pytest.raises(SceneError) as from_reference:
        reference.prepare(scene)
    assert str(from_yade.value) == str(from_reference.value)
    assert not (tmp_path / "dt").exists()  # nothing was started or written
    with pytest.raises(SceneError, match=r"simulation\.seed"):  # the schema bounds it to 64 bits
        scene_from_dict(chain_data(simulation={"seed": 2 ** 64}))
    # the plugin's own refusal of a value edited into the exported script (TimoshenkoBondMat is
    # built before any step): named by the scene key, nothing written
    scene = scene_from_dict(chain_data())
    script = yade_engine.export(scene, tmp_path / "core" / "yade")[0]
    _edit(script, "    bondYoung=", "    bondYoung=0.0,")
    with pytest.raises(HostFailed, match=r"bond\.young") as err:
        yade_engine.run_script(script, tmp_path / "core", progress_stream=False)
    assert "must be > 0" in str(err.value) and "yade_stderr.txt" in str(err.value)
    assert not (tmp_path / "core" / "timeseries.csv").exists()


def _edit(script, start, line):
    """Replace the one line of an exported script that starts with `start`."""
    lines = script.read_text().splitlines()
    hits = [k for k, x in enumerate(lines) if x.startswith(start)]
    assert len(hits) == 1, (start, hits)
    lines[hits[0]] = line
    script.write_text("\n".join(lines) + "\n")


def test_divergence_raises_numerical_error(tmp_path):
    """A step 30 times above the critical one, edited into the exported script by hand (the harness
    refuses it in a scene): the script writes status "diverged" and exits non-zero, the rows written
    before are kept; yade_engine raises NumericalError."""
    scene = scene_from_dict(chain_data(steps=3000))
    prep = yade_engine.prepare(scene)
    script = yade_engine.export(scene, tmp_path / "yade", prep)[0]
    _edit(script, "O.dt = ", f"O.dt = {30 * prep.dt!r}")
    with pytest.raises(NumericalError):
        yade_engine.run_script(script, tmp_path, progress_stream=False)
    summary = read_summary(tmp_path / "summary.json")
    assert summary["status"] == "diverged" and summary["engine"] == "yade"
    assert len((tmp_path / "timeseries.csv").read_text().splitlines()) >= 2  # header and row 0 kept


def test_output_files_have_the_reference_layout(tmp_path):
    """summary.json keys and timeseries.csv header/rows as the reference writes them."""
    scene = scene_from_dict(chain_data(steps=120))
    reference.run(scene, out=tmp_path / "ref")
    yade_engine.run(scene, out=tmp_path / "yade")
    ref = read_summary(tmp_path / "ref" / "summary.json")
    yade = read_summary(tmp_path / "yade" / "summary.json")
    assert set(yade) - set(ref) == {"yade_engines", "yade_threads", "yade_route", "yade_geometry", "yade_time_split",
                                    "yade_bond_phases", "yade_critical_time_step"} and set(ref) <= set(yade)
    assert set(yade["particles"][0]) == set(ref["particles"][0])
    assert set(yade["bonds"][0]) == set(ref["bonds"][0])
    assert set(yade["energy"]) == set(ref["energy"])
    ref_csv = (tmp_path / "ref" / "timeseries.csv").read_text().splitlines()
    yade_csv = (tmp_path / "yade" / "timeseries.csv").read_text().splitlines()
    assert yade_csv[0] == ref_csv[0]
    assert [r.split(",")[0] for r in yade_csv] == [r.split(",")[0] for r in ref_csv]  # rows 0, 50, 100, 120


def test_contacts_off_means_no_contact_forces_after_breakage():
    """The breaking cluster with contacts = "off": no collider, and broken bonds apply nothing
    (law.contacts = False; by default the plugin turns a broken bond into a Hertz-Mindlin
    contact). Same trajectory as the reference to 1e-10 relative (measured 2e-15), and the
    dissipated energy is the strain energy released at breakage, exact: 1e-12 relative."""
    data = breaking_cluster_data()
    data["simulation"]["contacts"] = "off"
    scene = scene_from_dict(data)
    ref, yade = reference.run(scene), yade_engine.run(scene)
    assert not yade["active_effects"]["contacts"] and "InsertionSortCollider" not in yade["yade_engines"]
    a, b = array_of(ref, "particles", "pos"), array_of(yade, "particles", "pos")
    assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max()
    assert sum(not x["intact"] for x in yade["bonds"]) == sum(not x["intact"] for x in ref["bonds"]) > 0
    assert yade["energy"]["dissipated"] == pytest.approx(ref["energy"]["dissipated"], rel=1e-12)
    assert yade["energy"]["contact"] == 0.0


def test_missing_plugin_is_engine_unavailable(monkeypatch, tmp_path):
    """Without the installed plugin library prepare() raises EngineUnavailable saying how to build."""
    from tbbm.hosts import EngineUnavailable

    monkeypatch.setattr(yade_engine, "PLUGIN_LIB", tmp_path / "libtbbm_yade.so")
    with pytest.raises(EngineUnavailable, match=r"make -C yade_plugin"):
        yade_engine.prepare(scene_from_dict(chain_data()))


# -------------------------------------------------------------- the compression scene, two ways

def _uniaxial_records(tmp_path, tag, steps, **kw):
    import csv
    import tomllib
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scenes" / "uniaxial" / "case48-tiny.toml"
    data = tomllib.loads(path.read_text())
    data["simulation"].pop("duration", None)
    data["simulation"]["steps"] = steps
    scene = scene_from_dict(data, source=str(path), name=path.stem)
    summary = yade_engine.run(scene, out=tmp_path / tag, **kw)
    with open(tmp_path / tag / "records.csv") as f:
        rows = list(csv.reader(f))
    return summary, {c: np.array([float(r[k]) for r in rows[1:]]) for k, c in enumerate(rows[0])}


def test_engine_and_law2_routes_give_the_same_compression_curve(tmp_path):
    # The bond engine (flat bond array) and the Law2 route (one interaction per bond) on the tiny
    # cylinder's scene, 1 thread, 12,000 steps (93 records, 13 bonds broken on the committed packing). The core gives both
    # routes the same bits; the routes add a body's bond and contact loads in another order, so they
    # differ by round-off, which the non-viscous damping amplifies once failures leave loosely held
    # particles (as between the engines, tests/test_liggghts_scenes.py). Measured with the core built
    # for x86-64-v3 (core/Makefile): bit-identical over the 93 records (97 on an earlier generated packing); with the
    # core built -march=native on an AVX-512 server (that generated packing): 1.2e-14 up to the first failure (record 15), then 5e-11 at record 24, 8e-9
    # at 27, at most 1.1e-5 up to record 97, the same broken bonds at every record. Tolerances: 1e-12 before the first failure (round-off of
    # a sum of ~900 bond forces), 1e-4 after it (9x the measured drift, 100x below the 1 % that
    # separates the engines' curves up to 0.4 fc').
    runs = {r: _uniaxial_records(tmp_path, r, 12000, route=r) for r in ("engine", "law2")}
    (sa, a), (sb, b) = runs["engine"], runs["law2"]
    assert sa["yade_route"] == "engine" and "TbbmBondEngine" in sa["yade_engines"]
    assert sb["yade_route"] == "law2" and "TbbmBondEngine" not in sb["yade_engines"]
    assert set(sa["yade_time_split"]) == {"bonds", "contacts", "walls", "collider", "integration", "recording"}
    assert len(a["stress"]) == len(b["stress"]) > 50 and b["broken"][-1] > 0
    rel = np.abs(a["stress"] - b["stress"]) / np.maximum(np.abs(b["stress"]), 1.0)
    intact = b["broken"] == 0
    print(f"MEASURED engine vs law2 route: stress {rel[intact].max():.3g} before the first failure, "
          f"{rel.max():.3g} over {len(rel)} records, {int(b['broken'][-1])} broken bonds")
    assert intact.sum() >= 4  # the elastic records before the first failure (5 on the committed packing)
    assert rel[intact].max() <= 1e-12
    assert rel.max() <= 1e-4
    assert np.array_equal(a["broken"], b["broken"])


def test_lean_geometry_gives_the_same_compression_curve_as_scgeom(tmp_path):
    # the lean functor only skips ScGeom's shear/rotation update, which neither the TBBM law nor the
    # walls read: the records must agree bit for bit (1 thread, same order), through failures
    runs = {g: _uniaxial_records(tmp_path, g, 8000, geometry=g) for g in ("lean", "scgeom")}
    (sa, a), (sb, b) = runs["lean"], runs["scgeom"]
    assert "Ig2_Sphere_Sphere_TbbmGeom" in sa["yade_engines"] and "Ig2_Sphere_Sphere_ScGeom" in sb["yade_engines"]
    assert b["broken"][-1] > 0
    for col in a:
        assert np.array_equal(a[col], b[col]), col
