"""Figures for a fit, on jaxship's shared style (jaxship.plots): measured
against fitted time histories with residuals (paged: one column per log, two
rows per channel), coefficient estimates with 95% intervals, and the
convergence history. Units come from jaxship.state.DISPLAY_UNITS."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from jaxship.plots import histories, style

PALETTE = 64     # PNG palette colours (line art: a third of the size)


def fit_columns(problem, z, z_start=None) -> list:
    """One histories.Column per log: measured (dots), fitted, start; residuals/sigma."""
    preds = problem.predict(z)
    starts = problem.predict(z_start) if z_start is not None else None
    cols = []
    for j, (p, pred) in enumerate(zip(problem.prepared, preds)):
        series, res = {}, {}
        for c in p.channels:
            ch = c["name"]
            s = [histories.Series(c["t"], c["y"], "measured", "measured", dots=True),
                 histories.Series(c["t"], pred[ch], "simulated", "fitted")]
            if starts is not None:
                s.append(histories.Series(c["t"], starts[j][ch], "start", "start"))
            series[ch] = s
            d = np.asarray(pred[ch]) - np.asarray(c["y"])
            if ch == "psi":   # headings differ modulo a turn
                d = np.arctan2(np.sin(d), np.cos(d))
            res[ch] = (c["t"], d / c["sigma"])
        cols.append(histories.Column(p.log.name, series, res))
    return cols


def fit_figures(problem, z, z_start=None, path=None, **kw) -> list:
    """The time-history pages as figures (see jaxship.plots.histories)."""
    return histories.figures(fit_columns(problem, z, z_start), path=path, **kw)


def time_histories(problem, z, path, z_start=None, dpi=90) -> list:
    """Write PATH (and PATH_2, PATH_3 ... when the logs or channels fill more
    than a page); return the paths written."""
    return histories.write(fit_columns(problem, z, z_start), path, dpi=dpi, colours=PALETTE,
                           title="measured against fitted")


@style.styled
def coefficients(report, path, dpi=90):
    """Estimate / reference with 95% interval, start and (if known) truth, per coefficient."""
    names = list(report["coefficients"])
    has_true = report["truth"] is not None
    fig, ax = style.subplots(figsize=(8, 0.28 * len(names) + 1.5), path=path)
    for k, n in enumerate(names):
        c = report["coefficients"][n]
        ref = c["true"] if has_true and c["true"] != 0 else (c["start"] if c["start"] != 0 else 1.0)
        lo, hi = sorted((c["ci95"][0] / ref, c["ci95"][1] / ref))
        est = c["estimate"] / ref
        col = style.COLOURS["simulated"] if c["identified"] else style.COLOURS["residual"]
        ax.plot([max(lo, -2), min(hi, 4)], [k, k], "-", color=col, lw=2)
        ax.plot(est, k, "o", color=col, ms=4)
        ax.plot(c["start"] / ref, k, "x", color=style.COLOURS["start"], ms=5)
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_yticks(range(len(names)), names, fontsize=style.MIN_FONT)
    ax.set_xlim(-0.5, 2.5)
    ax.set_xlabel("value / true value" if has_true else "value / start value")
    ax.set_title("estimates (o) with 95% intervals, start (x); red: poorly identified", fontsize=style.FONT)
    ax.invert_yaxis()
    style.save(fig, path, dpi=dpi)
    return path


@style.styled
def convergence(history, path, dpi=90):
    """Cost and largest relative step against iteration."""
    it = [h["iteration"] for h in history]
    cost = [h["cost"] for h in history]
    fig, ax = style.subplots(1, 2, figsize=style.SIZES["convergence"], path=path)
    ax[0].semilogy(it, cost, "o-", ms=3)
    ax[0].set_xlabel("iteration")
    ax[0].set_ylabel("cost 0.5|r|^2")
    steps = [h["step"] or np.nan for h in history]
    ax[1].semilogy(it, steps, "o-", ms=3, color="C2")
    ax[1].set_xlabel("iteration")
    ax[1].set_ylabel("max |step| (relative)")
    for a in ax:
        style.grid(a)
    style.save(fig, path, dpi=dpi)
    return path


def all_plots(problem, result, report, path):
    """PATH (time histories, with PATH_2 ... when paged), STEM_coefficients.png,
    STEM_convergence.png, where STEM is PATH's stem less a trailing
    "_timeseries" (so fit_timeseries.png goes with fit_coefficients.png and
    fit_convergence.png)."""
    path = Path(path)
    stem = path.stem[: -len("_timeseries")] if path.stem.endswith("_timeseries") else path.stem
    out = list(time_histories(problem, result.z, path, result.z_start))
    out.append(coefficients(report, path.with_name(stem + "_coefficients" + path.suffix)))
    out.append(convergence(result.history, path.with_name(stem + "_convergence" + path.suffix)))
    return out
