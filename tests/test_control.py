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
    _, delta_dot_max = control.steering_limits(ship)
    traj = control.autopilot_rollout(ship, op.state, gains, math.radians(degrees), op.state.n, DT, steps, env=env)
    return traj, delta_dot_max


@pytest.mark.slow
@pytest.mark.parametrize("ship_name", jaxship.builtin_ships())
def test_20_degree_course_change_overshoots_at_most_1_degree(ship_name):
    """Claim: with pole-placement gains from the linear model, a 20 deg course change
    overshoots by <= 1 deg, settles, and neither the command nor the rudder exceeds the
    steering machine's rate limit (every built-in ship)."""
    named = jaxship.load_ship(ship_name)
    # without its name (static metadata), ships of one model and parameter set share compilations
    ship = jaxship.Ship(named.model, named.params, named.groups)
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


@pytest.fixture(scope="module")
def sr108():
    return jaxship.load_ship("sr108")


@pytest.mark.slow
def test_los_follows_the_waypoints(sr108):
    """Claim: LOS guidance switches legs at the circle of acceptance and brings the ship onto the
    next leg: the cross-track error on the last leg ends within 2 m, and the ship passed
    within the acceptance radius of the turning waypoint."""
    gains = control.tune_autopilot(sr108)
    op = control.tuning.operating_point(sr108)
    dmax, ddmax = control.steering_limits(sr108)
    L = float(sr108.params["L"])
    waypoints = np.array([[0.0, 0.0], [2000.0, 0.0], [2000.0, 3000.0]])
    ctl, cs = control.los_autopilot(gains, waypoints, float(op.state.n), DT, dmax, ddmax,
                                    lookahead=control.default_lookahead(sr108), acceptance=2 * L)
    traj = jaxship.simulate(sr108, op.state._replace(y=jnp.asarray(150.0)), ctl, dt=DT, steps=700,
                            controller_state=cs)
    x, y = np.asarray(traj.x), np.asarray(traj.y)
    assert np.min(np.hypot(x - 2000.0, y)) < 2 * L
    y_e, _, _ = control.cross_track(jnp.asarray(waypoints), 1, x[-1], y[-1])
    assert abs(float(y_e)) < 2.0
    assert y[-1] > 1500.0                            # well along the second leg
    # the first leg's offset of 150 m was taken out before the turn
    first = (x > 800) & (x < 1600) & (y < 1000)
    assert first.any() and np.max(np.abs(y[first])) < 30.0


@pytest.mark.slow
def test_rudder_roll_damping_reduces_roll_in_a_beam_sea(sr108):
    """Claim: rudder-roll damping (the roll-rate column of an LQ gain on the linear model)
    reduces the roll RMS in a beam sea against the autopilot alone; the figure is reported
    (sr108, Hs 3 m, Tp 20 s from starboard, 600 s after 200 s, q_p = 1000: RMS about 11 % lower,
    the oscillation about the mean heel (the drift force's) about 27 % lower)."""
    from jaxship.environment import Environment, sea_state

    gains = control.tune_autopilot(sr108)
    rrd = control.rudder_roll_gains(sr108, gains)
    assert rrd.k_roll_rate > 0 and rrd.k_roll == 0.0
    op = control.tuning.operating_point(sr108)
    dmax, ddmax = control.steering_limits(sr108)
    env = Environment(waves=sea_state(3.0, 20.0, math.pi / 2, seed=1, n=40))
    both = jax.tree.map(lambda a, b: jnp.stack([jnp.asarray(a, float), jnp.asarray(b, float)]), gains, rrd)

    def roll_rms(g):
        ctl, cs = control.heading_autopilot(g, 0.0, float(op.state.n), 0.5, dmax, ddmax)
        traj = jaxship.simulate(sr108, op.state, ctl, dt=0.5, steps=1600, controller_state=cs, env=env)
        phi = traj.phi[400:]
        return jnp.sqrt(jnp.mean(phi**2)), jnp.std(phi), jnp.max(jnp.abs(jnp.diff(traj.delta) / 0.5))

    rms, std, rate = jax.jit(jax.vmap(roll_rms))(both)     # one compilation for both gain sets
    reduction = 1.0 - float(rms[1]) / float(rms[0])
    oscillation = 1.0 - float(std[1]) / float(std[0])
    print(f"roll RMS autopilot {math.degrees(float(rms[0])):.3f} deg, with RRD "
          f"{math.degrees(float(rms[1])):.3f} deg: reduction {100 * reduction:.1f} %; about the mean heel "
          f"(std) {math.degrees(float(std[0])):.3f} -> {math.degrees(float(std[1])):.3f} deg: {100 * oscillation:.1f} %")
    assert reduction > 0.05
    assert oscillation > 0.15
    assert float(jnp.max(rate)) <= ddmax * (1 + 1e-9)


@pytest.mark.slow
def test_gradient_tuned_gains_beat_the_linear_tuning_on_held_out_sea_states(sr108):
    """Claim: gains tuned by gradient through the closed loop on 3 sea states (seeds 0-2)
    have a lower course-keeping cost (heading error and rudder use) than the pole-placement
    gains on 3 held-out sea states (seeds 10-12)."""
    from jaxship.environment import Environment, Waves, realise_waves

    gains = control.tune_autopilot(sr108)
    op = control.tuning.operating_point(sr108)
    n = float(op.state.n)

    def envs(seeds):
        comp = jax.vmap(lambda s: realise_waves(3.0, 10.0, s, n=30))(jnp.asarray(seeds))
        B = len(seeds)
        return Environment(waves=Waves(jnp.full(B, 3.0), jnp.full(B, 10.0), jnp.full(B, math.radians(45.0)), comp))

    objective = control.gradient.objective(sr108, gains, op.state, n, 0.5, 300)
    tuned, history, theta = control.tune_by_gradient(sr108, gains, envs([0, 1, 2]), op.state, n, 0.5, 300,
                                                     iterations=6, objective_fn=objective)
    assert history[-1] < history[0]
    held_out = envs([10, 11, 12])            # the training batch's shape: the same compilation
    j_linear = float(objective[0](jnp.zeros_like(theta), held_out)[0])
    j_gradient = float(objective[0](theta, held_out)[0])
    print(f"held-out cost: linear tuning {j_linear:.3f}, gradient tuning {j_gradient:.3f}")
    assert j_gradient < 0.9 * j_linear


@pytest.mark.slow
def test_cli_course_keeping_and_turning_in_current_write_their_outputs(tmp_path, capsys):
    """Claim: `jaxship manoeuvre` runs course keeping in a sea state (statistics in its JSON,
    the heading/rudder plot) and a turning circle in a current (the track with arrows)."""
    import json

    from jaxship.cli import main

    out = tmp_path / "ck.json"
    assert main(["manoeuvre", "sr108", "course-keeping", "--sea", "2/9/30", "--duration", "300", "--dt", "1",
                 "--json", str(out), "--plot", str(tmp_path / "ck.png")]) == 0
    stats = json.loads(out.read_text())["metrics"]
    assert 0 < stats["heading_error_rms_deg"] < 2 and 0 < stats["roll_rms_deg"] < 10
    assert (tmp_path / "ck.png").stat().st_size > 10_000
    capsys.readouterr()
    assert main(["manoeuvre", "sr108", "turning", "--current", "1/90", "--duration", "200", "--dt", "1",
                 "--plot", str(tmp_path / "turn.png")]) == 0
    printed = capsys.readouterr().out     # the environment is named, and what is over ground
    assert "environment: current 1 m/s towards 090 deg" in printed and "over ground" in printed, printed
    assert (tmp_path / "turn_environment.png").stat().st_size > 10_000
    assert main(["manoeuvre", "sr108", "course-keeping", "--sea", "2/9"]) != 0   # Hs/Tp/from: three numbers
