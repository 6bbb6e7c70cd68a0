"""Model adequacy: does the fitted model explain the data to the noise level?

The covariance of identification.uncertainty (F^-1, F = J^T J of the
sigma-normalised residuals) is right only when the residuals at the optimum
are white noise of the declared sigmas. This module checks that, and gives
uncertainties that do not assume it.

Per log and channel (residual e_k = (simulated - measured) / sigma at the
channel's samples, heading wrapped):

  reduced chi-square   sum e_k^2 / n  (per channel; the overall one divides
                       by N - p, N data, p free parameters incl. nuisance)
  lag-1 autocorrelation rho_1
  Ljung-Box whiteness  Q = n (n + 2) sum_{k=1..m} rho_k^2 / (n - k), m =
                       min(20, n // 5). White noise gives p uniform on (0, 1);
                       model error gives p ~ 0. The verdict's p-value is a
                       permutation p-value (calibrated_p): chi2(m) is the
                       large-n law of Q only, and at n = 200, m = 20 it puts
                       1.87x the nominal share of white series below p = 0.01
                       and 3.4x below 0.002 (a Bonferroni level of the
                       verdict; benchmarks/whiteness_size.py). Permuting
                       the series' own values gives Q's exact null law for
                       exchangeable (white) residuals, whatever their
                       distribution; a sequential Monte Carlo (Besag &
                       Clifford 1991: stop at PERMUTATION_HITS exceedances,
                       else after max(1000, 4 / level) permutations) keeps it
                       cheap and the test exact: P(p <= a) <= a. The chi2
                       p-value is kept as ljung_box_p_chi2.

Verdict (one word, report key adequacy.verdict):

  "adequate"            every channel white (p >= ALPHA / number of channels,
                        Bonferroni) and every chi-square within CHI2_BAND
  "sigmas_misdeclared"  white, but some chi-square outside the band: the model
                        fits, the declared sigmas are wrong; the residual-scaled
                        standard errors are the ones to use
  "inadequate"          some channel's residuals are correlated: model and data
                        disagree (wrong model, wrong inputs, wrong initial
                        state). Covariance-based standard errors are then
                        unreliable; no coefficient is called identified; the
                        robust standard errors below are lower bounds of the
                        uncertainty, not a licence to trust the estimate.

Robust standard errors (report keys se_residual_scaled, se_robust):

  residual-scaled   sqrt(chi2_red) x the covariance-based se (right when the
                    residuals are white with a wrong sigma)
  robust (Newey-West sandwich)  A^-1 B A^-1 with A = J^T J and
                    B = sum over residual series of sum_{|l|<=L} w_l
                    sum_k g_k g_{k+l}^T, g_k = J_k^T e_k, Bartlett weights
                    w_l = 1 - |l| / (L + 1); L per series is 1.5 x the lag at
                    which its autocorrelation first falls below 2 / sqrt(n)
                    (at least 1, at most n / 4). It accounts for correlated
                    residuals within each channel of each log.
"""

from __future__ import annotations

import math

import numpy as np
# chdtrc(m, q) is what scipy.stats.chi2.sf(q, m) computes (bit for bit), without importing scipy.stats
# (1.5 s of every fit's start-up: tests/test_notebook.py)
from scipy.special import chdtrc

from typing import TYPE_CHECKING

if TYPE_CHECKING:   # annotations only
    from collections.abc import Mapping
    from collections.abc import Sequence
    from identification.loss_base import Loss
    from jax.typing import ArrayLike
    from typing import Any

ALPHA = 0.01
CHI2_BAND = (0.5, 2.0)
VERDICTS = ("adequate", "sigmas_misdeclared", "inadequate")
PERMUTATION_HITS = 10      # sequential permutation p-value: stop after this many Q_perm >= Q
PERMUTATION_SEED = 0


def ljung_box(e: ArrayLike, lags: int | None = None) -> tuple[float, float, int, float]:
    """(Q, p-value, lags, rho_1) of the Ljung-Box test of a residual series."""
    e = np.asarray(e, dtype=float)
    e = e[np.isfinite(e)]
    n = len(e)
    if n < 10:
        return float("nan"), float("nan"), 0, float("nan")
    m = int(lags or min(20, n // 5))
    rho = autocorrelation(e, m)
    q = n * (n + 2) * float(np.sum(rho[1:] ** 2 / (n - np.arange(1, m + 1))))
    return q, float(chdtrc(m, q)), m, float(rho[1])


def _q_of_rows(X, m, den):
    """Ljung-Box Q of each row of X (centred rows, each with sum of squares den), from the m lag sums.

    The m lag products are summed directly (one row-wise dot product per lag, O(n m) per row), not by
    FFT (O(nfft log nfft) for all n lags): with m <= 20 that is 3-4x cheaper, and it is the sum
    ljung_box takes (np.correlate), to the last bits (2e-15 relative)."""
    n = X.shape[1]
    rho = np.empty((X.shape[0], m))
    for k in range(1, m + 1):
        rho[:, k - 1] = np.einsum("ij,ij->i", X[:, :-k], X[:, k:])
    rho /= den
    return n * (n + 2) * np.sum(rho**2 / (n - np.arange(1, m + 1)), axis=1)


def calibrated_p(e: ArrayLike, q: ArrayLike, m: int, level: float = ALPHA, hits: int = PERMUTATION_HITS, seed: int = PERMUTATION_SEED) -> tuple[float, int]:
    """(p-value, permutations drawn) of a Ljung-Box statistic q of series e
    with m lags, from permutations of e (exact for exchangeable residuals).

    Sequential (Besag & Clifford 1991): stop at the `hits`-th permutation
    whose Q >= q, p = hits / permutations; otherwise after
    max(1000, ceil(4 / level)) permutations, p = (exceedances + 1) /
    (permutations + 1), so a series is resolved down to a quarter of the
    level the verdict tests it at. Deterministic: seeded by (seed, n)."""
    x = np.asarray(e, dtype=float)
    x = x[np.isfinite(x)]
    n = len(x)
    if n < 10 or not np.isfinite(q):
        return float("nan"), 0
    x = x - x.mean()
    den = float(x @ x)
    if den == 0.0:
        return 1.0, 0
    r_max = int(max(1000, math.ceil(4.0 / level)))
    rng = np.random.default_rng([seed, n])
    nfft = 1 << (2 * n - 1).bit_length()
    cap = max(16, int(2e6 // nfft))            # rows per batch: bounded memory
    count, done, batch = 0, 0, 32
    q_edge = q * (1.0 - 1e-12)                  # FFT and direct sums differ in the last bits
    while done < r_max:
        b = min(batch, cap, r_max - done)
        X = rng.permuted(np.tile(x, (b, 1)), axis=1)
        exceed = np.flatnonzero(_q_of_rows(X, m, den) >= q_edge)
        if count + len(exceed) >= hits:
            drawn = done + int(exceed[hits - count - 1]) + 1
            return hits / drawn, drawn
        count += len(exceed)
        done += b
        batch *= 2
    return (count + 1) / (r_max + 1), r_max


def autocorrelation(e: ArrayLike, max_lag: int) -> np.ndarray:
    """rho_0..rho_max_lag of a series (mean removed), rho_0 = 1."""
    e = np.asarray(e, dtype=float) - np.mean(e)
    n = len(e)
    den = float(e @ e)
    if den == 0.0:
        return np.r_[1.0, np.zeros(max_lag)]
    full = np.correlate(e, e, mode="full")[n - 1: n + max_lag]
    return full / den


def residual_series(problem: Loss, z: ArrayLike) -> list[tuple[Any, ...]]:
    """[(log name, channel, row offset, normalised residuals)] in the row order
    of problem.data_residuals (output-error problems): the rows of the
    problem's compiled residuals (heading wrapped, weighted by the sigmas in
    use), so a report compiles nothing more than the fit did. A problem with its own
    residual_series (filter error: its innovations) gives it."""
    import jax.numpy as jnp

    if hasattr(problem, "residual_series"):
        return problem.residual_series(z)
    if not hasattr(problem, "compiled"):
        return _predicted_series(problem, z)
    r = np.asarray(problem.compiled()[0](jnp.asarray(np.asarray(z, dtype=float))))
    out, offset = [], 0
    for p in problem.prepared:
        for c in p.channels:
            n = len(c["y"])
            out.append((p.log.name, c["name"], offset, r[offset: offset + n]))
            offset += n
    return out


def _predicted_series(problem, z):
    """residual_series from problem.predict (a problem without compiled residuals)."""
    preds = problem.predict(z)
    out, offset = [], 0
    data = getattr(problem, "data", None) or [[c["y"] for c in p.channels] for p in problem.prepared]
    for p, pred, ys in zip(problem.prepared, preds, data):
        for c, y in zip(p.channels, ys):
            d = np.asarray(pred[c["name"]]) - np.asarray(y)
            if c["name"] == "psi":
                d = np.arctan2(np.sin(d), np.cos(d))
            e = d / c["sigma"]
            out.append((p.log.name, c["name"], offset, e))
            offset += len(e)
    return out


def bandwidth(e: ArrayLike) -> int:
    """Newey-West truncation lag of one series (see the module docstring)."""
    n = len(e)
    top = max(1, n // 4)
    rho = autocorrelation(e, min(top, 400))
    below = np.flatnonzero(np.abs(rho[1:]) < 2.0 / math.sqrt(max(n, 1)))
    first = int(below[0]) + 1 if below.size else len(rho) - 1
    return int(min(max(1, math.ceil(1.5 * first)), top))


def _lagged_sum(G, w):
    """H[k] = sum_{l=1..len(w)} w[l-1] G[k-l] (rows k-l < 0 left out), along axis 0 of G."""
    L, n = len(w), G.shape[0]
    H = np.zeros_like(G)
    if L <= 32:
        for lag in range(1, min(L, n - 1) + 1):
            H[lag:] += w[lag - 1] * G[:-lag]
        return H
    nfft = 1 << (n + L).bit_length()          # linear (not circular) convolution of the first n rows
    kernel = np.fft.rfft(np.r_[0.0, w], nfft)  # kernel[l] = w_l, l = 0..L
    return np.fft.irfft(np.fft.rfft(G, nfft, axis=0) * kernel[:, None], nfft, axis=0)[:n]


def sandwich_covariance(J: ArrayLike, series: Sequence[tuple[Any, ...]], A_inv: ArrayLike) -> np.ndarray:
    """Newey-West covariance A^-1 B A^-1 (z units) over the residual series."""
    p = J.shape[1]
    B = np.zeros((p, p))
    for _, _, off, e in series:
        n = len(e)
        G = J[off: off + n] * e[:, None]      # g_k = J_k^T e_k, one row per sample
        B += G.T @ G
        L = bandwidth(e)
        # sum_{l=1..L} w_l G[l:]^T G[:-l] = G^T H, H[k] = sum_l w_l G[k-l] (the Bartlett-weighted lags of
        # G, a causal filter along the samples): one p x p product instead of L
        w = 1.0 - np.arange(1, L + 1) / (L + 1.0)
        H = _lagged_sum(G, w)
        C = G.T @ H
        B += C + C.T
    return A_inv @ B @ A_inv


def assess(problem: Loss, z: ArrayLike, J: ArrayLike | None = None, n_free: int | None = None) -> dict[str, Any]:
    """The adequacy section of a fit report (a JSON-able dict); see the module
    docstring. problem: an output-error problem; z: its full parameter vector;
    J: its jacobian at z (data rows first), computed when not given."""
    import jax.numpy as jnp

    z = np.asarray(z, dtype=float)
    if J is None:
        J = np.asarray(problem.compiled()[1](jnp.asarray(z))[0])
    J = np.asarray(J)
    series = residual_series(problem, z)
    n_data = sum(len(e) for *_, e in series)
    p = int(n_free if n_free is not None else J.shape[1])
    total = sum(float(e @ e) for *_, e in series)
    chi2_overall = total / max(n_data - p, 1)
    channels = {}
    k = max(len(series), 1)
    alpha = ALPHA / k
    worst = []
    for log, ch, _, e in series:
        q, p_chi2, m, rho1 = ljung_box(e)
        pval, drawn = calibrated_p(e, q, m, level=alpha)
        chi2 = float(e @ e) / max(len(e), 1)
        white = bool(not (pval < alpha))     # too few samples to test: not evidence against
        row = {"samples": int(len(e)), "reduced_chi2": chi2, "rms_over_sigma": math.sqrt(chi2),
               "lag1_autocorrelation": rho1, "ljung_box_q": q, "ljung_box_lags": m, "ljung_box_p": pval,
               "ljung_box_p_chi2": p_chi2, "ljung_box_permutations": drawn,
               "ljung_box_p_floor": bool(drawn and pval <= 1.0 / drawn + 1e-15),
               "white": white}
        channels.setdefault(log, {})[ch] = row
        if not white:
            worst.append(f"{log}:{ch}")
    chi2_ok = all(CHI2_BAND[0] <= r["reduced_chi2"] <= CHI2_BAND[1] for rows in channels.values()
                  for r in rows.values()) and CHI2_BAND[0] <= chi2_overall <= CHI2_BAND[1]
    # sigmas estimated from these residuals (identification.noise): their chi-square is ~1 by construction
    estimated = dict((getattr(problem, "sigma_estimation", None) or {}).get("estimated", {}))
    if worst:
        verdict = "inadequate"
    elif not chi2_ok:
        verdict = "sigmas_misdeclared"
    else:
        verdict = "adequate"
    # standard errors: covariance, residual-scaled, Newey-West (z units -> theta)
    data = J[:n_data]
    rows = J                                  # priors stay in A (a MAP estimate's curvature)
    A = rows.T @ rows
    A_inv = np.linalg.pinv(A, rcond=1e-14, hermitian=True)
    npar = problem.params.size
    scale = np.asarray(problem.params.scale)
    se_cov = np.sqrt(np.maximum(np.diag(A_inv)[:npar], 0.0)) * scale
    se_scaled = se_cov * math.sqrt(max(chi2_overall, 0.0))
    cov_nw = sandwich_covariance(data, series, A_inv)
    se_nw = np.sqrt(np.maximum(np.diag(cov_nw)[:npar], 0.0)) * scale
    return {
        "verdict": verdict,
        "reliable_covariance": verdict == "adequate",
        "reduced_chi2": chi2_overall,
        "n_data": int(n_data), "n_free": p,
        "alpha": ALPHA, "alpha_per_channel": alpha, "chi2_band": list(CHI2_BAND),
        "non_white": worst,
        "p_value": "permutation (sequential, Besag & Clifford); ljung_box_p_chi2 is the asymptotic chi2(m) one",
        "sigmas_estimated": estimated,
        "n_sigmas_estimated": len(set(estimated.values())),
        "channels": channels,
        "se_covariance": dict(zip(problem.params.names, map(float, se_cov))),
        "se_residual_scaled": dict(zip(problem.params.names, map(float, se_scaled))),
        "se_robust": dict(zip(problem.params.names, map(float, se_nw))),
        "robust_method": "Newey-West sandwich per log and channel (Bartlett kernel, data-driven lag)",
        "covariance_robust": cov_nw[:npar, :npar] * np.outer(scale, scale),
        "message": _message(verdict, chi2_overall, worst) + _estimated_note(estimated),
    }


def _estimated_note(estimated):
    if not estimated:
        return ""
    chans = sorted({k.split(":", 1)[-1] for k in estimated})
    return (f". Noise sigmas of {', '.join(chans)} ({len(estimated)} log channels) were estimated from these "
            "residuals: their "
            "chi-square is 1 by construction (each channel's samples less its share of the p fitted parameters), "
            "so for them the verdict rests on whiteness")


def _message(verdict, chi2, worst):
    if verdict == "adequate":
        return (f"model adequate: residuals white and at the noise level (reduced chi-square {chi2:.3g}); "
                "covariance-based uncertainties apply")
    if verdict == "sigmas_misdeclared":
        return (f"residuals white but reduced chi-square {chi2:.3g} is outside {CHI2_BAND}: the declared noise "
                "sigmas are wrong; use the residual-scaled standard errors")
    return (f"MODEL AND DATA DISAGREE: correlated residuals in {', '.join(worst[:8])}"
            + (" ..." if len(worst) > 8 else "") + f" (reduced chi-square {chi2:.3g}). The covariance-based "
            "uncertainties are unreliable and no coefficient counts as identified. Check the inputs "
            "(--rudder-input), the initial state (--initial-state estimate), the sigmas and the model")


def moved_orders(start: Mapping[str, float], estimate: Mapping[str, float], factor: float = 10.0) -> list[Any]:
    """Names whose estimate moved by more than `factor` (either way) or changed sign from the start."""
    out = []
    for n, s in start.items():
        e = estimate[n]
        if s == 0.0 or e == 0.0:
            continue
        ratio = e / s
        if ratio < 0 or abs(ratio) > factor or abs(ratio) < 1.0 / factor:
            out.append(n)
    return out
