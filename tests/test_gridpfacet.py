"""YADE's own grid elements (yade.gridpfacet) against the stiffness read in its code
(validation/structures/gridpfacet_compare.py): a grid link is kn = EA/l, ks = 12EI/l^3, kr = EI/l,
ktw = GJ/l, and its shear displacement is scaled by 2r/l while avoidGranularRatcheting is on (the
default), which makes it a Timoshenko element of Phi = l/(2r) - 1; with it off, Euler-Bernoulli's."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation" / "structures"))

import gridpfacet_compare as G  # noqa: E402

needs_yade = pytest.mark.skipif(not Path(G.YADE).exists(), reason=f"{G.YADE} missing (Debian package yade)")


@pytest.mark.parametrize("slenderness", [1.0, 5.0, 20.0])
@pytest.mark.parametrize("avoid_ratcheting", [True, False])
def test_chain_of_grid_links_has_the_tip_ratio_of_its_phi(slenderness, avoid_ratcheting):
    """The closed form 1 + Phi/(4 N^2) against a direct solve of the chain's planar stiffness."""
    links, radius = G.CANTILEVER_LINKS, 0.5 / slenderness
    length = G.LENGTH / links
    stiffness = G.grid_link_stiffness(G.S.E, G.S.NU, radius, length)
    K = G.chain_stiffness(links, length, stiffness, G.grid_shear_scale(radius, length, avoid_ratcheting))
    free = np.arange(3, 3 * (links + 1))
    load = np.zeros(3 * (links + 1))
    load[-2] = -1.0
    u = np.linalg.solve(K[np.ix_(free, free)], load[free])
    ratio = -u[-2] / (G.LENGTH ** 3 / (3.0 * G.S.circle_props(radius)["EI"]))
    assert ratio == pytest.approx(G.grid_cantilever_tip_ratio(slenderness, links, avoid_ratcheting), rel=1e-10)


@needs_yade
@pytest.mark.parametrize("avoid_ratcheting", [True, False])
def test_yade_grid_cantilever_obeys_the_read_stiffness(tmp_path, avoid_ratcheting):
    """Deep cantilever, L/d = 5, 10 links, P L^2/EI = 1e-5, in Debian's yade: the tip deflection over
    P L^3/3EI is 1 + Phi/(4 N^2) = 0.99875 with the defaults and 1 (Euler-Bernoulli) with
    avoidGranularRatcheting off; Timoshenko's closed form, 1.0217, is not what the grid gives."""
    slenderness = 5.0
    params = G.grid_parameters(G.CANTILEVER_LINKS, slenderness, G.CANTILEVER_LOAD, avoid_ratcheting, cost_steps=10)
    result = G.run_grid(params, tmp_path)
    print(json.dumps(result))
    value = G.cantilever_value(result["tip_y"], params["load"], params["radius"])
    predicted = G.grid_cantilever_tip_ratio(slenderness, G.CANTILEVER_LINKS, avoid_ratcheting)
    other = G.grid_cantilever_tip_ratio(slenderness, G.CANTILEVER_LINKS, not avoid_ratcheting)
    # the stop rule leaves the tip within ~1e-9 of its static value and P L^2/EI = 1e-5 keeps the
    # geometric non-linearity near 1e-10: 1e-6 is far below the 1.25e-3 between the two readings
    assert value == pytest.approx(predicted, rel=1e-6)
    assert abs(value / other - 1.0) > 1e-3
    assert abs(value / G.cf.timoshenko_cantilever_tip_ratio(slenderness, G.S.NU, G.S.FS) - 1.0) > 2e-2
    # the helper's stiffnesses as YADE holds them, the clamp carrying the whole load
    read = G.grid_link_stiffness(G.S.E, G.S.NU, params["radius"], G.LENGTH / G.CANTILEVER_LINKS)
    for name, k in read.items():
        assert result[name] == pytest.approx(k, rel=1e-12), name
    assert -result["root_force_y"] == pytest.approx(params["load"], rel=1e-6)
    assert result["status"] != "step cap" and math.isfinite(value)


def _plugin():
    from tbbm.hosts import yade as host

    return host.plugin_available()


@pytest.mark.yade
@pytest.mark.skipif(not _plugin()[0], reason=_plugin()[1] or "YADE plugin not built (make -C yade_plugin)")
def test_tbbm_yade_cantilever_and_its_timed_steps():
    """Model tbbm-yade: the deep cantilever (L/d = 5) on our YADE plugin gives Timoshenko's tip ratio like the
    reference engine, and the script's appended timing runs the engines alone, after the static state."""
    engine = G.TimedYade(cost_steps=500, cost_repeats=2)
    [row] = G.tbbm_rows("deep-cantilever", "tbbm-yade", engine, slenderness=5.0)
    assert row["status"] == "static" and row["rel_error"] < 1e-6
    timing = engine.last
    assert timing["cost_steps"] == 500 and len(timing["cost_repeats"]) == 2
    assert timing["steps_before"] == row["steps"]   # timed after the solve's own stop
    assert row["seconds_per_step"] == pytest.approx(min(timing["cost_repeats"]) / 500)
    assert "PyRunner" not in timing["engines"] and "TbbmBondEngine" in timing["engines"]
