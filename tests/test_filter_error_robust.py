"""The sandwich covariance (identification.uncertainty.sandwich_se) held to
statsmodels' heteroscedasticity- and autocorrelation-robust covariances on a
linear regression; the filter's score groups; the multi-start over the wave
states' period (identification.filter_error.fit_wave_starts)."""

import math
from types import SimpleNamespace

import jax.numpy as jnp
import numpy as np
import pytest

import identification as idf  # noqa: F401  (float64)
from identification import filter_error as fe
from identification import uncertainty
from identification.losses import FilterError
from tests.test_filter_error import CASES, _problems


class _Regression:
    """A least-squares 'problem' r = (y - X z) / sigma (each row its own score group)."""

    def __init__(self, X, y, sigma):
        self.X, self.y, self.sigma = X, y, sigma
        self.n_data = len(y)
        self.params = SimpleNamespace(size=X.shape[1], scale=np.ones(X.shape[1]))

    def compiled(self):
        X, y, s = jnp.asarray(self.X), jnp.asarray(self.y), self.sigma

        def res(z):
            return (y - X @ z) / s

        def jac(z):
            return -X / s, res(z)
        return res, jac


def _data(n=400, seed=0, hetero=True, ar=0.0):
    rng = np.random.default_rng(seed)
    X = np.c_[np.ones(n), rng.normal(size=n), rng.uniform(-1, 1, size=n)]
    e = rng.normal(size=n) * (0.2 + 2.0 * np.abs(X[:, 2]) if hetero else 1.0)
    for k in range(1, n):
        e[k] += ar * e[k - 1]
    y = X @ np.array([1.0, -0.5, 0.25]) + e
    return X, y


@pytest.mark.parametrize("lags", [0, 3])
def test_sandwich_matches_statsmodels_hc0_and_hac(lags):
    """Catches a wrong score (J r), a wrong bread (the Gauss-Newton inverse) or
    wrong Bartlett weights: on heteroscedastic, autocorrelated regression
    data, the sandwich se equal statsmodels' HC0 (lags 0) and HAC (Bartlett,
    no small-sample correction) to 1e-8 relative, whatever sigma the rows
    are scaled by."""
    sm = pytest.importorskip("statsmodels.api")
    X, y = _data(ar=0.6)
    prob = _Regression(X, y, sigma=0.37)
    z_hat = np.linalg.lstsq(X, y, rcond=None)[0]
    se, cov = uncertainty.sandwich_se(prob, z_hat, lags=lags)
    ols = sm.OLS(y, X)
    ref = (ols.fit(cov_type="HC0") if lags == 0 else
           ols.fit(cov_type="HAC", cov_kwds={"maxlags": lags, "use_correction": False}))
    np.testing.assert_allclose(se, ref.bse, rtol=1e-8)
    assert cov.shape == (3, 3)


def test_sandwich_agrees_with_the_crlb_only_when_the_noise_model_is_right():
    """With the noise as declared (i.i.d., sigma right) the sandwich se are
    the model-based se within 10% (n = 4000); with heteroscedastic noise the
    slope on the noisy regressor's se differs by more than 30%."""
    X, y = _data(n=4000, hetero=False)
    prob = _Regression(X, y, sigma=1.0)
    z_hat = np.linalg.lstsq(X, y, rcond=None)[0]
    model = np.sqrt(np.diag(np.linalg.inv(X.T @ X)))     # the CRLB, sigma 1
    np.testing.assert_allclose(uncertainty.sandwich_se(prob, z_hat)[0], model, rtol=0.1)
    X, y = _data(n=4000, hetero=True)
    z_hat = np.linalg.lstsq(X, y, rcond=None)[0]
    s = float(np.std(y - X @ z_hat))
    prob = _Regression(X, y, sigma=s)
    ratio = uncertainty.sandwich_se(prob, z_hat)[0] / (s * np.sqrt(np.diag(np.linalg.inv(X.T @ X))))
    assert ratio[2] > 1.3


def test_newey_west_lags():
    assert uncertainty.newey_west_lags(100) == 4
    assert uncertainty.newey_west_lags(150) == 4
    assert uncertainty.newey_west_lags(1000) == 6


def test_filter_score_groups_are_the_samples_nodes():
    """Catches the score groups out of data_residuals' row order: each sample's
    innovation row and log-det row share its filter node (the node output
    error's interpolation puts it on; a sample at the log's end on the last
    node), per log."""
    oe, filt = _problems(*CASES[0])
    logs, nodes = filt.score_groups()
    n = filt.n_data
    assert len(logs) == len(nodes) == 2 * n
    np.testing.assert_array_equal(nodes[:n], nodes[n:])
    expect = np.concatenate([c["idx"] + (c["w"] >= 1.0 - 1e-9) for p in oe.prepared for c in p.channels])
    np.testing.assert_array_equal(nodes[:n], expect)
    assert np.all(logs == 0)
    z = filt.z0()
    se, cov = uncertainty.sandwich_se(filt, z)
    assert se.shape == (filt.params.size,) and np.all(np.isfinite(se)) and np.all(se > 0)
    assert cov.shape == (filt.size, filt.size)


def test_start_at_wave_period_sets_the_frequency_and_refuses_out_of_range():
    oe, _ = _problems(*CASES[0])
    wav = FilterError(oe, initial_sd=0.0, linearisation="continuous", waves=("r",), wave_period=5.0)
    z = fe.start_at_wave_period(wav, 3.0)
    assert 2 * math.pi / wav.wave_frequency(z) == pytest.approx(3.0, rel=1e-12)
    np.testing.assert_array_equal(np.delete(z, wav.base.size + wav.n_q), np.delete(wav.z0(), wav.base.size + wav.n_q))
    with pytest.raises(ValueError, match="outside the fitted range"):
        fe.start_at_wave_period(wav, 50.0)
    with pytest.raises(ValueError, match="no wave states"):
        fe.start_at_wave_period(_problems(*CASES[0])[1], 5.0)


def test_fit_wave_starts_keeps_the_least_cost():
    """Catches the multi-start keeping the first or last fit instead of the
    best: its result's cost is the least of the single fits from each start
    (to 1e-9 relative), and its message names every start."""
    from identification.fit import fit

    oe, _ = _problems(*CASES[0])
    wav = FilterError(oe, initial_sd=0.0, linearisation="continuous", waves=("r",), wave_period=5.0)
    periods = (2.0, 5.0, 12.0)
    singles = [fit(wav, z0=fe.start_at_wave_period(wav, p), max_iter=3, progress=False).cost for p in periods]
    best = fe.fit_wave_starts(wav, periods, max_iter=3, progress=False)
    assert best.cost == pytest.approx(min(singles), rel=1e-9)
    assert all(f"{p:g} s ->" in best.message for p in periods)
    with pytest.raises(ValueError, match="no starting periods"):
        fe.fit_wave_starts(wav, ())


def test_workflow_fits_filter_error_with_disturbance_waves_and_starts():
    """Catches workflow.run padding z0 with only the process-noise intensities
    (a disturbance or wave state then has no start: a shape error), or the
    multi-start not reaching the fit: sr108, a 12 s log, N_r free,
    disturbance and wave states on r, starts 4 and 8 s; the fitted z has the
    filter's full size and the report names both starts."""
    import jaxship
    from identification import workflow
    from tests.test_filter_error import _log

    ship = jaxship.load_ship("sr108")
    opts = workflow.Options(free=["N_r"], loss="filter-error", dt=1.0, max_iter=2, progress=False,
                            disturbance="r", waves="r", wave_period=5.0,
                            wave_period_starts="4,8", sigmas="log")
    res = workflow.run(ship, [_log(ship, dt=0.5, every=1)], [], opts)
    problem = res.raw.problem
    assert problem.n_disturbance == 1 and problem.n_waves == 1
    assert len(res.raw.z) == problem.size
    assert any("wave-period starts: 4 s ->" in n and "8 s ->" in n for n in res.report["notes"])
    assert "waves_r" in res.report["process_noise"]
