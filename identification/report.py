"""Fit reports: a JSON-able dict and readable text.

    rep = build_report(result, ident, truth=ship_or_None, notes=[...])
    write_report(rep, "report.json");  print(report_text(rep))

Coefficients carry estimate, start, (synthetic) truth, standard error, 95%
interval and whether the trials identify them; poorly identified ones are
listed and their values printed with a warning, never as if known.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np


def channel_rms(problem, z):
    """Per log, per channel: RMS residual in units of the declared sigma and in SI."""
    preds = problem.predict(z) if hasattr(problem, "predict") else None
    out = {}
    if preds is None:
        return out
    for p, pred in zip(problem.prepared, preds):
        rows = {}
        for c in p.channels:
            d = pred[c["name"]] - c["y"]
            if c["name"] == "psi":
                d = np.arctan2(np.sin(d), np.cos(d))
            rms = float(np.sqrt(np.mean(d**2)))
            rows[c["name"]] = {"rms": rms, "rms_over_sigma": rms / c["sigma"], "samples": int(len(d))}
        out[p.log.name] = rows
    return out


def build_report(result, ident, truth=None, notes=(), command=None):
    problem = result.problem
    est, start = result.values, result.start_values
    coeffs = {}
    idd = ident.to_dict()["coefficients"]
    for n in result.names:
        row = {"estimate": est[n], "start": start[n], **{k: idd[n][k] for k in ("se", "rel_se", "ci95", "identified")}}
        if truth is not None:
            tv = float(truth.params[n])
            row["true"] = tv
            row["error_rel"] = (est[n] - tv) / abs(tv) if tv != 0 else est[n] - tv
            row["start_error_rel"] = (start[n] - tv) / abs(tv) if tv != 0 else start[n] - tv
            row["ci_covers_true"] = bool(idd[n]["ci95"][0] <= tv <= idd[n]["ci95"][1])
        coeffs[n] = row
    ship = problem.params.ship
    return {
        "ship": ship.name, "model": ship.model.NAME,
        "loss": problem.kind, "method": result.method, "estimate_kind": result.estimate_kind,
        "map": result.is_map, "priors": {k: list(v) for k, v in problem.params.priors.items()},
        "status": result.status, "converged": result.status == "converged", "message": result.message,
        "iterations": result.iterations,
        "cost": result.cost, "cost_start": result.history[0]["cost"] if result.history else None,
        "elapsed_s": result.elapsed,
        "n_data": int(problem.n_data), "n_free": len(result.names),
        "logs": [{"name": l.name, "path": l.path, "manoeuvre": l.meta.get("manoeuvre"),
                  "duration_s": l.duration, "channels": l.channels} for l in problem.logs],
        "dt": getattr(problem, "dt", None),
        "notes": list(notes), "command": command,
        "coefficients": coeffs,
        "identifiability": {k: v for k, v in ident.to_dict().items() if k != "coefficients"},
        "residuals": channel_rms(problem, result.z),
        "history": result.history,
        "truth": None if truth is None else truth.name,
    }


def write_report(rep, path):
    Path(path).write_text(json.dumps(rep, indent=1, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def report_text(rep) -> str:
    L = []
    L.append(f"Fit of {rep['ship']} ({rep['model']}): {rep['loss']}, {rep['method']}, {rep['estimate_kind']}")
    for n in rep["notes"]:
        L.append(f"  note: {n}")
    L.append(f"  {rep['status']} after {rep['iterations']} iterations ({rep['message']}); "
             f"cost {rep['cost_start']:.6g} -> {rep['cost']:.6g}; {rep['elapsed_s']:.1f} s")
    if rep["status"] != "converged":
        L.append(f"  WARNING: the fit did not converge (status {rep['status']}); the estimates and intervals "
                 f"below are those of the last iterate, not of an optimum"
                 + ("; raise --max-iter or --resume from the checkpoint" if rep["status"] != "failed" else ""))
    L.append(f"  {rep['n_data']} samples from {len(rep['logs'])} log(s): " +
             ", ".join(f"{l['name']} ({l['duration_s']:.0f} s)" for l in rep["logs"]))
    has_true = rep["truth"] is not None
    head = f"  {'coefficient':<12} {'estimate':>13} {'95% interval':>29} {'rel se':>8} {'start':>13}"
    if has_true:
        head += f" {'true':>13} {'error':>9}"
    L.append("")
    L.append(head)
    for n, c in rep["coefficients"].items():
        flag = "" if c["identified"] else "  <- poorly identified"
        line = (f"  {n:<12} {c['estimate']:>13.6g} [{c['ci95'][0]:>13.6g},{c['ci95'][1]:>13.6g}] "
                f"{_pct(c['rel_se']):>8} {c['start']:>13.6g}")
        if has_true:
            line += f" {c['true']:>13.6g} {_pct(c['error_rel']):>9}"
        L.append(line + flag)
    ident = rep["identifiability"]
    L.append("")
    L.append(f"  condition number of the scaled jacobian: {ident['condition_number']:.3g}")
    if ident["poorly_identified"]:
        L.append(f"  poorly identified (relative se > {ident['threshold_rel_se']:.0%}): "
                 + ", ".join(ident["poorly_identified"]) + " -- their values are not known from these trials")
    else:
        L.append(f"  every free coefficient identified to better than {ident['threshold_rel_se']:.0%} (1 se)")
    for w in ident["weak_combinations"][:6]:
        comb = " ".join(f"{v:+.2f}*{k}" for k, v in w["combination"])
        L.append(f"  weak combination (+-{w['sd_relative']:.3g} relative): {comb}")
        L.append(f"      would help: {w['suggest']}")
    L.append("")
    L.append("  residual RMS / sigma per channel:")
    for log, rows in rep["residuals"].items():
        L.append(f"    {log:<18} " + " ".join(f"{k}={v['rms_over_sigma']:.2f}" for k, v in rows.items()))
    return "\n".join(L)


def _pct(x):
    if x is None or not math.isfinite(x):
        return "inf"
    return f"{100 * x:.3g}%"
