"""Identification: exact recovery from noise-free logs, resumable fits, the
statistics of noisy fits against the Cramer-Rao bound, priors.

One problem (two short shipped trials at dt 0.5 s) serves every test so the
residual and jacobian compile once; its noise-free data are the model's own
predictions at the true sr108 coefficients (problem.synthetic_logs)."""

from pathlib import Path

import numpy as np
import pytest

import identification as idf
from identification.trials import read_trial

DATA = Path(__file__).resolve().parents[1] / "datasets" / "sr108"
FREE = ["Y_v", "Y_r", "N_v", "N_r", "K_phi", "Y_rrr", "Y_rphiphi"]
OFFSETS = [1.3, 0.7, 1.25, 0.75, 1.3, 0.72, 1.3]   # +-30% start
WELL = FREE[:6]                                       # Y_rphiphi: CRLB ~18%, poorly identified here


@pytest.fixture(scope="module")
def setup(sr108):
    logs = [read_trial(DATA / f"{n}.csv").subset(t_max=150.0) for n in ("zigzag_20_20", "prbs_15")]
    start = sr108.replace(**{n: sr108.params[n] * f for n, f in zip(FREE, OFFSETS)})
    base = idf.OutputError(start, logs, free=FREE, dt=0.5)
    truth = base.params.z_of([float(sr108.params[n]) for n in FREE])
    problem = base.with_data(base.synthetic_logs(truth))
    return base, problem, truth, np.array([float(sr108.params[n]) for n in FREE])


@pytest.fixture(scope="module")
def full_fit(setup):
    return idf.fit(setup[1], method="lm", progress=False, max_iter=40, tol=1e-14)


@pytest.mark.slow
def test_noise_free_recovery_to_1e_6(setup, full_fit):
    _, _, _, tru = setup
    res = full_fit
    assert res.status == "converged" and res.iterations < 30
    est = np.array([res.values[n] for n in FREE])
    np.testing.assert_array_less(np.abs(est / tru - 1), 1e-6)
    assert not res.is_map and "maximum likelihood" in res.estimate_kind
    assert res.cost < 1e-12


@pytest.mark.slow
def test_identifiability_flags_and_svd(setup):
    _, problem, truth, _ = setup
    a = idf.analyse(problem, truth, threshold=0.1)
    assert np.all(a.rel_se[:6] < 0.05)
    assert a.poorly == ["Y_rphiphi"]
    assert any(c == "Y_rphiphi" for w in a.weak for c, _ in w["combination"])
    assert a.weak[0]["suggest"]
    assert a.corr.shape == (7, 7) and np.allclose(np.diag(a.corr), 1.0)
    d = a.to_dict()
    assert d["coefficients"]["Y_rphiphi"]["identified"] is False


def test_interrupt_and_resume_from_checkpoint(setup, full_fit, tmp_path):
    problem = setup[1]
    ck = tmp_path / "fit.ckpt.npz"

    def stop(it, z, cost):
        if it == 2:
            raise KeyboardInterrupt

    part = idf.fit(problem, method="lm", progress=False, max_iter=40, tol=1e-14, checkpoint=ck, callback=stop)
    assert part.status == "interrupted" and part.iterations == 2 and ck.is_file()
    resumed = idf.fit(problem, method="lm", progress=False, max_iter=40, tol=1e-14, checkpoint=ck, resume=True)
    assert resumed.status == "converged" and resumed.iterations == full_fit.iterations
    np.testing.assert_allclose(resumed.z, full_fit.z, rtol=0, atol=1e-12)
    assert [h["iteration"] for h in resumed.history] == list(range(full_fit.iterations + 1))


def test_noisy_fits_match_crlb_small(setup):
    """Small version of benchmarks/fit_coverage.py (8 seeds instead of 50):
    RMS errors of the well-identified terms within 2x the CRLB, and the 95%
    intervals cover the truth most of the time."""
    base, problem, truth, tru = setup
    bound = idf.analyse(problem, truth, data_only=True).se
    errs, cover = [], []
    for seed in range(8):
        p = base.with_data(base.synthetic_logs(truth, np.random.default_rng(seed)))
        res = idf.fit(p, method="lm", progress=False, max_iter=40)
        lo, hi = idf.analyse(p, res.z).interval()
        est = np.array([res.values[n] for n in FREE])
        errs.append(est - tru)
        cover.append((lo <= tru) & (tru <= hi))
    rms = np.sqrt(np.mean(np.square(errs), axis=0))
    assert np.all(rms[:6] < 2.0 * bound[:6]), rms / bound
    assert np.mean(np.array(cover)[:, :6]) > 0.75


def test_priors_make_a_map_estimate(setup):
    _, problem, _, _ = setup
    priors = idf.losses.relative_prior(problem.params, ["Y_rphiphi"], 0.3)
    pm = problem.with_priors(priors)
    res = idf.fit(pm, method="lm", progress=False, max_iter=40)
    assert res.is_map and "MAP" in res.estimate_kind
    assert pm.compiled()[0](res.z).shape[0] == pm.n_data + 1


def test_bounds_are_respected(setup):
    _, problem, _, _ = setup
    pb = problem.with_bounds({"Y_v": (-0.0116 * 1.4, -0.0116 * 1.35)})
    res = idf.fit(pb, method="lm", progress=False, max_iter=5)
    assert -0.0116 * 1.4 - 1e-15 <= res.values["Y_v"] <= -0.0116 * 1.35 + 1e-15


def test_iteration_cap_is_reported_as_max_iterations(setup):
    """A fit stopped by max_iter says so in FitResult, the report and its text."""
    from identification import report
    problem = setup[1]
    res = idf.fit(problem, method="lm", progress=False, max_iter=2, tol=1e-14)
    assert res.iterations == 2 and res.status == "max_iterations" and not res.converged
    assert "NOT converged" in res.message
    rep = report.build_report(res, idf.analyse(problem, res.z))
    assert rep["status"] == "max_iterations" and rep["converged"] is False
    text = report.report_text(rep)
    assert "max_iterations after 2 iterations" in text and "did not converge" in text


def test_gauss_newton_reaches_the_lm_optimum(setup, full_fit):
    res = idf.fit(setup[1], method="gn", progress=False, max_iter=40, tol=1e-14)
    assert res.status == "converged" and res.iterations < 30
    np.testing.assert_allclose(res.z, full_fit.z, rtol=0, atol=1e-9)
    assert [h["cost"] for h in res.history] == sorted((h["cost"] for h in res.history), reverse=True)


def test_rudder_product_terms_are_exact_invariances(sr108):
    """identification.redundant_terms fixes aspect_ratio, a_H, x_H, epsilon:
    moving each along its invariance leaves a zigzag unchanged (so no trial can
    separate it), while A_R alone changes it."""
    import jax

    from jaxship import manoeuvres
    names = idf.free_names(sr108, "hull,rudder,roll")
    fixed = idf.redundant_terms(sr108, names)
    assert sorted(fixed) == ["a_H", "aspect_ratio", "epsilon", "x_H"]
    assert idf.redundant_terms(sr108, ["aspect_ratio", "Y_v"]) == {}   # A_R fixed: aspect_ratio is free
    P = {k: float(v) for k, v in sr108.params.items()}
    gain = lambda lam: 6.13 * lam / (lam + 2.25)   # noqa: E731
    lam2, aH, k = 1.3 * P["aspect_ratio"], 1.3 * P["a_H"], 1.2
    f = (1 + P["a_H"]) / (1 + aH)
    moved = {
        "aspect_ratio": dict(aspect_ratio=lam2, A_R=P["A_R"] * gain(P["aspect_ratio"]) / gain(lam2)),
        "a_H": dict(a_H=aH, A_R=P["A_R"] * f, c_RX=P["c_RX"] / f,
                    x_R=(P["x_R"] + P["a_H"] * P["x_H"]) / f - aH * P["x_H"]),
        "x_H": dict(x_H=1.3 * P["x_H"], x_R=P["x_R"] - 0.3 * P["a_H"] * P["x_H"]),
        "epsilon": dict(epsilon=k * P["epsilon"], A_R=P["A_R"] / k**2,
                        **{n: k * P[n] for n in ("gamma_pos", "gamma_neg", "c_Rr", "c_Rrrr", "c_Rrrv")}),
        "A_R only": dict(A_R=1.05 * P["A_R"]),
    }
    ships = [sr108] + [sr108.replace(**{n: np.float64(v) for n, v in m.items()}) for m in moved.values()]
    x0 = manoeuvres.approach_state(sr108, 80.0)
    run = jax.jit(lambda s: manoeuvres.zigzag(s, 20.0, 20.0, x0=x0, n=80.0, dt=0.5, duration=200.0).state.to_vector())
    out = [np.asarray(run(s)) for s in ships]
    scale = np.abs(out[0]).max(axis=0) + 1e-9
    diffs = [float((np.abs(o - out[0]).max(axis=0) / scale).max()) for o in out[1:]]
    assert max(diffs[:4]) < 1e-10, diffs
    assert diffs[4] > 1e-3, diffs
