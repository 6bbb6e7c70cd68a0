"""Unknown sensor noise: output-error fits with every channel's sigma
estimated (identification.noise, the relaxation), over noise seeds.

    python -m benchmarks.sigma_estimation_study [--seeds 20] [--duration 300] [--free hull]

Layout: the shipped zigzag 20/20 and pseudo-random-rudder SR108 logs (first
--duration s, 1 Hz, all ten channels; their rudder commands switch on the
sample grid), simulated at dt 0.5 s. Per seed: measurements = the model's
prediction at the sr108 file's coefficients + white Gaussian noise of the
logs' declared sigmas (the truth); the sigmas are then withheld: the fit
starts from the importer's high-pass guess of each channel's noise
(noise.with_starting_sigmas does the same for a log without sigmas) and
the coefficients start +-30% off (seeded). noise.relax (the loop `jaxship
fit --sigmas estimate` runs) fits and re-estimates the sigmas until they
settle. Reported: estimated / true sigma per channel, the adequacy verdict,
the coverage of the 95% intervals of the well-identified coefficients
(relative CRLB < 10%), iterations and rounds.

One more fit runs through the command line, as a user would: the seed-0
logs written as jaxship CSV with sidecars that carry no sigmas, then
`jaxship fit sr108 LOGS --sigmas estimate --start-offset 0.3 --free hull`.

Writes benchmarks/results/sigma_estimation.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

import identification as idf  # noqa: E402  (float64)
import jaxship  # noqa: E402
from identification import adequacy, noise  # noqa: E402
from identification.trials import read_trial, write_trial  # noqa: E402
from identification.trials.importer import estimate_sigma  # noqa: E402
from jaxship import atomic  # noqa: E402

LOGS = ("zigzag_20_20", "prbs_15")


def withheld(logs):
    """Copies of the logs with no sigmas in their metadata."""
    from identification.trials import TrialLog
    out = []
    for lg in logs:
        meta = {k: v for k, v in lg.meta.items() if k != "sigmas"}
        out.append(TrialLog(lg.t, lg.columns, meta, lg.path, dict(lg.fine_inputs)))
    return out


def run_seed(base, z_true, names, truth_sigmas, well, seed, max_iter):
    rng = np.random.default_rng(3000 + seed)
    logs = base.synthetic_logs(z_true, rng)
    start = [{c: estimate_sigma(lg.columns[c]) for c in lg.channels} for lg in logs]
    problem = base.with_data(logs).with_sigmas(start)
    plan = [list(lg.channels) for lg in logs]
    z0 = rng.uniform(-0.3, 0.3, base.size)
    t0 = time.perf_counter()
    res = noise.relax(problem, lambda pr, z, budget: idf.fit(pr, method="lm", z0=z, max_iter=budget, progress=False),
                      z0, plan, max_iter=max_iter)
    seconds = time.perf_counter() - t0
    est = res.problem.sigma_estimation["estimated"]
    ratio = {}
    for key, v in est.items():
        ratio.setdefault(key.split(":", 1)[1], v / truth_sigmas[key.split(":", 1)[1]])
    start_ratio = {c: start[0][c] / truth_sigmas[c] for c in start[0]}
    ad = adequacy.assess(res.problem, res.z)
    a = idf.analyse(res.problem, res.z)
    lo, hi = a.interval()
    est_theta = np.array([res.values[n] for n in names])
    tru = np.array([float(base.params.ship.params[n]) for n in names])
    cover = [bool(lo[i] <= tru[i] <= hi[i]) for i in well]
    return {"seed": seed, "status": res.status, "iterations": res.iterations,
            "rounds": len(res.problem.sigma_estimation["rounds"]), "settled": res.problem.sigma_estimation["settled"],
            "seconds": seconds, "sigma_over_true": ratio, "start_sigma_over_true": start_ratio,
            "verdict": ad["verdict"], "reduced_chi2": ad["reduced_chi2"], "non_white": ad["non_white"],
            "covered": int(sum(cover)), "intervals": len(cover),
            "max_error_over_se": float(np.max(np.abs(est_theta - tru)[well] / np.asarray(a.se)[well]))}


def cli_run(base, z_true, free, duration, dt):
    """The seed-0 logs as files without sigmas, fitted by `jaxship fit --sigmas estimate`."""
    from jaxship.cli import main
    rng = np.random.default_rng(3000)
    logs = withheld(base.synthetic_logs(z_true, rng))
    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for lg, name in zip(logs, LOGS):
            lg.meta["name"] = name
            path = Path(tmp) / f"{name}.csv"
            write_trial(lg, path)
            side = json.loads(path.with_suffix(".json").read_text())
            assert not side.get("sigmas"), "the sidecar must not carry sigmas"
            paths.append(str(path))
        report = Path(tmp) / "report.json"
        argv = ["fit", "sr108", *paths, "--sigmas", "estimate", "--start-offset", "0.3", "--free", free,
                "--dt", str(dt), "--no-progress", "--report", str(report)]
        t0 = time.perf_counter()
        status = main(argv)
        wall = time.perf_counter() - t0
        rep = json.loads(report.read_text())
    truth = {c: v for c, v in base.logs[0].meta["sigmas"].items()}
    sig = rep["sigmas"]["logs"][LOGS[0]]
    covered = [c["ci_covers_true"] for c in rep["coefficients"].values() if c["identified"]]
    return {"command": "jaxship " + " ".join(argv[:1] + ["sr108", "<zigzag_20_20.csv>", "<prbs_15.csv>"] + argv[4:-2]),
            "exit_status": status, "wall_s": wall, "verdict": rep["verdict"], "status": rep["status"],
            "iterations": rep["iterations"], "reduced_chi2": rep["adequacy"]["reduced_chi2"],
            "sigma_over_true": {c: r["sigma"] / truth[c] for c, r in sig.items()},
            "sources": sorted({r["source"] for r in sig.values()}),
            "identified": len(covered), "identified_covered": int(sum(covered)),
            "relaxation_rounds": len(rep["sigmas"]["estimation"]["rounds"])}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--duration", type=float, default=300.0)
    ap.add_argument("--free", default="hull")
    ap.add_argument("--dt", type=float, default=0.5)
    ap.add_argument("--max-iter", type=int, default=100)
    ap.add_argument("--no-cli", action="store_true", help="skip the command-line run")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sigma_estimation.json"))
    args = ap.parse_args(argv)
    true = jaxship.load_ship("sr108")
    logs = [read_trial(ROOT / "datasets" / "sr108" / f"{n}.csv").subset(t_max=args.duration) for n in LOGS]
    base = idf.OutputError(true, logs, free=args.free, dt=args.dt)
    names = base.params.names
    z_true = base.z0()
    bound = idf.analyse(base, z_true, data_only=True)
    tru = np.array([float(true.params[n]) for n in names])
    well = [i for i, n in enumerate(names) if bound.rel_se[i] < 0.10 and tru[i] != 0]
    truth_sigmas = dict(logs[0].meta["sigmas"])
    t0 = time.perf_counter()
    rows = []
    for seed in range(args.seeds):
        row = run_seed(base, z_true, names, truth_sigmas, well, seed, args.max_iter)
        rows.append(row)
        print(f"seed {seed}: {row['verdict']}, {row['iterations']} iterations in {row['rounds']} rounds, "
              f"sigma/true {min(row['sigma_over_true'].values()):.3f}-{max(row['sigma_over_true'].values()):.3f}, "
              f"covered {row['covered']}/{row['intervals']}", flush=True)
    channels = sorted(rows[0]["sigma_over_true"])
    ratios = {c: [r["sigma_over_true"][c] for r in rows] for c in channels}
    covered = sum(r["covered"] for r in rows)
    total = sum(r["intervals"] for r in rows)
    out = {
        "command": "python -m benchmarks.sigma_estimation_study "
                   + " ".join(argv if argv is not None else sys.argv[1:]),
        "seeds": args.seeds, "logs": list(LOGS), "duration_s": args.duration, "dt": args.dt,
        "free": names, "well_identified": [names[i] for i in well],
        "truth_sigmas": truth_sigmas,
        "sigma_over_true": {c: {"min": min(v), "median": float(np.median(v)), "max": max(v)}
                            for c, v in ratios.items()},
        "max_sigma_error": max(abs(x - 1.0) for v in ratios.values() for x in v),
        "start_sigma_over_true": {c: float(np.median([r["start_sigma_over_true"][c] for r in rows])) for c in channels},
        "verdicts": {v: sum(r["verdict"] == v for r in rows) for v in adequacy.VERDICTS},
        "coverage95": covered / max(total, 1), "intervals": total,
        "iterations_median": float(np.median([r["iterations"] for r in rows])),
        "rounds_median": float(np.median([r["rounds"] for r in rows])),
        "fit_seconds_median": float(np.median([r["seconds"] for r in rows])),
        "seconds_total": time.perf_counter() - t0,
        "per_seed": rows,
    }
    atomic.write_text(args.out, json.dumps(out, indent=1) + "\n")   # the seeds' results, before the CLI run
    if not args.no_cli:
        out["cli"] = cli_run(base, z_true, args.free, args.duration, args.dt)
        print("cli:", json.dumps(out["cli"]))
        atomic.write_text(args.out, json.dumps(out, indent=1) + "\n")
    print(f"coverage {out['coverage95']:.3f} of {total} intervals; verdicts {out['verdicts']}; "
          f"largest sigma error {100 * out['max_sigma_error']:.2f}%; wrote {args.out}")
    return out


if __name__ == "__main__":
    main()
