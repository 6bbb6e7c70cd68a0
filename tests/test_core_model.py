"""Son & Nomoto SR108: against MSS container.m, the paper's rpm-Froude table,
symmetry, and the physics a naval architect would check first."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from tests.mss_container import container, rk4 as mss_rk4


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([
        rng.uniform(3.0, 16.0, n),      # u
        rng.uniform(-2.0, 2.0, n),      # v
        rng.uniform(-0.02, 0.02, n),    # r
        rng.uniform(-1e3, 1e3, n),      # x
        rng.uniform(-1e3, 1e3, n),      # y
        rng.uniform(-np.pi, np.pi, n),  # psi
        rng.uniform(-0.03, 0.03, n),    # p
        rng.uniform(-0.3, 0.3, n),      # phi
        rng.uniform(-0.3, 0.3, n),      # delta (beyond the 10 deg limit too)
        rng.uniform(20.0, 170.0, n),    # n, rpm (above n_max too)
    ])


def test_mss_preset_matches_container_m_derivatives(sr108_mss):
    xs = random_states(200)
    rng = np.random.default_rng(1)
    us = np.column_stack([rng.uniform(-0.6, 0.6, 200), rng.uniform(0.0, 200.0, 200)])
    f = jax.jit(sr108_mss.derivatives)
    for x, ui in zip(xs, us):
        ours = np.asarray(f(jnp.asarray(x), jnp.asarray(ui)))
        ref = container(x, ui)
        scale = np.maximum(np.abs(ref), 1e-12)
        assert np.all(np.abs(ours - ref) <= 1e-10 * scale + 1e-15), (x, ui, ours - ref)


def test_mss_preset_matches_container_m_trajectory(sr108_mss):
    x0 = np.array([8.0, 0, 0, 0, 0, 0, 0, 0, 0, 80.0])
    ui = np.array([math.radians(10.0), 80.0])
    steps, h = 600, 0.1
    ref = [x0]
    for _ in range(steps):
        ref.append(mss_rk4(ref[-1], ui, h))
    ref = np.array(ref)
    traj = jaxship.simulate(sr108_mss, x0, ui, dt=h, steps=steps)
    ours = np.asarray(traj.state.to_vector())
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-9)


# Every built-in ship has x_G = 0 and T_rudder = 1 s, where the sign of the x_G row
# operation (N - Y x_G, eq. 31) and a servo lag of T against 1/T cannot show; this
# ship moves the centre of gravity 3.5 m forward and slows the servo to 2.5 s.
X_G, T_RUDDER = 0.02, 2.5


def test_off_centre_gravity_and_slow_servo_match_container_m_derivatives(sr108_mss):
    ship = sr108_mss.replace(x_G=X_G, T_rudder=T_RUDDER)
    xs = random_states(50, seed=2)
    rng = np.random.default_rng(3)
    us = np.column_stack([rng.uniform(-0.3, 0.3, 50), rng.uniform(0.0, 200.0, 50)])
    f = jax.jit(ship.derivatives)
    moved = 0.0
    for x, ui in zip(xs, us):
        ours = np.asarray(f(jnp.asarray(x), jnp.asarray(ui)))
        ref = container(x, ui, xG=X_G, T_rudder=T_RUDDER)
        scale = np.maximum(np.abs(ref), 1e-12)
        assert np.all(np.abs(ours - ref) <= 1e-10 * scale + 1e-15), (x, ui, ours - ref)
        moved = max(moved, abs(ref[2] - container(x, ui)[2]) / abs(ref[2]))
    assert moved > 1e-3, "x_G should change the yaw acceleration (test is not trivial)"


@pytest.mark.slow
def test_off_centre_gravity_and_slow_servo_match_container_m_trajectory(sr108_mss, backend="fast"):
    """A 60 s 8 deg turn (below the rudder limit, so the servo lag shapes delta) on the fast
    backend, whose folded constants carry x_G separately (the readable equations are held
    to container.m by the derivative test above)."""
    ship = sr108_mss.replace(x_G=X_G, T_rudder=T_RUDDER)
    x0 = np.array([8.0, 0, 0, 0, 0, 0, 0, 0, 0, 80.0])
    ui = np.array([math.radians(8.0), 80.0])
    steps, h = 600, 0.1
    ref = [x0]
    for _ in range(steps):
        ref.append(mss_rk4(ref[-1], ui, h, xG=X_G, T_rudder=T_RUDDER))
    ref = np.array(ref)
    traj = jaxship.simulate(ship, x0, ui, dt=h, steps=steps, backend=backend)
    np.testing.assert_allclose(np.asarray(traj.state.to_vector()), ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ["sr108", "sr108-mss"])
@pytest.mark.parametrize("rpm,froude,speed,printed_fn", [(79.10, 0.20, 8.2824, 0.1999), (118.64, 0.30, 12.4226, 0.2998),
                                                         (158.19, 0.40, 16.5638, 0.3998)])
def test_seed_rpm_gives_listed_froude_number(name, rpm, froude, speed, printed_fn):
    """The paper's Table 3 b): straight ahead, these shaft speeds give Fn 0.2, 0.3, 0.4. README:
    8.2824, 12.4226, 16.5638 m/s (Fn 0.1999, 0.2998, 0.3998): held to the digits printed,
    and the paper's Froude numbers to 0.07% (the model gives 0.052%, 0.060%, 0.058% low)."""
    ship = jaxship.load_ship(name)
    x0 = ship.initial_state(u=10.0, n=rpm)
    traj = jaxship.simulate(ship, x0, jaxship.Control(0.0, rpm), dt=1.0, steps=3000)
    U = np.asarray(traj.speed)
    assert abs(U[-1] - U[-100]) < 1e-6 * U[-1], "not yet at steady speed"
    assert U[-1] == pytest.approx(speed, abs=5e-5)
    assert ship.froude(U[-1]) == pytest.approx(printed_fn, abs=5e-5)
    assert abs(ship.froude(U[-1]) / froude - 1.0) < 7e-4


def turn(ship, rudder_deg, steps=3000, dt=0.2, rpm=80.0):
    x0 = ship.initial_state(u=8.0, n=rpm)
    return jaxship.simulate(ship, x0, jaxship.Control(math.radians(rudder_deg), rpm), dt=dt, steps=steps)


def test_mirrored_rudder_mirrors_track_with_constant_gamma(sr108_mss):
    """With constant gamma the hull is port-starboard symmetric: -delta mirrors everything."""
    a, b = turn(sr108_mss, 8.0), turn(sr108_mss, -8.0)
    for name in ("u", "x", "n"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-11, atol=1e-9)
    for name in ("v", "r", "y", "psi", "p", "phi", "delta"):
        np.testing.assert_allclose(getattr(a, name), -getattr(b, name), rtol=1e-11, atol=1e-9)


def test_two_sided_gamma_widens_starboard_turns(sr108):
    """Table 3 b): gamma is 0.193 for v <= 0, 0.088 for v > 0. A starboard turn drifts with
    v < 0, so the larger gamma straightens more flow, cuts the rudder's angle of attack
    and gives a slower, wider turn than the mirrored port turn."""
    stbd, port = turn(sr108, 10.0, steps=3000, dt=0.4), turn(sr108, -10.0, steps=3000, dt=0.4)
    assert float(stbd.v[-1]) < 0 < float(port.v[-1])
    r_stbd, r_port = float(stbd.r[-1]), -float(port.r[-1])
    assert r_stbd < r_port * 0.99
    # README: 0.5356 deg/s against 0.5490 deg/s to port (1200 s, to the digits printed)
    assert math.degrees(r_stbd) == pytest.approx(0.5356, abs=5e-5)
    assert math.degrees(r_port) == pytest.approx(0.5490, abs=5e-5)
    # The port turn (v > 0) sees gamma = 0.088, exactly the MSS constant-gamma ship.
    mss_port = turn(jaxship.load_ship("sr108-mss"), -10.0, steps=3000, dt=0.4)
    np.testing.assert_allclose(port.r, mss_port.r, rtol=1e-10, atol=1e-12)


def test_heel_is_first_inward_then_outward(sr108_mss):
    """Non-minimum-phase roll: the rudder force (low, aft) first heels the ship into a
    starboard turn (phi > 0), then the centrifugal moment heels it outward (phi < 0).
    README: +0.37 deg, then a steady -5.04 deg, in a 10 deg starboard turn."""
    traj = turn(sr108_mss, 10.0, steps=3000, dt=0.4)
    phi = np.asarray(traj.phi)
    t = np.asarray(traj.t)
    first_peak = np.argmax(phi[t < 30.0])
    assert math.degrees(phi[first_peak]) == pytest.approx(0.37, abs=0.005)
    assert np.argmin(phi) > first_peak
    assert math.degrees(phi[-1]) == pytest.approx(-5.04, abs=0.005)
    assert abs(phi[-1] - phi[-50]) < math.radians(0.005), "heel not steady"


@pytest.mark.slow
def test_readme_turning_table_for_the_mss_preset(sr108_mss):
    """README / docs/manoeuvres.md, sr108-mss, 10 deg turn from 8 m/s and 80 rpm (measured
    there with RK4 at dt 0.1 s over 1200 s), each figure to its last printed digit. The
    track figures are interpolated between samples, so they come from 600 s at dt 0.2 s;
    the steady ones from 1200 s at dt 0.4 s (both agree with dt 0.1 s to 1e-3 of the last digit)."""
    from jaxship.manoeuvres import metrics

    track = metrics.turning_metrics(turn(sr108_mss, 10.0, steps=3000, dt=0.2), sr108_mss)
    m = metrics.turning_metrics(turn(sr108_mss, 10.0, steps=3000, dt=0.4), sr108_mss)
    assert float(track["advance_m"]) == pytest.approx(971.23, abs=0.005)
    assert float(track["transfer_m"]) == pytest.approx(650.53, abs=0.005)
    assert float(track["tactical_diameter_m"]) == pytest.approx(1431.41, abs=0.005)
    assert float(m["steady_diameter_m"]) == pytest.approx(1390.22, abs=0.005)
    assert float(m["steady_rate_deg_s"]) == pytest.approx(0.5490, abs=5e-5)
    assert 100 * float(m["speed_loss_frac"]) == pytest.approx(16.74, abs=0.005)
    assert float(m["steady_heel_deg"]) == pytest.approx(-5.04, abs=0.005)
    assert float(m["peak_inward_heel_deg"]) == pytest.approx(0.37, abs=0.005)


@pytest.mark.slow
def test_steering_machine_limits_angle_and_rate(sr108_mss, sr108):
    for ship, limit in ((sr108_mss, 10.0), (sr108, 35.0)):
        traj = turn(ship, 35.0, steps=400, dt=0.1)
        delta = np.degrees(np.asarray(traj.delta))
        rate = np.diff(delta) / 0.1
        assert delta.max() == pytest.approx(limit, abs=1e-6)  # capped, never beyond
        assert rate.max() <= 5.0 + 1e-9
        assert rate.max() == pytest.approx(5.0, abs=1e-9)


def test_servo_lag_time_constant(sr108):
    """Below the rate limit the rudder follows delta_c as a first-order lag with T = 1 s."""
    traj = turn(sr108, 2.0, steps=100, dt=0.01)
    delta = np.asarray(traj.delta)
    expected = math.radians(2.0) * (1 - np.exp(-np.asarray(traj.t) / 1.0))
    np.testing.assert_allclose(delta, expected, atol=1e-9)


def test_energy_conserved_without_damping(sr108_mss):
    """Rigid body only (no added mass, no hydrodynamics, no rudder or thrust): Coriolis forces do
    no work, so 1/2 m (u^2+v^2) + 1/2 I_x p^2 + 1/2 I_z r^2 + 1/2 rho g nabla GM phi^2 is conserved."""
    zero = {k: 0.0 for k in sr108_mss.names("hull", "roll")}
    zero.update(m_x=0.0, m_y=0.0, J_x=0.0, J_z=0.0, A_R=0.0, K_T0=0.0, K_T1=0.0)
    ship = sr108_mss.replace(**zero)
    P = ship.params
    x0 = ship.initial_state(u=7.0, v=0.5, r=0.01, p=0.02, phi=0.05, n=80.0)
    traj = jaxship.simulate(ship, x0, jaxship.Control(0.0, 80.0), dt=0.05, steps=4000)
    L, rho = P["L"], P["rho"]
    m = P["m"] * 0.5 * rho * L**3
    ix, iz = P["I_x"] * 0.5 * rho * L**5, P["I_z"] * 0.5 * rho * L**5
    E = (0.5 * m * (traj.u**2 + traj.v**2) + 0.5 * ix * traj.p**2 + 0.5 * iz * traj.r**2
         + 0.5 * rho * P["g"] * P["nabla"] * P["GM"] * traj.phi**2)
    E = np.asarray(E)
    assert np.ptp(E) / E[0] < 1e-9
    assert np.ptp(np.asarray(traj.phi)) > 0.05, "roll should oscillate (test is not trivial)"


@pytest.mark.slow
def test_euler_converges_to_rk4(sr108_mss):
    x0 = sr108_mss.initial_state(u=8.0, n=80.0)
    ctrl = jaxship.Control(math.radians(10.0), 80.0)
    ref = jaxship.simulate(sr108_mss, x0, ctrl, dt=0.1, steps=1000)
    errs = []
    for dt, steps in ((0.1, 1000), (0.05, 2000)):
        e = jaxship.simulate(sr108_mss, x0, ctrl, dt=dt, steps=steps, method="euler")
        errs.append(abs(float(e.psi[-1] - ref.psi[-1])))
    assert errs[1] < 0.6 * errs[0]  # first order: halving dt halves the error


def test_float32_matches_float64(sr108_mss):
    x0 = np.array([8.0, 0, 0, 0, 0, 0, 0, 0, 0, 80.0])
    ui = np.array([math.radians(10.0), 80.0])
    ref = jaxship.simulate(sr108_mss, x0, ui, dt=0.1, steps=1000)
    with jax.enable_x64(False):
        f32 = jaxship.simulate(sr108_mss, x0, ui, dt=0.1, steps=1000)
        assert f32.psi.dtype == jnp.float32
        psi32 = np.asarray(f32.psi, dtype=float)
    np.testing.assert_allclose(psi32, np.asarray(ref.psi), rtol=2e-3, atol=1e-4)
