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


@pytest.mark.slow
def test_straight_running_over_ground_is_U_plus_c(sr108):
    """Claim: running straight, the speed over ground is U + c (following current) and U - c (head)."""
    from jaxship.linear import speed_at_rpm

    n = 80.0
    U = float(jax.jit(speed_at_rpm)(sr108, n))     # one compilation, not an eager Newton loop
    x0 = sr108.initial_state(u=U, n=n)
    for c in (1.0, -1.0):
        traj = jaxship.simulate(sr108, x0, jaxship.constant_control(0.0, n), dt=DT, steps=60,
                                env=_env_current(c, 0.0))
        ground = (float(traj.x[-1]) - float(traj.x[0])) / float(traj.t[-1])
        assert ground == pytest.approx(U + c, abs=1e-6)
        x_dot, _ = jaxship.environment.over_ground(traj, _env_current(c, 0.0))
        np.testing.assert_allclose(np.asarray(x_dot), U + c, atol=1e-6)


@pytest.mark.slow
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


# ---------------------------------------------------------------- wind

# Isherwood (1972), typed in again from the published table at five angles (deg):
# A0..A6 (C_X), B0..B6 (C_Y), C0..C5 (C_N)
ISHERWOOD_ROWS = {
    0: ([2.152, -5.00, 0.243, -0.164, 0, 0, 0], [0, 0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]),
    30: ([1.965, -4.81, 0.243, -0.154, 0, 0, 0.041], [0.225, 1.38, 0, 0.023, 0, -0.29, 0],
         [0.2258, 0.245, 0, 0, 0, -0.380]),
    90: ([0.355, 0, 0, 0, -0.247, 0, 0.018], [0.889, 0, 0.138, 0, 0, -0.66, 0], [0.2627, 0, 0, 0, 0, -0.508]),
    130: ([-0.142, 3.58, 0, 0.047, -0.700, 0, -0.028], [1.014, 0, 0.191, 0, -0.280, -0.69, 0.44],
          [-0.0189, 0, -0.0488, 0.0101, 0.1128, -0.420]),
    170: ([-2.707, 3.97, -0.175, 0.126, 0, 1.81, 0], [0.125, 0, 0.046, -0.012, 0, 0, 0],
          [0.0851, 0, -0.0122, 0.0025, 0, -0.220]),
}


@pytest.mark.slow
def test_isherwood_loads_match_the_published_table_at_5_angles(sr108):
    """Claim: the wind coefficients are Isherwood's regression evaluated with his table
    (5 angles, both sides: C_Y, C_N odd, C_X even), and the loads are 1/2 rho V^2 A C."""
    sd = jaxship.environment.for_ship(sr108)
    L, B, A_L, A_F = float(sd.L_oa), float(sd.B), float(sd.A_L), float(sd.A_F)
    geo = np.array([1, 2 * A_L / L**2, 2 * A_F / B**2, L / B, float(sd.S) / L, float(sd.C) / L])
    for deg, (a, b, c) in ISHERWOOD_ROWS.items():
        c_x = -np.dot(a, np.append(geo, float(sd.M)))
        c_y = -np.dot(b, np.append(geo, float(sd.A_SS) / A_L))    # from starboard: pushed to port
        c_n = -np.dot(c, geo)
        for side in (+1, -1):
            got = wind.coefficients(jnp.asarray(side * math.radians(deg)), sd)
            np.testing.assert_allclose([float(g) for g in got], [c_x, side * c_y if deg not in (0,) else 0.0,
                                                                 side * c_n if deg not in (0,) else 0.0],
                                       rtol=1e-12, atol=1e-12, err_msg=f"{deg} deg side {side}")
        X, Y, K, N = (float(v) for v in wind.loads(jnp.asarray(15.0), jnp.asarray(math.radians(deg)), sd))
        q = 0.5 * wind.RHO_AIR * 15.0**2
        np.testing.assert_allclose([X, Y, K, N], [q * A_F * c_x, q * A_L * c_y, q * A_L * c_y * float(sd.h_wind),
                                                  q * A_L * L * c_n], rtol=1e-12, atol=1e-9)
    # head wind on a ship at rest: pure drag astern; beam wind from starboard: pushed to port
    assert float(wind.coefficients(jnp.asarray(0.0), sd)[0]) < 0
    assert float(wind.loads(jnp.asarray(15.0), jnp.asarray(math.pi / 2), sd)[1]) < 0


def test_relative_wind_angle_and_speed():
    """Claim: the relative wind is the air's velocity minus the ship's, and its angle is where it comes from."""
    # ship heading north at 5 m/s, wind 10 m/s from the east (starboard beam)
    V_r, gamma = wind.relative_wind(jnp.asarray(5.0), jnp.asarray(0.0), jnp.asarray(0.0), *wind.wind_velocity(
        Wind(jnp.asarray(10.0), jnp.asarray(math.pi / 2)), 0.0))
    assert float(V_r) == pytest.approx(math.hypot(5.0, 10.0), rel=1e-12)
    assert float(gamma) == pytest.approx(math.atan2(10.0, 5.0), rel=1e-12)


@pytest.mark.slow
def test_side_wind_drift_and_heel_match_the_hand_equilibrium(sr108):
    """Claim: under a steady beam wind, the autopilot holding course, the ship settles where the
    model's own hydrodynamic forces (son_nomoto.forces) balance the Isherwood loads: the
    equilibrium (u, v, phi, delta) solved by SciPy from the force balance alone."""
    from scipy.optimize import fsolve

    from jaxship import control
    from jaxship.models import son_nomoto

    P = {k: float(v) for k, v in sr108.params.items()}
    sd = jaxship.environment.for_ship(sr108)
    n, V = 80.0, 25.0
    env = Environment(wind=Wind(jnp.asarray(V), jnp.asarray(math.pi / 2)))   # from the east: starboard beam

    @jax.jit
    def prime_balance(z):   # compiled once: fsolve calls it many times
        u, v, phi, delta = z
        s = jaxship.State(u=u, v=v, r=0.0, x=0.0, y=0.0, psi=0.0, p=0.0, phi=phi, delta=delta, n=n)
        tau, U = son_nomoto.forces(P, s)
        V_r, gamma = wind.relative_wind(u, v, 0.0, 0.0, -V)
        X, Y, K, N = wind.loads(V_r, gamma, sd)
        f, m = 0.5 * P["rho"] * P["L"] ** 2 * U**2, 0.5 * P["rho"] * P["L"] ** 3 * U**2
        return tau + jnp.stack([X / f, Y / f, K / m, N / m])

    def balance(z):
        return np.asarray(prime_balance(jnp.asarray(z, float)))

    u, v, phi, delta = fsolve(balance, [8.0, -0.1, 0.01, 0.0], xtol=1e-13)
    assert np.max(np.abs(balance([u, v, phi, delta]))) < 1e-10
    gains = control.tune_autopilot(sr108)
    x0 = sr108.initial_state(u=8.0, n=n)
    end = control.autopilot_rollout(sr108, x0, gains, 0.0, n, 1.0, 2500, env=env, save="final")
    assert abs(float(end.psi)) < 1e-5                       # the course is held
    np.testing.assert_allclose([float(end.u), float(end.v), float(end.phi), float(end.delta)],
                               [u, v, phi, delta], rtol=1e-4, atol=1e-7)
    assert v < 0 and phi < 0     # drifts to port (downwind), heels to port (downwind)


# ---------------------------------------------------------------- waves and gusts

@pytest.mark.slow
def test_spectrum_moments():
    """Claim: m0 = Hs^2/16 (PM exactly, JONSWAP within its A_gamma normalisation), and the
    mean and zero-crossing periods are DNV-RP-C205's ratios to Tp (PM: T1 = 0.772 Tp, Tz = 0.710 Tp;
    JONSWAP gamma = 3.3: T1/Tp = 0.834, Tz/Tp = 0.777 by DNV's polynomials)."""
    Hs, Tp = 3.0, 9.0
    omega = jnp.linspace(0.05, 40.0, 400001)
    spectrum_and_moments = jax.jit(lambda gamma: spectra.moments(spectra.jonswap(omega, Hs, Tp, gamma), omega))
    for gamma, m0_rtol, t1_ratio, tz_ratio in ((1.0, 1e-4, 0.7713, 0.7104), (3.3, 0.02, None, None)):
        m0, m1, m2 = (float(m) for m in spectrum_and_moments(gamma))
        assert m0 == pytest.approx(Hs**2 / 16, rel=m0_rtol)
        if t1_ratio is None:   # DNV-RP-C205 eq. 3.5.5: polynomials in gamma
            t1_ratio = 0.7303 + 0.04936 * gamma - 0.006556 * gamma**2 + 0.000361 * gamma**3
            tz_ratio = 0.6673 + 0.05037 * gamma - 0.006230 * gamma**2 + 0.0003341 * gamma**3
        assert 2 * math.pi * m0 / m1 == pytest.approx(t1_ratio * Tp, rel=2e-3)
        assert 2 * math.pi * math.sqrt(m0 / m2) == pytest.approx(tz_ratio * Tp, rel=2e-3)
    assert spectra.pierson_moskowitz(jnp.asarray(2 * math.pi / Tp), Hs, Tp) == pytest.approx(
        5 / 16 * Hs**2 * (2 * math.pi / Tp) ** -1 * math.exp(-1.25), rel=1e-12)


@pytest.mark.slow
def test_realisation_energy_within_5_percent_of_the_spectrum():
    """Claim: the variance of a generated elevation record is the spectrum's m0 within 5 %,
    and a gust record's variance is the NORSOK spectrum's integral over its band within 5 %."""
    Hs, Tp = 4.0, 10.0
    env_waves = jaxship.environment.sea_state(Hs, Tp, 0.0, seed=3, n=80)
    comp = env_waves.components
    repeat = 2 * math.pi / float(comp.omega[1] - comp.omega[0])
    t = jnp.arange(0.0, 4 * repeat, 0.25)
    zeta = jax.jit(waves.elevation)(env_waves, t)
    assert float(jnp.var(zeta)) == pytest.approx(Hs**2 / 16, rel=0.05)
    gust = spectra.norsok_gust(15.0, seed=1, n=60)
    t = jnp.arange(0.0, 4 * 2 * math.pi / float(gust.omega[1] - gust.omega[0]), 0.5)
    f = jnp.linspace(1 / 600, 0.2, 20001)
    assert float(jnp.var(jax.jit(spectra.evaluate)(gust, t))) == pytest.approx(
        float(jnp.trapezoid(spectra.norsok_wind(f, 15.0), f)), rel=0.05)
    # seeded: the same seed gives the same record, another seed another one
    again = jaxship.environment.sea_state(Hs, Tp, 0.0, seed=3, n=80).components
    other = jaxship.environment.sea_state(Hs, Tp, 0.0, seed=4, n=80).components
    assert np.array_equal(np.asarray(again.phase), np.asarray(comp.phase))
    assert not np.allclose(np.asarray(other.phase), np.asarray(comp.phase))


def test_drift_force_scales_with_Hs_squared(sr108):
    """Claim: the mean drift (wall formula and a user table) scales with Hs^2, pushes down-wave,
    and equals rho g (Hs^2/16) L in a beam sea (the wall asymptote)."""
    from jaxship.environment import DriftTable

    sd = jaxship.environment.for_ship(sr108)
    table = sd.replace(drift=DriftTable(jnp.linspace(0, math.pi, 5), jnp.array([-0.01, -0.005, 0.0, 0.002, 0.004]),
                                        jnp.array([0.0, -0.2, -0.3, -0.2, 0.0]), jnp.array([0.0, 0.01, 0.0, -0.01, 0.0])))
    L, rho, g = 175.0, 1025.0, 9.81
    for data in (sd, table):
        for gamma in (0.3, 1.2, -2.0):
            f2 = np.array([float(a) for a in waves.mean_drift(2.0, jnp.asarray(gamma), L, data, rho, g)])
            f4 = np.array([float(a) for a in waves.mean_drift(4.0, jnp.asarray(gamma), L, data, rho, g)])
            np.testing.assert_allclose(f4, 4.0 * f2, rtol=1e-12, atol=1e-9)
    beam = waves.mean_drift(3.0, jnp.asarray(math.pi / 2), L, sd, rho, g)
    assert float(beam[1]) == pytest.approx(-rho * g * 9.0 / 16.0 * L, rel=1e-12)
    assert float(waves.mean_drift(3.0, jnp.asarray(-math.pi / 2), L, sd, rho, g)[1]) > 0


@pytest.mark.slow
def test_time_varying_current_through_the_controller_mechanism_and_its_derivative(sr108):
    """Claim: an environment function env(t, state, env_state) varies the current in time (held
    over each step: the drift is sum_k c(t_k) dt exactly), and the rollout is differentiable in
    the environment: d y_end / d (current speed) = sin(towards) T (forward mode)."""
    x0 = sr108.initial_state(u=8.0, n=80.0)
    ctl = jaxship.constant_control(0.05, 80.0)
    steps, c0, a = 60, 0.5, 0.01

    def env_fn(t, state, es):   # es = (c0, a, towards): the same compiled rollout for every value
        return Environment(current=Current(es[0] + es[1] * t, es[2])), es

    def run(c, rate, towards, save="trajectory"):
        return jaxship.simulate(sr108, x0, ctl, dt=DT, steps=steps, env=env_fn, save=save, check=False,
                                env_state=(jnp.asarray(c), jnp.asarray(rate), jnp.asarray(towards)))

    still = run(0.0, 0.0, 0.0)
    varying = run(c0, a, 0.0)
    k = np.arange(steps + 1)
    drift = c0 * k * DT + a * DT**2 * k * (k - 1) / 2
    np.testing.assert_allclose(np.asarray(varying.x) - np.asarray(still.x), drift, atol=1e-9)
    np.testing.assert_allclose(np.asarray(varying.psi), np.asarray(still.psi), atol=1e-12)
    calm_end = jaxship.simulate(sr108, x0, ctl, dt=DT, steps=steps, save="final")   # the calm rollout itself
    np.testing.assert_allclose(float(still.x[-1]), float(calm_end.x), atol=1e-9)

    towards = 0.7
    _, dy = jax.jvp(lambda c: run(c, 0.0, towards).y[-1], (jnp.asarray(1.0),), (jnp.asarray(1.0),))
    assert float(dy) == pytest.approx(math.sin(towards) * steps * DT, rel=1e-10)


@pytest.mark.slow
def test_first_order_excitation_against_the_wave_field(sr108):
    """Claim: the first-order roll moment is rho g nabla GM r_e x (the surface slope across the
    ship, here by central differences of the elevation field), and the sway force and yaw moment
    are the Froude-Krylov strip integrals rho (nabla/L) int a_y (xi) dxi, int xi a_y dxi of the
    water's acceleration (here by time differences of the linear velocity field, trapezoidal strips)."""
    sd = jaxship.environment.for_ship(sr108)
    P = {k: float(v) for k, v in sr108.params.items()}
    L, nabla, GM, rho, g = P["L"], P["nabla"], P["GM"], P["rho"], P["g"]
    sea = jaxship.environment.sea_state(3.0, 11.0, 1.0, seed=2, n=24)
    t, x, y, psi = 7.0, 50.0, -20.0, 0.3
    Y, K, N = (float(v) for v in waves.first_order(sea, t, x, y, psi, L, nabla, GM, sd, rho, g))
    h = 0.01

    def zeta(d):
        return float(waves.elevation(sea, t, x - d * math.sin(psi), y + d * math.cos(psi)))

    alpha = -float(sd.r_e) * (zeta(h) - zeta(-h)) / (2 * h)
    assert K == pytest.approx(rho * g * nabla * GM * alpha, rel=1e-6)
    comp = sea.components
    w, a, eps = (np.asarray(v) for v in comp)
    k = w**2 / g
    b = 1.0
    xi = np.linspace(-L / 2, L / 2, 4001)
    px, py = x + xi * math.cos(psi), y + xi * math.sin(psi)

    def v_body_y(time):   # the water's velocity across the ship at the strips, deep-water linear waves
        theta = w * time + k * (px[:, None] * math.cos(b) + py[:, None] * math.sin(b)) + eps
        speed = w * a * np.exp(-k * float(sd.z_fk)) * np.cos(theta)       # along the travel direction b + pi
        travel = np.array([-math.cos(b), -math.sin(b)])
        across = np.array([-math.sin(psi), math.cos(psi)])
        return np.sum(speed * float(travel @ across), axis=1)

    dt = 1e-4
    a_y = (v_body_y(t + dt) - v_body_y(t - dt)) / (2 * dt)
    assert Y == pytest.approx(rho * nabla / L * np.trapezoid(a_y, xi), rel=1e-5)
    assert N == pytest.approx(rho * nabla / L * np.trapezoid(xi * a_y, xi), rel=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("ship_name", ["sr108", "kvlcc2-bj", "kvlcc2-mmg"])
def test_loads_enter_through_the_models_own_equations(ship_name, monkeypatch):
    """Claim: tau_E reaches the accelerations as the model's own equations take a force: the
    change in body_accelerations when the model's force function gets tau_E (Son & Nomoto: its
    prime generalised forces; Blanke & Jensen: its X_ext.. N_ext terms; MMG: a hull side force
    acting at the hull's own lever arm) equals loads.inverse_mass_si(ship) @ tau_E."""
    from jaxship.environment import loads

    if ship_name not in jaxship.builtin_ships():
        pytest.skip(f"{ship_name} is not a built-in ship here")
    ship = jaxship.load_ship(ship_name)
    P = dict(ship.params)
    s = jaxship.State(u=7.0, v=0.3, r=0.004, x=0.0, y=0.0, psi=0.0, p=0.001, phi=0.0, delta=0.05, n=80.0)
    U = math.hypot(7.0, 0.3)
    model = ship.model
    calm = np.array([float(a) for a in model.body_accelerations(P, s)])
    if model.NAME == "son_nomoto":
        from jaxship.models import son_nomoto

        tau_E = np.array([2e5, -3e5, 4e6, 5e7])
        L, rho = float(P["L"]), float(P["rho"])
        f, m = 0.5 * rho * L**2 * U**2, 0.5 * rho * L**3 * U**2
        original = son_nomoto.forces
        monkeypatch.setattr(son_nomoto, "forces", lambda P_, s_: (
            original(P_, s_)[0] + jnp.array([tau_E[0] / f, tau_E[1] / f, tau_E[2] / m, tau_E[3] / m]),
            original(P_, s_)[1]))
        loaded = np.array([float(a) for a in son_nomoto.body_accelerations(P, s)])
    elif model.NAME == "blanke_jensen":
        tau_E = np.array([2e5, -3e5, 4e6, 5e7])
        L, rho = float(P["L"]), float(P["rho"])
        f, m = 0.5 * rho * L**2 * U**2, 0.5 * rho * L**3 * U**2
        Pe = {**P, "X_ext": P["X_ext"] + tau_E[0] / f, "Y_ext": P["Y_ext"] + tau_E[1] / f,
              "K_ext": P["K_ext"] + tau_E[2] / m, "N_ext": P["N_ext"] + tau_E[3] / m}
        loaded = np.array([float(a) for a in model.body_accelerations(Pe, s)])
    else:
        from jaxship.models import mmg

        Y_E = -3e5
        arm = float(P["z_H"]) - (float(P["d"]) - float(P["KG"]))
        tau_E = np.array([0.0, Y_E, -arm * Y_E, 0.0])      # a side force at the hull's lever arm
        original = mmg.forces
        monkeypatch.setattr(mmg, "forces", lambda P_, s_: {**original(P_, s_), "Y_H": original(P_, s_)["Y_H"] + Y_E})
        loaded = np.array([float(a) for a in mmg.body_accelerations(P, s)])
    expected = np.asarray(loads.inverse_mass_si(ship)) @ tau_E
    # body_accelerations order (u, v, p, r), as inverse_mass_si's rows
    np.testing.assert_allclose(loaded - calm, expected, rtol=1e-8, atol=1e-14)
