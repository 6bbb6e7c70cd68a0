"""Unknown sensor noise (identification.noise): the sigma estimator's degrees
of freedom, the loss hook with_sigmas, the relaxation through the workflow
on a log whose sidecar gives no sigmas, and the --sigmas option. The
many-seed study (sigmas within 10%, coverage) is
benchmarks/sigma_estimation_study.py."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from identification import adequacy, noise, synthetic, workflow
from identification.trials import TrialLog, from_trajectory
from jaxship.errors import ParameterError

DEG_TO_RAD = math.pi / 180.0
SIGMAS = {"psi": 0.1 * DEG_TO_RAD, "r": 0.01 * DEG_TO_RAD, "phi": 0.02 * DEG_TO_RAD, "u": 0.02}


# --- the estimator ---------------------------------------------------------------------------------

def test_sigma_estimate_is_unbiased_with_the_hat_matrix_degrees_of_freedom():
    """y = X theta + noise (sigma 2), 40 samples, 10 parameters: sum d^2 / (n - trace H) averages
    sigma^2; dividing by n would average 0.75 sigma^2. Catches a lost degrees-of-freedom term."""
    rng = np.random.default_rng(0)
    n, p, sigma = 40, 10, 2.0
    X = rng.normal(size=(n, p))
    H = X @ np.linalg.solve(X.T @ X, X.T)
    var_lev, var_share = [], []
    for _ in range(400):
        y = X @ rng.normal(size=p) + rng.normal(0.0, sigma, n)
        d = y - H @ y
        var_lev.append(noise.estimate_sigmas({(0, "u"): d}, leverage={(0, "u"): np.trace(H)})[(0, "u")] ** 2)
        var_share.append(noise.estimate_sigmas({(0, "u"): d}, n_free=p)[(0, "u")] ** 2)
    assert np.mean(var_lev) == pytest.approx(sigma**2, rel=0.04)      # sd of the mean ~ 1.3%
    np.testing.assert_allclose(var_lev, var_share, rtol=1e-12)        # one channel: the same share


def test_pooling_gives_a_channel_one_sigma_over_the_logs():
    """pool=True: the same channel of two logs gets one value (their pooled rms); pool=False: each
    its own. Catches pooling across channels or not at all."""
    a, b, c = np.full(100, 1.0), np.full(100, 3.0), np.full(50, 2.0)
    pooled = noise.estimate_sigmas({(0, "r"): a, (1, "r"): b, (0, "u"): c})
    assert pooled[(0, "r")] == pooled[(1, "r")] == pytest.approx(math.sqrt(5.0))
    assert pooled[(0, "u")] == pytest.approx(2.0)
    apart = noise.estimate_sigmas({(0, "r"): a, (1, "r"): b}, pool=False)
    assert apart[(0, "r")] == pytest.approx(1.0) and apart[(1, "r")] == pytest.approx(3.0)
    with pytest.raises(ParameterError, match="no degrees of freedom"):
        noise.estimate_sigmas({(0, "r"): a[:5]}, n_free=5)


def test_sigmas_log_refuses_a_missing_sigma_and_auto_estimates_it():
    """--sigmas log names the log, the channel and the way out; auto plans only the missing
    channels; estimate plans every fitted channel. Catches a plan that estimates declared sigmas."""
    t = np.arange(20.0)
    cols = {"delta_c": np.zeros(20), "n_c": np.full(20, 80.0), "psi": np.zeros(20), "r": np.zeros(20)}
    log = TrialLog(t, cols, {"name": "run7", "sigmas": {"psi": 0.01}})
    with pytest.raises(ParameterError, match=r"run7.*\br\b.*--sigmas estimate"):
        noise.channels_to_estimate([log], "log")
    assert noise.channels_to_estimate([log], "auto") == [["r"]]
    assert noise.channels_to_estimate([log], "estimate") == [["r", "psi"]]
    with pytest.raises(ParameterError, match="--sigmas"):
        workflow.check_options(workflow.Options(sigmas="guess"))


# --- the relaxation through the workflow, and the loss hook --------------------------------------

@pytest.fixture(scope="module")
def withheld_fit(sr108):
    """A 120 s zigzag at 1 Hz (commands on the sample grid), noise of SIGMAS, the sidecar's sigmas
    withheld; N_v, N_r fitted from 20% off with the default --sigmas auto."""
    from jaxship.manoeuvres.runners import approach_state
    from jaxship.simulate import simulate
    from jaxship.state import Control

    sched = synthetic.zigzag_schedule(20, 30, 5.0, 120, jitter_s=0.0)
    dt, steps = 0.5, 240
    t = dt * np.arange(steps)
    x0 = approach_state(sr108, 80.0)
    traj = simulate(sr108, x0, Control(jnp.asarray(synthetic.command_at(sched, t)), jnp.full(steps, 80.0)),
                    dt=dt, steps=steps, check=False)
    log = from_trajectory(traj, tuple(SIGMAS), every=2, sigmas=SIGMAS, seed=5,
                          meta={"name": "zz20", "initial_state": {f: float(getattr(x0, f)) for f in
                                                                  ("u", "v", "r", "p", "phi", "psi", "x", "y")}})
    log.meta.pop("sigmas")
    return workflow.run(sr108, [log], options=workflow.Options(free="N_v,N_r", start_offset=0.2, seed=1,
                                                               progress=False))


def test_withheld_sigmas_are_estimated_and_reported(withheld_fit):
    """The default --sigmas auto estimates every sigma the sidecar lacks: within 15% of the truth
    (120 samples a channel: sd ~7%), the report lists them as estimated, the verdict is adequate and
    says its chi-square is 1 by construction. Catches the relaxation not updating (the starts are
    the high-pass guesses), a wrong unit or channel mix-up, and the report losing the sources."""
    rep = withheld_fit.report
    rows = rep["sigmas"]["logs"]["zz20"]
    assert {r["source"] for r in rows.values()} == {"estimated"}
    for c, r in rows.items():
        assert r["sigma"] == pytest.approx(SIGMAS[c], rel=0.15), c
    assert rep["sigmas"]["estimation"]["settled"] and len(rep["sigmas"]["estimation"]["rounds"]) >= 2
    assert rep["verdict"] == "adequate"
    assert rep["adequacy"]["n_sigmas_estimated"] == len(SIGMAS)
    assert "by construction" in rep["adequacy"]["message"]
    assert rep["adequacy"]["reduced_chi2"] == pytest.approx(1.0, abs=0.01)
    assert "noise sigmas ESTIMATED" in withheld_fit.text
    assert all(c["ci_covers_true"] for c in rep["coefficients"].values())
    # a validation log without sigmas (predicted, not fitted) gets the fit's estimates
    (filled,) = noise.fill_missing([withheld_fit.problem.logs[0].__class__(
        withheld_fit.problem.logs[0].t, withheld_fit.problem.logs[0].columns, {"name": "v"})], withheld_fit.problem)
    assert filled.meta["sigmas"] == pytest.approx({c: r["sigma"] for c, r in rows.items()})


def test_with_sigmas_rescales_rows_without_recompiling(withheld_fit):
    """with_sigmas: the heading rows of the residuals and jacobian scale by old/new sigma, every other
    row is unchanged, the compiled functions are shared, the logs carry the new sigma and the adequacy
    residuals use it. Catches a copy still weighting by the traced sigmas."""
    problem, z = withheld_fit.problem, withheld_fit.result.z
    old = noise.current_sigmas(problem)[0]["psi"]
    new = problem.with_sigmas({"psi": 2.0 * old})
    assert new._family is problem._family
    J0, r0 = (np.asarray(a) for a in problem.compiled()[1](jnp.asarray(z)))
    J1, r1 = (np.asarray(a) for a in new.compiled()[1](jnp.asarray(z)))
    scale = np.ones(len(r0))
    off = 0
    for c in problem.prepared[0].channels:
        if c["name"] == "psi":
            scale[off: off + len(c["y"])] = 0.5
        off += len(c["y"])
    np.testing.assert_allclose(r1, r0 * scale, rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(J1, J0 * scale[:, None], rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(np.asarray(new.compiled()[0](jnp.asarray(z))), r1, rtol=1e-13, atol=1e-300)
    assert new.logs[0].meta["sigmas"]["psi"] == 2.0 * old and noise.current_sigmas(new)[0]["psi"] == 2.0 * old
    e_old = {ch: e for _, ch, _, e in adequacy.residual_series(problem, z)}
    e_new = {ch: e for _, ch, _, e in adequacy.residual_series(new, z)}
    np.testing.assert_allclose(e_new["psi"], 0.5 * e_old["psi"], rtol=1e-13)
    np.testing.assert_allclose(e_new["r"], e_old["r"], rtol=1e-13)


def test_cli_passes_sigmas_to_the_workflow(monkeypatch, tmp_path):
    """`jaxship fit --sigmas estimate` reaches workflow.Options (default auto); other values refused."""
    from types import SimpleNamespace

    from identification.trials import write_trial
    from jaxship import cli

    seen = {}

    def fake_run(ship, logs, validation, opts):
        seen["opts"] = opts
        return SimpleNamespace(report={}, status="converged")

    monkeypatch.setattr(workflow, "run", fake_run)
    t = np.arange(20.0)
    log = TrialLog(t, {"delta_c": np.zeros(20), "n_c": np.full(20, 80.0), "psi": np.zeros(20)},
                   {"name": "a", "sigmas": {"psi": 0.01}})
    path = tmp_path / "a.csv"
    write_trial(log, path)
    assert cli.main(["fit", "sr108", str(path), "--sigmas", "estimate", "--no-progress"]) == 0
    assert seen["opts"].sigmas == "estimate"
    assert cli.main(["fit", "sr108", str(path), "--no-progress"]) == 0
    assert seen["opts"].sigmas == "auto"
    with pytest.raises(SystemExit):
        cli.main(["fit", "sr108", str(path), "--sigmas", "guess"])
