"""Figures for a fit: measured vs simulated time histories with residuals,
coefficient estimates with 95% intervals, convergence history."""

from __future__ import annotations

from pathlib import Path

import numpy as np

MAX_DOTS = 150   # measured / residual dots drawn per panel

UNITS = {"u": ("m/s", 1.0), "v": ("m/s", 1.0), "r": ("deg/s", 180 / np.pi), "x": ("m", 1.0), "y": ("m", 1.0),
         "psi": ("deg", 180 / np.pi), "p": ("deg/s", 180 / np.pi), "phi": ("deg", 180 / np.pi),
         "delta": ("deg", 180 / np.pi), "n": ("rpm", 1.0)}


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path, dpi):
    """PNG with a 64-colour palette (a third of the size; the figures are line art)."""
    fig.savefig(path, dpi=dpi)
    try:
        from PIL import Image
    except ImportError:
        return
    with Image.open(path) as im:
        small = im.convert("RGB").quantize(64)
    small.save(path, optimize=True)


def time_histories(problem, z, path, z_start=None):
    """Rows: channels, two per channel (values, residuals/sigma); columns: logs."""
    plt = _plt()
    preds = problem.predict(z)
    starts = problem.predict(z_start) if z_start is not None else None
    chans = [c for c in UNITS if any(c in [ch["name"] for ch in p.channels] for p in problem.prepared)]
    nl = len(problem.prepared)
    fig, axes = plt.subplots(2 * len(chans), nl, figsize=(4.2 * nl, 1.6 * 2 * len(chans)), squeeze=False,
                             sharex="col", gridspec_kw={"height_ratios": [2, 1] * len(chans)})
    for j, (p, pred) in enumerate(zip(problem.prepared, preds)):
        axes[0, j].set_title(p.log.name, fontsize=9)
        by = {c["name"]: c for c in p.channels}
        for i, ch in enumerate(chans):
            ax, axr = axes[2 * i, j], axes[2 * i + 1, j]
            unit, f = UNITS[ch]
            if ch not in by:
                ax.set_visible(False)
                axr.set_visible(False)
                continue
            c = by[ch]
            k = slice(None, None, max(1, len(c["t"]) // MAX_DOTS))   # thin the dots (the fit uses all)
            ax.plot(c["t"][k], c["y"][k] * f, ".", ms=1.5, color="0.5", label="measured")
            ax.plot(c["t"], pred[ch] * f, "-", lw=1.0, color="C0", label="fitted")
            if starts is not None:
                ax.plot(c["t"], starts[j][ch] * f, "--", lw=0.8, color="C1", label="start")
            d = pred[ch] - c["y"]
            if ch == "psi":
                d = np.arctan2(np.sin(d), np.cos(d))
            axr.plot(c["t"][k], (d / c["sigma"])[k], ".", ms=1.0, color="C3")
            axr.axhline(0, color="k", lw=0.5)
            if j == 0:
                ax.set_ylabel(f"{ch} [{unit}]", fontsize=8)
                axr.set_ylabel("res/sigma", fontsize=7)
            ax.tick_params(labelsize=7)
            axr.tick_params(labelsize=7)
        axes[-1, j].set_xlabel("t [s]", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    _save(fig, path, dpi=60)
    plt.close(fig)
    return path


def coefficients(report, path):
    """Estimate / reference with 95% interval, start and (if known) truth, per coefficient."""
    plt = _plt()
    names = list(report["coefficients"])
    has_true = report["truth"] is not None
    fig, ax = plt.subplots(figsize=(8, 0.28 * len(names) + 1.5))
    for k, n in enumerate(names):
        c = report["coefficients"][n]
        ref = c["true"] if has_true and c["true"] != 0 else (c["start"] if c["start"] != 0 else 1.0)
        lo, hi = sorted((c["ci95"][0] / ref, c["ci95"][1] / ref))
        est = c["estimate"] / ref
        col = "C0" if c["identified"] else "C3"
        ax.plot([max(lo, -2), min(hi, 4)], [k, k], "-", color=col, lw=2)
        ax.plot(est, k, "o", color=col, ms=4)
        ax.plot(c["start"] / ref, k, "x", color="C1", ms=5)
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set_xlim(-0.5, 2.5)
    ax.set_xlabel("value / true value" if has_true else "value / start value")
    ax.set_title("estimates (o) with 95% intervals, start (x); red: poorly identified", fontsize=9)
    ax.invert_yaxis()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def convergence(history, path):
    plt = _plt()
    it = [h["iteration"] for h in history]
    cost = [h["cost"] for h in history]
    fig, ax = plt.subplots(1, 2, figsize=(8, 3))
    ax[0].semilogy(it, cost, "o-", ms=3)
    ax[0].set_xlabel("iteration")
    ax[0].set_ylabel("cost 0.5|r|^2")
    steps = [h["step"] or np.nan for h in history]
    ax[1].semilogy(it, steps, "o-", ms=3, color="C2")
    ax[1].set_xlabel("iteration")
    ax[1].set_ylabel("max |step| (relative)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def all_plots(problem, result, report, path):
    """PATH (time histories), STEM_coefficients.png, STEM_convergence.png, where
    STEM is PATH's stem less a trailing "_timeseries" (so fit_timeseries.png
    goes with fit_coefficients.png and fit_convergence.png)."""
    path = Path(path)
    stem = path.stem[: -len("_timeseries")] if path.stem.endswith("_timeseries") else path.stem
    out = [time_histories(problem, result.z, path, result.z_start)]
    out.append(coefficients(report, path.with_name(stem + "_coefficients" + path.suffix)))
    out.append(convergence(result.history, path.with_name(stem + "_convergence" + path.suffix)))
    return out
