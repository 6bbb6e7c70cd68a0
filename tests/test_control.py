"""Controllers (jaxship.control): each claim measured on closed-loop rollouts."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import control

DT = 1.0


def course_change(ship, gains, degrees=20.0, steps=500, env=None):
    op = control.tuning.operating_point(ship)
    delta_max, delta_dot_max = control.steering_limits(ship)
    ctl, cs = control.heading_autopilot(gains, math.radians(degrees), float(op.state.n), DT, delta_max,
                                        delta_dot_max)
    return jaxship.simulate(ship, op.state, ctl, dt=DT, steps=steps, controller_state=cs, env=env), delta_dot_max


@pytest.mark.slow
@pytest.mark.parametrize("ship_name", jaxship.builtin_ships())
def test_20_degree_course_change_overshoots_at_most_1_degree(ship_name):
    """Claim: with pole-placement gains from the linear model, a 20 deg course change
    overshoots by <= 1 deg, settles, and neither the command nor the rudder exceeds the
    steering machine's rate limit (every built-in ship)."""
    ship = jaxship.load_ship(ship_name)
    gains = control.tune_autopilot(ship)
    traj, rate_limit = course_change(ship, gains)
    psi = np.degrees(np.asarray(traj.psi))
    overshoot = psi.max() - 20.0
    assert overshoot <= 1.0, f"{ship_name}: overshoot {overshoot:.3f} deg"
    assert abs(psi[-1] - 20.0) < 0.2, f"{ship_name}: final heading {psi[-1]:.3f} deg"
    assert psi.max() > 19.5                                      # it did turn
    command_rate = np.abs(np.diff(np.asarray(traj.delta_c))) / DT
    rudder_rate = np.abs(np.diff(np.asarray(traj.delta))) / DT
    assert command_rate.max() <= rate_limit * (1 + 1e-9)
    assert rudder_rate.max() <= rate_limit * (1 + 1e-9)
