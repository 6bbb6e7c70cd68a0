"""Noisy synthetic fits vs the Cramer-Rao bound, over many noise seeds.

    .venv/bin/python benchmarks/fit_coverage.py [--seeds 50] [--duration 300] [--free hull]

Layout: the shipped zigzag 20/20 and pseudo-random-rudder logs (first
--duration s, 1 Hz, all ten channels), simulated at dt 0.5 s. For each seed,
measurements = the model's prediction at the true sr108 coefficients + white
Gaussian noise of the declared sigmas; the fit starts +-30% off (seeded) and
runs Levenberg-Marquardt. Reported per well-identified coefficient (relative
CRLB < 10%): RMS error / CRLB, and the fraction of 95% intervals (from the
Fisher information at each optimum) covering the truth.
Writes benchmarks/results/fit_coverage.json.
"""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import identification as idf  # noqa: E402
import jaxship  # noqa: E402
from identification.trials import read_trial  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--free", default="hull")
    ap.add_argument("--dt", type=float, default=0.5)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "fit_coverage.json"))
    args = ap.parse_args()
    true = jaxship.load_ship("sr108")
    logs = [read_trial(ROOT / "datasets" / "sr108" / f"{n}.csv").subset(t_max=args.duration)
            for n in ("zigzag_20_20", "prbs_15")]
    base = idf.OutputError(true, logs, free=args.free, dt=args.dt)
    names = base.params.names
    tru = np.array([float(true.params[n]) for n in names])
    z_true = base.z0()
    bound = idf.analyse(base, z_true, data_only=True)
    well = [i for i, n in enumerate(names) if bound.rel_se[i] < 0.10 and tru[i] != 0]
    errs, cover, iters, times = [], [], [], []
    for seed in range(args.seeds):
        rng = np.random.default_rng(1000 + seed)
        p = base.with_data(base.synthetic_logs(z_true, rng))
        z0 = rng.uniform(-0.3, 0.3, len(names))   # start +-30% off the truth
        t0 = time.perf_counter()
        res = idf.fit(p, method="lm", z0=z0, progress=False, max_iter=100)
        times.append(time.perf_counter() - t0)
        a = idf.analyse(p, res.z)
        lo, hi = a.interval()
        est = np.array([res.values[n] for n in names])
        errs.append(est - tru)
        cover.append((lo <= tru) & (tru <= hi))
        iters.append(res.iterations)
        print(f"seed {seed}: {res.status} in {res.iterations} it, {times[-1]:.2f} s", flush=True)
    errs, cover = np.array(errs), np.array(cover)
    rms = np.sqrt(np.mean(errs**2, axis=0))
    ratio = rms / bound.se
    per = {names[i]: {"true": float(tru[i]), "crlb_rel": float(bound.rel_se[i]), "rms_rel": float(rms[i] / abs(tru[i])),
                      "rms_over_crlb": float(ratio[i]), "coverage95": float(np.mean(cover[:, i]))} for i in well}
    out = {
        "command": "benchmarks/fit_coverage.py " + " ".join(sys.argv[1:]),
        "seeds": args.seeds, "logs": [l.name for l in logs], "duration_s": args.duration, "dt": args.dt,
        "free": names, "well_identified": [names[i] for i in well],
        "poorly_identified": [n for i, n in enumerate(names) if i not in well],
        "max_rms_over_crlb": float(np.max(ratio[well])), "median_rms_over_crlb": float(np.median(ratio[well])),
        "coverage95_overall": float(np.mean(cover[:, well])),
        "iterations_median": float(np.median(iters)), "fit_seconds_median": float(np.median(times)),
        "per_coefficient": per,
    }
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: v for k, v in out.items() if k != "per_coefficient"}, indent=1))


if __name__ == "__main__":
    main()
