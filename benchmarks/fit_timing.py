"""Fit timing, and an unseen manoeuvre predicted by a fitted model.

    .venv/bin/python benchmarks/fit_timing.py [--dt 0.5] [--max-iter 100] [--compare-dt 0.1]

(a) All SR108 hull, rudder and roll coefficients from three shipped noisy
    manoeuvres, in float64, starting +-30% off (seed 0), Levenberg-Marquardt.
    - The four rudder terms that enter only as exact products with others
      (jaxship.models.redundant_terms: aspect_ratio, a_H, x_H,
      epsilon) are fixed at the file values: no trial can separate them, and
      A_R carries the effective rudder-lift gain. The other 51 are free.
    - Which three manoeuvres: every 3-of-4 combination of the shipped logs is
      scored by the number of priors it needs (below); the fewest wins.
    - Priors (30% relative sd, centred on the start) go only on the fewest
      coefficients that must have one so that every other coefficient is
      identified to 10% (identification.minimal_priors, greedy on the data's
      Fisher information at the start). A MAP estimate, and the result says so.
    - The fit runs its simulations at dt (default 0.5 s; RK4, logs at 1 Hz).
      Timed after compilation (one jacobian evaluated first). Jacobian
      evaluation times at dt and --compare-dt are measured too.
(b) Fit hull + roll (priors as above) on the two zigzags only, then predict
    the 35 deg turning circle (manoeuvres.turning, 800 s) with the fitted
    ship and with the true sr108, and compare the tactical diameters
    (metrics.turning_metrics).
Writes benchmarks/results/fit_timing.json.
"""

import argparse
import itertools
import json
import os
import sys
import time
from pathlib import Path

import jax
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import identification as idf  # noqa: E402
import jaxship  # noqa: E402
from identification.trials import read_trial  # noqa: E402
from identification.uncertainty import jacobian  # noqa: E402
from jaxship import manoeuvres  # noqa: E402
from jaxship.manoeuvres import metrics  # noqa: E402

DATA = ROOT / "datasets" / "sr108"
LOGS = ("zigzag_20_20", "turning_35_stbd", "prbs_15", "zigzag_10_10")   # preference order for ties
PRIOR_SD = 0.3


def perturbed(ship, free, seed=0, a=0.3):
    f = np.random.default_rng(seed).uniform(1 - a, 1 + a, len(free))
    return ship.replace(**{n: np.float64(float(ship.params[n]) * k) for n, k in zip(free, f)})


def free_set(ship, groups):
    names = idf.free_names(ship, groups)
    fixed = idf.redundant_terms(ship, names)
    return [n for n in names if n not in fixed], fixed


def timed_jacobian(p, z, repeat=3):
    t0 = time.perf_counter()
    jax.block_until_ready(p.compiled()[1](z))
    first = time.perf_counter() - t0
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(p.compiled()[1](z))
        ts.append(time.perf_counter() - t0)
    return first, min(ts)


def with_minimal_priors(p):
    J, _ = jacobian(p, p.z0())
    weak = idf.minimal_priors(p, p.z0(), PRIOR_SD, 0.1, J=J)
    return p.with_priors(idf.losses.relative_prior(p.params, weak, PRIOR_SD)), weak


def errors(res, true):
    out = {}
    for n, v in res.values.items():
        tv = float(true.params[n])
        out[n] = (v - tv) / abs(tv) if tv else v - tv
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dt", type=float, default=0.5)
    ap.add_argument("--compare-dt", type=float, default=0.1, help="also time one jacobian at this dt (0: skip)")
    ap.add_argument("--max-iter", type=int, default=100)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "fit_timing.json"))
    args = ap.parse_args()
    true = jaxship.load_ship("sr108")
    result = {"command": "benchmarks/fit_timing.py " + " ".join(sys.argv[1:]), "cpu_count": os.cpu_count(),
              "load_average_at_start": os.getloadavg()[0], "dt": args.dt, "prior_relative_sd": PRIOR_SD}
    logs = {n: read_trial(DATA / f"{n}.csv") for n in LOGS}

    free, fixed = free_set(true, "hull,rudder,roll")
    start = perturbed(true, free)
    scores = []
    for combo in itertools.combinations(LOGS, 3):
        p = idf.OutputError(start, [logs[n] for n in combo], free=free, dt=args.dt)
        t0 = time.perf_counter()
        pm, weak = with_minimal_priors(p)   # compiles, one jacobian, the greedy prior choice
        scores.append({"logs": list(combo), "n_priors": len(weak), "priors_on": weak, "_problem": pm,
                       "compile_plus_first_jacobian_s": time.perf_counter() - t0})
        print(f"{combo}: {len(weak)} priors needed", flush=True)
    best = min(scores, key=lambda s: s["n_priors"])
    p, weak = best["_problem"], best["priors_on"]
    compile_s = best["compile_plus_first_jacobian_s"]
    _, jac_s = timed_jacobian(p, p.z0())
    res = idf.fit(p, method="lm", max_iter=args.max_iter, progress=False)
    a = idf.analyse(p, res.z)
    err = errors(res, true)
    ident = [n for n in res.names if n not in a.poorly and n not in weak]
    compare = None
    if args.compare_dt:
        pc = idf.OutputError(start, p.logs, free=free, dt=args.compare_dt)
        c_first, c_jac = timed_jacobian(pc, pc.z0(), repeat=1)
        compare = {"dt": args.compare_dt, "compile_plus_first_jacobian_s": c_first, "jacobian_s": c_jac}
    result["all_coefficients"] = {
        "logs": best["logs"], "combinations_scored": [{k: v for k, v in s.items() if k != "_problem"}
                                                      for s in scores],
        "n_hull_rudder_roll": len(free) + len(fixed), "n_free": len(res.names),
        "fixed_redundant": fixed, "n_samples": p.n_data,
        "compile_plus_first_jacobian_s": compile_s, "jacobian_s": jac_s, "jacobian_at_compare_dt": compare,
        "fit_s_after_compilation": res.elapsed, "iterations": res.iterations, "status": res.status,
        "s_per_iteration": res.elapsed / max(res.iterations, 1),
        "estimate_kind": res.estimate_kind, "priors_on": weak, "n_priors": len(weak),
        "identified_by_data": ident, "poorly_identified_after_fit": a.poorly,
        "median_abs_error_identified": float(np.median([abs(err[n]) for n in ident])) if ident else None,
        "max_abs_error_identified": float(np.max([abs(err[n]) for n in ident])) if ident else None,
        "ci95_coverage_identified": float(np.mean([
            a.interval()[0][a.names.index(n)] <= float(true.params[n]) <= a.interval()[1][a.names.index(n)]
            for n in ident])) if ident else None,
        "condition_number": a.condition, "errors_rel": err,
        "rel_se": {n: float(s) for n, s in zip(a.names, a.rel_se)},
    }
    print(json.dumps({k: v for k, v in result["all_coefficients"].items()
                      if k not in ("errors_rel", "rel_se", "combinations_scored")}, indent=1), flush=True)

    zz = [logs["zigzag_10_10"], logs["zigzag_20_20"]]
    free2, _ = free_set(true, "hull,roll")
    p2, weak2 = with_minimal_priors(idf.OutputError(perturbed(true, free2), zz, free=free2, dt=args.dt))
    res2 = idf.fit(p2, method="lm", max_iter=args.max_iter, progress=False)
    fitted = res2.ship()
    start2 = p2.params.ship
    u0 = float(logs["turning_35_stbd"].meta["initial_state"]["u"])
    td = {}
    for label, ship in (("true", true), ("fitted", fitted), ("start", start2)):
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
    print(json.dumps({k: v for k, v in result["unseen_turning_circle"].items() if k != "free"}, indent=1))
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
