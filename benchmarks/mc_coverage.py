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

Also here, the throughput of one process against two jax.distributed
processes on this machine (the same turning circle from a fit report):

    .venv/bin/python benchmarks/mc_coverage.py --throughput REPORT.json [--n 4000] [--chunk 100]

runs it once in one process and once in two processes on 127.0.0.1 (each in
its own folder), checks that the two results are bit for bit
equal, and reports the end-to-end wall time and the steady rate (samples/s
after each process's first, compiling, chunk; summed over the processes).
Writes benchmarks/results/mc_processes.json.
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


_WORKER = """
import json, sys, time
t0 = time.perf_counter()
import jax
jax.config.update("jax_enable_x64", True)
from jaxship import montecarlo as mc
import jaxship
report, n, chunk, out_dir, port, pid, nproc = sys.argv[1:8]
if int(nproc) > 1:
    mc.distributed.initialize(f"127.0.0.1:{port}", int(nproc), int(pid))
t_init = time.perf_counter()
ship = jaxship.load_ship("sr108")
sampler = mc.FitSampler(ship, ship.initial_state(u=8.0, n=80.0), report, seed=0)
fn = mc.manoeuvre_metric("turning", sampler.ship, rudder=35.0, dt=0.5, duration=600.0)
stamps = []
res = mc.run(fn, sampler, n=int(n), chunk_size=int(chunk), out_dir=out_dir,
             on_chunk=lambda c, o: stamps.append(time.perf_counter()))
t_end = time.perf_counter()
print(json.dumps({"process": int(pid), "start_to_init_s": t_init - t0, "chunks": len(stamps),
                  "first_chunk_done_s": stamps[0] - t0 if stamps else None, "last_chunk_done_s": stamps[-1] - t0 if stamps else None,
                  "end_s": t_end - t0, "steady_samples_per_s": (len(stamps) - 1) * int(chunk) / (stamps[-1] - stamps[0])
                  if len(stamps) > 1 else None}))
"""


def throughput(report, n, chunk):
    import socket
    import subprocess
    import tempfile

    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONPATH=str(ROOT))
    env.pop("XLA_FLAGS", None)
    out = {"command": "benchmarks/mc_coverage.py " + " ".join(sys.argv[1:]), "n": n, "chunk": chunk,
           "cpu_count": os.cpu_count(), "manoeuvre": "turning 35 deg, dt 0.5 s, 600 s, from the fit report"}
    with tempfile.TemporaryDirectory() as tmp:
        for nproc in (1, 2):
            with socket.socket() as s:
                s.bind(("127.0.0.1", 0))
                port = s.getsockname()[1]
            folder = Path(tmp) / f"p{nproc}"
            load = os.getloadavg()[0]
            t0 = time.perf_counter()
            procs = [subprocess.Popen([sys.executable, "-c", _WORKER, str(report), str(n), str(chunk), str(folder),
                                       str(port), str(i), str(nproc)], stdout=subprocess.PIPE, text=True, env=env)
                     for i in range(nproc)]
            rows = [json.loads(p.communicate()[0].strip().splitlines()[-1]) for p in procs]
            wall = time.perf_counter() - t0
            out[f"{nproc}_process"] = {"wall_s": wall, "load_average_at_start": load,
                                       "steady_samples_per_s_total": sum(r["steady_samples_per_s"] or 0 for r in rows),
                                       "samples_per_s_end_to_end": n / wall, "processes": rows}
            print(nproc, json.dumps(out[f"{nproc}_process"]), flush=True)
        same = True
        for c in range(-(-n // chunk)):
            with np.load(Path(tmp) / "p1" / f"chunk_{c:06d}.npz") as a, np.load(Path(tmp) / "p2" / f"chunk_{c:06d}.npz") as b:
                same &= all(a[k].tobytes() == b[k].tobytes() for k in a.files)
        out["bit_identical"] = bool(same)
    return out


def main():
    if "--throughput" in sys.argv:
        ap = argparse.ArgumentParser()
        ap.add_argument("--throughput", metavar="REPORT.json", required=True)
        ap.add_argument("--n", type=int, default=4000)
        ap.add_argument("--chunk", type=int, default=100)
        ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "mc_processes.json"))
        args = ap.parse_args()
        res = throughput(args.throughput, args.n, args.chunk)
        Path(args.out).write_text(json.dumps(res, indent=1) + "\n")
        print(json.dumps({k: v for k, v in res.items() if not k.endswith("process")}, indent=1))
        return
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
