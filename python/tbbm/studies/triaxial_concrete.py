"""`tbbm triaxial --material concrete`: the paper's bonded concrete cylinder (Tables 2-3, a case of the
uniaxial test) inside the TBBM membrane at confining pressures sigma_2, its confined strength and strain
against Eurocode 2's and Richart's ratios (tbbm.analysis.triaxial.confined_strength_ratio).

The unconfined specimen runs first, in the same membrane and between the same platens: its peak platen
stress is fc(0), and pressures given as ratios sigma_2 / fc(0) are set from it. Results per pressure in
OUT/p<kPa>kPa/ as the sand's (tbbm.studies.triaxial), the summary in OUT/triaxial.json.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from tbbm.analysis import triaxial as ana
from tbbm.cases.triaxial import CONCRETE_STAGES, concrete_triaxial_data
from tbbm.studies.triaxial import analyse, analyse_bulge, finish_report, run_scene, write_results

#: the default pressures, as ratios sigma_2 / fc(0) (-): Eurocode 2's two branches meet at 0.05
CONCRETE_RATIOS = (0.0, 0.05, 0.1, 0.2)
#: a confined strength "meets" Eurocode 2 within this relative distance of its ratio (or between it and Richart's)
EUROCODE_TOLERANCE = 0.10


def run_label(confining: float) -> str:
    """The run folder's name of a pressure (Pa): p<kPa>kPa, as the sand's."""
    return f"p{confining / 1e3:g}kPa"


def analyse_concrete(run_dir: Path, info: dict, scene=None) -> dict:
    """One pressure's results of a concrete run folder: analyse's (the deviator, eps_v, the membrane) and the
    strength as the uniaxial test reads it: fck_c_pa, the bottom platen's peak stress over the initial area
    (Pa; it includes sigma_2); axial_strain_at_fck_c, the platen strain at that row from the start of
    shearing (-); gauge_strain_at_fck_c, the grains' gauge groups' strain from the start of shearing (-);
    isotropic_axial_strain, the platens' strain in the isotropic stage (-); broken bonds by mode at that
    peak and at the end of the run. `scene`: the run's loaded scene (default: its scene file, loaded here)."""
    import json

    from tbbm.scene.schema import load_scene

    r = analyse(run_dir, info)
    # the end rings are held radially (sealed onto the platens' rims): their supports, not the grains, take
    # their share of the pressure, so the grains' radial stress is compared with (sigma_2 - hoop) (1 - share)
    if scene is None:
        scene = load_scene(next(run_dir.glob("*.toml")))
    held = np.concatenate([scene.node_sets["membrane.start"], scene.node_sets["membrane.end"]])
    triangles = [load["triangles"] for load in scene.loads if load["kind"] == "pressure"]
    share = ana.supported_pressure_share(scene.pos, triangles[0], held) if triangles else 0.0
    if r["isotropic_radial_stress_pa"] is not None and info["confining"] > 0:
        r["ring_pressure_share"] = share
        r["isotropic_radial_expected_pa"] = (info["confining"] - r["isotropic_hoop_share_pa"]) * (1.0 - share)
    rows = np.genfromtxt(run_dir / "records.csv", delimiter=",", names=True)
    start = ana.isotropic_state(rows["time"], rows["stress_bottom"], rows["stress_top"], info["isotropic_time"])["row"]
    stress = rows["stress_bottom"]
    k = start + int(np.argmax(stress[start:]))
    gap = rows["gap"]
    modes = ("broken", "broken_tensile", "broken_compressive", "broken_shear")
    summary = json.loads((run_dir / "summary.json").read_text())
    r.update(fck_c_pa=float(stress[k]), axial_strain_at_fck_c=float((gap[start] - gap[k]) / gap[start]),
             gauge_strain_at_fck_c=float(rows["strain_gauge"][k] - rows["strain_gauge"][start]),
             isotropic_axial_strain=float(rows["strain"][start]),
             broken_at_fck_c={m: int(rows[m][k]) for m in modes},
             broken_final={m: int(rows[m][-1]) for m in modes}, stop_reason=summary.get("stop_reason"))
    return r


def compare_with_anchors(results: list) -> float:
    """Adds to each result (the first one unconfined) its ratios to the unconfined run and the anchors':
    sigma_2_over_fck, strength_ratio fc(sigma_2)/fc(0), strain_ratio eps_c(sigma_2)/eps_c(0) (platen strains
    at the peaks), eurocode_ratio, richart_ratio, eurocode_strain_ratio, strength_vs_eurocode
    (strength_ratio / eurocode_ratio - 1) and meets_goal (within EUROCODE_TOLERANCE of Eurocode's ratio or
    between it and Richart's). Returns fc(0) (Pa)."""
    fck, eps0 = results[0]["fck_c_pa"], results[0]["axial_strain_at_fck_c"]
    for r in results:
        s = r["confining_pa"] / fck
        anchors = ana.confined_strength_ratio(s)
        ratio = r["fck_c_pa"] / fck
        low, high = sorted((anchors["eurocode"], anchors["richart"]))
        r.update(sigma_2_over_fck=s, strength_ratio=ratio, strain_ratio=r["axial_strain_at_fck_c"] / eps0,
                 eurocode_ratio=anchors["eurocode"], richart_ratio=anchors["richart"],
                 eurocode_strain_ratio=anchors["eurocode_strain"],
                 strength_vs_eurocode=ratio / anchors["eurocode"] - 1.0,
                 meets_goal=bool(abs(ratio / anchors["eurocode"] - 1.0) <= EUROCODE_TOLERANCE or low <= ratio <= high))
    return fck


def run_concrete(confining=None, ratios=None, size: str = "medium", case=48, engine: str = "liggghts",
                 threads: int = 1, out=None, quiet: bool = False, **settings) -> dict:
    """The concrete cylinder unconfined and at each confining pressure: `confining` (Pa) or `ratios` of the
    unconfined strength (sigma_2 / fc(0), set after the unconfined run); settings go to
    concrete_triaxial_data (isotropic_time, strain_rate, max_strain, xi, damping). Returns the report."""
    from tbbm.hosts import get_engine

    if (confining is None) == (ratios is None):
        raise ValueError("give either confining pressures (Pa) or ratios sigma_2 / fc(0)")
    given = list(confining if confining is not None else ratios)
    bad = [v for v in given if not (v >= 0 and math.isfinite(v))]
    if bad:
        key = "--confining" if confining is not None else "--confining-ratio"
        raise ValueError(f"{key} {bad[0]!r}: must be >= 0 and finite")
    out = Path(out) if out else Path("out") / f"triaxial-concrete-{case}-{size}"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    eng = get_engine(engine)
    results = []

    def run_one(p: float) -> tuple:
        data, info = concrete_triaxial_data(p, size=size, case=case, **settings)
        run_dir = out / run_label(p) / "run"
        summary, scene = run_scene(eng, engine, threads, data, run_dir / f"triaxial-concrete-{case}-{size}-{run_label(p)}.toml",
                            f"Triaxial test, concrete case {case}, {size}, sigma_2 = {p:g} Pa "
                            "(written by tbbm.cases.triaxial.concrete_triaxial_data)",
                            None if quiet else lambda scene: (
                                f"tbbm triaxial: concrete case {case} {size}, sigma_2 = {p / 1e6:.4g} MPa: "
                                f"{info['grains']} particles, {scene.n_particles - info['grains']} membrane nodes"))
        r = analyse_concrete(run_dir, info, scene)
        r["bulge"] = analyse_bulge(run_dir, info)
        r.update(steps=summary["steps"], dt=summary["dt"], wall_seconds=summary.get("wall_seconds"))
        if not quiet:
            print(f"tbbm triaxial: sigma_2 = {p / 1e6:.4g} MPa: peak platen stress {r['fck_c_pa'] / 1e6:.3f} MPa at "
                  f"strain {r['axial_strain_at_fck_c']:.5f} ({r['steps']} steps, {r['wall_seconds'] or 0:.0f} s)",
                  file=sys.stderr, flush=True)
        return r, scene

    first_result, first = run_one(0.0)
    results.append(first_result)
    fck = first_result["fck_c_pa"]
    bonds = int(np.count_nonzero(first.bond_section == 0))  # the specimen's own bonds, not the membrane's
    pressures = [v for v in given if v > 0] if confining is not None else [v * fck for v in given if v > 0]
    for p in pressures:
        results.append(run_one(p)[0])
    compare_with_anchors(results)
    r0 = results[0]
    fields = {"material": "concrete", "case": case, "size": size, "engine": engine,
              "particles": int(np.count_nonzero(first.member_of < 0)), "bonds": bonds, "fck_pa": fck, "eps_c0": r0["axial_strain_at_fck_c"],
              "stages": {**CONCRETE_STAGES, **settings}, "eurocode_tolerance": EUROCODE_TOLERANCE}
    return finish_report(fields, results, out, time.time() - t0)


def write_concrete_results(report: dict, out: Path, dest: Path) -> list[Path]:
    """write_results' CSV, curves and plots, and concrete.png: the strength and strain ratios against
    sigma_2 / fc(0) beside Eurocode 2's curves and Richart's line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = write_results(report, out, dest)
    s = np.array([r["sigma_2_over_fck"] for r in report["pressures"]])
    smooth = np.linspace(0.0, max(0.25, float(s.max()) * 1.1), 200)
    anchors = [ana.confined_strength_ratio(v) for v in smooth]
    fig, (ax_f, ax_e) = plt.subplots(1, 2, figsize=(10, 4))
    ax_f.plot(smooth, [a["eurocode"] for a in anchors], "k-", label="Eurocode 2, f_ck,c / f_ck")
    ax_f.plot(smooth, [a["richart"] for a in anchors], "k--", label="Richart et al. 1928, 1 + 4.1 s")
    ax_f.fill_between(smooth, [a["eurocode"] * (1 - EUROCODE_TOLERANCE) for a in anchors],
                      [a["eurocode"] * (1 + EUROCODE_TOLERANCE) for a in anchors], color="0.85",
                      label=f"Eurocode +-{100 * EUROCODE_TOLERANCE:.0f} %")
    ax_f.plot(s, [r["strength_ratio"] for r in report["pressures"]], "o", color="C3", label=f"TBBM, {report['engine']}")
    ax_f.set(xlabel="sigma_2 / fc(0) (-)", ylabel="fc(sigma_2) / fc(0) (-)",
             title=f"concrete case {report['case']}, {report['size']}: fc(0) = {report['fck_pa'] / 1e6:.1f} MPa")
    ax_e.plot(smooth, [a["eurocode_strain"] for a in anchors], "k-", label="Eurocode 2, (f_ck,c / f_ck)^2")
    ax_e.plot(s, [r["strain_ratio"] for r in report["pressures"]], "o", color="C3", label="TBBM")
    ax_e.set(xlabel="sigma_2 / fc(0) (-)", ylabel="eps_c(sigma_2) / eps_c(0) (-)")
    for ax in (ax_f, ax_e):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(dest / "concrete.png", dpi=120)
    plt.close(fig)
    return written + [dest / "concrete.png"]
