"""Output error against filter error on logs with unmodelled forcing (issue 22,
"process noise, synthetic"): per model family, logs generated WITH wind gusts
and waves (jaxship.environment, in the generator only), fitted WITHOUT them,
by output error and by filter error (identification/filter_error.py), over
many seeds; the verdict, the whiteness of the residuals, the coverage of the
95% intervals of the free coefficients and their bias.

    python -m benchmarks.filter_error_study [--seeds 20] [--families sn,bj,mmg] [--duration 200]
        [--out benchmarks/results/filter_error_study.json]
    python -m benchmarks.filter_error_study --timing   # time per LM iteration, OE vs FE, README main job
    python -m benchmarks.filter_error_study --channels psi,r,u,phi   # the logs measure roll too

Each seed is a new environment realisation (gust and wave phases) and new
measurement noise. The fitted problems are compiled once per family (the
logs of every seed share one layout: with_data). The start is the truth
(coverage is a property of the estimator at its optimum; a start offset only
costs iterations), the initial state is given (the generator's), the rudder
commands are a +-10 deg square wave (the log carries them), the sigmas are
the injected ones.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

import identification  # noqa: F401  (float64)
import jax.numpy as jnp
import jaxship
from identification import adequacy, uncertainty
from identification.fit import fit as fit_problem
from identification.filter_error import DEFAULT_PROCESS_NOISE, FilterError, fit_wave_starts
from identification.losses import OutputError
from identification.trials import from_trajectory
from jaxship import atomic, environment
from jaxship.state import Control

ROOT = Path(__file__).resolve().parents[1]
DEG_TO_RAD = math.pi / 180.0
OUT = ROOT / "benchmarks" / "results" / "filter_error_study.json"
COMMAND = "python -m benchmarks.filter_error_study"
# family: (ship, free coefficients, approach (u m/s, n rpm))
FAMILIES = {
    "sn": ("sr108", ("Y_v", "N_v", "N_r"), (8.0, 80.0)),
    "bj": ("sr108-bj", ("Y_v", "N_v", "N_r"), None),
    "mmg": ("kvlcc2-mmg", ("Y_v", "N_v", "N_r"), None),
}
SIGMAS = {"psi": 0.1 * DEG_TO_RAD, "r": 0.02 * DEG_TO_RAD, "u": 0.02}
# channels a logger may add (--channels): roll from a motion sensor, roll rate from its gyro
MORE_SIGMAS = {"phi": 0.02 * DEG_TO_RAD, "p": 0.02 * DEG_TO_RAD, "v": 0.02}
WIND = (15.0, 45.0)         # mean speed m/s, from deg (NORSOK gusts on it)
SEA = (2.5, 8.0, 30.0)      # Hs m, Tp s, from deg (JONSWAP)
GEN_DT, FIT_DT, SAMPLE_DT = 0.1, 1.0, 1.0
# the filter-error problem's options (FilterError keywords), set by main from --disturbance / --linearisation
FE_OPTIONS = {}
# filter error's starting wave periods (s; --wave-period-starts): a multi-start, the best likelihood kept
WAVE_STARTS = ()


def env_tag():
    """The environment in the log cache's file names (a changed environment is not served stale logs)."""
    w = "calm" if WIND is None else "{:g}-{:g}".format(*WIND)
    sea = "flat" if SEA is None else "{:g}-{:g}-{:g}".format(*SEA)
    return f"w{w}_s{sea}" + ("" if tuple(SIGMAS) == ("psi", "r", "u") else "_" + "-".join(SIGMAS))


def approach(ship, given):
    if given is not None:
        return given
    P = ship.params
    if "U_norm" in P:
        return float(P["U_norm"]), float(P["n_norm"])
    return 8.0, 80.0


_ROLLOUTS = {}


def _rollout(ship, steps):
    """jaxship.simulate in an environment, jitted once per ship and length (the environment is an
    argument: every seed reuses the compilation)."""
    import jax

    key = (ship.name, steps)
    if key not in _ROLLOUTS:
        def run(x0, rudder, n0, env):
            return jaxship.simulate(ship, x0, Control(rudder, jnp.full(steps, n0)), dt=GEN_DT, steps=steps, env=env,
                                    check=False)
        _ROLLOUTS[key] = jax.jit(run)
    return _ROLLOUTS[key]


def generate(ship, seed, duration, approach_point):
    """A log of `ship` in gusts and waves (seeded), sampled at SAMPLE_DT with SIGMAS noise."""
    u0, n0 = approach_point
    steps = int(round(duration / GEN_DT))
    t = np.arange(steps) * GEN_DT
    rudder = np.where((t // 40.0) % 2 == 0, 10.0, -10.0) * DEG_TO_RAD
    rudder[t < 10.0] = 0.0
    env = environment.from_options(wind=WIND, sea=SEA, seed=seed, gusts=True)
    x0 = ship.initial_state(u=u0, n=n0)
    traj = _rollout(ship, steps)(x0, jnp.asarray(rudder), n0, env)
    every = int(round(SAMPLE_DT / GEN_DT))
    init = {f: float(getattr(x0, f)) for f in ("u", "v", "r", "p", "phi", "psi", "x", "y")}
    return from_trajectory(traj, tuple(SIGMAS), every=every, sigmas=SIGMAS, seed=10_000 + seed,
                           meta={"name": f"seed{seed}", "initial_state": init})


def summarise(problem, res, truth, names):
    """Verdict, whiteness, coverage and errors of one fit; with the model-based
    se (the CRLB: uncertainty.analyse), the sandwich se (uncertainty.sandwich_se,
    lag 0 and Newey-West lags) and their coverage."""
    ident = uncertainty.analyse(problem, res.z)
    ad = adequacy.assess(problem, res.z)
    J = np.asarray(problem.compiled()[1](jnp.asarray(res.z))[0])
    robust = {"sandwich": uncertainty.sandwich_se(problem, res.z, J=J, lags=0)[0],
              "hac": uncertainty.sandwich_se(problem, res.z, J=J, lags=None)[0]}
    est = res.values
    rows = {}
    for k, n in enumerate(names):
        tv = float(truth.params[n])
        se = float(ident.se[k])
        rows[n] = {"estimate": est[n], "true": tv, "se": se, "error_over_se": (est[n] - tv) / se,
                   "covered": bool(abs(est[n] - tv) <= 1.959964 * se)}
        for kind, ses in robust.items():
            rows[n][f"se_{kind}"] = float(ses[k])
            rows[n][f"covered_{kind}"] = bool(abs(est[n] - tv) <= 1.959964 * float(ses[k]))
    white = all(r["white"] for ch in ad["channels"].values() for r in ch.values())
    return {"verdict": ad["verdict"], "white": bool(white), "reduced_chi2": ad["reduced_chi2"],
            "status": res.status, "iterations": res.iterations, "fit_s": res.elapsed,
            "ljung_box_p": {c: r["ljung_box_p"] for ch in ad["channels"].values() for c, r in ch.items()},
            "coefficients": rows}


def cached(folder, name, make):
    """make() (a TrialLog), kept as folder/name.csv + .json (the trial format) when a folder is given:
    a rerun reads it back instead of generating it."""
    from identification.trials import read_trial, write_trial

    if folder is None:
        return make()
    path = Path(folder) / f"{name}.csv"
    if path.is_file():
        return read_trial(path)
    log = make()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_trial(log, path)
    return read_trial(path)      # the same values a rerun reads


def run_family(key, seeds, duration, max_iter, echo=lambda *a: print(*a, flush=True), partial=None, cache=None):
    name, free, ap = FAMILIES[key]
    truth = jaxship.load_ship(name)
    ap = approach(truth, ap)
    t0 = time.perf_counter()
    logs = [cached(cache, f"{key}_{s}_{duration:g}_{env_tag()}", lambda s=s: generate(truth, s, duration, ap))
            for s in range(seeds)]
    gen_s = time.perf_counter() - t0
    oe = OutputError(truth, [logs[0]], free=list(free), dt=FIT_DT)
    fe = FilterError(oe, **FE_OPTIONS)
    out = {"ship": name, "model": truth.model.NAME, "free": list(free), "seeds": seeds, "generate_s": gen_s,
           "output_error": [], "filter_error": []}
    for s, lg in enumerate(logs):
        for kind, base in (("output_error", oe), ("filter_error", fe)):
            problem = base.with_data([lg])
            try:
                if kind == "filter_error" and WAVE_STARTS and problem.n_waves:
                    res = fit_wave_starts(problem, WAVE_STARTS, max_iter=max_iter, progress=False)
                else:
                    res = fit_problem(problem, max_iter=max_iter, progress=False)
                row = summarise(problem, res, truth, free)
            except Exception as exc:  # noqa: BLE001 (a failed fit is a result of the study, recorded)
                row = {"verdict": "failed", "white": False, "error": repr(exc)[:300], "coefficients": {},
                       "iterations": 0, "fit_s": 0.0}
                res = None
            if kind == "filter_error" and res is not None:
                row["process_noise"] = problem.intensities(res.z)
                if problem.n_disturbance:
                    row["disturbance_intensity"] = problem.disturbance_intensities(res.z)
                if problem.n_waves:
                    row["wave_intensity"] = problem.wave_intensities(res.z)
                    row["wave_period_s"] = 2 * math.pi / problem.wave_frequency(res.z)
                    if WAVE_STARTS:
                        row["wave_starts"] = res.message
            out[kind].append(row)
        out["seeds_run"] = s + 1
        out["summary"] = {k: table_row(out[k]) for k in ("output_error", "filter_error")}
        if partial is not None:
            partial(out)
        echo(f"{key} seed {s} ({time.perf_counter() - t0:.0f} s): OE {out['output_error'][-1]['verdict']} "
             f"FE {out['filter_error'][-1]['verdict']} ({out['filter_error'][-1]['iterations']} it)")
    out["total_s"] = time.perf_counter() - t0
    out["summary"] = {k: table_row(out[k]) for k in ("output_error", "filter_error")}
    return out


def table_row(rows):
    cov = [c["covered"] for r in rows for c in r["coefficients"].values()]
    err = np.array([c["error_over_se"] for r in rows for c in r["coefficients"].values()])
    by_coef = {}
    for r in rows:
        for n, c in r["coefficients"].items():
            by_coef.setdefault(n, []).append(c["error_over_se"])
    return {"fits": len(rows), "adequate_frac": float(np.mean([r["verdict"] == "adequate" for r in rows])),
            "inadequate_frac": float(np.mean([r["verdict"] == "inadequate" for r in rows])),
            "white_frac": float(np.mean([r["white"] for r in rows])),
            "coverage_95": float(np.mean(cov)), "intervals": len(cov),
            **{f"coverage_95_{k}": float(np.mean([c[f"covered_{k}"] for r in rows for c in r["coefficients"].values()
                                                  if f"covered_{k}" in c] or [float("nan")]))
               for k in ("sandwich", "hac")},
            "mean_error_over_se": {n: float(np.mean(v)) for n, v in by_coef.items()},
            "rms_error_over_se": float(np.sqrt(np.mean(err**2))),
            "failed": int(sum(r["verdict"] == "failed" for r in rows)),
            "median_iterations": float(np.median([r["iterations"] for r in rows])),
            "median_fit_s": float(np.median([r["fit_s"] for r in rows]))}


MARIN_FREE = ("Y_v", "Y_r", "N_v", "N_r", "l_R")


def marin(every=4, max_iter=30, train=("zz_10",), free=MARIN_FREE, losses=("output-error", "filter-error"),
          fe_options=None):
    """kvlcc2-mmg fitted to MARIN zigzags (JAXSHIP_KVLCC2_DIR) by output error and by filter error, with
    datasets/fit_kvlcc2_mmg.py's start, priors (relative, sd PRIOR_SD) and dt, a short free set (CPU),
    on the training log thinned to every `every`-th sample (the same data for both); the other zigzags
    predicted (identification.validation, logged rudder, full rate). fe_options: more
    workflow.Options for the filter-error fit (disturbance, sigmas, waves, ...)."""
    from datasets import fit_kvlcc2_mmg as mm, kvlcc2_data
    from identification import validation, workflow
    from identification.trials import TrialLog

    def thin(lg):
        # the measured channels thinned; the prescribed rudder and shaft speed kept at the full rate
        fine = {k: (np.asarray(lg.t), np.asarray(lg.columns[k])) for k in ("delta", "n") if k in lg.columns}
        return TrialLog(lg.t[::every], {k: np.asarray(v)[::every] for k, v in lg.columns.items()}, dict(lg.meta),
                        lg.path, {**fine, **dict(getattr(lg, "fine_inputs", {}))})

    d = kvlcc2_data.data_dir(None)
    test = [k for k in mm.ZIGZAGS if k not in train]
    train_logs, test_logs = mm.read_logs(d, list(train)), mm.read_logs(d, test)
    pub, start, info = mm.start_ship(d, train_logs)
    fit_logs = [thin(lg) for lg in train_logs]
    out = {"train": list(train), "held_out": test, "every": every,
           "sample_interval_s": float(np.median(np.diff(fit_logs[0].t))), "free": list(free)}
    out["filter_error_options"] = dict(fe_options or {})
    for loss in losses:
        t0 = time.perf_counter()
        more = dict(fe_options or {}) if loss == "filter-error" else {}
        res = workflow.run(start, fit_logs, [], workflow.Options(
            free=list(free), priors="relative", prior_sd=mm.PRIOR_SD, threshold=0.1, dt=0.5,
            max_iter=max_iter, tol=1e-7, progress=False, loss=loss, **more))
        row = {"status": res.status, "iterations": res.result.iterations, "wall_s": time.perf_counter() - t0,
               "verdict": res.report["verdict"], "reduced_chi2": res.report["adequacy"]["reduced_chi2"],
               "non_white": res.report["adequacy"]["non_white"],
               "values": {n: float(res.ship.params[n]) for n in res.free},
               "predicted": validation.validate(res.ship, test_logs),
               "fitted": validation.validate(res.ship, train_logs)}
        if loss == "filter-error":
            row["process_noise"] = res.report["process_noise"]
            row["sigmas_used"] = res.report.get("sigmas_used")
        out[loss] = row
        print(loss, json.dumps({k: row[k] for k in ("status", "iterations", "wall_s", "verdict", "reduced_chi2")}),
              flush=True)
    return out


def markdown_table(result):
    """The docs table (docs/identification.md, "Which loss") from a study JSON: coverage by the
    model-based se (the CRLB), and, where the JSON has them, by the sandwich se (lag 0, Newey-West lags)."""
    names = {"sn": "Son & Nomoto (sr108)", "bj": "Blanke & Jensen (sr108-bj)", "mmg": "MMG (kvlcc2-mmg)"}
    robust = any("coverage_95_sandwich" in fam["summary"]["filter_error"] for fam in result["families"].values())
    extra = " 95% coverage, sandwich se (HAC) |" if robust else ""
    lines = ["| family | loss | seeds | adequate | innovations/residuals white | 95% coverage |" + extra
             + " mean (estimate - true) / se per coefficient | median iterations |",
             "|---|---|---|---|---|---|" + ("---|" if robust else "") + "---|---|"]
    for key, fam in result["families"].items():
        for kind, label in (("output_error", "output error"), ("filter_error", "filter error")):
            t = fam["summary"][kind]
            bias = ", ".join(f"{n} {v:+.2f}" for n, v in t["mean_error_over_se"].items())
            rob = ""
            if robust:
                rob = (f" {t['coverage_95_sandwich']:.0%} ({t['coverage_95_hac']:.0%}) |"
                       if "coverage_95_sandwich" in t else " - |")
            lines.append(f"| {names.get(key, key)} | {label} | {t['fits']} | {t['adequate_frac']:.0%} | "
                         f"{t['white_frac']:.0%} | {t['coverage_95']:.0%} of {t['intervals']} |{rob} {bias} | "
                         f"{t['median_iterations']:g} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--families", default="sn,bj,mmg")
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--max-iter", type=int, default=40)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--table", action="store_true", help="print the docs table of --out's JSON")
    ap.add_argument("--disturbance", default="",
                    help="filter error: velocity fields with a disturbance state (random walk), e.g. u,v,r")
    ap.add_argument("--disturbance-time", type=float, default=None,
                    help="filter error: the disturbance states' Gauss-Markov time constant (s; default random walk)")
    ap.add_argument("--waves", default="",
                    help="filter error: velocity fields with a wave state (shaping filter, fitted intensity and "
                         "frequency), e.g. v,r")
    ap.add_argument("--wave-period", type=float, default=6.0,
                    help="filter error: the wave states' starting period (s; the encounter period, fitted)")
    ap.add_argument("--wave-period-starts", default="",
                    help="filter error: a multi-start over the wave states' period, e.g. 3,5,8 (s): one fit from "
                         "each (identification.filter_error.fit_wave_starts), the best likelihood kept; each must "
                         "lie within --wave-period x exp(+-1.5)")
    ap.add_argument("--linearisation", default="step", help="filter error's linearisation (step or continuous)")
    ap.add_argument("--wind", default=None, help="mean wind SPEED,FROM_DEG (m/s, deg; NORSOK gusts on it), or none")
    ap.add_argument("--sea", default=None, help="HS,TP,FROM_DEG (m, s, deg; JONSWAP), or none")
    ap.add_argument("--channels", default="psi,r,u",
                    help="measured channels of the generated logs (default psi,r,u; phi, p, v may be added: "
                         f"sigmas {dict((k, round(v, 6)) for k, v in MORE_SIGMAS.items())} SI)")
    ap.add_argument("--cache", default=None, help="folder for the generated logs (the trial format, CSV + JSON; a rerun reuses them)")
    ap.add_argument("--timing", action="store_true",
                    help="only the time per LM iteration, output error vs filter error, on the README main job "
                         "(writes benchmarks/results/loss_iteration_timing.json)")
    ap.add_argument("--merge", nargs="+", default=None,
                    help="merge the JSONs of runs of single families (run in parallel) into --out")
    ap.add_argument("--marin", action="store_true",
                    help="the real-data case: kvlcc2-mmg on the MARIN zigzags (JAXSHIP_KVLCC2_DIR), output error "
                         "vs filter error (writes --marin-out); --disturbance, --sigmas and --linearisation apply to its filter-error fit")
    ap.add_argument("--marin-losses", default="output-error,filter-error",
                    help="--marin: the losses to fit (comma list; default output-error,filter-error)")
    ap.add_argument("--marin-out", default=str(ROOT / "benchmarks" / "results" / "filter_error_marin.json"),
                    help="--marin: the result JSON (default benchmarks/results/filter_error_marin.json)")
    ap.add_argument("--sigmas", default=None,
                    help="--marin: the filter-error fit's sigmas (auto, log or estimate: workflow.Options.sigmas)")
    args = ap.parse_args(argv)
    if args.marin:
        fe_opts = {}
        if args.disturbance:
            fe_opts["disturbance"] = args.disturbance
        if args.sigmas:
            fe_opts["sigmas"] = args.sigmas
        if args.linearisation != "step":
            fe_opts["linearisation"] = args.linearisation
        losses = tuple(x.strip() for x in args.marin_losses.split(",") if x.strip())
        res = {"command": COMMAND + " " + " ".join(argv if argv is not None else sys.argv[1:]),
               **marin(losses=losses, fe_options=fe_opts)}
        path = Path(args.marin_out)
        atomic.write_text(path, json.dumps(res, indent=1, default=float) + "\n")
        print(f"wrote {path}")
        return res
    if args.table:
        print(markdown_table(json.loads(Path(args.out).read_text())))
        return None
    if args.merge:
        parts = [json.loads(Path(p).read_text()) for p in args.merge]
        merged = {**parts[0], "families": {}, "runs": [p["command"] for p in parts]}
        for p in parts:
            merged["families"].update(p["families"])
        merged["command"] = " ; ".join(merged["runs"])
        atomic.write_text(args.out, json.dumps(merged, indent=1, default=float) + "\n")
        print(json.dumps({k: v["summary"] for k, v in merged["families"].items()}, indent=1, default=float))
        return merged
    if args.timing:
        res = {"command": COMMAND + " --timing", **iteration_timing()}
        path = ROOT / "benchmarks" / "results" / "loss_iteration_timing.json"
        atomic.write_text(path, json.dumps(res, indent=1) + "\n")
        print(json.dumps(res, indent=1))
        return res
    keys = [k.strip() for k in args.families.split(",") if k.strip()]
    global WIND, SEA, SIGMAS, WAVE_STARTS
    WAVE_STARTS = tuple(float(v) for v in args.wave_period_starts.split(",") if v.strip())
    chans = [c.strip() for c in args.channels.split(",") if c.strip()]
    known = {**SIGMAS, **MORE_SIGMAS}
    bad = [c for c in chans if c not in known]
    if bad:
        ap.error(f"--channels {','.join(bad)}: choose among {','.join(known)}")
    SIGMAS = {c: known[c] for c in chans}
    if args.wind:
        WIND = None if args.wind == "none" else tuple(float(v) for v in args.wind.split(","))
    if args.sea:
        SEA = None if args.sea == "none" else tuple(float(v) for v in args.sea.split(","))
    dist = tuple(f.strip() for f in args.disturbance.split(",") if f.strip())
    FE_OPTIONS.clear()
    wv = tuple(f.strip() for f in args.waves.split(",") if f.strip())
    FE_OPTIONS.update(linearisation=args.linearisation, disturbance=dist, disturbance_time=args.disturbance_time,
                      waves=wv, wave_period=args.wave_period)
    result = {"command": COMMAND + " " + " ".join(argv if argv is not None else sys.argv[1:]),
              "environment": {"wind_m_s_from_deg": WIND, "gusts": "NORSOK", "sea_Hs_Tp_from": SEA},
              "filter_error_options": {"process_noise": list(DEFAULT_PROCESS_NOISE),
                                       "disturbance": list(dist), "disturbance_time_s": args.disturbance_time,
                                       "disturbance_model": "random walk" if args.disturbance_time is None
                                       else "first-order Gauss-Markov", "waves": list(wv),
                                       "wave_period_start_s": args.wave_period if wv else None,
                                       "wave_period_starts_s": list(WAVE_STARTS) or None,
                                       "linearisation": args.linearisation},
              "sigmas": SIGMAS, "duration_s": args.duration, "fit_dt": FIT_DT, "sample_dt": SAMPLE_DT,
              "families": {}}
    def partial(k):
        def write(fam):
            result["families"][k] = fam
            atomic.write_text(args.out, json.dumps(result, indent=1, default=float) + "\n")
        return write

    for k in keys:
        result["families"][k] = run_family(k, args.seeds, args.duration, args.max_iter, partial=partial(k),
                                           cache=args.cache)
        atomic.write_text(args.out, json.dumps(result, indent=1, default=float) + "\n")
        print(json.dumps({k: result["families"][k]["summary"]}, indent=1, default=float), flush=True)
    print(f"wrote {args.out}")
    return result



def iteration_timing(reps=3):
    """Time per LM iteration (one jacobian and one residual evaluation, after
    compilation) of output error and filter error on the README main job's
    problem (sr108, the four shipped logs, hull free less the redundant terms,
    start +-30% seed 0, dt 0.5, initial states as workflow.run sets them), in
    the same process. benchmarks/suite.py's "losses" section."""
    from identification import workflow
    from identification.trials import read_trial
    from jaxship.cli.fit import default_logs

    ship = jaxship.load_ship("sr108")
    opts = workflow.Options(free="hull", start_offset=0.3, dt=0.5)
    free, _ = workflow.free_set(ship, opts)
    start = workflow.perturbed_start(ship, free, opts.start_offset, opts.seed)
    logs, _ = workflow._choose_inputs([read_trial(p) for p in default_logs()], opts, start, [], [])
    oe = OutputError(start, logs, free=free, dt=opts.dt, estimate_initial="auto")
    out = {"problem": f"sr108, {len(logs)} shipped logs, {len(free)} hull coefficients, dt {opts.dt}",
           "load_average_start": list(os.getloadavg())}
    for name, problem in (("output_error", oe), ("filter_error", FilterError(oe))):
        res, jac = problem.compiled()
        z = jnp.asarray(problem.z0())
        t0 = time.perf_counter()
        jac(z)[0].block_until_ready()
        res(z).block_until_ready()
        first = time.perf_counter() - t0
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            jac(z)[0].block_until_ready()
            res(z).block_until_ready()
            times.append(time.perf_counter() - t0)
        out[name] = {"size_z": int(problem.size), "rows": int(problem.n_data),
                     "compile_plus_first_s": first, "per_iteration_s": float(np.median(times)),
                     "per_iteration_all_s": times}
    out["ratio_filter_over_output"] = out["filter_error"]["per_iteration_s"] / out["output_error"]["per_iteration_s"]
    out["load_average_end"] = list(os.getloadavg())
    return out


if __name__ == "__main__":
    main()
