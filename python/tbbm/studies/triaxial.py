"""`tbbm triaxial`: the drained triaxial test of a sand specimen inside a TBBM membrane, at one or several
confining pressures: writes the scenes (tbbm.cases.triaxial.triaxial_data), runs them on an engine and
analyses them (tbbm.analysis.triaxial). Results per pressure in OUT/p<kPa>kPa/ (the run folder, curves.csv,
bulge.csv), the summary in OUT/triaxial.json; collect_triaxial analyses runs already there again.
"""
from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from tbbm.analysis import triaxial as ana
from tbbm.cases.structures import scene_text
from tbbm.cases.triaxial import SAND, SAND_RADII, SAND_SIZES, triaxial_data
from tbbm.harness.output import json_text, read_snapshots
from tbbm.scene import packing as pk
from tbbm.scene.schema import load_scene

#: initial porosity target of the sand packings (the generator's dense random packing; the container's
#: wall effect leaves the reached porosity in the packing's meta line)
SAND_POROSITY = 0.37


def sand_packing(size: str, seed: int = 1, quiet: bool = True) -> tuple[Path, dict]:
    """The cached sand packing of a size (tbbm.scene.packing.cached_cylinder_packing): its path and meta."""
    if size not in SAND_SIZES:
        raise ValueError(f"--size {size!r}: unknown sand size (known: {', '.join(SAND_SIZES)})")
    d, h = SAND_SIZES[size]
    say = None if quiet else (lambda msg: print(f"tbbm triaxial: packing: {msg}", file=sys.stderr, flush=True))
    _, _, meta, path = pk.cached_cylinder_packing(d, h, *SAND_RADII, porosity=SAND_POROSITY, seed=seed, progress=say)
    return path, meta


#: the axial strains (-) at which the deviator is reported (the two boundaries are compared at 1 %)
REPORT_STRAINS = (0.005, 0.01, 0.02, 0.05, 0.10, 0.15)


def deviator_at_strains(curves: dict, strains=REPORT_STRAINS) -> dict:
    """{f"{eps:g}": q (Pa) at that axial strain} of shear curves (NaN where the run did not reach it)."""
    return {f"{e:g}": ana.value_at_strain(curves["eps_a"], curves["q"], e) for e in strains}


def analyse(run_dir: Path, info: dict) -> dict:
    """One pressure's results from its run folder (the JSON entries `tbbm triaxial --json` prints)."""
    import json

    rows = np.genfromtxt(run_dir / "records.csv", delimiter=",", names=True)
    final = np.array([p["pos"] for p in json.loads((run_dir / "summary.json").read_text())["particles"]])
    grains = info["grains"]
    outside = ana.grains_outside(final[:grains], final[grains:])
    t = rows["time"]
    iso = ana.isotropic_state(t, rows["stress_bottom"], rows["stress_top"], info["isotropic_time"])
    curves = ana.shear_curves(t, rows["gap"], rows["volume"], rows["stress_bottom"], info["confining"],
                              info["isotropic_time"])
    start = iso["row"]
    area_c = info["area"] * curves["area_factor"]
    # the membrane's own share of the axial stress (Pa): the axial force its end ring puts on the platen,
    # counted from the start of shearing as ASTM D4767's correction is (the isotropic stage's is not in q)
    axial = rows["membrane_axial"][start:]
    membrane_stress = -(axial - axial[0]) / area_c
    # the grains' radial stress on the membrane and the membrane's own hoop share of sigma_3 (runs whose
    # scenes predate the membrane_radial record have neither)
    radial = hoop = None
    if "membrane_radial" in rows.dtype.names:
        eps_theta, eps_z = ana.membrane_strains(rows["volume"], rows["gap"])
        radius_now = info["radius"] * (1.0 + eps_theta)
        radial = ana.radial_contact_stress(rows["membrane_radial"], rows["gap"], radius_now)
        hoop = ana.membrane_hoop_share(eps_theta, eps_z, info["section"]["Et"], info["section"]["nu"], radius_now)
    peak = ana.peak_state(curves)
    k = int(np.argmax(curves["q"]))
    at_strains = deviator_at_strains(curves)
    astm = ana.membrane_correction(peak["eps_a"], info["membrane_young"], info["membrane_thickness"],
                                   2.0 * info["radius"], peak["eps_v"])
    with open(run_dir.parent / "curves.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "eps_a", "eps_v", "sigma_1_pa", "q_pa", "membrane_stress_pa"]
                   + (["radial_stress_pa", "hoop_share_pa"] if radial is not None else []))
        columns = [curves["time"], curves["eps_a"], curves["eps_v"], curves["sigma_1"], curves["q"], membrane_stress]
        if radial is not None:
            columns += [radial[start:], hoop[start:]]
        for row in zip(*columns):
            w.writerow([f"{v:.10g}" for v in row])
    return {"confining_pa": info["confining"], "isotropic_axial_stress_pa": iso["axial_stress_bottom"],
            "isotropic_top_stress_pa": iso["axial_stress_top"],
            "isotropic_radial_stress_pa": float(radial[start]) if radial is not None else None,
            "isotropic_hoop_share_pa": float(hoop[start]) if hoop is not None else None,
            "deviator_at_1pct_pa": at_strains["0.01"], "deviator_at_strains_pa": at_strains,
            "peak_deviator_pa": peak["q"], "axial_strain_at_peak": peak["eps_a"],
            "volumetric_strain_at_peak": peak["eps_v"], "sigma_1_at_peak_pa": peak["sigma_1"],
            "membrane_share_pa": float(membrane_stress[k]), "membrane_share_astm_pa": astm,
            "final_axial_strain": float(curves["eps_a"][-1]), "final_deviator_pa": float(curves["q"][-1]),
            "grains_outside_membrane": outside, "membrane_nodes": int(len(final) - grains),
            # unconfined (a bonded specimen's fc(0)): no confining pressure to scale the inertial number by
            "inertial_number": (ana.inertial_number(info["strain_rate"], info["mean_diameter"], info["density"],
                                                    info["confining"]) if info["confining"] > 0 else None)}


def bulge_profiles(run_dir: Path, info: dict, bins: int = 10) -> list[dict]:
    """The membrane's radial profile at each snapshot of a run folder (tbbm.analysis.triaxial.membrane_profile),
    in time order: axial_strain (-, from the platen gap at the start of shearing, as shear_curves counts it),
    z_fraction (-), radius_m (m), radial_strain (radius / R_m - 1, R_m the nodes' initial radius), nodes per
    bin and bulge (bulge_ratio, -). The bottom platen is fixed at z = 0, so the top one stands at the gap,
    interpolated in the records' time at the snapshot's time. No snapshots folder: []."""
    snapshots = read_snapshots(run_dir)
    if not snapshots:
        return []
    rows = np.genfromtxt(run_dir / "records.csv", delimiter=",", names=True)
    start = ana.isotropic_state(rows["time"], rows["stress_bottom"], rows["stress_top"], info["isotropic_time"])["row"]
    gap_start = float(rows["gap"][start])
    radius_start = info["membrane"]["radius"]
    profiles = []
    for _, t, positions in snapshots:
        gap = float(np.interp(t, rows["time"], rows["gap"]))
        prof = ana.membrane_profile(positions[info["grains"]:], 0.0, gap, bins)
        profiles.append({"axial_strain": (gap_start - gap) / gap_start, "z_fraction": prof["z_fraction"].tolist(),
                         "radius_m": prof["radius_m"].tolist(),
                         "radial_strain": (prof["radius_m"] / radius_start - 1.0).tolist(),
                         "nodes": prof["nodes"].tolist(), "bulge": ana.bulge_ratio(prof["radius_m"])})
    return profiles


def analyse_bulge(run_dir: Path, info: dict) -> list[dict]:
    """bulge_profiles of a run folder written to bulge.csv beside its curves.csv (one row per snapshot and
    height bin: axial_strain, z_fraction, radius_m, radial_strain); returns the compact summary, a list of
    {axial_strain, bulge} per snapshot. No snapshots: nothing written, []."""
    profiles = bulge_profiles(run_dir, info)
    if not profiles:
        return []
    with open(run_dir.parent / "bulge.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["axial_strain", "z_fraction", "radius_m", "radial_strain"])
        for p in profiles:
            for z, radius, strain in zip(p["z_fraction"], p["radius_m"], p["radial_strain"]):
                w.writerow([f"{v:.10g}" for v in (p["axial_strain"], z, radius, strain)])
    return [{"axial_strain": p["axial_strain"], "bulge": p["bulge"]} for p in profiles]


def finish_report(fields: dict, results: list, out: Path, wall_seconds_total: float,
                  sigma_3_key: str = "confining_pa") -> dict:
    """The report of a series: `fields` (material, size, engine, ...), the per-pressure results, Mohr-Coulomb
    through the peaks (sigma_3 of each result's `sigma_3_key`, sigma_1 its sigma_1_at_peak_pa), the output
    folder and the wall time; written to OUT/triaxial.json and returned."""
    fit = ana.mohr_coulomb([r[sigma_3_key] for r in results], [r["sigma_1_at_peak_pa"] for r in results])
    report = {**fields, "pressures": results, "friction_angle_deg": fit["friction_angle_deg"],
              "cohesion_pa": fit["cohesion_pa"], "out": str(out), "wall_seconds_total": wall_seconds_total}
    (out / "triaxial.json").write_text(json_text(report, indent=1))
    return report


def run_scene(eng, engine: str, threads: int, data: dict, scene_path: Path, title: str, describe=None) -> tuple:
    """Write scene data to scene_path (its folder is the run folder), run it on the engine module `eng`
    (named `engine`; `threads` OpenMP threads of yade or MPI ranks of liggghts) and return the run's
    summary and the loaded scene (for an analysis that needs it, without loading it again);
    describe(scene), when given, is the start of the line printed before the run."""
    run_dir = scene_path.parent
    run_dir.mkdir(parents=True, exist_ok=True)
    scene_path.write_text(scene_text(data, title))
    scene = load_scene(scene_path)
    prepared = eng.prepare(scene)
    if describe is not None:
        print(f"{describe(scene)}, dt = {prepared.dt:.4g} s, {prepared.steps} steps, {engine} -> {run_dir}",
              file=sys.stderr, flush=True)
    kwargs = {"yade": {"threads": threads}, "liggghts": {"np": threads}}.get(engine, {})
    return eng.run(scene, out=run_dir, prepared=prepared, progress=describe is not None, **kwargs), scene


def run_triaxial(confining: list, size: str = "tiny", engine: str = "liggghts", threads: int = 1, out=None,
                 seed: int = 1, quiet: bool = False, **settings) -> dict:
    """The sand specimen of `size` at each confining pressure (Pa); settings go to triaxial_data
    (isotropic_time, strain_rate, max_strain, dt_safety, damping). Returns the summary dict."""
    from tbbm.hosts import get_engine

    bad = [p for p in confining if not (p > 0 and math.isfinite(p))]
    if bad:
        raise ValueError(f"--confining {bad[0]!r}: a confining pressure must be > 0 Pa")
    out = Path(out) if out else Path("out") / f"triaxial-sand-{size}"
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    packing_path, meta = sand_packing(size, seed, quiet)
    d, h = SAND_SIZES[size]
    eng = get_engine(engine)
    results = []
    for p in confining:
        data, info = triaxial_data(p, str(packing_path.resolve()), d, h, SAND_RADII[0], grains=SAND, **settings)
        info["grains"] = int(meta["spheres"])
        run_dir = out / f"p{p / 1e3:g}kPa" / "run"
        summary, _ = run_scene(eng, engine, threads, data, run_dir / f"triaxial-sand-{size}-p{p / 1e3:g}kPa.toml",
                            f"Drained triaxial test, sand, {size}, sigma_3 = {p:g} Pa "
                            "(written by tbbm.cases.triaxial.triaxial_data)",
                            None if quiet else lambda scene: (
                                f"tbbm triaxial: sand {size}, sigma_3 = {p / 1e3:g} kPa: {meta['spheres']} grains, "
                                f"{scene.n_particles - meta['spheres']} membrane nodes"))
        r = analyse(run_dir, info)
        r["bulge"] = analyse_bulge(run_dir, info)
        r.update(steps=summary["steps"], dt=summary["dt"], wall_seconds=summary.get("wall_seconds"))
        results.append(r)
    return finish_report({"material": "sand", "size": size, "engine": engine, "grains": meta["spheres"],
                          "porosity": meta.get("porosity_reached"), "grain_material": SAND,
                          "radii_m": list(SAND_RADII), "diameter_m": d, "height_m": h},
                         results, out, time.time() - t0)


def collect_triaxial(confining: list, size: str = "tiny", out=None, seed: int = 1, **settings) -> dict:
    """run_triaxial's report rebuilt from the runs already in OUT/p<kPa>kPa/run, nothing run again: the
    analysis (curves.csv, bulge.csv, triaxial.json) is written into OUT as a run writes it; steps, dt and
    wall_seconds come from each run's summary.json, wall_seconds_total is the runs' sum. The settings
    must be the runs' own: a run whose scene file says otherwise is refused (ValueError), as is a folder
    without a finished run, before anything is analysed or written."""
    import json
    import tomllib

    bad = [p for p in confining if not (p > 0 and math.isfinite(p))]
    if bad:
        raise ValueError(f"--confining {bad[0]!r}: a confining pressure must be > 0 Pa")
    out = Path(out) if out else Path("out") / f"triaxial-sand-{size}"
    runs = [(p, out / f"p{p / 1e3:g}kPa" / "run") for p in confining]
    for p, run_dir in runs:
        needed = ["records.csv", "summary.json", f"triaxial-sand-{size}-p{p / 1e3:g}kPa.toml"]
        if not all((run_dir / name).is_file() for name in needed):
            raise ValueError(f"--collect: no finished run in {run_dir} ({', '.join(needed)} expected): "
                             "run `tbbm triaxial` without --collect first")
    packing_path, meta = sand_packing(size, seed)
    d, h = SAND_SIZES[size]
    infos = []
    for p, run_dir in runs:
        data, info = triaxial_data(p, str(packing_path.resolve()), d, h, SAND_RADII[0], grains=SAND, **settings)
        info["grains"] = int(meta["spheres"])
        infos.append(info)
        scene_path = run_dir / f"triaxial-sand-{size}-p{p / 1e3:g}kPa.toml"
        # the stage times and the strain the analysis splits the records by must be the run's
        ran = tomllib.loads(scene_path.read_text())["simulation"]
        differ = [k for k, v in data["simulation"].items() if ran.get(k) != v]
        if differ:
            k = differ[0]
            raise ValueError(f"--collect: {scene_path} has simulation.{k} = {ran.get(k)!r} where these settings give "
                             f"{data['simulation'][k]!r}: pass the run's --isotropic-time, --strain-rate, --max-strain")
    results, engines = [], []
    for (_, run_dir), info in zip(runs, infos):
        summary = json.loads((run_dir / "summary.json").read_text())
        r = analyse(run_dir, info)
        r["bulge"] = analyse_bulge(run_dir, info)
        r.update(steps=summary["steps"], dt=summary["dt"], wall_seconds=summary.get("wall_seconds"))
        results.append(r)
        engines.append(summary.get("engine"))
    return finish_report({"material": "sand", "size": size, "engine": ", ".join(dict.fromkeys(map(str, engines))),
                          "grains": meta["spheres"], "porosity": meta.get("porosity_reached"), "grain_material": SAND,
                          "radii_m": list(SAND_RADII), "diameter_m": d, "height_m": h},
                         results, out, sum(r["wall_seconds"] or 0.0 for r in results))


def write_results(report: dict, out: Path, dest: Path) -> list[Path]:
    """validation/triaxial/-style results of a `run_triaxial` report whose runs are in `out`: triaxial.csv
    (one row per pressure), the curves per pressure (curves_<kPa>kPa.csv), triaxial.json, and the plots
    q-eps_a, eps_v-eps_a and the Mohr circles at the peaks with the fitted envelope."""
    import shutil

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dest.mkdir(parents=True, exist_ok=True)
    written = []
    keys = [k for k in report["pressures"][0] if not isinstance(report["pressures"][0][k], (dict, list))]
    with open(dest / "triaxial.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for r in report["pressures"]:
            w.writerow([f"{r[k]:.8g}" if isinstance(r[k], float) else r[k] for k in keys])
    written.append(dest / "triaxial.csv")
    (dest / "triaxial.json").write_text(json_text(report, indent=1))
    written.append(dest / "triaxial.json")
    # stresses in kPa for sand, MPa for concrete
    unit, scale = ("MPa", 1e6) if report.get("material") == "concrete" else ("kPa", 1e3)
    fig, (ax_q, ax_v) = plt.subplots(1, 2, figsize=(10, 4))
    for r in report["pressures"]:
        kpa = f"{r['confining_pa'] / 1e3:g}"
        src = out / f"p{kpa}kPa" / "curves.csv"
        shutil.copyfile(src, dest / f"curves_{kpa}kPa.csv")
        written.append(dest / f"curves_{kpa}kPa.csv")
        c = np.genfromtxt(src, delimiter=",", names=True)
        label = f"sigma_3 = {r['confining_pa'] / scale:.4g} {unit}"
        ax_q.plot(100 * c["eps_a"], c["q_pa"] / scale, label=label)
        ax_v.plot(100 * c["eps_a"], 100 * c["eps_v"], label=label)
    ax_q.set(xlabel="axial strain eps_a (%)", ylabel=f"deviator q ({unit})",
             title=f"{report.get('material', 'sand')}, " + ("rigid lateral walls" if report.get("boundary") == "walls" else "TBBM membrane"))
    ax_v.set(xlabel="axial strain eps_a (%)", ylabel="volumetric strain eps_v (%, compression +)")
    for ax in (ax_q, ax_v):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(dest / "q_and_eps_v.png", dpi=120)
    plt.close(fig)
    written.append(dest / "q_and_eps_v.png")
    fig, ax = plt.subplots(figsize=(6, 4))
    top = 0.0
    for r in report["pressures"]:
        s3, s1 = r["confining_pa"] / scale, r["sigma_1_at_peak_pa"] / scale
        theta = np.linspace(0, math.pi, 200)
        centre, radius = 0.5 * (s1 + s3), 0.5 * (s1 - s3)
        ax.plot(centre + radius * np.cos(theta), radius * np.sin(theta))
        top = max(top, s1)
    phi, c = math.radians(report["friction_angle_deg"]), report["cohesion_pa"] / scale
    sigma = np.linspace(0, top, 50)
    ax.plot(sigma, c + sigma * math.tan(phi), "k--",
            label=f"phi = {report['friction_angle_deg']:.1f} deg, c = {c:.1f} {unit}")
    ax.set(xlabel=f"normal stress ({unit})", ylabel=f"shear stress ({unit})", title="Mohr circles at the peaks")
    ax.set_aspect("equal")
    ax.legend()
    fig.tight_layout()
    fig.savefig(dest / "mohr.png", dpi=120)
    plt.close(fig)
    written.append(dest / "mohr.png")
    # the membrane's radial profiles (analyse_bulge's bulge.csv, copied as bulge_<kPa>kPa.csv) and bulge.png,
    # one panel per pressure that has snapshots, a line per snapshot
    bulged = [(r, out / f"p{r['confining_pa'] / 1e3:g}kPa" / "bulge.csv") for r in report["pressures"]]
    bulged = [(r, src) for r, src in bulged if r.get("bulge") and src.is_file()]
    if bulged:
        fig, axes = plt.subplots(1, len(bulged), figsize=(1.0 + 3.2 * len(bulged), 4.5), sharey=True, squeeze=False)
        for ax, (r, src) in zip(axes[0], bulged):
            kpa = f"{r['confining_pa'] / 1e3:g}"
            shutil.copyfile(src, dest / f"bulge_{kpa}kPa.csv")
            written.append(dest / f"bulge_{kpa}kPa.csv")
            b = np.genfromtxt(src, delimiter=",", names=True)
            for eps_a in np.unique(b["axial_strain"]):
                at = b["axial_strain"] == eps_a
                ax.plot(100 * b["radial_strain"][at], b["z_fraction"][at], "o-", ms=3,
                        label=f"eps_a = {100 * eps_a:.1f} %")
            ax.set(xlabel="radial strain of the membrane (%)", title=f"sigma_3 = {kpa} kPa")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        axes[0][0].set(ylabel="height / platen gap (-)", ylim=(0.0, 1.0))
        fig.tight_layout()
        fig.savefig(dest / "bulge.png", dpi=120)
        plt.close(fig)
        written.append(dest / "bulge.png")
    return written
