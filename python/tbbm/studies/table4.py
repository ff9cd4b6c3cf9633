"""The paper's Table 4 from our own full-scale runs: collect, compare, plot (`tbbm table4`).

    tbbm table4 [--runs out/full] [--dest validation/results] [--run] [--size paper] [--threads 2]

Each case (28, 48, 68 MPa, Table 3 parameters) is one `tbbm uniaxial` run folder ``<runs>/case<N>``.
``--run`` first runs the cases whose folder has no summary.json, with the settings of
``RUN_SETTINGS`` (stated in the output). The light files of each run (curves, summary, plots) are
copied to ``<dest>/case<N>/``; ``<dest>/table4.csv`` and ``table4.md`` put our numbers beside the
paper's and Eurocode 2's, and two PNGs overlay the cases as the paper's Figs 10 and 11.
"""
from __future__ import annotations

import csv
import gzip
import math
import shutil
from pathlib import Path

import numpy as np

from tbbm.analysis import eurocode as ec
from tbbm.analysis.band import band_plane, cylinder_cov, post_peak_band  # noqa: F401 (band_plane: the study's API)
from tbbm.harness.output import read_summary
CASES = (28, 48, 68)
#: The columns of the paper's Table 4 first, then the comparison columns.
COLUMNS = ["case", "fc_mpa", "Ec_gpa", "eps_c", "nu_c", "particles", "bonds", "strain_basis",
           "Ec_platen_gpa", "eps_c_platen", "nu_c_platen", "porosity", "broken_fraction", "zero_strength_bonds", "tensile_share",
           "band_inclination_deg", "band_concentration", "band_inclination_sd_deg", "band_flat_low_deg",
           "band_flat_high_deg", "band_shape", "band_plane_enrichment", "paper_fc_mpa", "paper_Ec_gpa", "paper_eps_c", "paper_nu_c",
           "dev_fc_pct", "dev_Ec_pct", "dev_eps_c_pct", "eurocode_eps_c1", "eurocode_Ecm_gpa_0.3",
           "eurocode_Ecm_gpa_1/3", "xi", "dt", "steps", "threads", "wall_seconds",
           "steps_to_0.003", "wall_seconds_to_0.003"]
#: Settings of the committed full-scale runs (xi 0.8 is justified in docs/accuracy-cost.md and
#: benchmarks/results/results.md: 1.0 held, 1.2 diverged; the stop rules end the run once the
#: softening branch is clear, at 0.8 x peak or 1.3 x the strain at peak).
RUN_SETTINGS = {"xi": 0.8, "stop_drop": 0.8, "stop_strain_factor": 1.3}
#: Light files of a run folder that are committed (VTK and the full bond list stay in the run folder).
#: The packing of the committed paper-size runs (gzipped CSV of tbbm.scene.packing), see default_packing.
PAPER_PACKING = Path(__file__).resolve().parents[3] / "validation" / "results" / "packing_paper.csv.gz"
LIGHT_FILES = ("summary.json", "run.json", "curves.csv", "broken_bonds.csv", "stress_strain.png",
               "broken_bonds.png", "failure_modes.png", "slice.png")


def steps_to_strain(curves_csv: Path, strain: float = 0.003) -> float:
    """Steps from the start of loading to the first record at or beyond an axial strain (NaN if never)."""
    cv = np.genfromtxt(curves_csv, delimiter=",", names=True)
    hit = np.nonzero(cv["strain"] >= strain)[0]
    return float(cv["iter"][hit[0]]) if len(hit) else float("nan")


def case_row(case: int, run_dir: Path) -> dict:
    """One Table 4 row from a run folder's summary.json (and curves.csv, broken_bonds.csv)."""
    s = read_summary(Path(run_dir) / "summary.json")
    s.update({k: math.nan for k in ("fc_mpa", "Ec_gpa", "eps_c", "nu_c") if s.get(k, 0) is None})  # NaN written as null
    n3 = steps_to_strain(Path(run_dir) / "curves.csv")
    # failure records carry the platen-gap strain
    band = post_peak_band(Path(run_dir) / "broken_bonds.csv", s.get("eps_c_platen", s["eps_c"]), s.get("diameter_m") or 0.1,
                          s.get("height_m") or 0.2)
    paper = ec.PAPER_CASES[case]
    t = ec.targets(case)
    bm = s.get("broken_by_mode") or {}
    total = sum(bm.values()) or 1
    return {
        "case": case, "fc_mpa": s["fc_mpa"], "Ec_gpa": s["Ec_gpa"], "eps_c": s["eps_c"], "nu_c": s["nu_c"],
        "particles": s["particles"], "bonds": s["bonds"], "strain_basis": s.get("strain_basis", "platen"),
        "Ec_platen_gpa": s.get("Ec_platen_gpa"), "eps_c_platen": s.get("eps_c_platen"), "nu_c_platen": s.get("nu_c_platen"),
        "porosity": s.get("porosity"), "broken_fraction": s.get("broken_fraction"),
        "zero_strength_bonds": s.get("zero_strength_bonds", 0),
        "tensile_share": bm.get("tensile", 0) / total,
        "band_inclination_deg": band["inclination_deg"], "band_concentration": band["concentration"],
        "band_inclination_sd_deg": band.get("inclination_sd_deg"), "band_flat_low_deg": band.get("inclination_flat_low_deg"),
        "band_flat_high_deg": band.get("inclination_flat_high_deg"), "band_shape": band["shape"],
        "band_plane_enrichment": band.get("plane_enrichment"),
        "paper_fc_mpa": paper["fc_mpa"], "paper_Ec_gpa": paper["Ec_gpa"], "paper_eps_c": paper["eps_c"],
        "paper_nu_c": paper["nu_c"],
        "dev_fc_pct": ec.deviation(s["fc_mpa"], paper["fc_mpa"]),
        "dev_Ec_pct": ec.deviation(s["Ec_gpa"], paper["Ec_gpa"]),
        "dev_eps_c_pct": ec.deviation(s["eps_c"], paper["eps_c"]),
        "eurocode_eps_c1": t["eps_c1"], "eurocode_Ecm_gpa_0.3": t["E_cm_gpa_0.3"], "eurocode_Ecm_gpa_1/3": t["E_cm_gpa_1/3"],
        "xi": s.get("xi"), "dt": s.get("dt"), "steps": s.get("steps"), "threads": s.get("threads"),
        "wall_seconds": s.get("wall_seconds"),
        # the cost target: steps and seconds to strain 0.003 (at the run's mean cost per step, setup excluded)
        "steps_to_0.003": n3, "wall_seconds_to_0.003": n3 * s["seconds_per_step"] if s.get("seconds_per_step") else None,
    }


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    return str(v)


def write_csv(rows: list[dict], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([_fmt(r.get(c)) for c in COLUMNS])


def markdown(rows: list[dict]) -> str:
    """Table 4 beside the paper's, one column pair per case."""
    head = "| quantity | " + " | ".join(f"case {r['case']}: ours | paper | dev %" for r in rows) + " |"
    sep = "|---|" + "---|---|---|" * len(rows)
    lines = [head, sep]

    def line(label, key, pkey, fmt):
        cells = []
        for r in rows:
            ours, paper = r[key], r[pkey]
            dev = "" if paper is None or ours is None else f"{ec.deviation(ours, paper):+.1f}"
            cells.append(f"{fmt(ours)} | {'' if paper is None else fmt(paper)} | {dev}")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    basis = rows[0].get("strain_basis", "platen") if rows else "platen"
    line("fc' (MPa)", "fc_mpa", "paper_fc_mpa", lambda v: f"{v:.1f}")
    line(f"Ec(0.4) (GPa), {basis} (compared)", "Ec_gpa", "paper_Ec_gpa", lambda v: f"{v:.1f}")
    line(f"eps_c, {basis} (compared)", "eps_c", "paper_eps_c", lambda v: f"{v:.6f}")
    line(f"nu_c(0.4), {basis} (compared)", "nu_c", "paper_nu_c", lambda v: f"{v:.3f}")
    if basis != "platen":
        line("Ec(0.4) (GPa), platen gap", "Ec_platen_gpa", "paper_Ec_gpa", lambda v: f"{v:.1f}")
        line("eps_c, platen gap", "eps_c_platen", "paper_eps_c", lambda v: f"{v:.6f}")
        line("nu_c(0.4), platen gap and whole-height shell", "nu_c_platen", "paper_nu_c",
             lambda v: "n/a" if v is None else f"{v:.3f}")
    extra = ["", "| run | " + " | ".join(f"case {r['case']}" for r in rows) + " |", "|---|" + "---|" * len(rows)]
    for label, key, fmt in (("particles", "particles", str), ("bonds", "bonds", str),
                            ("broken bonds at the end (% of loaded bonds)", "broken_fraction", lambda v: f"{100 * v:.1f}"),
                            ("zero-strength bonds (broken unloaded, apart)", "zero_strength_bonds", str),
                            ("tensile share of broken bonds (%)", "tensile_share", lambda v: f"{100 * v:.1f}"),
                            ("post-peak band inclination (deg from horizontal)", "band_inclination_deg", lambda v: f"{v:.0f}"),
                            ("post-peak band concentration (1 = diffuse)", "band_concentration", lambda v: f"{v:.2f}"),
                            ("band inclination: bootstrap sd (deg)", "band_inclination_sd_deg", lambda v: f"{v:.1f}"),
                            ("band inclination: fit within 5 % of its best (deg)", "band_flat_low_deg", None),
                            ("band shape (densest plane's enrichment)", "band_shape", None),
                            ("Eurocode eps_c1", "eurocode_eps_c1", lambda v: f"{v:.6f}"),
                            ("Eurocode E_cm exp 0.3 / 1/3 (GPa)", None, None),
                            ("xi, steps, threads", None, None), ("wall time (min)", "wall_seconds", lambda v: f"{v / 60:.1f}"),
                            ("wall time to strain 0.003 (min)", "wall_seconds_to_0.003", lambda v: f"{v / 60:.1f}")):
        if key is None and label.startswith("Eurocode"):
            cells = [f"{r['eurocode_Ecm_gpa_0.3']:.1f} / {r['eurocode_Ecm_gpa_1/3']:.1f}" for r in rows]
        elif key is None:
            cells = [f"{r['xi']:.2f}, {r['steps']}, {r['threads']}" for r in rows]
        elif key == "band_flat_low_deg":
            cells = ["" if r.get(key) is None else f"{r[key]:.0f}-{r['band_flat_high_deg']:.0f}" for r in rows]
        elif key == "band_shape":
            cells = [f"{r[key]} ({r['band_plane_enrichment']:.1f})" if r.get("band_plane_enrichment") is not None
                     else str(r.get(key, "")) for r in rows]
        else:
            cells = [fmt(r[key]) if r.get(key) is not None else "" for r in rows]
        extra.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines + extra) + "\n"


def plot_cases(run_dirs: dict[int, Path], dest: Path) -> list[str]:
    """stress_strain_cases.png (cf. Fig. 10) and broken_bonds_cases.png (cf. Fig. 11)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {28: "tab:blue", 48: "tab:green", 68: "tab:red"}
    fig, ax = plt.subplots(figsize=(7, 4.5))
    fig2, ax2 = plt.subplots(figsize=(7, 4.5))
    for case, d in sorted(run_dirs.items()):
        cv = np.genfromtxt(Path(d) / "curves.csv", delimiter=",", names=True)
        run = read_summary(Path(d) / "run.json")
        summary = Path(d) / "summary.json"
        basis = read_summary(summary).get("strain_basis", "platen") if summary.is_file() else "platen"
        c = colours.get(case, "k")
        strain = cv["strain_gauge"] if basis == "gauge" else cv["strain"]
        ax.plot(strain * 1e3, cv["stress"] / 1e6, "-", color=c, lw=1.5, label=f"DEM case {case} ({basis} strain)")
        e, s = ec.curve(case, ec.EXPONENT_CODE)
        ax.plot(e * 1e3, s, "--", color=c, lw=1, label=f"Eurocode 2, f_cm = {case} MPa")
        p = ec.PAPER_CASES[case]
        ax.plot([p["eps_c"] * 1e3], [p["fc_mpa"]], "s", color=c, mfc="none", ms=6)
        loaded = max(run["bonds"] - int(run.get("zero_strength_bonds") or 0), 1)
        ax2.plot(cv["strain"] * 1e3, 100.0 * cv["broken"] / loaded, "-", color=c, label=f"case {case}")
    ax.plot([], [], "ks", mfc="none", label="paper Table 4 peaks")
    ax.set_xlabel("axial strain (‰)")
    ax.set_ylabel("axial stress (MPa)")
    ax.set_title("DEM against Eurocode 2 for three concrete strengths (cf. Fig. 10)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(dest / "stress_strain_cases.png", dpi=130)
    ax2.set_xlabel("axial strain (‰)")
    ax2.set_ylabel("broken bonds (% of initial bonds)")
    ax2.set_title("Progression of broken bonds (cf. Fig. 11)")
    ax2.legend()
    fig2.tight_layout()
    fig2.savefig(dest / "broken_bonds_cases.png", dpi=130)
    plt.close(fig)
    plt.close(fig2)
    return ["stress_strain_cases.png", "broken_bonds_cases.png"]


def portable_paths(text: str) -> str:
    """Text with this checkout's absolute path made relative and the home folder written ~."""
    root = str(Path(__file__).resolve().parents[3])
    return text.replace(root + "/", "").replace(root, ".").replace(str(Path.home()), "~")


def collect(runs: Path, dest: Path, cases=CASES) -> list[dict]:
    """Rows for the cases whose run folder is complete; copies their light files and writes the tables."""
    runs = Path(runs)
    found = {c: runs / f"case{c}" for c in cases if (runs / f"case{c}" / "summary.json").is_file()}
    return collect_folders(found, dest)


CALIBRATION_COLUMNS = ["case", "E_b_gpa", "S_T_mpa", "table3_E_b_gpa", "table3_S_T_mpa", "runs", "converged",
                       "fc_mpa", "target_fc_mpa", "dev_fc_pct", "eps_c", "target_eps_c", "dev_eps_c_pct",
                       "Ec_gpa", "eurocode_Ecm_gpa_0.3", "dev_Ec_eurocode_pct", "nu_c", "wall_seconds"]


def collect_calibrated(results: list[dict], dest: Path, wall_seconds: float | None = None) -> list[dict]:
    """validation/results/calibrated/: Table 4 of each calibration's last run (``case`` = the target
    strength, the columns of table4.csv) and calibration.csv (our E_b, S_T beside Table 3's, runs, the
    misses, the wall time of each calibration); `wall_seconds` of the whole calibration in calibration.md."""
    dest = Path(dest)
    found = {int(round(r["target_fc_mpa"])): Path(r["out"]) / f"iter{len(r['history'])}" for r in results}
    rows = collect_folders(found, dest)
    cal = []
    for r in sorted(results, key=lambda r: r["target_fc_mpa"]):
        case = int(round(r["target_fc_mpa"]))
        last = r["history"][-1]
        paper = ec.PAPER_CASES.get(case, {})
        t = ec.targets(case)
        cal.append({"case": case, "E_b_gpa": r["E_b"] / 1e9, "S_T_mpa": r["S_T"] / 1e6,
                    "table3_E_b_gpa": paper.get("E_b", math.nan) / 1e9, "table3_S_T_mpa": paper.get("S_T", math.nan) / 1e6,
                    "runs": len(r["history"]), "converged": r["converged"], "fc_mpa": last["fc_mpa"],
                    "target_fc_mpa": r["target_fc_mpa"], "dev_fc_pct": ec.deviation(last["fc_mpa"], r["target_fc_mpa"]),
                    "eps_c": last["eps_c"], "target_eps_c": r["target_eps_c"],
                    "dev_eps_c_pct": ec.deviation(last["eps_c"], r["target_eps_c"]), "Ec_gpa": last["Ec_gpa"],
                    "eurocode_Ecm_gpa_0.3": t["E_cm_gpa_0.3"], "dev_Ec_eurocode_pct": ec.deviation(last["Ec_gpa"], t["E_cm_gpa_0.3"]),
                    "nu_c": last["nu_c"], "wall_seconds": sum(h["wall_seconds"] or 0.0 for h in r["history"])})
    with open(dest / "calibration.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(CALIBRATION_COLUMNS)
        for c in cal:
            w.writerow([_fmt(c[k]) for k in CALIBRATION_COLUMNS])
    lines = ["| target fc' (MPa) | E_b GPa (Table 3) | S_T MPa (Table 3) | runs | fc' (dev) | eps_c (dev) | "
             "Ec(0.4) GPa (vs Eurocode E_cm) | nu_c | wall min |", "|---|---|---|---|---|---|---|---|---|"]
    for c in cal:
        lines.append(f"| {c['case']} | {c['E_b_gpa']:.2f} ({c['table3_E_b_gpa']:g}) | {c['S_T_mpa']:.1f} ({c['table3_S_T_mpa']:g}) | "
                     f"{c['runs']}{'' if c['converged'] else ' (not converged)'} | {c['fc_mpa']:.2f} ({c['dev_fc_pct']:+.1f} %) | "
                     f"{c['eps_c']:.5f} ({c['dev_eps_c_pct']:+.1f} %) | {c['Ec_gpa']:.1f} ({c['dev_Ec_eurocode_pct']:+.1f} %) | "
                     f"{c['nu_c']:.3f} | {c['wall_seconds'] / 60:.1f} |")
    if wall_seconds is not None:
        lines += ["", f"Wall time of the whole calibration (every run, set-up included): {wall_seconds / 60:.1f} min."]
    (dest / "calibration.md").write_text("\n".join(lines) + "\n")
    return cal


def collect_folders(found: dict, dest: Path) -> list[dict]:
    """Rows for run folders {case: folder}; copies their light files and writes the tables into dest."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    rows = [case_row(c, d) for c, d in sorted(found.items())]
    for c, d in found.items():
        (dest / f"case{c}").mkdir(exist_ok=True)
        for name in LIGHT_FILES:
            if not (d / name).is_file():
                continue
            if name.endswith(".json"):  # paths of this machine become checkout-relative or ~
                (dest / f"case{c}" / name).write_text(portable_paths((d / name).read_text()))
            elif name == "broken_bonds.csv":  # ~40,000 rows: gzip (numpy.genfromtxt reads it as is)
                with open(d / name, "rb") as src, gzip.GzipFile(dest / f"case{c}" / (name + ".gz"), "wb", mtime=0) as dst:
                    shutil.copyfileobj(src, dst)
            else:
                shutil.copy2(d / name, dest / f"case{c}" / name)
    if rows:
        write_csv(rows, dest / "table4.csv")
        (dest / "table4.md").write_text(markdown(rows))
        plot_cases(found, dest)
    return rows


def default_packing(size: str) -> Path | None:
    """The committed packing of the committed runs for the paper size (None for other sizes or if absent).

    The packing generator relaxes 28k spheres over ~20k FIRE iterations in NumPy, whose SIMD kernels
    differ in the last bit between processors: two machines grow different (equally valid) packings,
    115,769 and 115,745 bonds. Running on the committed file makes Table 4 the same on every machine.
    """
    return PAPER_PACKING if size == "paper" and PAPER_PACKING.is_file() else None


def run_missing(runs: Path, size: str = "paper", threads: int = 2, cases=CASES, quiet: bool = False,
                packing: Path | None = None, **overrides) -> None:
    """Run `tbbm uniaxial` with RUN_SETTINGS (and overrides) for each case that has no summary.json yet.

    packing: a packing file (CSV or .csv.gz) instead of the cached generated packing of ``size``.
    """
    from tbbm.studies.uniaxial import run_uniaxial

    for c in cases:
        out = Path(runs) / f"case{c}"
        if (out / "summary.json").is_file():
            continue
        run_uniaxial(c, size=size, threads=threads, out=out, quiet=quiet, packing=packing,
                     **{**RUN_SETTINGS, **overrides})
