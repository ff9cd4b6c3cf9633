"""Structures in LIGGGHTS, what only this host has: 2 processors giving 1 processor's result bit for bit
under a follower pressure, the committed portal deck (liggghts_style/examples/in.portal) run by hand, the
fixes' error messages (sections, loads, hinge axes, type_material). The structure cases, hinges and members'
contact materials on YADE and on LIGGGHTS are test_structures_hosts.py. Skipped when the launcher is not built.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tbbm.cases import structures as S
from tbbm.hosts import HostFailed
from tbbm.hosts import liggghts as liggghts_engine
from tbbm.scene import load_scene, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "liggghts_style" / "examples"
_available, _why = liggghts_engine.launcher_available()
pytestmark = [pytest.mark.liggghts,
              pytest.mark.skipif(not _available, reason=_why or "LIGGGHTS launcher not built (make -C liggghts_style)")]


def check(result):
    assert result["engine"] == "liggghts"
    assert result["rel_error"] <= result["goal"], result


# --- processors, the committed deck, bad input -------------------------------------------------------------------

def test_two_processors_give_one_processors_membrane_bit_for_bit(tmp_path):
    """The membrane under its follower pressure (the case's scene, 2 x 1 x 1 processors) ends in the same
    state as on 1 processor, every bit: fix tbbm/load gathers its nodes and every processor computes the
    whole load in the file's order, the bonds are computed identically on both sides of a processor
    boundary, the sums of the ratio come from fixed per-atom orders."""
    one = S.membrane(liggghts_engine.on_ranks(1), out=tmp_path / "np1")
    two = S.membrane(liggghts_engine.on_ranks(2), out=tmp_path / "np2")
    check(one)
    assert one["steps"] == two["steps"] and one["value"] == two["value"]
    s1 = (tmp_path / "np1" / "liggghts" / "state.txt").read_text().splitlines()[1:]
    s2 = (tmp_path / "np2" / "liggghts" / "state.txt").read_text().splitlines()[1:]
    assert s1 == s2
    b1 = (tmp_path / "np1" / "liggghts" / "bonds.txt").read_text()
    b2 = (tmp_path / "np2" / "liggghts" / "bonds.txt").read_text()
    assert b1 == b2


def test_portal_deck_is_the_export_of_its_scene_and_runs_by_hand(tmp_path):
    """liggghts_style/examples/in.portal and its files are byte for byte the export of
    scenes/structures/portal.toml (name "portal"); run by hand in a copy of their folder, the deck stops
    static with the sway of the closed form within 0.5 %."""
    paths = liggghts_engine.export(load_scene(ROOT / "scenes" / "structures" / "portal.toml"), tmp_path / "x",
                                   name="portal")
    names = [p.name for p in paths]
    assert names == ["in.portal", "data.portal", "portal_particles.txt", "portal_pairs.txt", "portal_sections.txt",
                     "portal_load0.txt"]
    for path in paths:
        assert (EXAMPLES / path.name).read_bytes() == path.read_bytes(), (
            f"liggghts_style/examples/{path.name} is stale: regenerate it with tbbm.hosts.liggghts.export("
            "load_scene('scenes/structures/portal.toml'), 'liggghts_style/examples', name='portal')")
    run = tmp_path / "run"
    run.mkdir()
    for name in names:
        shutil.copy(EXAMPLES / name, run / name)
    proc = subprocess.run([str(liggghts_engine.LAUNCHER), "-in", "in.portal"], cwd=run, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:]
    header = (run / "state.txt").read_text().splitlines()[0].split()
    assert header[header.index("status") + 1] == "static"
    state = np.loadtxt(run / "state.txt", comments="#")
    sway = 0.5 * (state[1, 1] + state[2, 1])  # the top corners' mean x displacement (they start at x = 0, 1 m)
    sway -= 0.5 * (0.0 + 1.0)
    assert abs(sway / 5.952380952380953e-07 - 1.0) < 0.005  # portal_sway_ratio(1) H h^3/(E I_c)


def test_bad_sections_and_loads_name_the_keyword(tmp_path):
    """A bad value in fix bond/timoshenko's sections file or in a fix tbbm/load stops LIGGGHTS before the
    first step with one line naming the file, line and keyword (HostFailed carries it)."""
    scene = load_scene(ROOT / "scenes" / "structures" / "portal.toml")
    work = tmp_path / "w"
    liggghts_engine.export(scene, work, name="tbbm")
    sections = work / "tbbm_sections.txt"
    sections.write_text(sections.read_text().replace("radius 0.01", "radius -1", 1))
    with pytest.raises(HostFailed, match=r"sections tbbm_sections.txt line 2: .*radius"):
        liggghts_engine.run_deck(work / "in.tbbm", 1, timeout=120)
    liggghts_engine.export(scene, work, name="tbbm")
    deck = work / "in.tbbm"
    deck.write_text(deck.read_text().replace("tbbm/load dead file tbbm_load0.txt ramp 0",
                                             "tbbm/load dead file tbbm_load0.txt ramp -2"))
    with pytest.raises(HostFailed, match=r"ramp -2 must be >= 0"):
        liggghts_engine.run_deck(deck, 1, timeout=120)
    pairs = work / "tbbm_pairs.txt"
    liggghts_engine.export(scene, work, name="tbbm")
    pairs.write_text(pairs.read_text().replace(" 1\n", " 7\n", 1))
    with pytest.raises(HostFailed, match=r"pairs tbbm_pairs.txt line \d+: section 7 does not exist"):
        liggghts_engine.run_deck(work / "in.tbbm", 1, timeout=120)


def test_a_hinge_axis_off_the_bending_axes_is_refused(tmp_path):
    """A pairs line whose hinge axis is no bending axis of its bond (here along the bond) stops LIGGGHTS at
    bond creation, naming the bond and the axis."""
    from test_structures import _hinged_beam

    data, *_ = _hinged_beam()
    work = tmp_path / "w"
    liggghts_engine.export(scene_from_dict(data, name="hinged"), work, name="tbbm")
    pairs = work / "tbbm_pairs.txt"
    pairs.write_text(pairs.read_text().replace("4 0 0 1", "4 1 0 0"))
    with pytest.raises(HostFailed, match=r"bond 3 4: .*axis"):
        liggghts_engine.run_deck(work / "in.tbbm", 1, timeout=120)


def test_type_material_errors_name_the_keyword(tmp_path):
    """fix tbbm/contacts refuses a bad type_material naming it: the type, a misplaced or bad value, a value the
    core refuses (its ParameterError text), a type given twice."""
    scene = load_scene(ROOT / "scenes" / "structures" / "ball-on-member.toml")
    deck_dir = tmp_path / "deck"
    liggghts_engine.export(scene, deck_dir)
    deck = (deck_dir / "in.tbbm").read_text()
    line = next(ln for ln in deck.splitlines() if "tbbm/contacts" in ln)
    good = "type_material 2 young 10000000 poisson 0.45000000000000001 friction 0.80000000000000004"
    assert good in line
    cases = {
        "type_material 7 young": "type_material 7 is not an atom type",
        "type_material 2 young 1e7 poisson 0.7 friction": "type_material 2 poisson 0.7 (contact.poisson = 0.7",
        "type_material 2 young 1e7 friction 0.45 poisson": "type_material 2: friction where poisson belongs",
        "type_material 2 young abc poisson": "type_material 2 young abc is not a finite number",
    }
    old = {"type_material 7 young": "type_material 2 young",
           "type_material 2 young 1e7 poisson 0.7 friction": "type_material 2 young 10000000 poisson 0.45000000000000001 friction",
           "type_material 2 young 1e7 friction 0.45 poisson": "type_material 2 young 10000000 poisson 0.45000000000000001 friction",
           "type_material 2 young abc poisson": "type_material 2 young 10000000 poisson"}
    twice = line + " " + line[line.index("type_material"):]
    for bad, why in list(cases.items()) + [(None, "type_material 2 is given twice")]:
        text = deck.replace(line, twice) if bad is None else deck.replace(old[bad], bad, 1)
        if bad is not None:
            assert text != deck
        (deck_dir / "in.bad").write_text(text)
        proc = subprocess.run([str(liggghts_engine.LAUNCHER), "-in", "in.bad"], cwd=deck_dir, capture_output=True,
                              text=True, errors="replace", timeout=120)
        out = proc.stdout + proc.stderr
        assert proc.returncode != 0 and "Illegal fix tbbm/contacts command: " + why in out, (bad, out[-600:])
