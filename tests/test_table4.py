"""tbbm.studies.table4: a Table 4 from run folders."""
import csv
import json

import numpy as np
import pytest

from tbbm.analysis import eurocode as ec
from tbbm.studies import table4
from tbbm.harness.output import read_summary
def _fake_run(d, case, fc, Ec, eps_c):
    d.mkdir(parents=True)
    summary = {"fc_mpa": fc, "Ec_gpa": Ec, "eps_c": eps_c, "nu_c": 0.19, "particles": 100, "bonds": 400,
               "Ec_gauge_gpa": Ec * 1.2, "nu_c_gauge": 0.2, "porosity": 0.37, "broken_fraction": 0.2,
               "broken_by_mode": {"tensile": 75, "compressive": 5, "shear": 20}, "xi": 0.8, "dt": 2e-7,
               "steps": 1000, "threads": 2, "wall_seconds": 60.0, "seconds_per_step": 0.05,
               "diameter_m": 0.1, "height_m": 0.1}
    (d / "summary.json").write_text(json.dumps(summary))
    (d / "run.json").write_text(json.dumps({"bonds": 400}))
    eps = np.linspace(0, 2 * eps_c, 50)
    with open(d / "curves.csv", "w") as f:
        f.write("iter,strain,stress,broken\n")
        for k, e in enumerate(eps):
            f.write(f"{10 * k},{e},{1e6 * fc * ec.stress_ratio(min(e, eps_c), fc)},{int(1e5 * e)}\n")
    # broken after the peak on the plane z = x (45 degrees)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-0.05, 0.05, 200), rng.uniform(-0.05, 0.05, 200)
    with open(d / "broken_bonds.csv", "w") as f:
        f.write("iter,time,strain,x,y,z,mode,mode_name,id1,id2\n")
        for k in range(200):
            f.write(f"{k},0,{1.5 * eps_c},{x[k]},{y[k]},{x[k] + rng.normal(0, 1e-4)},1,tensile,{k},{k + 1}\n")


def test_collect_writes_the_issue_columns_and_deviations(tmp_path):
    runs, dest = tmp_path / "runs", tmp_path / "dest"
    _fake_run(runs / "case48", 48, 50.0, 25.0, 0.0025)
    _fake_run(runs / "case28", 28, 28.4, 18.5, 0.001969)
    rows = table4.collect(runs, dest)
    assert [r["case"] for r in rows] == [28, 48]  # case 68 has no folder: left out, not invented
    with open(dest / "table4.csv") as f:
        got = list(csv.DictReader(f))
    assert list(got[0])[:7] == ["case", "fc_mpa", "Ec_gpa", "eps_c", "nu_c", "particles", "bonds"]
    r48 = got[1]
    assert float(r48["dev_fc_pct"]) == pytest.approx(100 * (50.0 - 48.5) / 48.5, rel=1e-5)
    assert float(r48["dev_eps_c_pct"]) == pytest.approx(100 * (0.0025 - 0.00232) / 0.00232, rel=1e-5)
    assert float(got[0]["dev_fc_pct"]) == pytest.approx(0.0, abs=1e-9)  # the paper's own numbers give 0
    assert float(r48["tensile_share"]) == pytest.approx(0.75)
    assert float(r48["band_inclination_deg"]) == pytest.approx(45.0, abs=1.0)
    # strain 0.003 is first reached at record k = ceil(0.003 / (2 eps_c / 49)) = 30 (iter 300): 15 s at 0.05 s/step
    assert float(r48["steps_to_0.003"]) == 300 and float(r48["wall_seconds_to_0.003"]) == pytest.approx(15.0)
    back = np.genfromtxt(dest / "case48" / "broken_bonds.csv.gz", delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert len(back) == 200
    for f in ("table4.md", "stress_strain_cases.png", "broken_bonds_cases.png", "case48/curves.csv"):
        assert (dest / f).is_file(), f
    assert "| fc' (MPa) | 28.4 | 28.4 | +0.0 |" in (dest / "table4.md").read_text()


def test_committed_json_has_no_machine_paths():
    from pathlib import Path

    root = Path(table4.__file__).resolve().parents[3]
    text = f'{{"out": "{root}/out/full/case48", "packing": "{Path.home()}/.cache/tbbm/p.csv", "root": "{root}"}}'
    assert table4.portable_paths(text) == '{"out": "out/full/case48", "packing": "~/.cache/tbbm/p.csv", "root": "."}'


def test_committed_runs_are_on_the_committed_packing():
    """validation/results holds the packing its runs used: same sphere count and bond count (eta 1.1)
    in the packing, in packing_paper.txt and in every case's summary.json, and --run defaults to it.
    Exact integers: one different packing would change the bond count (115,769 against 115,745 for
    the two machines' packings of the same seed)."""
    from pathlib import Path

    from tbbm.scene import packing as P

    path = table4.default_packing("paper")
    assert path == table4.PAPER_PACKING and path.is_file() and table4.default_packing("tiny") is None
    pos, radius, meta = P.load_packing(path)
    bonds = len(P.bond_pairs_within(pos, radius, 1.1))
    report = (path.parent / "packing_paper.txt").read_text()
    stated = {line.split()[0]: line.split()[-2] for line in report.splitlines()
              if line.startswith(("spheres ", "bonds, eta = 1.1 "))}
    assert stated == {"spheres": str(len(radius)), "bonds,": str(bonds)}, stated
    for case in table4.CASES:
        s = read_summary(Path(path.parent) / f"case{case}" / "summary.json")
        assert (s["particles"], s["bonds"]) == (len(radius), bonds), case
