"""The time series' energy columns are second order in dt on every engine: a 3-particle chain spinning
about y with its middle particle vibrating, undamped, no contacts, two revolutions, run at dt_safety 0.2
and 0.1; the excursion (max - min over the rows) of K + U_bond + U_contact falls by at least 3.2x.

Why 3.2: a symplectic step's energy error is second order when its kinetic and potential energy are
taken at one instant, so halving dt divides the excursion by 4; 3.2 leaves room for the higher-order
terms.

Measured (J, dt_safety 0.2 / 0.1, ratio), the same to 4 digits on the reference, YADE and LIGGGHTS:
1.512e-3 / 3.764e-4 (4.02). With the kinetic energy of the half-step velocities beside the bond
energy of the whole step (before the energy columns shared one instant) the same chain gave
3.868e-2 / 1.933e-2 (2.00): first order.

Run: .venv/bin/python -m pytest tests/test_energy_order.py -q -s   (-s prints the measured values)
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import tbbm.reference.engine as reference
from engines import MODULES, engine_params
from tbbm.scene import scene_from_dict

ENGINES = engine_params()

RADIUS, YOUNG, DENSITY = 0.01, 1e9, 2500.0
# the spin, fixed in s^-1 for both steps: 0.01 x 2 / dt_crit of this chain (the critical step does not
# depend on dt_safety), so two revolutions take 3142 steps at dt_safety 0.2
SPIN_FRACTION, REVOLUTIONS = 0.01, 2.0
VIBRATION = 0.5  # the middle particle's extra velocity along z, as a fraction of the ends' spin speed


def chain(dt_safety: float) -> dict:
    """The chain along x through the origin, bonded 0-1-2, in rigid rotation about y (v = w x x, angular
    velocity w) plus a velocity of the middle particle along z (a bending vibration in the rotation plane),
    a row every step."""
    xs = [-2.0 * RADIUS, 0.0, 2.0 * RADIUS]
    data = {"simulation": {"steps": 1, "damping": 0.0, "contacts": "off", "dt_safety": dt_safety},
            "bond": {"young": YOUNG, "poisson": 0.3, "pairs": [[0, 1], [1, 2]]},
            "particle_material": {"density": DENSITY},
            "particles": [{"pos": [x, 0.0, 0.0], "radius": RADIUS} for x in xs],
            "output": {"every": 1, "track": [0, 1, 2]}}
    critical = reference.prepare(scene_from_dict(data)).time_steps["critical"]
    spin = SPIN_FRACTION * 2.0 / critical
    w = np.array([0.0, spin, 0.0])
    for k, x in enumerate(xs):
        v = np.cross(w, [x, 0.0, 0.0])
        if k == 1:
            v = v + np.array([0.0, 0.0, VIBRATION * spin * xs[-1]])
        data["particles"][k].update(velocity=v.tolist(), angular_velocity=w.tolist())
    data["simulation"]["steps"] = int(round(REVOLUTIONS * 2.0 * math.pi / (spin * dt_safety * critical)))
    return data


def excursion(summary: dict) -> float:
    """max - min over every row of kinetic + bond + contact energy (J): what a user plots."""
    ts = summary["_timeseries"]
    e = ts.column("kinetic_energy") + ts.column("bond_energy") + ts.column("contact_energy")
    return float(e.max() - e.min())


@pytest.mark.parametrize("engine", ENGINES)
def test_energy_excursion_is_second_order_in_dt(engine):
    runs = {}
    for xi in (0.2, 0.1):
        summary = engine.run(scene_from_dict(chain(xi)))
        assert summary["status"] == "completed"
        assert summary["energy"]["dissipated"] == 0.0 and summary["energy"]["external_work"] == 0.0
        runs[xi] = excursion(summary)
    ratio = runs[0.2] / runs[0.1]
    name = {module: key for key, module in MODULES.items()}[engine]
    print(f"\nMEASURED energy excursion [{name}]: dt_safety 0.2 {runs[0.2]:.4g} J, 0.1 {runs[0.1]:.4g} J, "
          f"ratio {ratio:.4g}")
    assert ratio >= 3.2  # second order gives 4x; 3.2x leaves room for the higher-order terms
