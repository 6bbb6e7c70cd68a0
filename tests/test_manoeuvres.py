"""Manoeuvre controllers and runners: the trial rules, an independent re-implementation
(plain Python loop over ship.derivatives, NumPy post-processing), symmetry,
saturation, batching, gradients and the unsupported crash stop."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxship import manoeuvres as M
from jaxship.manoeuvres import metrics
from jaxship.state import Control


def reference_trial(ship, kind, rudder_deg, switch_deg=None, u0=8.0, n=80.0, dt=0.1, T=300.0):
    """An independent trial loop: classical RK4 written out here over a jitted
    ship.derivatives, the zigzag rule checked at each sample in Python."""
    f = jax.jit(lambda x, c: ship.derivatives(x, c))
    x = np.array([u0, 0, 0, 0, 0, 0, 0, 0, 0, n], dtype=float)
    side, xs, cs = 1.0, [x], []
    d, s = math.radians(rudder_deg), None if switch_deg is None else math.radians(switch_deg)
    for _ in range(int(round(T / dt))):
        if kind == "zigzag":
            if side > 0 and x[5] >= s:
                side = -1.0
            elif side < 0 and x[5] <= -s:
                side = 1.0
        c = np.array([side * d, n])
        k1 = np.asarray(f(x, c))
        k2 = np.asarray(f(x + dt / 2 * k1, c))
        k3 = np.asarray(f(x + dt / 2 * k2, c))
        k4 = np.asarray(f(x + dt * k3, c))
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        xs.append(x)
        cs.append(c)
    return np.array(xs), np.array(cs)


@pytest.mark.slow
def test_zigzag_matches_independent_loop(sr108_mss):
    T = 100.0
    ref, ref_c = reference_trial(sr108_mss, "zigzag", 10.0, 10.0, T=T)
    traj = M.zigzag(sr108_mss, 10.0, 10.0, duration=T)
    assert np.allclose(np.asarray(traj.state.to_vector()), ref, rtol=1e-9, atol=1e-9)
    assert np.allclose(np.asarray(traj.delta_c)[:-1], ref_c[:, 0])
    # Overshoot by plain NumPy: peak heading beyond +10 deg after the first reversal.
    psi = np.degrees(ref[:, 5])
    k1 = int(np.argmax(psi >= 10.0))
    over1 = psi[k1:].max() - 10.0  # the first peak; 100 s ends before the second
    m = metrics.zigzag_metrics(traj, 10.0)
    assert float(m["overshoot_1_deg"]) == pytest.approx(over1, abs=2e-4)  # sampled vs parabolic peak
    assert int(m["n_reversals"]) == 1


def test_zigzag_rule_reverses_at_first_sample_past_switch(sr108_mss):
    traj = M.zigzag(sr108_mss, 10.0, 5.0, duration=100.0, first_side=-1)
    psi = np.degrees(np.asarray(traj.psi))
    dc = np.degrees(np.asarray(traj.delta_c))
    assert dc[0] == pytest.approx(-10.0)
    flips = np.flatnonzero(np.diff(np.sign(dc))) + 1
    assert len(flips) >= 2
    k = flips[0]
    assert psi[k] <= -5.0 < psi[k - 1]      # port first: reversed when psi reaches -5 deg
    k = flips[1]
    assert psi[k] >= 5.0 > psi[k - 1]


# One turning configuration for all turning tests, so they share compiled scans.
TURN = dict(dt=0.5, duration=400.0)


@pytest.mark.slow
def test_execute_time_holds_rudder_amidships(sr108_mss):
    traj = M.turning(sr108_mss, 10.0, execute_time=10.0, **TURN)
    t, dc = np.asarray(traj.t), np.asarray(traj.delta_c)
    assert np.all(dc[t < 10.0 - 1e-9] == 0.0) and np.all(dc[t >= 10.0 - 1e-9] == pytest.approx(math.radians(10)))
    m = metrics.turning_metrics(traj, sr108_mss, execute_time=10.0)
    assert float(m["execute_time_s"]) == pytest.approx(10.0)
    assert float(m["time_to_90_s"]) > 0


@pytest.mark.slow
def test_turning_port_mirrors_starboard_for_constant_gamma(sr108_mss, sr108):
    # Fact: with constant gamma the model is symmetric under y, v, r, p, phi, delta -> -(...).
    tr = M.turning(sr108_mss, jnp.array([10.0, 10.0]), side=jnp.array([1.0, -1.0]), **TURN)
    s, p = jax.tree.map(lambda a: a[0], tr), jax.tree.map(lambda a: a[1], tr)
    assert np.allclose(np.asarray(s.y), -np.asarray(p.y), atol=1e-8)
    assert np.allclose(np.asarray(s.phi), -np.asarray(p.phi), atol=1e-12)
    m = metrics.turning_metrics(tr, sr108_mss)
    assert float(m["advance_m"][0]) == pytest.approx(float(m["advance_m"][1]), rel=1e-10)
    assert float(m["tactical_diameter_m"][0]) == pytest.approx(float(m["tactical_diameter_m"][1]), rel=1e-10)
    # sr108's two-sided gamma breaks the symmetry.
    m2 = metrics.turning_metrics(M.turning(sr108, jnp.array([35.0, 35.0]), side=jnp.array([1.0, -1.0]),
                                           **TURN), sr108)
    assert abs(float(m2["tactical_diameter_m"][0]) - float(m2["tactical_diameter_m"][1])) > 1.0


def test_rudder_saturation_is_reported(sr108_mss):
    tr = M.turning(sr108_mss, jnp.array([35.0, 10.0]), side=jnp.array([1.0, 1.0]), **TURN)
    m = metrics.turning_metrics(tr, sr108_mss)
    assert bool(m["rudder_capped"][0]) and not bool(m["rudder_capped"][1])
    assert float(m["rudder_commanded_max_deg"][0]) == pytest.approx(35.0)
    assert float(m["rudder_actual_max_deg"][0]) == pytest.approx(10.0, abs=1e-6)
    # Capped at the limit, 35 deg commanded turns exactly like 10 deg commanded.
    assert float(m["tactical_diameter_m"][0]) == pytest.approx(float(m["tactical_diameter_m"][1]), rel=1e-12)


@pytest.mark.slow
def test_turning_steady_values_are_consistent(sr108):
    tr35 = M.turning(sr108, 35.0, **TURN)
    m = metrics.turning_metrics(tr35, sr108)
    assert float(m["steady_rate_variation_frac"]) < 1e-3
    # speed loss is 1 - U_steady / U_approach of this run (the README's figure for sr108-mss,
    # 16.74%, is held to its digits in test_core_model.py::test_readme_turning_table_for_the_mss_preset)
    loss = float(m["speed_loss_frac"])
    assert loss == pytest.approx(1.0 - float(m["steady_speed_m_s"]) / float(m["approach_speed_m_s"]), rel=1e-12)
    U = np.hypot(np.asarray(tr35.u), np.asarray(tr35.v))
    assert float(m["approach_speed_m_s"]) == pytest.approx(float(U[0]), rel=1e-12)
    assert U[-1] <= float(m["steady_speed_m_s"]) * 1.01 and float(m["steady_speed_m_s"]) <= U[-200:].max() * 1.01
    assert 0.4 < loss < 0.6   # a 35 deg turn: far more than the 10 deg turn's 16.7%
    assert float(m["steady_heel_deg"]) < 0.0 < float(m["peak_inward_heel_deg"])  # outward heel to port
    assert float(m["tactical_diameter_m"]) > float(m["steady_diameter_m"])


BATCH_T, BATCH_DT = 150.0, 0.5


@pytest.mark.slow
def test_thousand_zigzags_batched_equal_single_runs(sr108_mss):
    rng = np.random.default_rng(3)
    N = 1000
    rudder = rng.uniform(5.0, 10.0, N)
    switch = rng.uniform(5.0, 15.0, N)
    u0 = rng.uniform(6.0, 9.0, N)
    side = np.where(rng.random(N) < 0.5, -1.0, 1.0)
    batch = M.zigzag(sr108_mss, rudder, switch, u0=u0, dt=BATCH_DT, duration=BATCH_T, first_side=side)
    steps = int(BATCH_T / BATCH_DT)
    assert batch.t.shape == (N, steps + 1)
    assert all(a.shape == (N, steps + 1) for a in batch.state)
    assert np.all(np.isfinite(np.asarray(batch.psi)))
    mb = metrics.zigzag_metrics(batch, 10.0)
    assert mb["overshoots_deg"].shape == (N, 8)
    for i in rng.choice(N, 5, replace=False):
        one = M.zigzag(sr108_mss, rudder[i], switch[i], u0=u0[i], dt=BATCH_DT, duration=BATCH_T,
                       first_side=side[i])
        np.testing.assert_allclose(np.asarray(batch.state.to_vector())[i], np.asarray(one.state.to_vector()),
                                   rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(np.asarray(batch.delta_c)[i], np.asarray(one.delta_c), rtol=0, atol=1e-12)


def test_batch_of_turns_of_one_ship_runs_natively_and_equals_single_runs(sr108_mss, monkeypatch):
    """One ship, a batch of rudder angles: the runner's native batch (no vmap) gives the single runs."""
    from jaxship.manoeuvres import runners

    modes, run_jit = [], runners._run_jit

    def spy(*args, **kw):
        modes.append(kw["batched"])
        return run_jit(*args, **kw)

    monkeypatch.setattr(runners, "_run_jit", spy)
    rudders = np.array([10.0, -20.0])
    tr = M.turning(sr108_mss, rudders, **TURN)
    assert modes == ["native"]          # the batch took the native path
    ships = sr108_mss.replace(N_r=sr108_mss.params["N_r"] * np.array([1.0, 1.0]))
    M.turning(ships, rudders, **TURN)
    assert modes[-1] is True             # batched parameters: the vmap path
    assert tr.t.shape == tr.psi.shape == (2, 801)
    for i, rudder in enumerate(rudders):
        one = M.turning(sr108_mss, rudder, **TURN)
        np.testing.assert_allclose(np.asarray(tr.state.to_vector())[i], np.asarray(one.state.to_vector()),
                                   rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(np.asarray(tr.t)[i], np.asarray(one.t), rtol=1e-14, atol=0)


def test_batch_over_ship_params(sr108_mss):
    scales = np.array([0.9, 1.1])
    ships = sr108_mss.replace(N_r=sr108_mss.params["N_r"] * scales)
    tr = M.turning(ships, 10.0, **TURN)
    assert tr.psi.shape == (2, 801)
    for i, sc in enumerate(scales):
        one = M.turning(sr108_mss.replace(N_r=sr108_mss.params["N_r"] * sc), 10.0, **TURN)
        np.testing.assert_allclose(np.asarray(tr.psi[i]), np.asarray(one.psi), rtol=1e-11, atol=1e-12)


@pytest.mark.slow
def test_overshoot_gradient_matches_finite_difference(sr108_mss):
    def over(scale):
        ship = sr108_mss.replace(N_r=sr108_mss.params["N_r"] * scale)
        ctrl, cs0 = M.zigzag_controller(math.radians(10), math.radians(10), 80.0)
        from jaxship import simulate
        tr = simulate(ship, M.straight_state(8.0, 80.0), ctrl, dt=0.5, steps=130, controller_state=cs0, check=False)
        return metrics.zigzag_metrics(tr, 10.0)["overshoot_1_deg"]

    h = 1e-4
    # One compiled, vmapped JVP: its tangent at 1 is the derivative, its primals at 1 +- h the difference.
    primal, tangent = jax.jit(jax.vmap(lambda s: jax.jvp(over, (s,), (jnp.ones_like(s),))))(
        jnp.array([1.0 - h, 1.0, 1.0 + h]))
    g, fd = tangent[1], (primal[2] - primal[0]) / (2 * h)
    assert np.isfinite(float(g)) and float(g) != 0.0
    assert float(g) == pytest.approx(float(fd), rel=1e-3)


def test_steady_speed_matches_seed_froude(sr108):
    # The paper's Table 3 b): 79.10 rpm gives Fn 0.2 (U about 8.28 m/s).
    x = M.approach_state(sr108, 79.10)
    assert sr108.froude(float(x.u)) == pytest.approx(0.20, abs=0.001)
    assert abs(float(sr108.derivatives(x, Control(0.0, 79.10)).u)) < 1e-12


def test_zigzag_rule_per_side_rudder_and_approach():
    """port_rudder and approach_rudder: the approach rudder before execute, each side's own magnitude
    after, reversal when the heading change reaches the switch angle (zigzag_step, the one rule)."""
    from jaxship.state import State
    ctrl, cs = M.zigzag_controller(math.radians(10), math.radians(10), 80.0, first_side=-1, execute_time=5.0,
                                   port_rudder=math.radians(10.7), approach_rudder=math.radians(0.8))
    x = State(*[jnp.asarray(0.0)] * 10)._replace(u=jnp.asarray(8.0), psi=jnp.asarray(0.3))
    seen = []
    for t, psi in ((0.0, 0.3), (5.0, 0.3), (10.0, 0.3 - math.radians(9.9)), (15.0, 0.3 - math.radians(10.01)),
                   (20.0, 0.3 + math.radians(9.9)), (25.0, 0.3 + math.radians(10.01))):
        c, cs = ctrl(t, x._replace(psi=jnp.asarray(psi)), cs)
        seen.append(round(math.degrees(float(c.delta_c)), 9))
    assert seen == [0.8, -10.7, -10.7, 10.0, 10.0, -10.7]
    assert int(cs.reversals) == 2 and float(cs.psi_ref) == pytest.approx(0.3)


@pytest.mark.slow
def test_controllers_trace_under_jit_and_vmap(sr108_mss):
    from jaxship import simulate

    def run(rudder):
        ctrl, cs0 = M.zigzag_controller(rudder, jnp.deg2rad(10.0), 80.0)
        return simulate(sr108_mss, M.straight_state(8.0, 80.0), ctrl, dt=0.5, steps=100,
                        controller_state=cs0, check=False).psi[-1]

    out = jax.jit(jax.vmap(run))(jnp.deg2rad(jnp.array([5.0, 10.0])))
    assert out.shape == (2,) and np.all(np.isfinite(np.asarray(out)))
    # the traced, vmapped controller gives the runner's zigzag (same rule, same start), run by run
    for i, rudder in enumerate((5.0, 10.0)):
        one = M.zigzag(sr108_mss, rudder, 10.0, u0=8.0, n=80.0, dt=0.5, duration=50.0)
        assert float(out[i]) == pytest.approx(float(one.psi[-1]), rel=1e-10, abs=1e-12)
    assert abs(float(out[1])) > math.radians(5.0)   # 50 s in: the 10/10 zigzag has turned


@pytest.mark.slow
def test_pull_out_and_spirals_show_a_stable_ship(sr108_mss):
    po = M.pull_out(sr108_mss, 10.0, turn_time=300.0, duration=900.0, dt=0.5)
    m = metrics.pull_out_metrics(po, 300.0)
    assert float(m["rate_before_deg_s"]) > 0.3
    assert abs(float(m["residual_frac"])) < 0.02  # the rate decays: directionally stable
    angles = np.array([10.0, 2.0, -2.0, -10.0, -2.0, 2.0, 10.0])
    tr, _ = M.spiral(sr108_mss, angles, hold_time=300.0, dt=1.0)
    sm = metrics.spiral_metrics(tr, angles, 300.0)
    r = np.asarray(sm["rate_deg_s"])
    assert np.all(np.sign(r) == np.sign(angles))
    assert abs(float(sm["loop_width_deg"])) < 0.1
    rs, rates = M.reverse_spiral(sr108_mss, np.array([0.3, 0.0, -0.3]), hold_time=300.0, dt=1.0)
    rm = metrics.reverse_spiral_metrics(rs, rates, 300.0)
    assert np.allclose(rm["rate_error_deg_s"], 0.0, atol=5e-3)
    assert float(rm["rudder_deg"][0]) > 0 > float(rm["rudder_deg"][2])


def test_stopping_is_refused_for_son_nomoto(sr108):
    with pytest.raises(M.ManoeuvreNotSupported, match="the son_nomoto model has no astern thrust"):
        M.stopping(sr108)


def test_the_package_keeps_the_old_names():
    import jaxship.metrics
    from jaxship.manoeuvres import controllers, runners

    assert M.turning is runners.turning and M.zigzag_controller is controllers.zigzag_controller
    assert jaxship.metrics.turning_metrics is metrics.turning_metrics
    # the approach state and the linearisation's operating point come from one solver
    from jaxship.linear import trim
    assert runners.speed_at_rpm is trim.speed_at_rpm


def test_bad_initial_speed_names_the_argument(sr108):
    from jaxship.errors import StateError
    # the runner names the arguments; the model (validate_state) says why the state is singular
    with pytest.raises(StateError, match=r"u0 = 0 m/s, n = 80 rpm: sr108: u, v: .*Son & Nomoto"):
        M.turning(sr108, 10.0, u0=0.0, **TURN)
    with pytest.raises(StateError, match=r"u0 = 8 m/s, n = 0 rpm: .*n: shaft speed must be > 0"):
        M.turning(sr108, 10.0, u0=jnp.array([8.0, 8.0]), n=jnp.array([80.0, 0.0]), **TURN)
    with pytest.raises(StateError, match="u0 must be finite"):
        M.turning(sr108, 10.0, u0=float("inf"), **TURN)
    with pytest.raises(ValueError, match="duration"):
        M.zigzag(sr108, 10.0, 10.0, duration=0.01)


@pytest.mark.slow
def test_zigzag_float32(sr108_mss):
    with jax.enable_x64(False):
        tr = M.zigzag(sr108_mss, 10.0, 10.0, duration=BATCH_T, dt=BATCH_DT)
        assert tr.psi.dtype == jnp.float32
        o32 = float(metrics.zigzag_metrics(tr, 10.0)["overshoot_1_deg"])
    o64 = float(metrics.zigzag_metrics(M.zigzag(sr108_mss, 10.0, 10.0, duration=BATCH_T, dt=BATCH_DT), 10.0)
                ["overshoot_1_deg"])
    assert o32 == pytest.approx(o64, abs=0.01)
