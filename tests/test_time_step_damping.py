"""The damping factor of the critical step (docs/bond-algorithm.md section 3) is the real stability limit.

One leap-frog oscillator (k = m = 1, omega = 1) with the reference's non-viscous damping: the
step dt = xi x 2/(omega sqrt(1 + alpha)) must stay bounded for xi <= 0.995 and, for alpha >= 0.3
where the factor matters, grow already at xi = 1.01 (so the factor is neither loose nor unsafe
by more than 1 %). Bounded: |x| < 1e3 after 3000 steps from |x0| = 1 (an unstable step grows by
orders of magnitude per hundred steps; a stable one never exceeds about 1/xi^2 of the start).
"""
import math

import numpy as np
import pytest

from tbbm.harness.dynamics import nonviscous_damping
from tbbm.reference.timestep import critical_time_step, damping_time_step_factor
from tbbm.scene import SceneError

STARTS = ((1.0, 0.0), (1.0, 0.3), (1.0, -0.7), (1.0, 1.0))  # (x0, v0): several phases of the sign switch


def grows(xi: float, alpha: float, steps: int = 3000) -> bool:
    dt = xi * 2.0 * damping_time_step_factor(alpha)
    one = np.ones(1)
    for x0, v0 in STARTS:
        x, v = np.array([x0]), np.array([v0])
        for _ in range(steps):
            f = nonviscous_damping(-x, v, one, dt, alpha)
            v = v + dt * f
            x = x + dt * v
            if abs(x[0]) > 1e3:
                return True
    return False


@pytest.mark.parametrize("alpha", [0.0, 0.1, 0.3, 0.5, 0.7, 0.9])
def test_damped_leapfrog_is_stable_below_the_damped_critical_step(alpha):
    assert not any(grows(xi, alpha) for xi in (0.5, 0.8, 0.9, 0.95, 0.99, 0.995))


@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.7, 0.9])
def test_damped_leapfrog_grows_just_above_the_damped_critical_step(alpha):
    assert grows(1.01, alpha)


def test_undamped_limit_is_two_over_omega():
    assert not grows(0.999, 0.0) and grows(1.001, 0.0)


def test_critical_time_step_combines_and_refuses_bad_damping():
    assert critical_time_step(0.2, 0.1, 0.05, True, 0.5) == pytest.approx(0.05 / math.sqrt(1.5), rel=1e-15)
    assert critical_time_step(0.2, 0.1, 0.05, False, 0.0) == 0.1
    with pytest.raises(SceneError, match="simulation.damping"):
        damping_time_step_factor(1.0)
