"""The environment (jaxship.environment): current, wind, waves, each claim against an
independent reference (exact kinematics, Isherwood's table typed in again here, a force
balance solved by SciPy on the model's own force function, spectral moments from DNV)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship.environment import Current, Environment, Waves, Wind, spectra, waves, wind
from jaxship.manoeuvres.controllers import turning_controller

DT = 0.5


@pytest.fixture(scope="module")
def sr108():
    return jaxship.load_ship("sr108")


def _env_current(speed, towards_deg):
    return Environment(current=Current(jnp.asarray(speed), jnp.asarray(math.radians(towards_deg))))


@pytest.mark.slow
def test_turning_circle_in_current_drifts_by_current_times_time(sr108):
    """Claim: in a uniform current the track drifts by exactly c t and the water-relative
    motion is unchanged (1e-9, float64)."""
    x0 = sr108.initial_state(u=8.0, n=80.0)
    ctl, cs = turning_controller(math.radians(35.0), 80.0)
    calm = jaxship.simulate(sr108, x0, ctl, dt=DT, steps=800, controller_state=cs)
    c, towards = 1.5, 60.0
    cur = jaxship.simulate(sr108, x0, ctl, dt=DT, steps=800, controller_state=cs, env=_env_current(c, towards))
    t = np.asarray(calm.t)
    for field in ("u", "v", "r", "psi", "p", "phi", "delta", "n"):
        np.testing.assert_allclose(np.asarray(getattr(cur, field)), np.asarray(getattr(calm, field)), rtol=0,
                                   atol=1e-9, err_msg=field)
    np.testing.assert_allclose(np.asarray(cur.x) - np.asarray(calm.x), c * math.cos(math.radians(towards)) * t,
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.asarray(cur.y) - np.asarray(calm.y), c * math.sin(math.radians(towards)) * t,
                               rtol=0, atol=1e-9)
    assert abs(float(calm.psi[-1])) > math.radians(300)   # it did turn a circle's worth


def test_straight_running_over_ground_is_U_plus_c(sr108):
    """Claim: running straight, the speed over ground is U + c (following current) and U - c (head)."""
    from jaxship.linear import speed_at_rpm

    n = 80.0
    U = float(speed_at_rpm(sr108, n))
    x0 = sr108.initial_state(u=U, n=n)
    for c in (1.0, -1.0):
        traj = jaxship.simulate(sr108, x0, jaxship.constant_control(0.0, n), dt=DT, steps=60,
                                env=_env_current(c, 0.0))
        ground = (float(traj.x[-1]) - float(traj.x[0])) / float(traj.t[-1])
        assert ground == pytest.approx(U + c, abs=1e-6)
        x_dot, _ = jaxship.environment.over_ground(traj, _env_current(c, 0.0))
        np.testing.assert_allclose(np.asarray(x_dot), U + c, atol=1e-6)


def test_current_batch_matches_single_runs(sr108):
    """Claim: a batch of currents (vmap over the environment) equals the single runs."""
    x0 = sr108.initial_state(u=8.0, n=80.0)
    ctl = jaxship.constant_control(0.2, 80.0)
    speeds = jnp.array([0.0, 0.7, 1.4])
    env = Environment(current=Current(speeds, jnp.asarray(1.0)))
    batch = jaxship.simulate(sr108, x0, ctl, dt=DT, steps=60, env=env)
    assert batch.x.shape == (3, 61)
    for i, c in enumerate(np.asarray(speeds)):   # the same compiled single rollout as the test above
        one = jaxship.simulate(sr108, x0, ctl, dt=DT, steps=60, env=_env_current(float(c), math.degrees(1.0)))
        np.testing.assert_allclose(np.asarray(batch.x[i]), np.asarray(one.x), atol=1e-9)
        np.testing.assert_allclose(np.asarray(batch.psi[i]), np.asarray(one.psi), atol=1e-12)
