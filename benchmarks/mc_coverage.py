"""Coverage of Monte-Carlo prediction bands from fits (outside CI).

    .venv/bin/python benchmarks/mc_coverage.py [--seeds 50] [--samples 400] [--duration 200]

Truth: the sr108 ship file. Free set --free (default N_r,N_v,Y_r,Y_v: the
linear hull terms, which every trial identifies; the other coefficients are
held at their true values, so the model is correct). Logs: the shipped
zigzag_20_20 and prbs_15, first --duration s, fitted at dt 0.5 s.

1. Shipped logs: one fit of the shipped logs themselves (their own noise);
   the 95% band (2.5-97.5 percentiles) of --samples coefficient sets drawn
   from the fit's covariance (jaxship.montecarlo.FitSampler) is propagated
   through the 35 deg starboard turning circle (dt 0.5 s, 600 s); does it
   cover the true ship's metrics?
2. Synthetic refits: for each of --seeds seeds, new noise of the declared
   sigmas on the true ship's prediction, a fit started +-10% off, and the same
   band; the fraction of seeds whose band covers the true metric, per metric
   (advance, transfer, tactical diameter, steady turning diameter, in L).

The samples are drawn by the FitSampler (the same draws montecarlo.run
makes) and run as one batched turning manoeuvre (jaxship.manoeuvres.turning
with batched ship parameters: compiled once for all seeds) with its batched
metrics: the computation of manoeuvre_metric, outside montecarlo.run only so
that 50 fits with different covariances share one compiled rollout.
Writes benchmarks/results/mc_coverage.json.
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
from identification.trials import read_trial  # noqa: E402
from jaxship import manoeuvres as M, montecarlo as mc  # noqa: E402

METRICS = ("advance_L", "transfer_L", "tactical_diameter_L", "steady_diameter_L")
DT, DURATION, RUDDER = 0.5, 600.0, 35.0


def report_of(problem, res):
    """The keys of a `jaxship fit` report that FitSampler reads, from a fit in memory."""
    a = idf.analyse(problem, res.z)
    names = list(problem.params.names)
    cov = a.corr * np.outer(a.se, a.se)
    return {"coefficients": {n: {"estimate": float(res.values[n]), "se": float(s)} for n, s in zip(names, a.se)},
            "names": names, "covariance": cov.tolist(), "ship": "sr108"}


def turning_metrics(ship_batch):
    traj = M.turning(ship_batch, RUDDER, u0=8.0, n=80.0, dt=DT, duration=DURATION)
    m = M.metrics.turning_metrics(traj, ship_batch)
    return {k: np.asarray(m[k]) for k in METRICS}


def band_of(true_ship, rep, seed, samples):
    x0 = true_ship.initial_state(u=8.0, n=80.0)
    sampler = mc.FitSampler(true_ship, x0, rep, seed=seed)
    drawn = sampler.draw(0, samples)
    batch = sampler.ship.replace(**{k[6:]: v for k, v in drawn.items()})
    m = turning_metrics(batch)
    return {k: (float(np.percentile(v, 2.5)), float(np.percentile(v, 97.5)), int(np.isfinite(v).sum()))
            for k, v in m.items()}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--samples", type=int, default=400)
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--free", default="N_r,N_v,Y_r,Y_v")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "mc_coverage.json"))
    args = ap.parse_args()
    t_start = time.perf_counter()
    true = jaxship.load_ship("sr108")
    free = args.free.split(",")
    truth = {k: float(v) for k, v in turning_metrics(true).items()}
    logs = [read_trial(ROOT / "datasets" / "sr108" / f"{n}.csv").subset(t_max=args.duration)
            for n in ("zigzag_20_20", "prbs_15")]
    base = idf.OutputError(true, logs, free=free, dt=0.5)
    z_true = base.z0()
    names = base.params.names

    # 1. the shipped logs themselves
    rng = np.random.default_rng(99)
    res = idf.fit(base, method="lm", z0=rng.uniform(-0.1, 0.1, len(names)), progress=False, max_iter=50)
    shipped_band = band_of(true, report_of(base, res), 0, args.samples)
    shipped = {k: {"band95": [lo, hi], "true": truth[k], "covers": bool(lo <= truth[k] <= hi)}
               for k, (lo, hi, _) in shipped_band.items()}
    print("shipped logs:", json.dumps(shipped), flush=True)

    # 2. synthetic refits
    covers = {k: [] for k in METRICS}
    widths = {k: [] for k in METRICS}
    statuses = []
    for seed in range(args.seeds):
        rng = np.random.default_rng(2000 + seed)
        p = base.with_data(base.synthetic_logs(z_true, rng))
        res = idf.fit(p, method="lm", z0=rng.uniform(-0.1, 0.1, len(names)), progress=False, max_iter=50)
        statuses.append(res.status)
        band = band_of(true, report_of(p, res), seed, args.samples)
        for k, (lo, hi, _n) in band.items():
            covers[k].append(bool(lo <= truth[k] <= hi))
            widths[k].append(hi - lo)
        print(f"seed {seed}: {res.status}, " + ", ".join(f"{k} {'in' if covers[k][-1] else 'OUT'}" for k in METRICS),
              flush=True)
    cov = {k: float(np.mean(v)) for k, v in covers.items()}
    out = {
        "command": "benchmarks/mc_coverage.py " + " ".join(sys.argv[1:]),
        "cpu_count": os.cpu_count(), "seeds": args.seeds, "samples_per_band": args.samples,
        "free": names, "logs": [lg.name for lg in logs], "log_duration_s": args.duration, "fit_dt_s": 0.5,
        "manoeuvre": {"kind": "turning", "rudder_deg": RUDDER, "u0_m_s": 8.0, "rpm": 80.0, "dt_s": DT,
                      "duration_s": DURATION},
        "true_metrics": truth, "shipped_logs": shipped,
        "coverage95": cov, "coverage95_all_metrics": float(np.mean([c for v in covers.values() for c in v])),
        "band95_width_median": {k: float(np.median(v)) for k, v in widths.items()},
        "fit_status": {s: statuses.count(s) for s in set(statuses)},
        "elapsed_s": time.perf_counter() - t_start,
    }
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: v for k, v in out.items() if k not in ("true_metrics",)}, indent=1))


if __name__ == "__main__":
    main()
