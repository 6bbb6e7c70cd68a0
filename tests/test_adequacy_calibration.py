"""The adequacy statistics held to independent references and to their
nominal behaviour: Ljung-Box against statsmodels, its calibrated (permutation)
p-value's size at n = 200, the overall reduced chi-square's n - p, and the
Sobol estimator against SALib (test-only dependencies: the `test` extra)."""

import math

import numpy as np
import pytest

from identification import adequacy, sensitivity


def _ar1(rng, n, phi):
    e = rng.normal(size=n)
    out = np.empty(n)
    out[0] = e[0]
    for k in range(1, n):
        out[k] = phi * out[k - 1] + e[k]
    return out


# --- Ljung-Box -------------------------------------------------------------------------------------

def test_ljung_box_statistic_and_chi2_p_equal_statsmodels():
    """Catches a wrong weight (n (n + 2) / (n - k)), a missing mean removal, a lag off by one, or the
    wrong degrees of freedom of the chi2 reference: statsmodels' acorr_ljungbox is the reference."""
    acorr_ljungbox = pytest.importorskip("statsmodels.stats.diagnostic").acorr_ljungbox
    rng = np.random.default_rng(7)
    for series in (rng.normal(size=200) + 3.0, _ar1(rng, 150, 0.3), rng.standard_t(4, size=333)):
        q, p, m, _ = adequacy.ljung_box(series)
        ref = acorr_ljungbox(series, lags=[m], return_df=True)
        assert q == pytest.approx(float(ref["lb_stat"].iloc[0]), rel=1e-10)
        assert p == pytest.approx(float(ref["lb_pvalue"].iloc[0]), rel=1e-8, abs=1e-300)


def test_size_study_machinery_on_a_tiny_case():
    """benchmarks/whiteness_size.py (the measured size at n = 200) on 200 series: the counts add up and
    the permutation p never rejects more than chi2 does here. The size itself is the benchmark's."""
    from benchmarks.whiteness_size import size
    out = size(n=200, levels=(0.05,), series=200, seed=1)
    row = out["levels"]["0.05"]
    assert row["series"] == 200 and 0 <= row["rejected_permutation"] <= row["rejected_chi2"] + 3


def test_calibrated_p_resolves_correlated_series_below_the_level():
    """AR(1) residuals (rho 0.7, n = 200) must fail at a Bonferroni level of 0.01 / 20: the sequential
    permutations run to max(1000, 4 / level) = 8000 and report the floor 1 / 8001. Catches a cap too
    low to reject at the verdict's level."""
    rng = np.random.default_rng(3)
    e = _ar1(rng, 200, 0.7)
    q, _, m, _ = adequacy.ljung_box(e)
    p, drawn = adequacy.calibrated_p(e, q, m, level=0.01 / 20)
    assert drawn == 8000 and p == pytest.approx(1 / 8001)


def test_the_verdict_uses_the_calibrated_p_value():
    """A white series (seed 766, n = 200) whose chi2(20) p-value is 0.0027 but whose permutation
    p-value is 0.017: one channel, level 0.01, so the verdict is adequate only if it reads the
    calibrated p. Catches the verdict falling back to the chi2 p-value."""
    e = np.random.default_rng(766).normal(size=200)
    a = adequacy.assess(_Linear(np.ones((200, 1)), e, 1.0), np.zeros(1), J=np.ones((200, 1)))
    row = a["channels"]["lin"]["u"]
    assert row["ljung_box_p_chi2"] < 0.005 < 0.01 < row["ljung_box_p"]
    assert a["verdict"] == "adequate" and row["white"]


# --- overall reduced chi-square: N - p ------------------------------------------------------------

class _Linear:
    """A duck-typed output-error problem: y = X theta + noise, one log, one channel (what assess reads)."""

    kind = "output-error"

    def __init__(self, X, y, sigma):
        from types import SimpleNamespace
        self.X = X
        self.params = SimpleNamespace(size=X.shape[1], scale=np.ones(X.shape[1]),
                                      names=[f"c{i}" for i in range(X.shape[1])], priors={})
        self.prepared = [SimpleNamespace(log=SimpleNamespace(name="lin"),
                                         channels=[{"name": "u", "y": y, "sigma": sigma}])]

    def predict(self, z):
        return [{"u": self.X @ z}]


def test_overall_reduced_chi2_divides_by_n_minus_p():
    """30 samples, 12 free parameters (p is 40% of n): at the least-squares optimum of correctly
    weighted data the overall reduced chi-square averages 1 over seeds; dividing by n instead
    gives 0.6. Catches the mutant that drops p (the audit's surviving mutant)."""
    rng = np.random.default_rng(11)
    n, p, sigma = 30, 12, 0.5
    X = rng.normal(size=(n, p))
    chi2 = []
    for _ in range(150):
        y = X @ rng.normal(size=p) + rng.normal(0.0, sigma, n)
        z = np.linalg.lstsq(X, y, rcond=None)[0]
        a = adequacy.assess(_Linear(X, y, sigma), z, J=X / sigma)
        assert a["n_free"] == p and a["n_data"] == n
        chi2.append(a["reduced_chi2"])
    assert abs(np.mean(chi2) - 1.0) < 0.08          # sd of the mean ~ sqrt(2 / 18 / 150) = 0.027


# --- Sobol ----------------------------------------------------------------------------------------

def _salib_layout(values, n, k):
    """Our stacked design values [A; B; AB_1..AB_k] in SALib's row order (per sample: A, AB_1..AB_k, B)."""
    v = np.asarray(values).reshape(k + 2, n)
    return np.stack([v[0], *v[2:], v[1]], axis=1).reshape(-1)


def test_sobol_estimator_equals_salib():
    """Saltelli 2010 (S_i) and Jansen (ST_i) as SALib implements them, on the same model runs
    (Ishigami, N = 2048). SALib centres by the mean of all runs, jaxship by that of A and B; the
    difference of S_i is exactly (mean_all - mean_AB) mean(f(AB_i) - f(A)) / V, checked too. Catches
    any change of the estimators (a swapped A/B, a missing 1/2 in ST, another variance)."""
    salib_sobol = pytest.importorskip("SALib.analyze.sobol")
    n, k = 2048, 3
    _, _, design = sensitivity.saltelli_design(n, k, seed=5)
    y = sensitivity.ishigami(np.pi * (2.0 * design - 1.0))
    ours = sensitivity.indices_from_values(y, n, k, n_boot=2)
    problem = {"num_vars": k, "names": ["x1", "x2", "x3"], "bounds": [[-np.pi, np.pi]] * k}
    ref = salib_sobol.analyze(problem, _salib_layout(y, n, k), calc_second_order=False, num_resamples=2, seed=1)
    np.testing.assert_allclose(ours.total, ref["ST"], rtol=1e-10)
    v = y.reshape(k + 2, n)
    shift = (v.mean() - v[:2].mean()) * np.mean(v[2:] - v[0], axis=1) / np.var(v[:2].reshape(-1))
    np.testing.assert_allclose(ours.first_order, ref["S1"] + shift, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(ours.first_order - ref["S1"])) < 0.01


def test_sobol_indices_do_not_change_when_a_constant_is_added():
    """S_i and ST_i of f + c equal those of f (to rounding) for c = 1e4 x sd(f). Catches dropping
    the centring in indices_from_values (the audit's surviving mutant): S_i then moves by
    c mean(f(AB_i) - f(A)) / V, here by order 10."""
    n, k = 1024, 3
    _, _, design = sensitivity.saltelli_design(n, k, seed=2)
    y = sensitivity.ishigami(np.pi * (2.0 * design - 1.0))
    base = sensitivity.indices_from_values(y, n, k, n_boot=2)
    shifted = sensitivity.indices_from_values(y + 1e4 * np.std(y), n, k, n_boot=2)
    np.testing.assert_allclose(shifted.first_order, base.first_order, atol=1e-8)
    np.testing.assert_allclose(shifted.total, base.total, atol=1e-8)
    assert math.isclose(shifted.variance, base.variance, rel_tol=1e-9)


# --- the fast forms of the permutation Q and the Newey-West lag sum, held to the direct formulas --------

def test_permutation_q_of_rows_equals_ljung_box_of_each_row():
    """_q_of_rows (the permutations' Q from the m lag sums) is ljung_box's Q of each row: catches a lag off
    by one, a missing row, a wrong weight or denominator."""
    rng = np.random.default_rng(3)
    for n in (57, 400, 1031):
        x = _ar1(rng, n, 0.4)
        x = x - x.mean()
        m = min(20, n // 5)
        X = rng.permuted(np.tile(x, (9, 1)), axis=1)
        q = adequacy._q_of_rows(X, m, float(x @ x))
        ref = [adequacy.ljung_box(row, m)[0] for row in X]
        assert q == pytest.approx(ref, rel=1e-12)


def _sandwich_by_the_lag_loop(J, series, A_inv):
    """The Newey-West sum as written in the module docstring: one product per lag."""
    p = J.shape[1]
    B = np.zeros((p, p))
    for _, _, off, e in series:
        G = J[off: off + len(e)] * e[:, None]
        B += G.T @ G
        L = adequacy.bandwidth(e)
        for lag in range(1, L + 1):
            C = G[lag:].T @ G[:-lag]
            B += (1.0 - lag / (L + 1.0)) * (C + C.T)
    return A_inv @ B @ A_inv


def test_sandwich_equals_the_lag_loop_for_short_and_long_bandwidths():
    """sandwich_covariance's filtered form (a direct sum up to 32 lags, an FFT convolution beyond) equals the
    lag-by-lag sum, for bandwidths on both sides of 32 and a series shorter than its lags would reach."""
    rng = np.random.default_rng(5)
    series, off = [], 0
    for n, phi in ((3000, 0.995), (800, 0.6), (300, 0.0), (12, 0.9)):
        series.append(("l", "c", off, _ar1(rng, n, phi)))
        off += n
    widths = [adequacy.bandwidth(e) for *_, e in series]
    assert max(widths) > 32 and min(widths) <= 32
    J = rng.normal(size=(off, 7))
    A_inv = np.linalg.inv(J.T @ J)
    ref = _sandwich_by_the_lag_loop(J, series, A_inv)
    got = adequacy.sandwich_covariance(J, series, A_inv)
    assert np.max(np.abs(got - ref)) <= 1e-12 * np.max(np.abs(ref))
