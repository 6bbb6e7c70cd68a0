"""Which asymmetric terms can carry the MARIN zigzags' port/starboard split, and how it scales with the
rudder angle: the closed-loop overshoots' sensitivities, linearised, and a leave-one-out on them. No fit.

    python -m datasets.kvlcc2_mmg_overshoot_sensitivity [--data DIR] [--ship kvlcc2-mmg-fit]

Writes docs/img/kvlcc2_mmg_overshoot_sensitivity.json. For SHIP (rotation +1, the KVLCC2's right-handed
propeller), each term below is changed by +-step and the four zigzags replayed closed loop
(datasets.kvlcc2_mmg_data_check.replay: validation.zigzag_replay's rule); the central differences give
the 8 x k sensitivity S of the eight overshoots (first and second of zz_10, zz_20, zz_-10, zz_-20).
Then, for each set of terms, linearised about SHIP:
  * in-sample: the least-squares change x minimising |S x - (measured - predicted)| over all eight
    overshoots, and the largest remaining error;
  * leave-one-out: x from the six overshoots of the other three runs, the held-out run's two predicted
    (predicted + S x); a fold is met when both are within 1.5 deg (the issue's must-show).
The measured split: its antisymmetric part per amplitude ((port-first-swing - starboard) / 2 etc.)
is reported beside each term's own antisymmetric response, to show how each term scales from 10/10 to
20/20 against the data.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from pathlib import Path

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it from the repository root as a module: python -m datasets.kvlcc2_mmg_overshoot_sensitivity")

import numpy as np

import identification  # noqa: F401  (float64)
import jaxship
from datasets import kvlcc2_data
from datasets.kvlcc2_data import ZIGZAGS
from datasets.kvlcc2_mmg_data_check import replay
from identification import validation

DEG = math.pi / 180.0
OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "kvlcc2_mmg_overshoot_sensitivity.json"
# term: (step, unit shown, kind). Steps: of the size the fits moved them, small enough to stay linear
TERMS = {
    "delta_0": (0.5 * DEG, "rad", "asymmetric, rudder-angle independent (static inflow-angle offset)"),
    "side_thrust": (0.01, "-", "asymmetric, rudder-angle independent, scales with the thrust"),
    "swirl_delta": (1.0 * DEG, "rad", "asymmetric, rudder-angle independent, scales with the loading"),
    "kappa_side": (0.05, "-", "asymmetric, proportional to the rudder force (side-dependent slipstream)"),
    "gamma_neg": (0.05, "-", "side-dependent flow straightening, beta_R < 0"),
    "gamma_pos": (0.05, "-", "side-dependent flow straightening, beta_R > 0"),
    "N_r": (0.005, "-", "symmetric, linear yaw damping"),
    "N_vvr": (0.09, "-", "symmetric, nonlinear yaw (30% of captive)"),
    "N_vrr": (0.017, "-", "symmetric, nonlinear yaw (30% of captive)"),
    "N_rrr": (0.004, "-", "symmetric, nonlinear yaw (30% of captive)"),
}
SETS = [("delta_0",), ("side_thrust",), ("swirl_delta",), ("kappa_side",), ("gamma_neg", "gamma_pos"),
        ("delta_0", "kappa_side"), ("side_thrust", "kappa_side"), ("side_thrust", "gamma_neg", "gamma_pos"),
        ("side_thrust", "N_vvr", "N_vrr", "N_rrr"), ("side_thrust", "kappa_side", "N_vvr", "N_vrr", "N_rrr"),
        ("side_thrust", "kappa_side", "gamma_neg", "gamma_pos", "N_r", "N_vvr", "N_vrr", "N_rrr"),
        ("delta_0", "side_thrust", "swirl_delta", "kappa_side", "gamma_neg", "gamma_pos", "N_r", "N_vvr",
         "N_vrr", "N_rrr")]


NAMES = [f"{k}:{i}" for k in ZIGZAGS for i in ("first", "second")]


def antisym(v):
    """The port/starboard split, (port swing - starboard swing) / 2, of the eight overshoots v (NAMES' order)
    per amplitude and overshoot. zz_10 and zz_20 go to port first (MARIN's sign), zz_-10 and zz_-20 to
    starboard: the first overshoot of zz_10 is a port swing, its second a starboard one."""
    a = dict(zip(NAMES, v))
    return {"10/10 first": (a["zz_10:first"] - a["zz_-10:first"]) / 2,
            "10/10 second": (a["zz_-10:second"] - a["zz_10:second"]) / 2,
            "20/20 first": (a["zz_20:first"] - a["zz_-20:first"]) / 2,
            "20/20 second": (a["zz_-20:second"] - a["zz_20:second"]) / 2}


def overshoots(ship, logs):
    return np.array([v for lg in logs for v in replay(ship, lg)])


def solve(S, e, ridge=1e-6):
    """Least squares x of S x = e, scaled columns and a tiny ridge (rank-deficient sets stay finite)."""
    scale = np.maximum(np.linalg.norm(S, axis=0), 1e-12)
    A = S / scale
    x = np.linalg.solve(A.T @ A + ridge * np.eye(A.shape[1]), A.T @ e)
    return x / scale


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=None)
    ap.add_argument("--ship", default="kvlcc2-mmg-fit",
                    help="the ship linearised about; 'start': the calibrated captive set (fit_kvlcc2_mmg's start, "
                         "which has seen no run's manoeuvre: every fold of the linearised LOO is then clean; "
                         "kvlcc2-mmg-fit was fitted on zz_10 and zz_20, so only the zz_-10 and zz_-20 folds are)")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    d = kvlcc2_data.data_dir(args.data)
    keys = list(ZIGZAGS)
    logs = kvlcc2_data.read_logs(d, keys)
    if args.ship == "start":
        from datasets import fit_kvlcc2_mmg
        ship = fit_kvlcc2_mmg.start_ship(d, logs)[1]
    else:
        ship = jaxship.load_ship(args.ship)
    ship = ship.replace(rotation=np.float64(1.0))
    measured = np.array([validation.validate(ship, [lg], rudder="zigzag")["logs"][0][k]["measured"]
                         for lg in logs for k in ("overshoot_1_deg", "overshoot_2_deg")])
    base = overshoots(ship, logs)
    names = NAMES
    S = np.zeros((8, len(TERMS)))
    for j, (t, (h, _, _)) in enumerate(TERMS.items()):
        v = float(ship.params[t])
        up = overshoots(ship.replace(**{t: np.float64(v + h)}), logs)
        dn = overshoots(ship.replace(**{t: np.float64(v - h)}), logs)
        S[:, j] = (up - dn) / (2 * h)
        print(f"{t}: per step {np.round(S[:, j] * h, 2)}", flush=True)
    err = measured - base
    idx = {k: [2 * i, 2 * i + 1] for i, k in enumerate(keys)}
    results = []
    for terms in SETS:
        cols = [list(TERMS).index(t) for t in terms]
        Ss = S[:, cols]
        x = solve(Ss, err)
        resid = err - Ss @ x
        folds = {}
        for held in keys:
            train = [i for k in keys if k != held for i in idx[k]]
            xf = solve(Ss[train], err[train])
            pred_err = -(err[idx[held]] - Ss[idx[held]] @ xf)     # predicted - measured
            folds[held] = {"errors_deg": pred_err.tolist(), "met": bool(np.max(np.abs(pred_err)) <= 1.5),
                           "change": dict(zip(terms, xf.tolist()))}
        results.append({"terms": list(terms), "in_sample_change": dict(zip(terms, x.tolist())),
                        "in_sample_max_error_deg": float(np.max(np.abs(resid))),
                        "in_sample_errors_deg": (-resid).tolist(),
                        "loo_folds_met": sum(f["met"] for f in folds.values()), "loo": folds})
        print(f"{'+'.join(terms)}: in-sample max error {np.max(np.abs(resid)):.2f} deg; LOO folds met "
              f"{results[-1]['loo_folds_met']} of 4: "
              + ", ".join(f"{k} {np.round(f['errors_deg'], 2).tolist()}" for k, f in folds.items()), flush=True)

    out = {"command": "python -m datasets.kvlcc2_mmg_overshoot_sensitivity " + " ".join(argv or sys.argv[1:]),
           "ship": args.ship, "overshoots": names, "measured_deg": measured.tolist(),
           "predicted_deg": base.tolist(),
           "measured_antisymmetric_deg": antisym(measured), "predicted_antisymmetric_deg": antisym(base),
           "terms": {t: {"step": h, "unit": u, "kind": kind, "sensitivity_per_step_deg": (S[:, j] * h).tolist(),
                         "antisymmetric_per_step_deg": antisym(S[:, j] * h)}
                     for j, (t, (h, u, kind)) in enumerate(TERMS.items())},
           "sets": results}
    print(json.dumps({"measured_antisymmetric_deg": out["measured_antisymmetric_deg"],
                      "predicted_antisymmetric_deg": out["predicted_antisymmetric_deg"],
                      **{t: v["antisymmetric_per_step_deg"] for t, v in out["terms"].items()}}, indent=1))
    Path(args.out).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
