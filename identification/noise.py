"""Measurement noise that nobody declared: the diagonal noise covariance R
(one sigma per fitted channel) estimated from the fit's own residuals.

Output error is maximum likelihood only with the right R. When the sensors'
sigmas are unknown, the standard method (Maine & Iliff 1985, NASA RP-1138;
Jategaonkar, Flight Vehicle System Identification, 2nd ed., ch. 4) is the
relaxation: hold R and minimise over the parameters (Gauss-Newton /
Levenberg-Marquardt), hold the parameters and set R to the residuals'
covariance, and repeat until R settles. With R diagonal the second step is,
per channel c,

    sigma_c^2 = sum_k d_k^2 / (n_c - p n_c / N)

d_k the SI residuals (heading wrapped), n_c the channel's samples, N all
the fitted samples and p the free parameters (coefficients and nuisance
parameters). Each sample carries its share p / N of the degrees of freedom
the fit used, so when every channel is estimated sum e^2 / (N - p) = 1
exactly (the overall reduced chi-square is then no test, which the adequacy
section says; the verdict rests on whiteness for those channels). pool=True
(default) gives a channel one sigma over all logs that estimate it (the same
sensor on every run); pool=False one per log and channel.

    plan = channels_to_estimate(logs, "auto")       # per log, the channels
    logs = with_starting_sigmas(logs, plan)         # high-pass starts for missing ones
    result = relax(problem, fit, z0, plan)          # FitResult, problem at the estimated R

Choices (jaxship fit --sigmas, workflow.Options.sigmas):

  "auto"      (default) the log's sigmas where the sidecar gives them; the
              channels it gives none for are estimated (before this option
              such a log was refused). Sigmas the importer guessed from a
              high-pass residual (sidecar "sigmas_estimated") are used as
              given: a note says that "estimate" re-estimates them.
  "log"       the log's sigmas only; a missing one is an error naming the
              log, the channel and this option.
  "estimate"  every fitted channel's sigma is estimated (the log's values
              are only the start of the relaxation).

residuals_by_channel(problem, z) gives the SI residuals of any loss: the
loss's own method of that name when it has one (filter error: the
innovations), else the output-error prediction errors.
"""

from __future__ import annotations

import math

import numpy as np

from jaxship.errors import ParameterError

CHOICES = ("auto", "log", "estimate")
TOLERANCE = 1e-3       # relaxation stops when no sigma moves by more than this fraction
MAX_ROUNDS = 10


def estimate_sigmas(residuals, n_free=0, n_data=None, pool=True):
    """{key: sigma} from {key: SI residual array}, key = (log, channel).

    n_free: parameters fitted to the data (each sample consumes n_free /
    n_data degrees of freedom); n_data: samples they were fitted to (default:
    all the residuals given). pool: one sigma per channel over the logs."""
    sizes = {k: int(np.isfinite(np.asarray(v, dtype=float)).sum()) for k, v in residuals.items()}
    total = int(n_data if n_data is not None else sum(sizes.values()))
    share = float(n_free) / max(total, 1)
    sums = {k: float(np.nansum(np.asarray(v, dtype=float) ** 2)) for k, v in residuals.items()}
    groups = {}
    for k in residuals:
        groups.setdefault(k[1] if pool else k, []).append(k)
    out = {}
    for g, keys in groups.items():
        dof = sum(sizes[k] * (1.0 - share) for k in keys)
        if not dof > 0:
            raise ParameterError(f"noise sigma of {', '.join(f'{a}:{b}' for a, b in keys)}: no degrees of freedom "
                                 f"left ({sum(sizes[k] for k in keys)} samples, {n_free} free parameters over "
                                 f"{total}); give the sigma (--sigmas log) or fit fewer parameters")
        sigma = math.sqrt(sum(sums[k] for k in keys) / dof)
        if not sigma > 0:
            raise ParameterError(f"noise sigma of {', '.join(f'{a}:{b}' for a, b in keys)} estimated as 0: the "
                                 "residuals vanish (noise-free data?); give the sigma in the sidecar")
        for k in keys:
            out[k] = sigma
    return out


def channels_to_estimate(logs, choice="auto"):
    """Per log, the fitted channels whose sigma is estimated under `choice`."""
    if choice not in CHOICES:
        raise ParameterError(f"sigmas (--sigmas) = {choice!r}: one of {CHOICES}")
    out = []
    for lg in logs:
        given = lg.meta.get("sigmas") or {}
        if choice == "estimate":
            out.append(list(lg.channels))
            continue
        missing = [c for c in lg.channels if c not in given]
        if choice == "log" and missing:
            raise ParameterError(f"{lg.path or lg.name}: no noise sigma for channel(s) {', '.join(missing)} in the "
                                 "sidecar's 'sigmas', and --sigmas log was asked; give them, or use --sigmas "
                                 "estimate (estimated from the fit residuals)")
        out.append(missing if choice == "auto" else [])
    return out


def with_starting_sigmas(logs, plan):
    """Copies of the logs in which every channel to estimate that has no sigma
    gets a start: the importer's high-pass estimate of its noise
    (identification.trials.importer.estimate_sigma); meta "sigmas_start"
    records the relaxation's start of every estimated channel."""
    from identification.trials import TrialLog
    from identification.trials.importer import estimate_sigma

    out = []
    for lg, chans in zip(logs, plan):
        if not chans:
            out.append(lg)
            continue
        meta = dict(lg.meta)
        sig = dict(meta.get("sigmas") or {})
        for c in chans:
            if c not in sig:
                s = estimate_sigma(lg.columns[c])
                if not (math.isfinite(s) and s > 0):
                    raise ParameterError(f"{lg.path or lg.name}: channel {c!r} has too few finite samples to "
                                         "start its noise sigma; give it in the sidecar")
                sig[c] = s
        meta["sigmas"] = sig
        meta["sigmas_start"] = {c: float(sig[c]) for c in chans}
        out.append(TrialLog(lg.t, lg.columns, meta, lg.path, dict(lg.fine_inputs)))
    return out


def residuals_by_channel(problem, z):
    """{(log name, channel): SI residuals (predicted - measured, heading
    wrapped)} at z. A loss with its own residuals_by_channel (innovations of
    a filter) answers for itself."""
    if hasattr(problem, "residuals_by_channel"):
        return problem.residuals_by_channel(z)
    view = problem.output_error_view()
    z = np.asarray(z, dtype=float)[: view.size]
    out = {}
    for p, pred in zip(view.prepared, view.predict(z)):
        for c in p.channels:
            d = np.asarray(pred[c["name"]]) - np.asarray(c["y"])
            if c["name"] == "psi":
                d = np.arctan2(np.sin(d), np.cos(d))
            out[(p.log.name, c["name"])] = d
    return out


def current_sigmas(problem):
    """Per log (in order), {channel: sigma (SI)} the problem weights its channels by."""
    view = problem.output_error_view()
    return [{c["name"]: float(c["sigma"]) for c in p.channels} for p in view.prepared]


def relax(problem, fit, z0, plan, pool=True, tol=TOLERANCE, max_rounds=MAX_ROUNDS, max_iter=None, echo=None):
    """The relaxation: fit, re-estimate the planned channels' sigmas, refit
    from there, until no sigma moves by more than `tol` (relative).

    fit(problem, z0, max_iter) -> FitResult (identification.fit.fit with the
    fit's options); plan: per log, the channels to estimate; max_iter: the
    iteration budget of all rounds together (None: each round its own).
    Returns one FitResult: the last round's problem (at the sigmas its
    estimate was made with, which the reported ones are), z and status, the
    iterations, history and time of every round; the problem (and its
    output-error view) carry `sigma_estimation`, the record of the rounds."""
    from identification.fit import FitResult

    names = [lg.name for lg in problem.logs]
    keys = [(n, c) for n, chans in zip(names, plan) for c in chans]
    if not keys:
        return fit(problem, z0, max_iter)
    z = np.asarray(z0, dtype=float)
    rounds, history, iterations, elapsed = [], [], 0, 0.0
    res = None
    start = {(n, c): v for n, sig in zip(names, current_sigmas(problem)) for c, v in sig.items() if (n, c) in keys}
    for k in range(max_rounds):
        budget = None if max_iter is None else max(max_iter - iterations, 0)
        res = fit(problem, z, budget)
        for h in res.history[(1 if history else 0):]:
            history.append({**h, "iteration": h["iteration"] + iterations, "relaxation_round": k + 1})
        iterations += res.iterations
        elapsed += res.elapsed
        z = np.asarray(res.z, dtype=float)
        resid = residuals_by_channel(problem, z)
        view = problem.output_error_view()   # multiple shooting: its segment states are no data's freedom
        new = estimate_sigmas({key: resid[key] for key in keys}, n_free=view.size, n_data=view.n_data, pool=pool)
        old = {(n, c): v for n, sig in zip(names, current_sigmas(problem)) for c, v in sig.items()}
        change = max(abs(new[key] / old[key] - 1.0) for key in keys)
        rounds.append({"round": k + 1, "iterations": res.iterations, "cost": res.cost, "max_change": change,
                       "sigmas": {f"{a}:{b}": old[(a, b)] for a, b in keys}})
        if echo is not None:
            echo(f"jaxship fit: noise sigmas, relaxation round {k + 1}: {res.iterations} iterations, largest "
                 f"change of a sigma {100 * change:.3g}%")
        if change <= tol or res.status != "converged" or (max_iter is not None and iterations >= max_iter):
            break
        per_log = [{c: new[(n, c)] for c in chans} for n, chans in zip(names, plan)]
        problem = problem.with_sigmas(per_log)
    settled = rounds[-1]["max_change"] <= tol
    record = {"method": "relaxation (Maine & Iliff): R = residual covariance per channel between fits, "
                        "degrees of freedom n_c (1 - p / N)",
              "pooled_over_logs": bool(pool), "rounds": rounds, "settled": settled, "tolerance": tol,
              "estimated": {f"{a}:{b}": v for (a, b), v in ((key, old[key]) for key in keys)},
              "start": {f"{a}:{b}": float(start[(a, b)]) for a, b in keys}}
    problem.sigma_estimation = record
    view = problem.output_error_view()
    if view is not problem:
        view.sigma_estimation = record
    message = res.message + (f"; noise sigmas settled in {len(rounds)} relaxation rounds" if settled else
                             f"; noise sigmas NOT settled after {len(rounds)} relaxation rounds "
                             f"(last change {100 * rounds[-1]['max_change']:.3g}%)")
    return FitResult(problem, z, res.cost, iterations, res.status, res.method, history, np.asarray(z0, dtype=float),
                     elapsed, message)


def report_section(problem):
    """The report's "sigmas" section: per log and channel the sigma (SI) the
    fit weighted by and its source ("log", "log, importer's high-pass
    estimate", "estimated"), and the relaxation record when there was one."""
    record = getattr(problem, "sigma_estimation", None)
    estimated = set((record or {}).get("estimated", {}))
    logs = {}
    for lg, sig in zip(problem.logs, current_sigmas(problem)):
        guessed = set(lg.meta.get("sigmas_estimated") or {})
        rows = {}
        for c, v in sig.items():
            key = f"{lg.name}:{c}"
            source = "estimated" if key in estimated else ("log, importer's high-pass estimate" if c in guessed
                                                           else "log")
            row = {"sigma": v, "source": source}
            if key in estimated and record is not None:
                row["start"] = record["start"][key]
            rows[c] = row
        logs[lg.name] = rows
    values = set((record or {}).get("estimated", {}).values())
    return {"logs": logs, "estimation": record, "n_estimated": len(values)}


# units the sigma lines are printed in
_SHOW = {"psi": ("deg", 180 / math.pi), "phi": ("deg", 180 / math.pi), "delta": ("deg", 180 / math.pi),
         "r": ("deg/s", 180 / math.pi), "p": ("deg/s", 180 / math.pi), "u": ("m/s", 1.0), "v": ("m/s", 1.0),
         "x": ("m", 1.0), "y": ("m", 1.0), "n": ("rpm", 1.0)}


def report_lines(section) -> list:
    """Text lines of report_section's dict."""
    if not section:
        return []
    L = []
    rec = section.get("estimation")
    if rec:
        how = "one per channel over the logs" if rec["pooled_over_logs"] else "per log and channel"
        L.append(f"  noise sigmas ESTIMATED from the residuals ({how}; relaxation, {len(rec['rounds'])} rounds, "
                 + ("settled" if rec["settled"] else "NOT settled") + "):")
    else:
        L.append("  noise sigmas (the logs'; --sigmas estimate estimates them from the residuals):")
    for log, rows in section["logs"].items():
        parts = []
        for c, r in rows.items():
            unit, f = _SHOW.get(c, ("SI", 1.0))
            tag = {"estimated": " est", "log": "", "log, importer's high-pass estimate": " hp"}[r["source"]]
            parts.append(f"{c}={r['sigma'] * f:.3g} {unit}{tag}")
        L.append(f"    {log:<18} " + ", ".join(parts))
    if any(r["source"].startswith("log, importer") for rows in section["logs"].values() for r in rows.values()):
        L.append("    (hp = the importer's high-pass guess; --sigmas estimate estimates them from the fit residuals)")
    return L
