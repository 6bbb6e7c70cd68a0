"""Validation: predict held-out trial logs with a fitted ship and report how
far the predictions are from the measurements.

    from identification import validation
    report = validation.validate(ship, logs, plot="held_out.png")
    print(validation.text(report, "held out"))

Each log is simulated from its own initial state (the log's `initial_state`,
else its first samples) with its own inputs (the logged commands through the
actuators, or the logged actual rudder and shaft speed prescribed), on the
grid of identification.workflow.simulate_log. Per log it reports:

  * heading, yaw-rate and roll RMS (deg, deg/s) and surge-speed RMS (m/s)
    against the measured channels (workflow.predict);
  * zigzags: the first and second overshoots (and the time to the first
    reversal), measured and predicted (jaxship.metrics.zigzag_metrics with
    the log's switching angle, first side and execute time);
  * turning logs (a rudder held at one angle past 90 deg of heading change):
    advance, transfer, tactical diameter, steady turning diameter and speed
    loss, measured and predicted (jaxship.metrics.turning_metrics, the turn
    ending where the rudder leaves its held angle, e.g. at a pull-out).

and a summary (the largest heading RMS and overshoot errors). `plot` writes
one figure of measured against predicted histories (jaxship.plots.trajectory).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from identification import workflow
from jaxship import atomic
from jaxship.metrics import turning_metrics

DEG = math.pi / 180.0
TURNING_KEYS = ("advance_m", "transfer_m", "tactical_diameter_m", "steady_diameter_m", "speed_loss_frac",
                "steady_rate_deg_s", "steady_drift_deg", "steady_heel_deg", "end_time_s")


def is_turning(log, held_deg=1.0, min_change_deg=90.0):
    """A turning log: after its execute, the heading changes by min_change_deg with the rudder
    held (within held_deg) at one angle of at least 10 deg."""
    if workflow.is_zigzag(log) or "psi" not in log.columns:
        return False
    t = np.asarray(log.t)
    d = workflow.rudder(log)
    k = int(np.argmax(np.abs(np.unwrap(log.columns["psi"]) - log.columns["psi"][0]) >= min_change_deg * DEG))
    if k == 0:
        return False
    held = d[k]
    te = workflow.execute_time(log)
    ramp_done = t >= te + 35.0 / 2.0          # no MARIN rudder ramps slower than 2 deg/s
    window = (t <= t[k]) & ramp_done
    return bool(abs(held) >= 10 * DEG and np.all(np.abs(d[window] - held) <= held_deg * DEG))


def _turning_row(ship, log, sim):
    te = workflow.execute_time(log)
    L = float(ship.params["L"])
    ms = turning_metrics(sim, execute_time=te, L=L)
    mm = turning_metrics(workflow.log_trajectory(log), execute_time=te, L=L)
    return {k: {"measured": float(mm[k]), "predicted": float(ms[k]), "error": float(ms[k] - mm[k]),
                "error_frac": float(ms[k] / mm[k] - 1.0) if float(mm[k]) != 0 else float("nan")}
            for k in TURNING_KEYS}


def validate(ship, logs, *, plot=None, dt=0.5, labels=("measured", "predicted")) -> dict:
    """Predict each log from its own initial state and inputs; {"logs": [row per log],
    "summary": {...}, "plots": [paths]}. Rows hold the RMS errors (rms_psi_deg, rms_r_deg_s,
    rms_phi_deg, rms_u_m_s), for zigzags overshoot_1_deg / overshoot_2_deg / time_to_first_reversal_s
    as {"measured", "predicted", "error"}, for turning logs the TURNING_KEYS the same way."""
    rows, pairs = [], []
    for log in logs:
        row, sim = workflow.predict(ship, log, dt)
        for k in workflow.ZIGZAG_METRICS:
            if k in row:
                row[k] = {"measured": row[k]["measured"], "predicted": row[k]["simulated"], "error": row[k]["error"]}
        row["kind"] = "zigzag" if workflow.is_zigzag(log) else ("turning" if is_turning(log) else "other")
        if row["kind"] == "turning":
            row["turning"] = _turning_row(ship, log, sim)
        rows.append(row)
        pairs.append((log, sim))
    summary = {"ship": ship.name, "n_logs": len(rows)}
    for key in ("rms_psi_deg", "rms_r_deg_s", "rms_phi_deg"):
        vals = [r[key] for r in rows if key in r]
        if vals:
            summary[f"max_{key}"] = float(max(vals))
    for key in ("overshoot_1_deg", "overshoot_2_deg"):
        errs = [abs(r[key]["error"]) for r in rows if key in r and np.isfinite(r[key]["error"])]
        if errs:
            summary[f"max_abs_{key}_error"] = float(max(errs))
    out = {"summary": summary, "logs": rows, "plots": []}
    if plot is not None and pairs:
        from jaxship.plots import trajectory
        titles = [f"{Path(lg.path).stem if lg.path else lg.name}: {lg.meta.get('manoeuvre', '')}" for lg, _ in pairs]
        written = trajectory.measured_vs_simulated(pairs, Path(plot), title=f"{ship.name}: measured vs predicted",
                                                   titles=titles, labels=(labels[0], f"{labels[1]} ({ship.name})"),
                                                   dpi=80)
        out["plots"] = [str(p) for p in (written if isinstance(written, (list, tuple)) else [plot])]
    return out


def text(report, heading="validation"):
    """A few lines: per log the RMS errors and the overshoots / turning figures."""
    lines = [f"{heading} ({report['summary']['ship']}):"]
    for r in report["logs"]:
        parts = [f"  {r['log']}:"]
        for key, label in (("rms_psi_deg", "psi RMS"), ("rms_r_deg_s", "r RMS"), ("rms_phi_deg", "phi RMS")):
            if key in r:
                parts.append(f"{label} {r[key]:.3g}")
        for key in ("overshoot_1_deg", "overshoot_2_deg"):
            if key in r:
                parts.append(f"{key[:11].replace('_', ' ')} {r[key]['predicted']:.2f} vs {r[key]['measured']:.2f} deg")
        for key, v in r.get("turning", {}).items():
            parts.append(f"{key} {v['predicted']:.4g} vs {v['measured']:.4g}")
        lines.append(" ".join(parts))
    return "\n".join(lines)


def write_json(obj, path):
    """Atomically write a JSON report (NaN as null)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def clean(o):
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if isinstance(o, (float, np.floating)):
            return float(o) if np.isfinite(o) else None
        if isinstance(o, (np.integer,)):
            return int(o)
        if isinstance(o, np.ndarray):
            return clean(o.tolist())
        return o

    return atomic.write_text(path, json.dumps(clean(obj), indent=1) + "\n")
