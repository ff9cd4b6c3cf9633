"""The compression test as statistics: Table 4's cases over strength seeds and packings (`tbbm table4 --seeds`).

One packing and one strength seed are one draw: the weak zone, the band and part of fc', Ec, eps_c
and nu_c belong to the dice. Each (case, size, strength seed, packing seed) is one `tbbm uniaxial`
run folder ``<runs>/<size>/case<C>-s<S>-p<P>``; the rows go to ``<dest>/seeds.csv`` (merged with the
rows already there, so tiny, medium and paper rows live side by side), the spread per case and size
(mean, standard deviation, range) to ``spread.csv`` and ``seeds.md``, and ``seeds.png`` plots each
quantity's draws beside the paper's value and Eurocode 2's.

Packing seed 1 at paper size is the committed packing (validation/results/packing_paper.csv.gz) and at
tiny size the committed scenes/uniaxial/packing-tiny.csv, so those rows reproduce on any machine; other
packing seeds are generated (tbbm.scene.packing, cached), whose last bits depend on the processor.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from tbbm.analysis import eurocode as ec
from tbbm.studies import table4

ROOT = Path(__file__).resolve().parents[3]
TINY_PACKING = ROOT / "scenes" / "uniaxial" / "packing-tiny.csv"
#: the committed runs' settings, with a later stop: the stress down to 60 % of the peak or twice the
#: strain at peak, so the post-peak band has formed when the broken bonds are read (Table 4's runs stop
#: at 80 % or 1.3 x, while the softening has only begun)
SEED_RUN_SETTINGS = {**table4.RUN_SETTINGS, "stop_drop": 0.6, "stop_strain_factor": 2.0}
QUANTITIES = ("fc_mpa", "Ec_gpa", "eps_c", "nu_c", "band_inclination_deg")
COLUMNS = ["case", "size", "strength_seed", "packing_seed", "engine", "threads", "particles", "bonds", "fc_mpa",
           "Ec_gpa", "eps_c", "nu_c", "broken_fraction", "band_inclination_deg", "band_inclination_sd_deg",
           "band_flat_low_deg", "band_flat_high_deg", "band_shape", "band_plane_enrichment", "steps", "wall_seconds"]
KEY = ("case", "size", "strength_seed", "packing_seed")


def run_folder(runs: Path, case: int, size: str, strength_seed: int, packing_seed: int) -> Path:
    return Path(runs) / size / f"case{case}-s{strength_seed}-p{packing_seed}"


def packing_for(size: str, packing_seed: int) -> Path | None:
    """The packing file of a size and generator seed: the committed one for seed 1 (paper, tiny), else
    the generated one (cached); None lets run_uniaxial generate the default."""
    if packing_seed == 1 and size == "paper":
        return table4.PAPER_PACKING
    if packing_seed == 1 and size == "tiny" and TINY_PACKING.is_file():
        return TINY_PACKING
    from tbbm.cases.uniaxial import get_packing

    return get_packing(size, seed=packing_seed)


def run_seeds(runs: Path, cases, strength_seeds, packing_seeds=(1,), size: str = "paper", engine: str = "yade",
              threads: int = 2, quiet: bool = True, **overrides) -> list[dict]:
    """Run the (case, strength seed, packing seed) pairs of seed_pairs that have no summary.json yet with
    SEED_RUN_SETTINGS (and overrides); returns the rows of all of them."""
    from tbbm.studies.uniaxial import run_uniaxial

    rows = []
    for case in cases:
        for s, p in seed_pairs(strength_seeds, packing_seeds):
            out = run_folder(runs, case, size, s, p)
            if not (out / "summary.json").is_file():
                run_uniaxial(case, size=size, engine=engine, threads=threads, out=out, packing=packing_for(size, p),
                             seed=s, quiet=quiet, plots=False, **{**SEED_RUN_SETTINGS, **overrides})
            rows.append(seed_row(case, size, s, p, out, engine, threads))
    return rows


def seed_pairs(strength_seeds, packing_seeds) -> list[tuple[int, int]]:
    """The (strength seed, packing seed) pairs the two spreads of `spread` read: every strength seed on the
    first packing seed, then every other packing seed at the first strength seed (not the whole cross
    product: its other runs belong to neither spread)."""
    strength_seeds, packing_seeds = list(strength_seeds), list(packing_seeds)
    pairs = [(s, packing_seeds[0]) for s in strength_seeds]
    return pairs + [(strength_seeds[0], p) for p in packing_seeds[1:]]


def seed_row(case: int, size: str, strength_seed: int, packing_seed: int, folder: Path, engine: str = "yade",
             threads: int = 2) -> dict:
    """One row of seeds.csv from a finished run folder (Table 4's row of it, with the seeds)."""
    r = table4.case_row(case, Path(folder))
    row = {k: r.get(k) for k in COLUMNS if k in r}
    row.update(case=case, size=size, strength_seed=strength_seed, packing_seed=packing_seed, engine=engine,
               threads=threads)
    return row


def read_rows(path: Path) -> list[dict]:
    """seeds.csv's rows (numbers as floats, the key columns as ints), [] if there is none."""
    if not Path(path).is_file():
        return []
    with open(path) as f:
        rows = list(csv.DictReader(f))
    out = []
    for r in rows:
        row = {}
        for k, v in r.items():
            if k in ("case", "strength_seed", "packing_seed", "threads", "particles", "bonds", "steps"):
                row[k] = int(float(v)) if v not in ("", "nan") else None
            elif k in ("size", "engine", "band_shape"):
                row[k] = v
            else:
                row[k] = float(v) if v != "" else None
        out.append(row)
    return out


def merge_rows(old: list[dict], new: list[dict]) -> list[dict]:
    """old with new's rows added or replacing the row of the same (case, size, strength seed, packing seed)."""
    table = {tuple(r[k] for k in KEY): r for r in old}
    table.update({tuple(r[k] for k in KEY): r for r in new})
    order = {"tiny": 0, "small": 1, "medium": 2, "paper": 3}
    return sorted(table.values(), key=lambda r: (order.get(r["size"], 9), r["case"], r["packing_seed"], r["strength_seed"]))


def spread(rows: list[dict]) -> list[dict]:
    """Per (size, case, packing seeds varied or not): mean, sample standard deviation, min and max of each
    quantity over the rows, and their count. Two groups per case and size when both vary: the strength
    seeds on packing 1 ("strength") and packing seeds at strength seed 1 ("packing")."""
    out = []
    groups = {}
    for r in rows:
        if r["packing_seed"] == 1:
            groups.setdefault((r["size"], r["case"], "strength"), []).append(r)
        if r["strength_seed"] == 1:
            groups.setdefault((r["size"], r["case"], "packing"), []).append(r)
    for (size, case, varied), g in sorted(groups.items()):
        if len(g) < 2:
            continue
        row = {"size": size, "case": case, "varied": varied, "runs": len(g)}
        for q in QUANTITIES:
            v = np.array([x[q] for x in g if x.get(q) is not None and np.isfinite(x[q])], dtype=float)
            row.update({f"{q}_mean": float(v.mean()) if len(v) else math.nan,
                        f"{q}_sd": float(v.std(ddof=1)) if len(v) > 1 else math.nan,
                        f"{q}_min": float(v.min()) if len(v) else math.nan, f"{q}_max": float(v.max()) if len(v) else math.nan})
        out.append(row)
    return out


SPREAD_COLUMNS = ["size", "case", "varied", "runs"] + [f"{q}_{s}" for q in QUANTITIES for s in ("mean", "sd", "min", "max")]


def _write(path: Path, columns: list[str], rows: list[dict]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for r in rows:
            w.writerow([table4._fmt(r.get(c)) for c in columns])


def markdown(spreads: list[dict]) -> str:
    """The spread per case beside the paper's value and Eurocode 2's target."""
    lines = ["| size | case | varied | runs | fc' MPa: mean +- sd (range) | Ec(0.4) GPa | eps_c | nu_c | band deg |",
             "|---|---|---|---|---|---|---|---|---|"]
    fmts = {"fc_mpa": "{:.2f}", "Ec_gpa": "{:.2f}", "eps_c": "{:.5f}", "nu_c": "{:.3f}", "band_inclination_deg": "{:.0f}"}
    for s in spreads:
        cells = []
        for q in QUANTITIES:
            f = fmts[q]
            cells.append(f"{f.format(s[q + '_mean'])} +- {f.format(s[q + '_sd'])} ({f.format(s[q + '_min'])}-{f.format(s[q + '_max'])})")
        lines.append(f"| {s['size']} | {s['case']} | {s['varied']} | {s['runs']} | " + " | ".join(cells) + " |")
    lines += ["", "Paper (Table 4) and Eurocode 2 (f_cm = the case): "
              + "; ".join(f"case {c}: fc' {ec.PAPER_CASES[c]['fc_mpa']} MPa, Ec {ec.PAPER_CASES[c]['Ec_gpa']} GPa, "
                          f"eps_c {ec.PAPER_CASES[c]['eps_c']} (Eurocode eps_c1 {ec.targets(c)['eps_c1']:.5f}, "
                          f"E_cm {ec.targets(c)['E_cm_gpa_0.3']:.1f} GPa)" for c in table4.CASES)]
    return "\n".join(lines) + "\n"


def plot(rows: list[dict], dest: Path, size: str) -> Path | None:
    """seeds-<size>.png: each quantity's draws per case (strength seeds on packing 1) beside the paper's
    value (square) and Eurocode 2's (diamond)."""
    sel = [r for r in rows if r["size"] == size and r["packing_seed"] == 1]
    if not sel:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 4, figsize=(13, 3.4))
    for ax, (q, label, paper_key, code) in zip(axes, (("fc_mpa", "fc' (MPa)", "fc_mpa", lambda c: float(c)),
                                                     ("Ec_gpa", "Ec(0.4) (GPa)", "Ec_gpa", lambda c: ec.targets(c)["E_cm_gpa_0.3"]),
                                                     ("eps_c", "eps_c", "eps_c", lambda c: ec.targets(c)["eps_c1"]),
                                                     ("nu_c", "nu_c", "nu_c", None))):
        first = True
        for k, case in enumerate(table4.CASES):
            v = [r[q] for r in sel if r["case"] == case and r.get(q) is not None]
            if not v:
                continue
            ax.plot(np.full(len(v), k) + np.linspace(-0.1, 0.1, len(v)), v, "o", color="tab:blue", ms=4,
                    label="ours, one per seed" if first else None)
            ax.plot(k + 0.25, ec.PAPER_CASES[case][paper_key], "s", color="tab:orange", label="paper" if first else None)
            if code is not None:
                ax.plot(k + 0.35, code(case), "D", color="tab:green", label="Eurocode 2" if first else None)
            first = False
        ax.set_xticks(range(len(table4.CASES)), [f"case {c}" for c in table4.CASES])
        ax.set_title(label)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Spread over strength seeds ({size} specimen, packing 1)")
    fig.tight_layout()
    path = Path(dest) / f"seeds-{size}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write(rows: list[dict], dest: Path) -> list[dict]:
    """Merge rows into dest/seeds.csv and rewrite spread.csv, seeds.md and the plots; returns the merged rows."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    merged = merge_rows(read_rows(dest / "seeds.csv"), rows)
    _write(dest / "seeds.csv", COLUMNS, merged)
    spreads = spread(merged)
    _write(dest / "spread.csv", SPREAD_COLUMNS, spreads)
    (dest / "seeds.md").write_text(markdown(spreads))
    for size in sorted({r["size"] for r in merged}):
        plot(merged, dest, size)
    return merged
