"""The covariance, the Cramer-Rao bound and the uncertainty helpers, each
against something built here rather than by identification.uncertainty:

  * crlb() against (J^T J)^-1 with J from central finite differences of the
    residuals (the noise sigmas normalise the residuals, so F = J^T J);
  * seeded noisy refits: the RMS error over the bound and the coverage of the
    fitted 95% and 68% intervals, both two-sided (a covariance 2x, 0.5x or 100x
    too large, or too small, fails);
  * scale_by_residual against the reduced chi-square worked out here;
  * minimal_priors on hand-built jacobians with a known answer;
  * optimistix's Levenberg-Marquardt reaches our LM's optimum (the README's cross-check).

One small problem (one shipped zigzag, 150 s, Euler at dt 0.5 s, five free
coefficients) compiles once for the module; its data are the model's own
predictions at the true sr108 coefficients plus seeded noise of the log's
declared sigmas, so the CRLB is the exact large-sample covariance.
"""

from pathlib import Path

import numpy as np
import pytest

import identification as idf
from identification.trials import read_trial

DATA = Path(__file__).resolve().parents[1] / "datasets" / "sr108"
FREE = ["Y_v", "Y_r", "N_v", "N_r", "K_phi"]
SEEDS = 40
Z95 = 1.959963984540054

pytestmark = pytest.mark.slow   # the module compiles one residual jacobian (~6-20 s)


@pytest.fixture(scope="module")
def setup(sr108):
    logs = [read_trial(DATA / "zigzag_20_20.csv").subset(t_max=150.0)]
    base = idf.OutputError(sr108, logs, free=FREE, dt=0.5, method="euler")
    truth = base.params.z_of([float(sr108.params[n]) for n in FREE])
    problem = base.with_data(base.synthetic_logs(truth))
    return base, problem, np.asarray(truth, dtype=float), np.array([float(sr108.params[n]) for n in FREE])


@pytest.fixture(scope="module")
def noisy_fits(setup):
    """SEEDS refits to noisy copies of the data: (errors, fitted standard errors, problems, results)."""
    base, _, truth, tru = setup
    errs, ses, fits = [], [], []
    for seed in range(SEEDS):
        p = base.with_data(base.synthetic_logs(truth, np.random.default_rng(seed)))
        res = idf.fit(p, method="lm", progress=False, max_iter=40)
        assert res.status == "converged", (seed, res.status)
        est = np.array([res.values[n] for n in FREE])
        errs.append(est - tru)
        ses.append(idf.analyse(p, res.z).se)
        fits.append((p, res))
    return np.array(errs), np.array(ses), fits


def finite_difference_jacobian(problem, z, h=1e-6):
    res_fn, _ = problem.compiled()
    cols = []
    for e in np.eye(z.size):
        cols.append((np.asarray(res_fn(z + h * e)) - np.asarray(res_fn(z - h * e))) / (2 * h))
    return np.stack(cols, axis=1)[: problem.n_data]


def test_crlb_is_the_inverse_fisher_information_from_finite_differences(setup):
    _, problem, truth, tru = setup
    J = finite_difference_jacobian(problem, truth)
    cov_z = np.linalg.inv(J.T @ J)
    scale = np.asarray(problem.params.scale)
    rel = np.sqrt(np.diag(cov_z)) * scale / np.abs(tru)
    bound = idf.crlb(problem, truth)
    np.testing.assert_allclose(bound, rel, rtol=1e-6)
    a = idf.analyse(problem, truth, data_only=True)
    np.testing.assert_allclose(a.se, np.sqrt(np.diag(cov_z)) * scale, rtol=1e-6)
    corr = cov_z / np.sqrt(np.outer(np.diag(cov_z), np.diag(cov_z)))
    np.testing.assert_allclose(a.corr, corr, rtol=0, atol=1e-6)
    assert np.all(bound < 0.01)   # all five are well identified by a 20/20 zigzag


def test_noisy_refits_match_the_bound_two_sided(setup, noisy_fits):
    """Errors over the CRLB: per coefficient the RMS ratio is within 0.6-1.6 (40 seeds:
    its sampling sd is ~11%), pooled over the five within 0.7-1.2 (the errors are
    correlated, so the pooled sd is ~8%, not 5%). Measured: 0.76-0.95, pooled 0.87."""
    _, problem, truth, _ = setup
    errs, _, _ = noisy_fits
    bound = idf.analyse(problem, truth, data_only=True).se
    ratio = np.sqrt(np.mean((errs / bound) ** 2, axis=0))
    assert np.all((0.6 < ratio) & (ratio < 1.6)), ratio
    pooled = float(np.sqrt(np.mean((errs / bound) ** 2)))
    assert 0.7 < pooled < 1.2, pooled
    # unbiased: the mean error is within 4 standard errors of the mean of zero
    assert np.all(np.abs(errs.mean(axis=0)) < 4 * bound / np.sqrt(SEEDS))


def test_fitted_intervals_cover_at_their_level_but_not_always(noisy_fits):
    """The fitted (not the true-point) covariance: 95% intervals cover the truth in
    88-99.5% of 200 cases (at least two misses), 1-sigma intervals in 60-85% (nominal 68.3%;
    binomial sd 3.3%, wider for the correlated errors). Measured: 96.5% and 76%."""
    errs, ses, _ = noisy_fits
    z = np.abs(errs) / ses
    c95 = float(np.mean(z <= Z95))
    c68 = float(np.mean(z <= 1.0))
    assert 0.88 <= c95 <= 0.995, c95
    assert 0.60 <= c68 <= 0.85, c68


def test_scale_by_residual_multiplies_by_the_reduced_chi_square(setup, noisy_fits):
    _, problem, _, _ = setup
    _, _, fits = noisy_fits
    p, res = fits[0]
    r = np.asarray(p.compiled()[0](res.z))[: p.n_data]
    chi2 = float(r @ r) / (p.n_data - len(FREE))
    plain = idf.analyse(p, res.z)
    scaled = idf.analyse(p, res.z, scale_by_residual=True)
    assert scaled.noise_scale == pytest.approx(chi2, rel=1e-9)
    np.testing.assert_allclose(scaled.se, plain.se * np.sqrt(chi2), rtol=1e-9)
    # declared sigmas are the true ones here: chi2 ~ 1 +- sqrt(2/n)
    assert abs(chi2 - 1.0) < 4 * np.sqrt(2.0 / p.n_data)
    # residuals twice as sensitive to every coefficient (sigmas half as large): half the se
    J, _ = idf.uncertainty.jacobian(p, res.z)
    doubled = idf.analyse(p, res.z, J=2 * J, scale_by_residual=False)
    np.testing.assert_allclose(doubled.se, plain.se / 2, rtol=1e-9)


def test_minimal_priors_on_jacobians_with_a_known_answer(setup):
    """rows = n_data x 5 (z units). Column 3 scaled down 1e4 (unidentified alone) needs a
    prior; columns 0 and 1 made identical to 1e-5 need one prior between them, not two,
    when the prior is tighter than the threshold."""
    _, problem, truth, _ = setup
    rng = np.random.default_rng(7)
    n = problem.n_data
    J = rng.normal(size=(n, 5)) * 2.0   # F_ii ~ 4 n: relative sd ~ 1/(2 sqrt(n)) ~ 0.013, all identified
    assert idf.minimal_priors(problem, truth, J=J) == []
    weak = J.copy()
    weak[:, 3] *= 1e-4
    assert idf.minimal_priors(problem, truth, J=weak) == [FREE[3]]
    twins = J.copy()
    twins[:, 1] = twins[:, 0] + 1e-5 * rng.normal(size=n)   # only their difference is unidentified
    # a prior tighter than the threshold on one twin identifies the other through their sum
    chosen = idf.minimal_priors(problem, truth, rel_sd=0.05, J=twins)
    assert len(chosen) == 1 and chosen[0] in FREE[:2]
    # a looser one (0.3 > 0.1) passes its sd on to the partner, which then needs one too
    assert sorted(idf.minimal_priors(problem, truth, rel_sd=0.3, J=twins)) == sorted(FREE[:2])
    both = twins.copy()
    both[:, 3] *= 1e-4
    chosen = idf.minimal_priors(problem, truth, rel_sd=0.05, J=both)
    assert len(chosen) == 2 and FREE[3] in chosen and (set(chosen) - {FREE[3]}) <= set(FREE[:2])
    # the real problem: every coefficient identified, no prior needed
    assert idf.minimal_priors(problem, truth) == []


def test_optimistix_lm_cross_checks_our_lm(setup, noisy_fits):
    """README: optimistix's Levenberg-Marquardt as a cross-check: from the same start,
    on noisy data, both reach the same optimum (to well inside the standard errors)."""
    _, _, fits = noisy_fits
    p, ours = fits[1]
    theirs = idf.fit(p, method="optimistix-lm", progress=False, max_iter=100, tol=1e-12)
    assert theirs.status == "converged", theirs.message
    se_z = idf.analyse(p, ours.z).se / np.asarray(p.params.scale)
    np.testing.assert_array_less(np.abs(theirs.z - ours.z), 1e-3 * se_z)
    assert theirs.cost == pytest.approx(ours.cost, rel=1e-9)
