"""The filter-error loss (identification/filter_error.py): its Kalman filter
and RTS smoother held to dynamax's on a linear-Gaussian model, its samples
and steps held to output error's for every model, R replaceable, the CLI
choice, and the study script's machinery on a tiny case."""

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import identification as idf  # noqa: F401  (float64)
import jaxship
from identification import filter_error as fe
from identification.losses import FilterError, OutputError
from identification.trials import from_trajectory
from jaxship.state import Control
from tests.helpers import LINEAR, ONE_SHIP_PER_MODEL, approach, ship_by_name

DEG_TO_RAD = math.pi / 180.0


def _linear_case(T=40, seed=0):
    """A 4-state linear-Gaussian model with a bias, fields 0 and 2 measured, simulated with noise."""
    rng = np.random.default_rng(seed)
    A = 0.9 * np.eye(4) + 0.05 * rng.normal(size=(4, 4))
    b = rng.normal(size=4) * 0.1
    Q = np.diag([0.02, 0.01, 0.03, 0.005])
    fields = np.array([0, 2])
    sig = np.array([0.3, 0.2])
    m0, P0 = rng.normal(size=4), np.diag([0.5, 0.4, 0.3, 0.2])
    x = rng.multivariate_normal(m0, P0)
    ys = []
    for _ in range(T):
        ys.append(x[fields] + sig * rng.normal(size=2))
        x = A @ x + b + rng.multivariate_normal(np.zeros(4), Q)
    return A, b, Q, fields, sig, m0, P0, np.array(ys)


def _dynamax_reference(m0, P0, F, bias, Q, fields, sig, ys):
    """dynamax's linear-Gaussian filter and smoother (the reference) of x' = F x + bias + w (cov Q),
    y = x[fields] + v (sd sig)."""
    dyn = pytest.importorskip("dynamax.linear_gaussian_ssm")
    from dynamax.linear_gaussian_ssm.inference import (ParamsLGSSM, ParamsLGSSMDynamics, ParamsLGSSMEmissions,
                                                       ParamsLGSSMInitial)
    n, m = len(m0), len(fields)
    params = ParamsLGSSM(
        initial=ParamsLGSSMInitial(mean=jnp.asarray(m0), cov=jnp.asarray(P0)),
        dynamics=ParamsLGSSMDynamics(weights=jnp.asarray(F), bias=jnp.asarray(bias), input_weights=jnp.zeros((n, 0)),
                                     cov=jnp.asarray(Q)),
        emissions=ParamsLGSSMEmissions(weights=jnp.asarray(np.eye(n)[fields]), bias=jnp.zeros(m),
                                       input_weights=jnp.zeros((m, 0)), cov=jnp.diag(jnp.asarray(sig**2))))
    return dyn.lgssm_filter(params, jnp.asarray(ys)), dyn.lgssm_smoother(params, jnp.asarray(ys))


def test_kalman_filter_and_smoother_match_dynamax():
    """Catches any error in the filter's update (gain, Joseph form), its log-det
    rows, the node timing (update then predict) or the smoother's gain: the
    log-likelihood (rtol 1e-8), filtered means and smoothed moments (to 1e-8 of
    their O(1) size; the two differ by ~2e-9 from the covariance update forms)
    must equal dynamax's (lgssm_filter / lgssm_smoother). Samples on the nodes
    (the interpolating path is the ship tests')."""
    A, b, Q, fields, sig, m0, P0, ys = _linear_case()
    T = len(ys)
    ref_f, ref_s = _dynamax_reference(m0, P0, A, b, Q, fields, sig, ys)

    def step(x, c):
        return jnp.asarray(A) @ x + jnp.asarray(b)

    slot = np.ones((T, 2))
    e, rho, nu, x_post, P_post, x_next, P_next, F = fe.filter_scan(
        step, jnp.asarray(m0), jnp.asarray(P0), jnp.zeros((T, 2)), jnp.asarray(ys), jnp.asarray(np.tile(fields, (T, 1))),
        jnp.zeros((T, 2)), jnp.asarray(slot * sig), jnp.ones((T, 2), bool), jnp.zeros((T, 2), bool),
        jnp.asarray(Q), keep=True, interpolate=False)
    ll = fe.log_likelihood(e, rho, slot * sig, np.ones((T, 2), bool))
    np.testing.assert_allclose(float(ll), float(ref_f.marginal_loglik), rtol=1e-8)
    np.testing.assert_allclose(np.asarray(x_post), np.asarray(ref_f.filtered_means), rtol=1e-8, atol=1e-8)
    xs, Ps = fe.rts_smoother(x_post, P_post, x_next, P_next, F)
    np.testing.assert_allclose(np.asarray(xs[:T]), np.asarray(ref_s.smoothed_means), rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(np.asarray(Ps[:T]), np.asarray(ref_s.smoothed_covariances), rtol=1e-8, atol=1e-8)


def _log(ship, seconds=12.0, dt=1.0, every=1):
    u, n = approach(ship)
    steps = int(round(seconds / dt))
    ctrl = Control(jnp.where(jnp.arange(steps) < steps // 2, 10 * DEG_TO_RAD, -10 * DEG_TO_RAD), jnp.full(steps, n))
    traj = jaxship.simulate(ship, ship.initial_state(u=u, n=n), ctrl, dt=dt, steps=steps)
    sig = {"psi": 0.1 * DEG_TO_RAD, "r": 0.01 * DEG_TO_RAD, "u": 0.02}
    return from_trajectory(traj, tuple(sig), every=every, sigmas=sig, seed=3, meta={"name": "zz"})


# one ship per model family (Son & Nomoto, Blanke & Jensen, MMG), the fast backend and, for one, the
# readable one. The continuous linearisation: it compiles in about half the time of the discrete step's
# jacobian (the default), which the dynamax test runs (jax.jacfwd of its linear step) and the study uses.
CASES = [("sr108", "auto", "continuous"), ("sr108-bj", "readable", "continuous"),
         ("kvlcc2-mmg", "auto", "continuous"), (LINEAR, "auto", "step")]
# every model of the matrix (tests/helpers.py) has a case
assert {ship_by_name(c[0]).model.NAME for c in CASES} == {ship_by_name(n).model.NAME for n in ONE_SHIP_PER_MODEL}


@functools.lru_cache(maxsize=None)
def _problems(name, backend="auto", linearisation="continuous"):
    """(OutputError, FilterError with P0 = 0) of a 12 s log at 2 Hz on a 1 s grid (half the samples
    between nodes), compiled once for the tests that share them."""
    ship = ship_by_name(name)
    from jaxship import models
    free = ["N_r"] if "N_r" in ship.params else models.default_free(ship)[:1]   # the linear ship has no N_r
    oe = OutputError(ship, [_log(ship, dt=0.5, every=1)], free=free, dt=1.0)
    return oe, FilterError(oe, initial_sd=0.0, backend=backend, linearisation=linearisation)


@pytest.mark.parametrize("name,backend,linearisation", CASES)
def test_without_process_noise_the_innovations_are_output_errors(name, backend, linearisation):
    """Catches samples put on the wrong node or slot, controls or initial state
    misaligned with output error's, a model or backend the filter's step does
    not run: with the process noise at its lower bound (q = q0 e^-30) and an
    exact initial state (P0 = 0) the normalised innovations are -(output-error
    residuals) (to 1e-8) and every log-det row is 1; with process noise
    (q = q0 e^8) they differ and stay finite, and the log-det rows exceed 1."""
    oe, filt = _problems(name, backend, linearisation)
    r_oe = np.asarray(oe.compiled()[0](jnp.zeros(oe.size)))
    res = filt.compiled()[0]
    n, k = oe.n_data, oe.size
    quiet = np.asarray(res(jnp.asarray(np.r_[np.zeros(k), np.full(4, -fe.Z_Q_BOUND)])))
    assert quiet.shape == (2 * n + 4,)                # innovations, log-det rows, the bound anchors
    np.testing.assert_allclose(quiet[:n], -r_oe, rtol=0, atol=1e-8 * max(1.0, np.max(np.abs(r_oe))))
    np.testing.assert_allclose(quiet[n: 2 * n], 1.0, atol=1e-10)
    noisy = np.asarray(res(jnp.asarray(np.r_[np.zeros(k), np.full(4, 8.0)])))
    assert np.all(np.isfinite(noisy)) and np.max(np.abs(noisy[:n] + r_oe)) > 1e-3
    assert np.all(noisy[n: 2 * n] >= 1.0 - 1e-12) and np.max(noisy[n: 2 * n]) > 1.0 + 1e-6
    assert np.all(noisy[2 * n:] == 0.0)


def test_with_sigmas_replaces_R_and_shares_the_compilation():
    """Catches sigmas baked into the compiled residuals as constants (the
    estimate of R, --sigmas estimate, must reach them) and with_sigmas
    leaving the log's sigma in place: doubling every sigma with no process
    noise halves the innovations and leaves the log-det rows at 1; the copy
    reuses the compiled functions."""
    _, quiet = _problems(*CASES[0])
    res, _ = quiet.compiled()
    z = jnp.asarray(np.r_[np.zeros(quiet.size - 4), np.full(4, -fe.Z_Q_BOUND)])
    r = np.asarray(res(z))
    doubled = quiet.with_sigmas({k: 2 * v for k, v in quiet.sigmas()[0].items()})
    r2 = np.asarray(doubled.compiled()[0](z))
    assert doubled._family is quiet._family
    n = quiet.n_data
    np.testing.assert_allclose(r2[:n], r[:n] / 2, rtol=1e-8)
    np.testing.assert_allclose(r2[n: 2 * n], 1.0, atol=1e-10)
    assert doubled.sigmas()[0]["psi"] == pytest.approx(2 * quiet.sigmas()[0]["psi"])
    with pytest.raises(ValueError, match="zz:psi"):
        quiet.with_sigmas({"psi": -1.0})


def _fit_options(monkeypatch, argv):
    """The workflow.Options that `jaxship fit ARGV` hands to workflow.run (the run itself stopped)."""
    from identification import workflow
    from jaxship.cli import main

    seen = {}

    class Done(Exception):
        pass

    def fake_run(ship, logs, validation, opts):
        seen["opts"] = opts
        raise Done

    monkeypatch.setattr(workflow, "run", fake_run)
    with pytest.raises(Done):
        main(argv)
    return seen["opts"]


def test_cli_loss_filter_error_reaches_the_workflow(monkeypatch, tmp_path):
    """Catches --loss filter-error or --process-noise not reaching
    workflow.Options (workflow.run stubbed: no fit), and a bad field accepted."""
    from identification import workflow

    seen = {"opts": _fit_options(monkeypatch, ["fit", "sr108", "--default", "--loss", "filter-error", "--process-noise", "r,v", "--disturbance", "v,r",
              "--no-progress"])}
    assert seen["opts"].loss == "filter-error" and seen["opts"].process_noise == "r,v"
    assert seen["opts"].disturbance == "v,r"
    assert "filter-error" in workflow.LOSSES
    oe, _ = _problems(*CASES[0])
    with pytest.raises(jaxship.errors.ParameterError, match="--process-noise"):
        fe.from_options(oe, workflow.Options(process_noise="r,delta"))
    with pytest.raises(jaxship.errors.ParameterError, match="--disturbance"):
        fe.from_options(oe, workflow.Options(disturbance="v,psi"))
    made = fe.from_options(oe, workflow.Options(process_noise="r", disturbance="v,r"))
    assert made.noise_fields == ("r",) and made.disturbance_fields == ("v", "r")


def test_cli_wave_options_reach_the_workflow_and_are_checked(monkeypatch):
    """Catches --waves, --wave-period or --wave-period-starts not reaching
    workflow.Options or FilterError, and starts outside the fitted period
    range, starts without wave states or a non-number accepted."""
    from identification import workflow

    seen = {"opts": _fit_options(monkeypatch, ["fit", "sr108", "--default", "--loss", "filter-error", "--waves", "r", "--wave-period", "5",
              "--wave-period-starts", "3,5,8", "--no-progress"])}
    o = seen["opts"]
    assert (o.waves, o.wave_period, o.wave_period_starts) == ("r", 5.0, "3,5,8")
    assert fe.wave_starts_of(o) == (3.0, 5.0, 8.0)
    oe, _ = _problems(*CASES[0])
    made = fe.from_options(oe, workflow.Options(waves="r", wave_period=5.0, wave_period_starts="3,8"))
    assert made.wave_fields == ("r",) and made.wave_period == 5.0 and made.size == oe.size + 4 + 1 + 1
    with pytest.raises(jaxship.errors.ParameterError, match="outside the fitted range"):
        fe.from_options(oe, workflow.Options(waves="r", wave_period=5.0, wave_period_starts="3,40"))
    with pytest.raises(jaxship.errors.ParameterError, match="needs wave states"):
        fe.from_options(oe, workflow.Options(wave_period_starts="3,8"))
    with pytest.raises(jaxship.errors.ParameterError, match="--waves"):
        fe.from_options(oe, workflow.Options(waves="psi"))
    with pytest.raises(jaxship.errors.ParameterError, match="comma list"):
        fe.wave_starts_of(workflow.Options(wave_period_starts="3,five"))


def test_disturbance_states_match_dynamax_with_the_augmented_matrices():
    """Catches a disturbance state entering the wrong equation, a wrong sign or
    rate of its Gauss-Markov decay, a wave state's oscillator wrong (omega,
    damping, which of its states is the force), or their noise or prior missing
    from the filter: a linear continuous model x' = A x + b, augmented (as
    FilterError does, fe.augmented_derivative) with disturbances on fields 0
    and 2 (T_b = 30 s) and a wave state on field 1 (omega 1.1 rad/s, zeta 0.2),
    stepped by RK4 and filtered by filter_scan, must give
    dynamax's lgssm log-likelihood and smoothed moments (1e-7: the weakly
    observed disturbances make the two covariance-update forms differ by ~2e-8) with the
    augmented discrete matrices written out here: F = sum_{j<=4} (h A_aug)^j / j!,
    bias h sum_{j<=3} (h A_aug)^j / (j+1)! b_aug."""
    pytest.importorskip("dynamax.linear_gaussian_ssm")
    from jaxship.integrate import rk4_step

    rng = np.random.default_rng(4)
    h, T, Tb, idx, om, ze = 0.5, 60, 30.0, [0, 2], 1.1, 0.2
    Ac = -0.2 * np.eye(4) + 0.05 * rng.normal(size=(4, 4))
    bc = 0.1 * rng.normal(size=4)
    Aa = np.zeros((8, 8))
    Aa[:4, :4] = Ac
    Aa[0, 4] = Aa[2, 5] = 1.0
    Aa[4, 4] = Aa[5, 5] = -1.0 / Tb
    Aa[1, 7] = 1.0                                   # the wave state's eta is the acceleration on field 1
    Aa[6, 7] = 1.0                                   # xi' = eta
    Aa[7, 6], Aa[7, 7] = -om**2, -2 * ze * om        # eta' = -omega^2 xi - 2 zeta omega eta
    ba = np.r_[bc, 0.0, 0.0, 0.0, 0.0]
    F = sum(np.linalg.matrix_power(h * Aa, j) / math.factorial(j) for j in range(5))
    bias = h * sum(np.linalg.matrix_power(h * Aa, j) / math.factorial(j + 1) for j in range(4)) @ ba
    Q = np.diag([0.01, 0.02, 0.005, 0.01, 0.003, 0.002, 0.0, 0.05]) * h
    fields, sig = np.array([0, 2]), np.array([0.2, 0.1])
    m0, P0 = np.r_[rng.normal(size=4), 0.0, 0.0, 0.0, 0.0], np.diag([0.3, 0.2, 0.3, 0.1, 0.5, 0.4, 0.2, 0.3])
    x = rng.multivariate_normal(m0, P0)
    ys = []
    for _ in range(T):
        ys.append(x[fields] + sig * rng.normal(size=2))
        x = F @ x + bias + rng.multivariate_normal(np.zeros(8), Q)
    ys = np.array(ys)
    ref_f, ref_s = _dynamax_reference(m0, P0, F, bias, Q, fields, sig, ys)

    f_aug = fe.augmented_derivative(lambda v, c: jnp.asarray(Ac) @ v + jnp.asarray(bc), idx, Tb, [1], om, ze)

    def step(x, c):
        return rk4_step(f_aug, x, c, h)

    slot = np.ones((T, 2))
    e, rho, nu, x_post, P_post, x_next, P_next, Fk = fe.filter_scan(
        step, jnp.asarray(m0), jnp.asarray(P0), jnp.zeros((T, 2)), jnp.asarray(ys), jnp.asarray(np.tile(fields, (T, 1))),
        jnp.zeros((T, 2)), jnp.asarray(slot * sig), jnp.ones((T, 2), bool), jnp.zeros((T, 2), bool),
        jnp.asarray(Q), keep=True, interpolate=False)
    np.testing.assert_allclose(np.asarray(Fk[0]), F, rtol=1e-12, atol=1e-12)
    ll = fe.log_likelihood(e, rho, slot * sig, np.ones((T, 2), bool))
    np.testing.assert_allclose(float(ll), float(ref_f.marginal_loglik), rtol=1e-7)
    xs, Ps = fe.rts_smoother(x_post, P_post, x_next, P_next, Fk)
    np.testing.assert_allclose(np.asarray(xs[:T]), np.asarray(ref_s.smoothed_means), rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(np.asarray(Ps[:T]), np.asarray(ref_s.smoothed_covariances), rtol=1e-7, atol=1e-7)


def test_zero_disturbance_is_todays_filter_and_a_disturbance_reaches_the_innovations():
    """Catches the disturbance option changing the filter when it is off, or
    not reaching it when on (a ship, the fit's own step): with disturbance
    states on v and r at zero prior sd and intensity at its lower bound, every
    residual row equals the plain filter's to 1e-10 (process noise on); with a
    disturbance intensity e^8 q0 the innovations differ and stay finite; the
    z layout, bounds, intensities and smoother carry the new states."""
    oe, plain = _problems(*CASES[0])
    dist = FilterError(oe, initial_sd=0.0, linearisation="continuous", disturbance=("v", "r"),
                       disturbance_initial_sd=0.0)
    assert dist.size == plain.size + 2 and dist.n_q == 6
    n, k = oe.n_data, oe.size
    z_plain = np.r_[np.zeros(k), np.full(4, 2.0)]
    r_plain = np.asarray(plain.compiled()[0](jnp.asarray(z_plain)))
    res = dist.compiled()[0]
    off = np.asarray(res(jnp.asarray(np.r_[z_plain, np.full(2, -fe.Z_Q_BOUND)])))
    np.testing.assert_allclose(off[: 2 * n], r_plain[: 2 * n], rtol=0, atol=1e-10)
    on = np.asarray(res(jnp.asarray(np.r_[z_plain, np.full(2, 8.0)])))
    assert np.all(np.isfinite(on)) and np.max(np.abs(on[:n] - r_plain[:n])) > 1e-3
    z_on = np.r_[z_plain, 8.0, 8.0]
    q = dist.disturbance_intensities(z_on)
    assert q["v"] == pytest.approx(fe.disturbance_intensity("v") * math.exp(8.0))
    assert set(dist.intensities(z_on)) == {"u", "v", "r", "p"}
    sm = dist.smooth(z_on)[0]
    assert sm["mean"].shape[1] == 10 and set(sm["disturbance"]) == {"v", "r"}
    assert np.all(np.isfinite(sm["disturbance"]["r"]["sd"]))
    rep = dist.process_noise_report(z_on)
    assert rep["disturbance_r"]["q"] == pytest.approx(q["r"])
    with pytest.raises(ValueError, match="disturbance"):
        FilterError(oe, disturbance=("psi",))


def test_wave_states_reach_the_innovations():
    """Catches the wave states' intensity or fitted frequency not reaching the
    filter, or the z layout, report and smoother not carrying them (the
    oscillator's equations are the dynamax test's): wave states on r at e^6 q0
    change the innovations, moving the frequency changes them again, the
    report's period is 2 pi / omega."""
    oe, plain = _problems(*CASES[0])
    wav = FilterError(oe, initial_sd=0.0, linearisation="continuous", waves=("r",), wave_period=5.0)
    assert wav.size == plain.size + 2 and wav.n_q == 5 and wav.n_omega == 1
    n, k = oe.n_data, oe.size
    z_plain = np.r_[np.zeros(k), np.full(4, 2.0)]
    r_plain = np.asarray(plain.compiled()[0](jnp.asarray(z_plain)))
    res = wav.compiled()[0]
    on = np.asarray(res(jnp.asarray(np.r_[z_plain, 6.0, 0.0])))
    moved = np.asarray(res(jnp.asarray(np.r_[z_plain, 6.0, 0.5])))
    assert np.all(np.isfinite(on)) and np.max(np.abs(on[:n] - r_plain[:n])) > 1e-3
    assert np.max(np.abs(moved[:n] - on[:n])) > 1e-4
    assert wav.wave_frequency(np.r_[z_plain, 6.0, 0.5]) == pytest.approx(2 * math.pi / 5.0 * math.exp(0.5))
    rep = wav.process_noise_report(np.r_[z_plain, 6.0, 0.5])
    assert rep["waves_r"]["wave_period_s"] == pytest.approx(5.0 / math.exp(0.5))
    assert set(wav.smooth(np.r_[z_plain, 6.0, 0.0])[0]["waves"]) == {"r"}


def test_an_intensity_near_its_lower_bound_is_held_in_the_covariance():
    """Catches the anchor rows holding an intensity only exactly ON its bound:
    a fit that stopped at z_q = -29.7 (q ~ 1e-13 q0, a ~0 jacobian column)
    made the coefficients' se 100 times too large (2 of 18 study fits). With
    one intensity 0.3 above the bound and one 6 above it, only the first gets
    its anchor row (jacobian 1, residual 0, cost unchanged), and analyse's se
    of the coefficient is the same (to 1e-6) as with that intensity on the
    bound."""
    from identification import uncertainty

    _, filt = _problems(*CASES[0])
    k = filt.base.size
    z_near = np.r_[np.zeros(k), -fe.Z_Q_BOUND + 0.3, -fe.Z_Q_BOUND + 6.0, 0.0, 0.0]
    J, r = filt.compiled()[1](jnp.asarray(z_near))
    J, r = np.asarray(J), np.asarray(r)
    anchors = J[-4:]
    assert anchors[0, k] == 1.0 and np.count_nonzero(anchors) == 1 and np.all(r[-4:] == 0.0)
    z_on = z_near.copy()
    z_on[k] = -fe.Z_Q_BOUND
    se_near = uncertainty.analyse(filt, z_near).se
    se_on = uncertainty.analyse(filt, z_on).se
    np.testing.assert_allclose(se_near, se_on, rtol=1e-6)
    assert filt.process_noise_report(z_near)["u"]["at_bound"] and not filt.process_noise_report(z_near)["v"]["at_bound"]


def test_em_residuals_estimate_R_where_the_innovations_overstate_it():
    """Catches R estimated from the innovations (their variance is H P H^T + R,
    so sigma comes out too large under process noise) or the smoothed
    variance left out of the EM update (too small): on a long linear-Gaussian
    series with its A, Q known, iterating R <- mean(em_residuals^2) from a
    start 3x too large settles within 5% of the true sigmas, while the
    innovations' RMS at the truth overstates them by more than 10%."""
    from types import SimpleNamespace

    A, b, Q, fields, sig, m0, P0, ys = _linear_case(T=3000, seed=5)
    T = len(ys)

    def step(x, c):
        return jnp.asarray(A) @ x + jnp.asarray(b)

    @jax.jit
    def run(s):     # compiled once: the filter and smoother at sigmas s
        _, _, nu, x_post, P_post, x_next, P_next, F = fe.filter_scan(
            step, jnp.asarray(m0), jnp.asarray(P0), jnp.zeros((T, 2)), jnp.asarray(ys),
            jnp.asarray(np.tile(fields, (T, 1))), jnp.zeros((T, 2)), jnp.ones((T, 2)) * s, jnp.ones((T, 2), bool),
            jnp.zeros((T, 2), bool), jnp.asarray(Q), keep=True, interpolate=False)
        return nu, *fe.rts_smoother(x_post, P_post, x_next, P_next, F)

    def em_sigmas(s):
        nu, xs, Ps = run(jnp.asarray(s))
        sd = np.sqrt(np.diagonal(np.asarray(Ps), axis1=1, axis2=2))
        prepared = [SimpleNamespace(channels=[{"idx": np.arange(T), "w": np.zeros(T), "field": int(f), "y": ys[:, j],
                                               "name": f"x{f}"} for j, f in enumerate(fields)])]
        d = fe.em_residuals(prepared, [{"mean": np.asarray(xs), "sd": sd}])
        return np.array([np.sqrt(np.mean(d[(0, f"x{f}")] ** 2)) for f in fields]), np.asarray(nu)

    s = 3.0 * sig
    for _ in range(60):
        s, _ = em_sigmas(s)
    np.testing.assert_allclose(s, sig, rtol=0.05)
    _, nu = em_sigmas(sig)
    assert np.all(np.sqrt(np.mean(nu**2, axis=0)) > 1.1 * sig)


def test_em_residuals_are_output_errors_without_process_noise():
    """Catches em_residuals reading the wrong node, weight, field or sign on a
    ship log (samples between nodes): with no process noise and an exact
    initial state the smoothed states are the simulation, their sd 0, so the
    EM residuals equal output error's prediction errors (SI) to 1e-8."""
    oe, filt = _problems(*CASES[0])
    z = np.r_[np.zeros(oe.size), np.full(4, -fe.Z_Q_BOUND)]
    d = filt.residuals_by_channel(z)
    pred = oe.predict(np.zeros(oe.size))[0]
    for c in oe.prepared[0].channels:
        e = pred[c["name"]] - c["y"]
        if c["name"] == "psi":
            e = np.arctan2(np.sin(e), np.cos(e))
        np.testing.assert_allclose(d[(0, c["name"])], e, rtol=0, atol=1e-8 * max(1.0, np.max(np.abs(e))))
