"""Manoeuvre metrics on synthetic trajectories with known answers, independent of
any ship model: a circle of known radius, a sine heading of known overshoot,
a straight deceleration, an exponential yaw-rate decay, a spiral curve."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxship.manoeuvres import metrics
from jaxship.state import Control, State, Trajectory


def make_traj(t, x, y, psi, u=None, v=None, r=None, phi=None, delta=None, delta_c=None):
    t = jnp.asarray(t)
    z = jnp.zeros_like(t)
    u = z + 5.0 if u is None else u
    state = State(u=u, v=z if v is None else v, r=z if r is None else r, x=x, y=y, psi=psi, p=z,
                  phi=z if phi is None else phi, delta=z if delta is None else delta, n=z + 80.0)
    return Trajectory(t=t, state=state, control=Control(z if delta_c is None else delta_c, z + 80.0))


def circle(R, side=1.0, psi0=0.0, omega=0.01, dt=0.7, T=1000.0, straight=0.0, U=None):
    """Straight along psi0 for `straight` s, then a circle of radius R to `side`.
    The midship point moves at U = omega R; heading rate omega."""
    t = jnp.arange(0.0, T, dt)
    U = omega * R if U is None else U
    s_arc = jnp.maximum(t - straight, 0.0)
    theta = omega * s_arc
    lead = U * jnp.minimum(t, straight)  # distance run before execute
    along = lead + R * jnp.sin(theta)
    across = R * (1 - jnp.cos(theta))
    x = along * jnp.cos(psi0) - side * across * jnp.sin(psi0)
    y = along * jnp.sin(psi0) + side * across * jnp.cos(psi0)
    psi = psi0 + side * theta
    r = side * jnp.where(t >= straight, omega, 0.0)
    return make_traj(t, x, y, psi, u=jnp.full_like(t, U), r=r)


@pytest.mark.slow
@pytest.mark.parametrize("side", [1.0, -1.0])
@pytest.mark.parametrize("psi0", [0.0, 0.6])
def test_circle_advance_transfer_tactical(side, psi0):
    R = 700.0
    m = metrics.turning_metrics(circle(R, side, psi0), L=175.0)
    # Fact: on a circle from the execute point, advance = transfer = R at 90 deg, 2R across at 180.
    # Linear interpolation between samples 0.4 deg apart: chord error < R (0.007 rad)^2 / 8.
    assert float(m["advance_m"]) == pytest.approx(R, rel=1e-5)
    assert float(m["transfer_m"]) == pytest.approx(R, rel=1e-5)
    assert float(m["tactical_diameter_m"]) == pytest.approx(2 * R, rel=1e-5)
    assert float(m["advance_at_180_m"]) == pytest.approx(0.0, abs=1e-2)
    assert float(m["steady_diameter_m"]) == pytest.approx(2 * R, rel=1e-12)
    assert float(m["tactical_diameter_L"]) == pytest.approx(2 * R / 175.0, rel=1e-5)
    assert float(m["time_to_90_s"]) == pytest.approx((math.pi / 2) / 0.01, rel=1e-9)
    assert float(m["time_to_180_s"]) == pytest.approx(math.pi / 0.01, rel=1e-9)
    assert float(m["side"]) == side
    assert float(m["speed_loss_frac"]) == pytest.approx(0.0, abs=1e-12)
    assert float(m["steady_rate_deg_s"]) == pytest.approx(side * math.degrees(0.01), rel=1e-12)


@pytest.mark.slow
def test_circle_after_straight_approach_with_execute_time():
    R, omega = 500.0, 0.012
    traj = circle(R, 1.0, 0.3, omega=omega, dt=0.3, T=800.0, straight=100.0)
    m = metrics.turning_metrics(traj, execute_time=100.0)
    assert float(m["execute_time_s"]) == pytest.approx(100.0, abs=0.3)
    # The execute sample is at t = 100.2 (first sample >= 100), 0.2 s into the circle.
    t_e = float(m["execute_time_s"])
    th_e = omega * (t_e - 100.0)
    # Rotate the known circle into the execute sample's frame.
    px, py = R * math.sin(th_e), R * (1 - math.cos(th_e))
    def local(th):
        dx, dy = R * math.sin(th) - px, R * (1 - math.cos(th)) - py
        return (dx * math.cos(th_e) + dy * math.sin(th_e), -dx * math.sin(th_e) + dy * math.cos(th_e))
    adv, tra = local(th_e + math.pi / 2)
    _, tac = local(th_e + math.pi)
    assert float(m["advance_m"]) == pytest.approx(adv, rel=1e-5)
    assert float(m["transfer_m"]) == pytest.approx(tra, rel=1e-5)
    assert float(m["tactical_diameter_m"]) == pytest.approx(tac, rel=1e-5)


def test_crossing_is_interpolated_not_nearest_sample():
    # Samples 7 deg of heading apart: the nearest sample to 90 deg would miss by up to 3.5 deg.
    R, omega, dt = 400.0, 0.02, 6.0
    m = metrics.turning_metrics(circle(R, omega=omega, dt=dt, T=600.0))
    assert float(m["time_to_90_s"]) == pytest.approx(math.pi / 2 / omega, rel=1e-9)
    # chord interpolation over 7 deg: error < R (0.12 rad)^2 / 8 = 0.7 m
    assert abs(float(m["advance_m"]) - R) < 0.8
    assert abs(float(m["tactical_diameter_m"]) - 2 * R) < 1.5


@pytest.mark.slow
def test_unreached_quantity_is_nan():
    m = metrics.turning_metrics(circle(500.0, T=200.0))  # 200 s at 0.01 rad/s: 115 deg
    assert bool(m["found_90"]) and not bool(m["found_180"])
    assert np.isnan(float(m["tactical_diameter_m"]))


def test_tactical_diameter_is_differentiable_in_the_radius():
    def tac(R):
        return metrics.turning_metrics(circle(R))["tactical_diameter_m"]
    g = jax.grad(tac)(600.0)
    assert float(g) == pytest.approx(2.0, rel=1e-4)


def test_heel_metrics():
    t = jnp.arange(0, 1000.0, 0.5)
    tr = circle(500.0, 1.0)
    phi = jnp.deg2rad(jnp.where(t < 30, 0.5 * jnp.sin(math.pi * t / 30), -4.0 - 2.0 * jnp.exp(-(t - 60) ** 2 / 50)))
    tr = tr._replace(state=tr.state._replace(phi=phi[: tr.t.shape[0]]))
    m = metrics.turning_metrics(tr)
    assert float(m["steady_heel_deg"]) == pytest.approx(-4.0, abs=1e-9)
    assert float(m["peak_heel_deg"]) == pytest.approx(-6.0, abs=1e-3)
    assert float(m["peak_outward_heel_deg"]) == pytest.approx(6.0, abs=1e-3)
    assert float(m["peak_inward_heel_deg"]) == pytest.approx(0.5, abs=1e-3)


def sine_heading(A_deg=15.0, period=100.0, dt=0.5, T=400.0, sign=1.0):
    t = jnp.arange(0.0, T, dt)
    psi = sign * jnp.deg2rad(A_deg) * jnp.sin(2 * math.pi * t / period)
    r = jnp.gradient(psi, dt)
    return make_traj(t, 5.0 * t, 0.0 * t, psi, r=r)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_sine_heading_overshoots(sign):
    # Fact: a heading A sin(w t) in a psi_s zigzag overshoots by A - psi_s after every
    # reversal; reversals at asin(psi_s/A)/w + k pi/w; period 2 pi / w.
    A, P, s = 15.0, 100.0, 10.0
    m = metrics.zigzag_metrics(sine_heading(A, P, sign=sign), s, first_side=sign)
    over = np.asarray(m["overshoots_deg"])
    n_expected = 7  # 8 reversals in 400 s, the 8th overshoot peak lies past the end
    assert np.allclose(over[:n_expected], A - s, atol=2e-4)
    assert float(m["overshoot_1_deg"]) == pytest.approx(5.0, abs=2e-4)
    assert float(m["overshoot_2_deg"]) == pytest.approx(5.0, abs=2e-4)
    w = 2 * math.pi / P
    t1 = math.asin(s / A) / w
    rev = np.asarray(m["reversal_times_s"])
    expect = [t1 + k * P / 2 for k in range(8)]
    assert np.allclose(rev[:8], expect, atol=0.02)  # linear interpolation of a sine over 0.5 s
    assert float(m["time_to_first_reversal_s"]) == pytest.approx(t1, abs=0.02)
    assert float(m["period_s"]) == pytest.approx(P, abs=0.02)
    peaks = np.asarray(m["overshoot_times_s"])[:n_expected]
    assert np.allclose(peaks, [P / 4 + k * P / 2 for k in range(n_expected)], atol=0.05)


def test_zigzag_first_and_second_overshoot_differ():
    # Heading 14 sin for the first half cycle, then 18 sin: overshoots 4 then 8 deg.
    P, dt = 100.0, 0.25
    t = jnp.arange(0.0, 300.0, dt)
    amp = jnp.where(t < P / 2, 14.0, 18.0)
    psi = jnp.deg2rad(amp * jnp.sin(2 * math.pi * t / P))
    m = metrics.zigzag_metrics(make_traj(t, t, t, psi), 10.0, first_side=1)
    assert float(m["overshoot_1_deg"]) == pytest.approx(4.0, abs=1e-3)
    assert float(m["overshoot_2_deg"]) == pytest.approx(8.0, abs=1e-3)


@pytest.mark.slow
def test_zigzag_overshoot_gradient_matches_amplitude():
    def over(A):
        t = jnp.arange(0.0, 200.0, 0.5)
        psi = jnp.deg2rad(A) * jnp.sin(2 * math.pi * t / 100.0)
        return metrics.zigzag_metrics(make_traj(t, t, t, psi), 10.0, first_side=1)["overshoot_1_deg"]
    assert float(jax.grad(over)(15.0)) == pytest.approx(1.0, abs=1e-3)


def test_batched_metrics_equal_single():
    trs = [circle(R) for R in (400.0, 550.0, 700.0)]
    batch = jax.tree.map(lambda *a: jnp.stack(a), *trs)
    mb = metrics.turning_metrics(batch, L=175.0)
    for i, tr in enumerate(trs):
        m1 = metrics.turning_metrics(tr, L=175.0)
        for k in ("advance_m", "transfer_m", "tactical_diameter_m", "steady_diameter_m"):
            assert float(mb[k][i]) == pytest.approx(float(m1[k]), rel=1e-12)


def test_initial_turning_track_reach_on_circle():
    R = 600.0
    m = metrics.initial_turning_metrics(circle(R, dt=0.2, T=100.0), 10.0, L=175.0)
    arc = R * math.radians(10.0)
    assert float(m["track_reach_m"]) == pytest.approx(arc, rel=1e-6)
    assert float(m["advance_m"]) == pytest.approx(R * math.sin(math.radians(10)), rel=1e-6)
    assert float(m["track_reach_L"]) == pytest.approx(arc / 175.0, rel=1e-6)


def test_stopping_on_linear_deceleration():
    U0, T = 8.0, 300.0
    t = jnp.arange(0.0, 400.0, 0.7)
    u = U0 * (1 - t / T)
    s = U0 * (t - t**2 / (2 * T))
    m = metrics.stopping_metrics(make_traj(t, s, 0.0 * t, 0.0 * t, u=u), L=175.0)
    assert float(m["time_to_stop_s"]) == pytest.approx(T, rel=1e-9)
    assert float(m["head_reach_m"]) == pytest.approx(U0 * T / 2, rel=1e-5)
    assert float(m["track_reach_m"]) == pytest.approx(U0 * T / 2, rel=1e-5)


def test_pull_out_residual_rates():
    t = jnp.arange(0.0, 1200.0, 1.0)
    r = jnp.where(t < 600, 0.01, 0.002 + 0.008 * jnp.exp(-(t - 600) / 20.0))
    m = metrics.pull_out_metrics(make_traj(t, t, t, t * 0, r=r), 600.0)
    assert float(m["rate_before_deg_s"]) == pytest.approx(math.degrees(0.01), rel=1e-12)
    assert float(m["residual_rate_deg_s"]) == pytest.approx(math.degrees(0.002), rel=1e-9)
    assert float(m["residual_frac"]) == pytest.approx(0.2, rel=1e-9)


def test_spiral_curve_and_loop_width():
    # A curve with a loop: r = sign-branch + slope, jumping at delta = -2 going down and +2 going up.
    angles = np.array([6.0, 3.0, 1.0, -1.0, -3.0, -6.0, -3.0, -1.0, 1.0, 3.0, 6.0])
    hold = 100.0
    branch_pos = [1, 1, 1, 1, 0, 0, 0, 0, 0, 1, 1]  # on the r > 0 branch?
    rate = np.array([(0.2 if b else -0.2) + 0.01 * a for a, b in zip(angles, branch_pos)])
    t = np.arange(0.0, hold * len(angles), 1.0)
    r = jnp.deg2rad(jnp.asarray(rate[np.minimum((t // hold).astype(int), len(angles) - 1)]))
    m = metrics.spiral_metrics(make_traj(t, t, t, t * 0, r=r), angles, hold)
    assert np.allclose(m["rate_deg_s"], rate, atol=1e-12)
    # zero crossings by linear interpolation between -1 (r=0.19) and -3 (r=-0.23) and mirrored.
    d_down = -1.0 + (0.19 / 0.42) * (-2.0)
    assert float(m["zero_rate_rudder_down_deg"]) == pytest.approx(d_down, rel=1e-9)
    assert float(m["zero_rate_rudder_up_deg"]) == pytest.approx(-d_down, rel=1e-9)
    assert float(m["loop_width_deg"]) == pytest.approx(2 * d_down, rel=1e-9)


def test_to_python_is_json_ready():
    import json
    m = metrics.to_python(metrics.turning_metrics(circle(500.0, T=200.0)))
    assert m["tactical_diameter_m"] is None
    json.dumps(m)


def test_metrics_float32():
    with jax.enable_x64(False):
        m = metrics.turning_metrics(circle(700.0))
        assert m["advance_m"].dtype == jnp.float32
        assert float(m["tactical_diameter_m"]) == pytest.approx(1400.0, rel=1e-4)
