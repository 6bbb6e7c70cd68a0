"""The steering machine (seed, Van Amerongen 1982) against its closed-form solutions.

    delta_dot = clip((clip(delta_c, +-delta_max) - delta) / T_rudder, +-delta_dot_max)

Every built-in ship has T_rudder = 1 s, which cannot tell a lag of T from one
of 1/T, so these tests use a ship with T_rudder = 2.5 s. Steps go both ways
(and through zero from one side to the other) so that each rate limit is
exercised. The references are the hand-solved responses, not jaxship code:

  * below the rate limit (|delta_c - delta0| / T <= rate): a first-order lag,
        delta(t) = delta_c + (delta0 - delta_c) exp(-t / T);
  * beyond it: a ramp at -+rate until |delta_c - delta| = rate T (at
        t1 = (|delta_c - delta0| - rate T) / rate), then the lag from there,
        delta(t) = delta_c - sgn(delta_c - delta0) rate T exp(-(t - t1) / T).

The rudder equation does not depend on the rest of the state, so RK4 with a
small step reproduces these to its truncation error (checked at 1e-8 rad on
the smooth lag; 1e-6 rad across the ramp-to-lag kink, where RK4 is only
first order within the one step that straddles it).
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import actuators

T_RUDDER = 2.5           # s
RATE = math.radians(5.0)  # rad/s, sr108's delta_dot_max
LIMIT = math.radians(35.0)
DT, STEPS = 0.01, 1500    # 15 s


@pytest.fixture(scope="module")
def ship(sr108):
    return sr108.replace(T_rudder=T_RUDDER)


@pytest.fixture(scope="module")
def rudder_run(ship):
    """One compiled rollout: the rudder from delta0 with delta_c held (a vmap over cases)."""
    x_base = ship.initial_state(u=8.0, n=80.0)

    @jax.jit
    def run(delta0, delta_c):
        def one(d0, dc):
            x0 = x_base._replace(delta=d0)
            control = jaxship.Control(jnp.full(STEPS, dc), jnp.full(STEPS, 80.0))
            return jaxship.simulate(ship, x0, control, dt=DT, steps=STEPS).delta
        return jax.vmap(one)(delta0, delta_c)

    return run


def closed_form(delta0, delta_c, t, T=T_RUDDER, rate=RATE, limit=LIMIT):
    """The hand-solved response of the steering machine to a held command."""
    target = min(max(delta_c, -limit), limit)
    gap = target - delta0
    sign = math.copysign(1.0, gap)
    if abs(gap) <= rate * T:
        return target - gap * np.exp(-t / T)
    t1 = (abs(gap) - rate * T) / rate
    ramp = delta0 + sign * rate * t
    lag = target - sign * rate * T * np.exp(-(t - t1) / T)
    return np.where(t <= t1, ramp, lag)


@pytest.mark.slow  # compiles the rollout (~2 s)
def test_first_order_lag_with_its_time_constant_both_ways(rudder_run):
    """2 deg steps up and down (below the rate limit: 2 deg / 2.5 s < 5 deg/s)."""
    t = np.arange(STEPS + 1) * DT
    cases = [(0.0, 2.0), (0.0, -2.0), (1.0, -1.0), (-1.0, 3.0), (3.0, 0.0)]
    d0 = jnp.radians(jnp.array([c[0] for c in cases]))
    dc = jnp.radians(jnp.array([c[1] for c in cases]))
    out = np.asarray(rudder_run(d0, dc))
    for (a, b), got in zip(cases, out):
        ref = closed_form(math.radians(a), math.radians(b), t)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-8, err_msg=f"{a} -> {b} deg")
    # the time constant itself: 63.2% of the step after T seconds
    k = int(round(T_RUDDER / DT))
    assert out[0, k] / math.radians(2.0) == pytest.approx(1 - math.exp(-1), abs=1e-6)


@pytest.mark.slow
def test_rate_limited_ramps_in_both_directions_then_the_lag(rudder_run):
    """Large steps: a ramp at exactly +-5 deg/s, then the lag; the command is capped at +-35 deg."""
    t = np.arange(STEPS + 1) * DT
    cases = [(0.0, 30.0), (0.0, -30.0), (20.0, -20.0), (-20.0, 20.0), (0.0, -60.0)]
    d0 = jnp.radians(jnp.array([c[0] for c in cases]))
    dc = jnp.radians(jnp.array([c[1] for c in cases]))
    out = np.asarray(rudder_run(d0, dc))
    for (a, b), got in zip(cases, out):
        ref = closed_form(math.radians(a), math.radians(b), t)
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-6, err_msg=f"{a} -> {b} deg")
        rate = np.diff(got) / DT
        sign = math.copysign(1.0, b - a)
        # the ramp runs at the limit, in the commanded direction, and never faster
        assert sign * rate[:100] == pytest.approx(np.full(100, RATE), abs=1e-9), f"{a} -> {b} deg"
        assert np.max(np.abs(rate)) <= RATE + 1e-9
    assert np.min(out[4]) >= -LIMIT - 1e-12   # -60 deg commanded: stops at -35 deg


def test_steering_rate_function_by_hand():
    """The formula itself at points worked by hand (T = 2.5 s, rate 5 deg/s, limit 35 deg)."""
    f = lambda d, dc: float(actuators.steering_rate(math.radians(d), math.radians(dc), LIMIT, RATE, T_RUDDER))
    assert math.degrees(f(0.0, 5.0)) == pytest.approx(2.0, rel=1e-12)      # 5 deg / 2.5 s
    assert math.degrees(f(0.0, -5.0)) == pytest.approx(-2.0, rel=1e-12)
    assert math.degrees(f(10.0, 0.0)) == pytest.approx(-4.0, rel=1e-12)
    assert math.degrees(f(0.0, 30.0)) == pytest.approx(5.0, rel=1e-12)     # 12 deg/s, limited
    assert math.degrees(f(0.0, -30.0)) == pytest.approx(-5.0, rel=1e-12)
    assert math.degrees(f(0.0, 90.0)) == pytest.approx(5.0, rel=1e-12)
    assert math.degrees(f(34.0, 90.0)) == pytest.approx(0.4, rel=1e-12)    # towards the 35 deg cap
    assert math.degrees(f(-34.0, -90.0)) == pytest.approx(-0.4, rel=1e-12)


def test_exact_solution_is_the_hand_solved_response_both_ways_and_in_float32():
    """actuators.steering_flow / steering_response (the one exact solution: switches and the log
    replays use it) against the hand-solved closed form, for lags and ramps both ways, the capped
    command, a sample-and-hold sequence, and float32 inputs giving float32."""
    t = np.linspace(0.0, 15.0, 301)
    for a, b in [(0.0, 2.0), (1.0, -1.0), (0.0, 30.0), (20.0, -20.0), (0.0, -60.0)]:
        got = actuators.steering_flow(math.radians(a), math.radians(b), jnp.asarray(t), LIMIT, RATE, T_RUDDER)
        np.testing.assert_allclose(np.asarray(got), closed_form(math.radians(a), math.radians(b), t),
                                   rtol=0, atol=1e-13, err_msg=f"{a} -> {b} deg")
    # held commands: 20 deg for 6 s, then -10 deg; the second leg starts where the first ends
    times = np.arange(0.0, 12.01, 0.5)
    cmd = np.where(times < 6.0, math.radians(20.0), math.radians(-10.0))
    got = np.asarray(actuators.steering_response(times, cmd, 0.0, LIMIT, RATE, T_RUDDER))
    first = closed_form(0.0, math.radians(20.0), times[times <= 6.0])
    second = closed_form(first[-1], math.radians(-10.0), times[times >= 6.0] - 6.0)
    np.testing.assert_allclose(got, np.concatenate([first, second[1:]]), rtol=0, atol=1e-13)
    f32 = actuators.steering_response(times.astype(np.float32), cmd.astype(np.float32), np.float32(0.0),
                                      np.float32(LIMIT), np.float32(RATE), np.float32(T_RUDDER))
    assert f32.dtype == jnp.float32
    np.testing.assert_allclose(np.asarray(f32), got, rtol=0, atol=1e-6)


def test_the_log_replay_is_the_exact_solution(ship):
    """identification's replay of a logged command is actuators.steering_response on the ship's
    [steering] section, differentiable in T_rudder."""
    from identification.trials.inputs import replay_steering

    times = np.arange(0.0, 20.0, 0.1)
    cmd = np.where(times < 10.0, math.radians(25.0), math.radians(-5.0))
    replay = replay_steering(times, cmd, ship, math.radians(1.0))
    assert replay.dtype == np.float64
    np.testing.assert_allclose(replay, np.asarray(actuators.steering_response(
        times, cmd, math.radians(1.0), LIMIT, RATE, T_RUDDER)), rtol=1e-14, atol=1e-15)
    slope = jax.grad(lambda T: actuators.steering_response(times, cmd, 0.0, LIMIT, RATE, T)[50])(T_RUDDER)
    assert np.isfinite(float(slope)) and float(slope) < 0.0   # a slower machine lags further behind


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("T", [1.0, 0.1, 0.001])
def test_exact_solution_has_finite_gradients_on_the_ramp_for_any_lag(dtype, T):
    """On the rate-limited ramp the lag branch is not taken; a fast servo (small T_rudder), above
    all in float32, once overflowed its exp there and turned the gradient NaN. The gradient on the
    ramp is the ramp's: d/dtau = rate, d/d(delta) = 1, d/d(delta_c) = 0."""
    c = lambda v: jnp.asarray(v, dtype=dtype)  # noqa: E731
    f = lambda tau, d, cmd: actuators.steering_flow(d, cmd, tau, c(LIMIT), c(RATE), c(T))  # noqa: E731
    args = (c(0.5), c(-LIMIT), c(LIMIT))       # hard over to hard over: half a second into the ramp
    value = f(*args)
    grads = jax.grad(f, argnums=(0, 1, 2))(*args)
    tol = 1e-5 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(float(value), -LIMIT + 0.5 * RATE, rtol=0, atol=tol)
    np.testing.assert_allclose([float(g) for g in grads], [RATE, 1.0, 0.0], rtol=0, atol=tol)
