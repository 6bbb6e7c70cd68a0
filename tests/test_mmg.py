"""The MMG model (jaxship/models/mmg.py) against the independent NumPy
transcription of Yasukawa & Yoshimura (2015) (tests/mmg_numpy.py), its mirror
symmetry, its jacobian, its roll extension and the kvlcc2-mmg ship file."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship.errors import ShipFileError, StateError
from jaxship.models import mmg
from jaxship.state import State

from tests.mmg_numpy import mmg3_accelerations


DEG = math.pi / 180.0
SHIP = jaxship.load_ship("kvlcc2-mmg")
ACC = jax.jit(lambda P, s: jnp.stack(mmg.body_accelerations(P, s)))


def _state(u, v, r, delta, n, p=0.0, phi=0.0):
    z = jnp.zeros(())
    f = lambda a: jnp.asarray(a, dtype=jnp.float64)
    return State(u=f(u), v=f(v), r=f(r), x=z, y=z, psi=z, p=f(p), phi=f(phi), delta=f(delta), n=f(n))


def _random_states(rng, k):
    """Ahead states of every regime the model supports: the approach, hard turns (drift to 30 deg,
    r' to 1.2, both signs of beta_P and beta_R), slow speed (U down to 0.05 m/s) with the rpm up
    (J_P near 0: the slipstream term large), slow rpm (J_P large: K_T < 0), full rudder."""
    out = []
    L = float(SHIP.params["L"])
    for i in range(k):
        regime = i % 4
        U = {0: rng.uniform(5.0, 9.0), 1: rng.uniform(2.0, 8.0), 2: rng.uniform(0.05, 1.0),
             3: rng.uniform(4.0, 9.0)}[regime]
        beta = rng.uniform(-30, 30) * DEG if regime == 1 else rng.uniform(-8, 8) * DEG
        r_prime = rng.uniform(-1.2, 1.2) if regime == 1 else rng.uniform(-0.3, 0.3)
        n = {0: rng.uniform(60, 120), 1: rng.uniform(60, 120), 2: rng.uniform(60, 120), 3: rng.uniform(5, 30)}[regime]
        out.append(dict(u=U * math.cos(beta), v=-U * math.sin(beta), r=r_prime * U / L,
                        delta=rng.uniform(-35, 35) * DEG, n=n))
    return out


def test_three_dof_equals_independent_numpy_transcription():
    """roll held at zero: u_dot, v_dot, r_dot equal tests/mmg_numpy.py to 1e-10 (relative to the
    largest of the three in its own units; float64), at 240 states of every regime."""
    P = SHIP.params
    prm = {k: float(v) for k, v in P.items()}
    rng = np.random.default_rng(14)
    for st in _random_states(rng, 240):
        ours = np.asarray(ACC(P, _state(**st)))
        ref = np.array(mmg3_accelerations(prm, st["u"], st["v"], st["r"], st["delta"], st["n"] / 60.0))
        mine = ours[[0, 1, 3]]
        scale = np.array([1.0, 1.0, 1.0 / prm["L"]]) * np.max(np.abs(ref * np.array([1.0, 1.0, prm["L"]])))
        err = np.max(np.abs(mine - ref) / scale)
        assert err < 1e-10, (st, mine, ref)
        assert np.all(np.isfinite(ours))


def test_transcription_differs_when_a_coefficient_differs():
    """The comparison can fail: one coefficient 1% off in the transcription is seen."""
    P = SHIP.params
    prm = {k: float(v) for k, v in P.items()}
    prm["gamma_pos"] *= 1.01
    st = dict(u=7.5, v=-1.0, r=0.004, delta=10 * DEG, n=90.0)   # beta_R > 0: gamma_pos in use
    ours = np.asarray(ACC(P, _state(**st)))[[0, 1, 3]]
    ref = np.array(mmg3_accelerations(prm, st["u"], st["v"], st["r"], st["delta"], st["n"] / 60.0))
    assert np.max(np.abs(ours - ref) / np.abs(ref)) > 1e-4


def test_mirror_symmetry():
    """Mirroring v, r, p, phi, delta mirrors v_dot, p_dot, r_dot and keeps u_dot, when the two
    sides' gamma_R and C_2 are equal (Y&Y's asymmetric values break the symmetry, as they should)."""
    P = dict(SHIP.params)
    sym = {**P, "gamma_neg": P["gamma_pos"], "C_2_neg": P["C_2_pos"]}
    rng = np.random.default_rng(3)
    for st in _random_states(rng, 40):
        a = np.asarray(ACC(sym, _state(**st, p=0.001, phi=0.02)))
        mirrored = dict(st, v=-st["v"], r=-st["r"], delta=-st["delta"])
        b = np.asarray(ACC(sym, _state(**mirrored, p=-0.001, phi=-0.02)))
        np.testing.assert_allclose(b, a * np.array([1, -1, -1, -1]), rtol=1e-12, atol=1e-15)
    st = dict(u=7.5, v=-1.0, r=0.004, delta=10 * DEG, n=90.0)
    a = np.asarray(ACC(P, _state(**st)))
    b = np.asarray(ACC(P, _state(**dict(st, v=1.0, r=-0.004, delta=-10 * DEG))))
    assert abs(b[3] + a[3]) > 1e-3 * abs(a[3])     # published gamma_neg != gamma_pos: not mirror-symmetric


@pytest.mark.slow
def test_jacobian_against_finite_differences():
    """jax.jacfwd of the accelerations in (u, v, r, p, phi, delta, n) and in a few coefficients
    equals central differences (relative 1e-6)."""
    P = SHIP.params
    x0 = np.array([7.6, -0.8, 0.003, 0.001, 0.02, 12 * DEG, 92.0])

    @jax.jit
    def f(x, c):
        Q = {**P, "Y_v": c[0], "f_alpha": c[1], "w_P0": c[2], "z_H": c[3]}
        return jnp.stack(mmg.body_accelerations(Q, _state(u=x[0], v=x[1], r=x[2], p=x[3], phi=x[4],
                                                          delta=x[5], n=x[6])))

    c0 = np.array([float(P[k]) for k in ("Y_v", "f_alpha", "w_P0", "z_H")])
    jx, jc = jax.jacfwd(f, argnums=(0, 1))(x0, c0)
    for arg, jac, base in ((0, jx, x0), (1, jc, c0)):
        for i in range(base.size):
            h = 1e-6 * max(abs(base[i]), 1e-3)
            e = np.zeros_like(base)
            e[i] = h
            args_p = (x0 + e, c0) if arg == 0 else (x0, c0 + e)
            args_m = (x0 - e, c0) if arg == 0 else (x0, c0 - e)
            fd = (np.asarray(f(*args_p)) - np.asarray(f(*args_m))) / (2 * h)
            np.testing.assert_allclose(np.asarray(jac)[:, i], fd, rtol=1e-6,
                                       atol=1e-9 * np.max(np.abs(fd)) + 1e-14)


def test_roll_restoring_period_and_heel_signs():
    """Heel alone: p_dot / phi = -g GM / k_xx^2 (free-roll period 2 pi k_xx / sqrt(g GM), 18.1 s for
    the KVLCC2); starboard rudder heels the ship to starboard at first (rudder force to port
    below G), and a steady starboard turn heels it to port (hull force inward, below G)."""
    P = SHIP.params
    g, GM, kxx = float(P["g"]), float(P["GM"]), float(P["k_xx"])
    base = np.asarray(ACC(P, _state(8.0, 0.0, 0.0, 0.0, 91.6)))
    heeled = np.asarray(ACC(P, _state(8.0, 0.0, 0.0, 0.0, 91.6, phi=0.01)))
    assert (heeled[2] - base[2]) / 0.01 == pytest.approx(-g * GM / kxx**2, rel=1e-12)
    assert 2 * math.pi * kxx / math.sqrt(g * GM) == pytest.approx(18.1, abs=0.05)
    assert float(ACC(P, _state(8.0, 0.0, 0.0, 10 * DEG, 91.6))[2]) > 0
    # steady starboard turn (drift out, r > 0, rudder to starboard): outward (port) heel moment
    L = float(P["L"])
    assert float(ACC(P, _state(6.0, -1.2, 0.5 * 6.1 / L, 35 * DEG, 91.6))[2]) < 0


@pytest.mark.slow
def test_straight_running_speed_equals_surge_balance():
    """The rollout settles at the speed where the transcription's surge force balances (brentq on
    u_dot(u) = 0 at 91.6 rpm, straight), for the published set: 6.94 m/s, 1.027 m/s at model scale."""
    prm = {k: float(v) for k, v in SHIP.params.items()}
    lo, hi = 5.0, 9.0
    f = lambda u: mmg3_accelerations(prm, u, 0.0, 0.0, 0.0, 91.6 / 60.0)[0]
    for _ in range(80):          # bisection (no scipy needed)
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) > 0 else (lo, mid)
    final = jaxship.simulate(SHIP, SHIP.initial_state(u=8.0, n=91.6), jaxship.constant_control(0.0, 91.6),
                             2.5, 2400, save="final")
    assert float(final.u) == pytest.approx(lo, rel=1e-6)
    assert lo / math.sqrt(45.7) == pytest.approx(1.027, abs=0.002)


def test_validation_names_fields():
    with pytest.raises(StateError, match="u: surge speed"):
        SHIP.initial_state(u=-1.0, n=90.0)
    with pytest.raises(StateError, match="n: shaft speed"):
        SHIP.initial_state(u=5.0, n=-10.0)
    assert mmg.validate_params({**SHIP.params, "t_P": 1.2})[0].startswith("[wake] t_P")
    assert not mmg.validate_params(SHIP.params)
    assert not jaxship.models.has_astern_thrust(mmg)


def test_ship_file_errors_name_section(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nextends = "kvlcc2-mmg"\nmodel = "mmg"\n[wake]\nt_P = 1.5\n')
    with pytest.raises(ShipFileError, match=r"\[wake\] t_P"):
        jaxship.load_ship(bad)


def test_redundant_products_are_exact():
    """The named products are exact: scaling epsilon, gamma by s and f_alpha by 1/s^2 changes no force;
    nor do the a_H/(f_alpha, t_R, x_H) and A_R/f_alpha exchanges."""
    P = dict(SHIP.params)
    st = _state(7.0, -0.9, 0.004, 15 * DEG, 92.0, p=0.001, phi=0.02)
    a = np.asarray(ACC(P, st))
    s = 1.3
    Q = {**P, "epsilon": P["epsilon"] * s, "gamma_neg": P["gamma_neg"] * s, "gamma_pos": P["gamma_pos"] * s,
         "f_alpha": P["f_alpha"] / s**2}
    np.testing.assert_allclose(np.asarray(ACC(Q, st)), a, rtol=1e-12)
    aH = 0.2
    k = (1 + aH) / (1 + P["a_H"])       # f_alpha -> f/k keeps (1 + a_H) f; t_R, x_H keep the other two
    f2 = P["f_alpha"] / k
    Q = {**P, "a_H": aH, "f_alpha": f2, "t_R": 1 - (1 - P["t_R"]) * k,
         "x_H": ((P["x_R"] + P["a_H"] * P["x_H"]) * k - P["x_R"]) / aH}
    np.testing.assert_allclose(np.asarray(ACC(Q, st)), a, rtol=1e-12)
    Q = {**P, "A_R": P["A_R"] * s, "f_alpha": P["f_alpha"] / s}
    np.testing.assert_allclose(np.asarray(ACC(Q, st)), a, rtol=1e-12)
    red = jaxship.models.redundant_terms(SHIP, jaxship.models.default_free(SHIP) + ["f_alpha", "t_R", "a_H", "x_H"])
    assert set(red) == {"epsilon", "a_H"}


@pytest.mark.slow
def test_turning_metrics_end_at_the_pull_out():
    """A measured turning log that ends with a pull-out (rudder to 0, the turn dies out): the steady
    values come from the turn, not from the straight track after it. A circle of radius 500 m at
    5 m/s (hand-worked: steady diameter 1000 m, r = 0.01 rad/s) for 800 s, then the rudder to 0
    and r decaying to 0: auto-detected end gives 1000 m; end_time=None (the old behaviour) is far off."""
    from jaxship.metrics import turning_metrics
    from jaxship.state import Control, Trajectory

    dt, U, R = 0.5, 5.0, 500.0
    t = np.arange(0.0, 1400.0 + dt / 2, dt)
    r = np.where(t < 800.0, U / R, U / R * np.exp(-(t - 800.0) / 30.0))
    r[t < 20.0] = 0.0
    psi = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * dt)])
    x = np.concatenate([[0.0], np.cumsum(U * np.cos(psi[1:]) * dt)])
    y = np.concatenate([[0.0], np.cumsum(U * np.sin(psi[1:]) * dt)])
    delta = np.where((t >= 20.0) & (t < 800.0), 35 * DEG, 0.0)
    z = np.zeros_like(t)
    st = State(u=U + z, v=z, r=r, x=x, y=y, psi=psi, p=z, phi=z, delta=delta, n=z + 90.0)
    traj = Trajectory(t, st, Control(delta, st.n))
    auto = turning_metrics(traj, execute_time=20.0)
    assert float(auto["end_time_s"]) == pytest.approx(800.0 - dt, abs=1e-9)
    assert float(auto["steady_diameter_m"]) == pytest.approx(2 * R, rel=1e-9)
    assert float(auto["tactical_diameter_m"]) == pytest.approx(2 * R, rel=2e-3)
    given = turning_metrics(traj, execute_time=20.0, end_time=700.0)
    assert float(given["end_time_s"]) == pytest.approx(700.0) and float(given["steady_diameter_m"]) == pytest.approx(2 * R)
    old = turning_metrics(traj, execute_time=20.0, end_time=None)
    assert float(old["steady_diameter_m"]) > 20 * 2 * R


@pytest.mark.slow
def test_validate_a_turning_log_with_a_pull_out():
    """identification.validation on a turning log that ends with a pull-out, made by kvlcc2-mmg
    itself (so the prediction must equal the 'measurement'): it is recognised as a turning log, the
    errors are ~0, and its steady diameter is the turn's (~2.5 L), not the pull-out's straight track."""
    from identification import validation, workflow
    from identification.trials.log import TrialLog

    dt = 1.0
    t = np.arange(0.0, 1200.0 + dt / 2, dt)
    ramp = np.clip((t - 10.0) * 2.32 * DEG, 0.0, 35 * DEG)
    delta = np.where(t < 900.0, ramp, np.maximum(35 * DEG - (t - 900.0) * 2.32 * DEG, 0.0))
    u0 = 6.94
    base = TrialLog(t=t, columns={"delta": delta, "n": np.full_like(t, 91.6)}, meta={
        "initial_state": {"u": u0, "n": 91.6}, "manoeuvre": "turning 35 then pull-out"}, path="synthetic_turn.csv")
    sim = workflow.simulate_log(SHIP, base, dt)
    cols = {f: np.interp(t, np.asarray(sim.t), np.asarray(getattr(sim.state, f)))
            for f in ("u", "v", "r", "x", "y", "psi", "p", "phi")}
    meta = {**base.meta, "sigmas": {f: 1.0 for f in cols}}
    log = TrialLog(t=t, columns={**cols, "delta": delta, "n": np.full_like(t, 91.6)}, meta=meta,
                   path="synthetic_turn.csv")
    report = validation.validate(SHIP, [log], dt=dt)
    row = report["logs"][0]
    assert row["kind"] == "turning"
    assert row["rms_psi_deg"] < 1e-6 and row["rms_phi_deg"] < 1e-6
    turn = row["turning"]
    L = float(SHIP.params["L"])
    assert 1.5 * L < turn["steady_diameter_m"]["measured"] < 4.0 * L
    assert abs(turn["steady_diameter_m"]["error"]) < 1e-6 * L and abs(turn["tactical_diameter_m"]["error"]) < 1e-6 * L
    assert turn["end_time_s"]["measured"] == pytest.approx(900.0, abs=1.5 * dt)
    assert 0.2 < turn["speed_loss_frac"]["measured"] < 0.9


@pytest.mark.slow
def test_validate_a_zigzag_closed_loop_is_the_manoeuvre_runner():
    """validation.validate(rudder="zigzag") predicts a zigzag log closed loop: on a 20/20 zigzag made
    by jaxship.manoeuvres.runners.zigzag (its own controller, another implementation), the replay of
    the log with the same ship reproduces it (errors ~0); with a changed ship (N'_r x 0.8, a less
    damped yaw) the replay is that ship's own zigzag from the runner (its reversals, not the log's),
    while the logged-rudder prediction keeps the log's reversal instants."""
    from identification import validation
    from identification.trials.log import TrialLog
    from jaxship.manoeuvres import runners
    from jaxship.metrics import zigzag_metrics

    dt, n0, u0 = 1.0, 91.6, 6.94
    x0 = SHIP.initial_state(u=u0, n=n0)
    kw = dict(rudder_deg=20.0, switch_deg=20.0, n=n0, dt=dt, duration=500.0, first_side=-1, execute_time=10.0, x0=x0)
    made = runners.zigzag(SHIP, **kw)
    t = np.asarray(made.t)
    cols = {f: np.asarray(getattr(made.state, f)) for f in ("u", "v", "r", "x", "y", "psi", "p", "phi", "delta", "n")}
    log = TrialLog(t=t, columns=cols, meta={"initial_state": {f: float(cols[f][0]) for f in cols},
                                            "manoeuvre": "zigzag 20/20", "sigmas": {f: 1.0 for f in cols}},
                   path="synthetic_zigzag.csv")
    same = validation.validate(SHIP, [log], dt=dt, rudder="zigzag")["logs"][0]
    assert same["rudder"] == "zigzag" and same["rms_psi_deg"] < 1e-6
    assert abs(same["overshoot_1_deg"]["error"]) < 1e-6 and abs(same["overshoot_2_deg"]["error"]) < 1e-6
    other = SHIP.replace(N_r=SHIP.params["N_r"] * 0.8)
    closed = validation.validate(other, [log], dt=dt, rudder="zigzag")["logs"][0]
    own = zigzag_metrics(runners.zigzag(other, **kw), switch_deg=20.0, first_side=-1, execute_time=10.0)
    for k in ("overshoot_1_deg", "overshoot_2_deg", "time_to_first_reversal_s"):
        assert closed[k]["predicted"] == pytest.approx(float(own[k]), abs=1e-6)
    assert abs(closed["time_to_first_reversal_s"]["error"]) >= dt      # the changed ship reverses at its own time
    logged = validation.validate(other, [log], dt=dt)["logs"][0]
    assert logged["rudder"] == "logged" and abs(closed["overshoot_2_deg"]["error"]) > 0.1
    with pytest.raises(ValueError, match="rudder='helm'"):
        validation.validate(SHIP, [log], rudder="helm")
