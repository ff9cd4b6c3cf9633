"""`tbbm triaxial --boundary walls`: the sand triaxial test between rigid frictionless lateral walls, beside
the membrane's (tbbm.studies.triaxial). The specimen is a square prism of the membrane specimen's
cross-section area and height, a dense packing of the same grains (box_packing); four lateral
walls, force-driven by sigma_3 on their faces' initial area, hold it (tbbm.cases.triaxial.box_triaxial_data).
Results per pressure in OUT/p<kPa>kPa/ (the run folder, curves.csv), the summary in OUT/triaxial.json;
compare_boundaries sets the two boundaries' curves side by side.
"""
from __future__ import annotations

import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from tbbm.analysis import triaxial as ana
from tbbm.cases.triaxial import SAND, SAND_RADII, SAND_SIZES, box_side, box_triaxial_data
from tbbm.scene import packing as pk
from tbbm.studies.triaxial import REPORT_STRAINS, SAND_POROSITY, deviator_at_strains, finish_report, run_scene


def box_packing(size: str, seed: int = 1, quiet: bool = True) -> tuple[Path, dict]:
    """The square prism of a sand size (side box_side(D), height H): a dense packing of the same grains by
    the project's generator in that prism (tbbm.scene.packing.box_packing, seed `seed`, the membrane
    specimen's porosity target), cached under ~/.cache/tbbm/packings. Returns its path and meta."""
    if size not in SAND_SIZES:
        raise ValueError(f"--size {size!r}: unknown sand size (known: {', '.join(SAND_SIZES)})")
    d, h = SAND_SIZES[size]
    say = None if quiet else (lambda msg: print(f"tbbm triaxial: packing: {msg}", file=sys.stderr, flush=True))
    _, _, meta, path = pk.cached_box_packing(box_side(d), h, *SAND_RADII, porosity=SAND_POROSITY, seed=seed,
                                             progress=say)
    return path, meta


def analyse_walls(run_dir: Path, info: dict) -> dict:
    """One pressure's results of a rigid-wall run folder (the entries `tbbm triaxial --boundary walls --json`
    prints); writes curves.csv beside the run folder (time_s, eps_a, eps_v, sigma_1_pa, q_pa, sigma_lat_pa)."""
    rows = np.genfromtxt(run_dir / "records.csv", delimiter=",", names=True)
    curves = ana.box_curves(rows["time"], rows["gap"], rows["gap_x"], rows["gap_y"], rows["stress_bottom"] * info["area"],
                            rows["force_x"], rows["force_y"], info["isotropic_time"])
    peak = ana.peak_state(curves)
    k = int(np.argmax(curves["q"]))
    at_strains = deviator_at_strains(curves)
    with open(run_dir.parent / "curves.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "eps_a", "eps_v", "sigma_1_pa", "q_pa", "sigma_lat_pa"])
        for row in zip(curves["time"], curves["eps_a"], curves["eps_v"], curves["sigma_1"], curves["q"],
                       curves["sigma_lat"]):
            w.writerow([f"{v:.10g}" for v in row])
    return {"confining_pa": info["confining"], "isotropic_axial_stress_pa": float(curves["sigma_1"][0]),
            "isotropic_lateral_stress_pa": float(curves["sigma_lat"][0]),
            "deviator_at_1pct_pa": at_strains["0.01"],
            "lateral_stress_at_1pct_pa": ana.value_at_strain(curves["eps_a"], curves["sigma_lat"], 0.01),
            "deviator_at_strains_pa": at_strains,
            "peak_deviator_pa": peak["q"], "axial_strain_at_peak": peak["eps_a"],
            "volumetric_strain_at_peak": peak["eps_v"], "sigma_1_at_peak_pa": peak["sigma_1"],
            "lateral_stress_at_peak_pa": float(curves["sigma_lat"][k]),
            "final_axial_strain": float(curves["eps_a"][-1]), "final_deviator_pa": float(curves["q"][-1]),
            "inertial_number": ana.inertial_number(info["strain_rate"], info["mean_diameter"], info["density"],
                                                   info["confining"])}


def run_walls(confining: list, size: str = "tiny", engine: str = "liggghts", threads: int = 1, out=None,
              seed: int = 1, quiet: bool = False, collect: bool = False, **settings) -> dict:
    """The prism of `size` between rigid walls at each confining pressure (Pa); settings go to
    box_triaxial_data (isotropic_time, strain_rate, max_strain, dt_safety, damping). collect: run nothing,
    analyse the runs already in OUT again (a missing run folder: ValueError). Returns the summary dict."""
    from tbbm.hosts import get_engine

    bad = [p for p in confining if not (p > 0 and math.isfinite(p))]
    if bad:
        raise ValueError(f"--confining {bad[0]!r}: a confining pressure must be > 0 Pa")
    out = Path(out) if out else Path("out") / f"triaxial-sand-{size}-walls"
    runs = [(p, out / f"p{p / 1e3:g}kPa" / "run") for p in confining]
    if collect:
        for _, run_dir in runs:
            if not ((run_dir / "records.csv").is_file() and (run_dir / "summary.json").is_file()):
                raise ValueError(f"--collect: no finished run in {run_dir} (records.csv, summary.json expected): "
                                 "run `tbbm triaxial --boundary walls` without --collect first")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    packing_path, meta = box_packing(size, seed, quiet)
    _, h = SAND_SIZES[size]
    side = meta["side"]
    eng = None if collect else get_engine(engine)
    results = []
    for p, run_dir in runs:
        data, info = box_triaxial_data(p, str(packing_path.resolve()), side, h, grains=SAND, **settings)
        if collect:
            summary = json.loads((run_dir / "summary.json").read_text())
        else:
            summary, _ = run_scene(eng, engine, threads, data, run_dir / f"triaxial-walls-sand-{size}-p{p / 1e3:g}kPa.toml",
                                f"Drained triaxial test between rigid walls, sand, {size}, sigma_3 = {p:g} Pa "
                                "(written by tbbm.cases.triaxial.box_triaxial_data)",
                                None if quiet else lambda scene: (
                                    f"tbbm triaxial: sand {size} between rigid walls, sigma_3 = {p / 1e3:g} kPa: "
                                    f"{meta['spheres']} grains, B = {side * 1e3:.2f} mm"))
        r = analyse_walls(run_dir, info)
        r.update(steps=summary["steps"], dt=summary["dt"], wall_seconds=summary.get("wall_seconds"))
        results.append(r)
    # Mohr-Coulomb through the peaks with the lateral stress the walls held there
    return finish_report({"material": "sand", "boundary": "walls", "size": size, "engine": engine,
                          "grains": meta["spheres"], "porosity": meta.get("porosity_reached"), "grain_material": SAND,
                          "radii_m": list(SAND_RADII), "side_m": side, "height_m": h},
                         results, out, sum(r["wall_seconds"] or 0.0 for r in results) if collect else time.time() - t0,
                         sigma_3_key="lateral_stress_at_peak_pa")


def compare_boundaries(membrane_dir: Path, walls_report: dict, walls_out: Path, dest: Path) -> list[Path]:
    """The two boundaries side by side: membrane_dir holds the membrane's curves_<kPa>kPa.csv (a `tbbm
    triaxial --dest` folder), walls_out the rigid-wall runs' p<kPa>kPa/curves.csv. Writes into dest
    boundary_comparison.csv (per pressure and REPORT_STRAINS axial strain: q and eps_v of each boundary and
    the walls' q over the membrane's) and boundaries.png (q and eps_v against eps_a, membrane solid, walls
    dashed). Pressures without a membrane curve are left out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dest.mkdir(parents=True, exist_ok=True)
    rows = []
    fig, (ax_q, ax_v) = plt.subplots(1, 2, figsize=(10, 4))
    for n, r in enumerate(walls_report["pressures"]):
        kpa = f"{r['confining_pa'] / 1e3:g}"
        src = membrane_dir / f"curves_{kpa}kPa.csv"
        if not src.is_file():
            continue
        m = np.genfromtxt(src, delimiter=",", names=True)
        w = np.genfromtxt(walls_out / f"p{kpa}kPa" / "curves.csv", delimiter=",", names=True)
        colour = f"C{n}"
        for c, style, label in ((m, "-", "membrane"), (w, "--", "rigid walls")):
            ax_q.plot(100 * c["eps_a"], c["q_pa"] / 1e3, style, color=colour, label=f"{kpa} kPa, {label}")
            ax_v.plot(100 * c["eps_a"], 100 * c["eps_v"], style, color=colour, label=f"{kpa} kPa, {label}")
        for e in REPORT_STRAINS:
            qm, qw = (ana.value_at_strain(c["eps_a"], c["q_pa"], e) for c in (m, w))
            vm, vw = (ana.value_at_strain(c["eps_a"], c["eps_v"], e) for c in (m, w))
            rows.append([r["confining_pa"], e, qm, qw, qw / qm if qm else math.nan, vm, vw])
    ax_q.set(xlabel="axial strain eps_a (%)", ylabel="deviator q (kPa)", title="sand: membrane and rigid walls")
    ax_v.set(xlabel="axial strain eps_a (%)", ylabel="volumetric strain eps_v (%, compression +)")
    for ax in (ax_q, ax_v):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(dest / "boundaries.png", dpi=120)
    plt.close(fig)
    with open(dest / "boundary_comparison.csv", "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["confining_pa", "eps_a", "q_membrane_pa", "q_walls_pa", "q_walls_over_membrane",
                      "eps_v_membrane", "eps_v_walls"])
        for row in rows:
            out.writerow([f"{v:.8g}" for v in row])
    return [dest / "boundary_comparison.csv", dest / "boundaries.png"]
