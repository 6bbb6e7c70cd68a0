"""Fit timing, and an unseen manoeuvre predicted by a fitted model.

    .venv/bin/python benchmarks/fit_timing.py [--dt 0.1] [--max-iter 60]

(a) All SR108 hull, rudder and roll coefficients (55) from three shipped
    noisy manoeuvres (zigzag 10/10, zigzag 20/20, turning circle 35 deg), in
    float64, starting +-30% off (seed 0), Levenberg-Marquardt. Coefficients
    whose relative CRLB at the start exceeds 10% get a Gaussian prior (30%
    relative sd, centred on the start): a MAP estimate. The fit time is
    measured after compilation (one jacobian evaluated first).
(b) Fit hull + roll (priors as above) on the two zigzags only, then predict
    the 35 deg turning circle (manoeuvres.turning, 800 s) with the fitted
    ship and with the true sr108, and compare the tactical diameters
    (metrics.turning_metrics).
Writes benchmarks/results/fit_timing.json.
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import identification as idf  # noqa: E402
import jaxship  # noqa: E402
from identification.fit import _jitted  # noqa: E402
from jaxship import manoeuvres, metrics  # noqa: E402
from jaxship.trials import read_trial  # noqa: E402

DATA = ROOT / "datasets" / "sr108"


def perturbed(ship, free, seed=0, a=0.3):
    f = np.random.default_rng(seed).uniform(1 - a, 1 + a, len(free))
    return ship.replace(**{n: np.float64(float(ship.params[n]) * k) for n, k in zip(free, f)})


def setup(ship_true, logs, groups, dt, prior_sd=0.3):
    free = idf.free_names(ship_true, groups)
    start = perturbed(ship_true, free)
    p = idf.OutputError(start, logs, free=free, dt=dt)
    t0 = time.perf_counter()
    _jitted(p)[1](p.z0())                      # compile + one jacobian
    compile_s = time.perf_counter() - t0
    weak = idf.analyse(p, p.z0(), data_only=True).poorly
    p = p.with_priors(idf.losses.relative_prior(p.params, weak, prior_sd))
    return p, weak, compile_s


def errors(res, true):
    out = {}
    for n, v in res.values.items():
        tv = float(true.params[n])
        out[n] = (v - tv) / abs(tv) if tv else v - tv
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dt", type=float, default=0.1)
    ap.add_argument("--max-iter", type=int, default=60)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "fit_timing.json"))
    args = ap.parse_args()
    true = jaxship.load_ship("sr108")
    result = {"command": "benchmarks/fit_timing.py " + " ".join(sys.argv[1:]), "cpu_count": os.cpu_count(),
              "dt": args.dt}

    logs = [read_trial(DATA / f"{n}.csv") for n in ("zigzag_10_10", "zigzag_20_20", "turning_35_stbd")]
    p, weak, compile_s = setup(true, logs, "hull,rudder,roll", args.dt)
    res = idf.fit(p, method="lm", max_iter=args.max_iter, progress=False)
    a = idf.analyse(p, res.z)
    err = errors(res, true)
    ident = [n for n in res.names if n not in a.poorly]
    result["all_coefficients"] = {
        "logs": [l.name for l in logs], "n_free": len(res.names), "n_samples": p.n_data,
        "compile_plus_first_jacobian_s": compile_s, "fit_s_after_compilation": res.elapsed,
        "iterations": res.iterations, "status": res.status, "estimate_kind": res.estimate_kind,
        "priors_on": weak, "poorly_identified_after_fit": a.poorly,
        "median_abs_error_identified": float(np.median([abs(err[n]) for n in ident])) if ident else None,
        "max_abs_error_identified": float(np.max([abs(err[n]) for n in ident])) if ident else None,
        "condition_number": a.condition, "errors_rel": err,
    }
    print(json.dumps({k: v for k, v in result["all_coefficients"].items() if k != "errors_rel"}, indent=1), flush=True)

    zz = logs[:2]
    p2, weak2, _ = setup(true, zz, "hull,roll", args.dt)
    res2 = idf.fit(p2, method="lm", max_iter=args.max_iter, progress=False)
    fitted = res2.ship()
    start = p2.params.ship
    u0 = float(logs[2].meta["initial_state"]["u"])
    td = {}
    for label, ship in (("true", true), ("fitted", fitted), ("start", start)):
        traj = manoeuvres.turning(ship, 35.0, u0=u0, n=80.0, dt=0.1, duration=800.0, execute_time=10.0)
        m = metrics.turning_metrics(traj, ship, execute_time=10.0)
        td[label] = {"tactical_diameter_m": float(m["tactical_diameter_m"]), "advance_m": float(m["advance_m"])}
    result["unseen_turning_circle"] = {
        "fitted_on": [l.name for l in zz], "free": res2.names, "priors_on": weak2, "status": res2.status,
        "iterations": res2.iterations, "fit_s": res2.elapsed, **td,
        "tactical_diameter_error_rel": td["fitted"]["tactical_diameter_m"] / td["true"]["tactical_diameter_m"] - 1,
        "start_tactical_diameter_error_rel": td["start"]["tactical_diameter_m"] / td["true"]["tactical_diameter_m"] - 1,
        "advance_error_rel": td["fitted"]["advance_m"] / td["true"]["advance_m"] - 1,
    }
    print(json.dumps(result["unseen_turning_circle"], indent=1))
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
