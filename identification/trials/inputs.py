"""Inputs as they are logged: which rudder signal drives the simulation of a
log, and a check that the logged command is consistent with the measured
rudder.

A log may carry the commanded rudder ``delta_c`` (the fit passes it through
the ship's steering machine, holding each sample until the next), the
measured actual rudder ``delta`` (prescribed: interpolated linearly and
bypassing the steering machine), or both. The choice, per log:

    "command"   delta_c through the steering machine (delta, if logged, is
                then a measured channel that the fit compares)
    "measured"  the measured delta, prescribed (delta_c is ignored)
    "auto"      the sidecar's "rudder_input" when it declares one; else
                "command", unless the log has both and the measured rudder
                moves before the logged command does (a command that
                switched between samples, which a sample-and-hold replay
                simulates up to one sample late): then "measured"

The sidecar key is ``"rudder_input": "command" | "measured"``; the CLI option
``jaxship fit --rudder-input`` overrides it for every log.

Early-switch detection (early_switches): replay the logged command through
the steering machine (sample-and-hold, fine sub-steps, NumPy) and compare
with the measured rudder at the first sample after each command change. A
switch made between samples shows as a measured rudder already moved towards
the new command by more than max(3 sigma_delta, 0.05 deg) at a sample where
the replay has not moved yet. The lead (how much earlier the switch was) is
estimated as that excess angle over the rudder rate limit.
"""

from __future__ import annotations

import math

import numpy as np

from identification.trials.log import TrialLog

CHOICES = ("auto", "command", "measured")
MIN_EXCESS = math.radians(0.05)


def replay_steering(t, delta_c, ship, delta0=0.0, substeps=20):
    """The rudder angle at the log's times when `delta_c` (held between samples)
    drives the ship's first-order, rate-limited steering machine."""
    P = {k: float(np.asarray(ship.params[k])) for k in ("delta_max", "delta_dot_max", "T_rudder")}
    dc = np.clip(np.asarray(delta_c, dtype=float), -P["delta_max"], P["delta_max"])
    out = np.empty_like(dc)
    d = float(delta0)
    for i in range(len(dc)):
        out[i] = d
        if i + 1 < len(dc):
            h = (t[i + 1] - t[i]) / substeps
            for _ in range(substeps):
                d += h * min(max((dc[i] - d) / P["T_rudder"], -P["delta_dot_max"]), P["delta_dot_max"])
    return out


def early_switches(log: TrialLog, ship) -> dict:
    """Command changes that the measured rudder anticipates (see the module
    docstring): {"switches", "early", "lead_s" (per early switch), "times_s",
    "detected"}. Empty (detected False) when the log lacks delta_c or delta."""
    out = {"switches": 0, "early": 0, "lead_s": [], "times_s": [], "detected": False}
    if "delta_c" not in log.columns or "delta" not in log.columns:
        return out
    t = np.asarray(log.t, dtype=float)
    dc = np.asarray(log.columns["delta_c"], dtype=float)
    dm = np.asarray(log.columns["delta"], dtype=float)
    d0 = float(dm[0]) if np.isfinite(dm[0]) else 0.0
    replay = replay_steering(t, dc, ship, d0)
    sigma = float((log.meta.get("sigmas") or {}).get("delta", 0.0))
    threshold = max(3.0 * sigma, MIN_EXCESS)
    rate = float(np.asarray(ship.params["delta_dot_max"]))
    changes = np.flatnonzero(np.diff(dc) != 0.0) + 1     # sample k holds the new command
    for k in changes:
        out["switches"] += 1
        direction = np.sign(dc[k] - dc[k - 1])
        if not np.isfinite(dm[k]):
            continue
        # at sample k the replay has held the old command; a measured rudder
        # already moved towards the new one means the switch came earlier
        excess = direction * (dm[k] - replay[k])
        if excess > threshold:
            out["early"] += 1
            out["lead_s"].append(float(min(excess / rate, t[k] - t[k - 1])))
            out["times_s"].append(float(t[k]))
    out["detected"] = out["switches"] > 0 and out["early"] >= max(1, out["switches"] // 2)
    return out


def choose_rudder(log: TrialLog, choice="auto", ship=None):
    """(log with meta["rudder_input"] set, note dict) for one log; see the module docstring."""
    if choice not in CHOICES:
        raise ValueError(f"rudder input {choice!r}: choose one of {CHOICES}")
    declared = log.meta.get("rudder_input")
    name = log.path or log.name
    if declared is not None and declared not in ("command", "measured"):
        raise ValueError(f"{name}: sidecar field 'rudder_input' is {declared!r}; use \"command\" or \"measured\"")
    has_c, has_m = "delta_c" in log.columns, "delta" in log.columns
    check = early_switches(log, ship) if (ship is not None and has_c and has_m) else None
    if choice == "auto":
        if declared is not None:
            chosen, why = declared, "declared in the sidecar"
        elif check is not None and check["detected"]:
            chosen = "measured"
            why = (f"the measured rudder moves before the logged command at {check['early']} of "
                   f"{check['switches']} command changes (commands switched between samples, by up to "
                   f"{max(check['lead_s']):.2f} s): prescribing the measured rudder")
        else:
            chosen, why = ("command" if has_c else "measured"), "default"
    else:
        chosen, why = choice, "chosen (--rudder-input)"
    if chosen == "measured" and not has_m:
        raise ValueError(f"{name}: rudder input 'measured' needs a measured rudder column 'delta'")
    if chosen == "command" and not has_c:
        raise ValueError(f"{name}: rudder input 'command' needs a commanded rudder column 'delta_c'")
    meta = dict(log.meta)
    meta["rudder_input"] = chosen
    cols = dict(log.columns)
    if chosen == "measured":
        cols.pop("delta_c", None)   # the prescribed rudder is the input; delta is no longer compared
    note = {"log": log.name, "rudder_input": chosen, "why": why, "early_switches": check}
    if chosen == "command" and check is not None and check["detected"]:
        note["warning"] = (f"{log.name}: the measured rudder moves before the logged command at {check['early']} "
                           f"of {check['switches']} changes (commands switched between samples); the "
                           "sample-and-hold replay simulates them late. Use --rudder-input measured")
    return TrialLog(log.t, cols, meta, log.path), note
