"""Rerun the probe's commands of issue 25 (bad inputs and faults) against the
command line, each in its own process, and record what each gives.

    python -m benchmarks.probe_rerun            # writes benchmarks/results/probe_rerun.json

Every case states what must hold ("expect"): the exit status, a phrase of the
message, that no Python traceback or RuntimeWarning is printed, and for the
data-loss cases that the files are unchanged (or bit for bit what a clean run
gives). `ok` is whether it held. A few cases start a long command (a fit) and
stop it, by its process id, once the line under test has been printed.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "probe_rerun.json"
LOG = ROOT / "datasets" / "sr108" / "turning_35_stbd.csv"
MAP = ('time = "t"\n[columns]\npsi = "hdg [deg]"\ndelta = "rud [deg]"\nr = "rot [deg/s]"\n'
       '[constant_inputs]\nn_c = 80.0\n')


def rows(t, rud=None):
    rud = rud or [5.0] * len(t)
    return "t,hdg,rud,rot\n" + "".join(f"{a},{0.1 * i},{r},0.2\n" for i, (a, r) in enumerate(zip(t, rud)))


BAD_RAW = {
    "non_monotonic": rows([0, 1, 2, 1.5, 4, 5, 6, 7]),
    "duplicated": rows([0, 1, 2, 2, 4, 5, 6, 7]),
    "zone_mixed": "t,hdg,rud,rot\n" + "".join(f"2024-05-01T12:00:0{i}{'Z' if i != 2 else ''},{i},5,0.2\n"
                                               for i in range(7)),
    "nan_row": rows([0, 1, 2, "", 4, 5, 6, 7]),
    "one_row": rows([0]),
    "two_rows": rows([0, 1]),
    "degrees_as_rad": rows(list(range(40)), [30.0] * 40),
}


def run(cmd, cwd, timeout=300, stop_when=None, env=None):
    """(rc, stdout, stderr) of `python -m jaxship.cli CMD`; with stop_when, the process is
    stopped (SIGTERM to its own pid) once that phrase is on stderr, and rc is 'stopped'."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), JAXSHIP_NO_CACHE="1", **(env or {}))
    argv = [sys.executable, "-m", "jaxship.cli", *cmd]
    if stop_when is None:
        p = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
        return p.returncode, p.stdout, p.stderr
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    err, start = [], time.monotonic()
    for line in proc.stderr:
        err.append(line)
        if all(s in "".join(err) for s in stop_when) or time.monotonic() - start > timeout:
            break
    rc = proc.poll()
    if rc is None:
        os.kill(proc.pid, signal.SIGTERM)
        proc.wait(30)
        rc = "stopped"
    return rc, proc.stdout.read(), "".join(err)


def case(results, name, cmd, cwd, rc, needles=(), check=None, **kw):
    t0 = time.perf_counter()
    got_rc, out, err = run(cmd, cwd, **kw)
    text = out + err
    problems = []
    if got_rc != rc:
        problems.append(f"exit {got_rc}, expected {rc}")
    problems += [f"missing {n!r}" for n in needles if n not in text]
    if "Traceback (most recent call last)" in text:
        problems.append("a Python traceback")
    if "RuntimeWarning" in text:
        problems.append("a RuntimeWarning")
    if check is not None:
        problems += check()
    last = [ln for ln in err.strip().splitlines() if ln.strip()]
    results.append({"case": name, "command": "jaxship " + " ".join(cmd), "rc": got_rc, "ok": not problems,
                    "problems": problems, "message": last[-1][:300] if last else "",
                    "seconds": round(time.perf_counter() - t0, 2)})
    print(("ok   " if not problems else "FAIL ") + name + ("" if not problems else f": {problems}"), flush=True)


def fit_report(ship):
    import math

    import jaxship

    s = jaxship.load_ship(ship)
    names = ["N_r", "N_v"] if "N_r" in s.params else sorted(s.params)[:2]
    return {"ship": s.name, "model": s.model.NAME, "names": names, "covariance": [[1e-6, 0], [0, 1e-6]],
            "coefficients": {n: {"estimate": float(s.params[n]), "se": math.sqrt(1e-6)} for n in names}}


def main():
    sys.path.insert(0, str(ROOT))
    results = []
    work = Path(tempfile.mkdtemp(prefix="probe_rerun."))
    try:
        d = work
        # --- data loss and wrong results -------------------------------------------------------------
        (d / "map.toml").write_text(MAP)
        (d / "rad.toml").write_text(MAP.replace("rud [deg]", "rud [rad]"))    # degrees declared as rad
        (d / "good.csv").write_text(rows([0.5 * i for i in range(40)]))
        case(results, "log import: a good raw file", ["log", "import", "good.csv", "--map", "map.toml", "--out",
                                                      "keep"], d, 0)
        good = {p: (d / p).read_bytes() for p in ("keep.csv", "keep.json")}
        for kind, text in BAD_RAW.items():
            (d / f"{kind}.csv").write_text(text)
            unchanged = (lambda: [] if all((d / p).read_bytes() == b for p, b in good.items())
                         else ["keep.csv/keep.json replaced"])
            mp = "rad.toml" if kind == "degrees_as_rad" else "map.toml"
            case(results, f"log import --force {kind}: the good pair kept",
                 ["log", "import", f"{kind}.csv", "--map", mp, "--out", "keep", "--force"], d, 2,
                 check=unchanged)
            case(results, f"log import {kind}: no file left",
                 ["log", "import", f"{kind}.csv", "--map", mp, "--out", f"new_{kind}"], d, 2,
                 check=lambda kind=kind: [f"left {p.name}" for p in d.iterdir()
                                          if p.name.startswith((f"new_{kind}", "."))])
        for fit_ship, into in (("sr108", "kvlcc2-bj"), ("sr108-mss", "kvlcc2-mmg")):
            (d / f"r_{fit_ship}.json").write_text(json.dumps(fit_report(fit_ship)))
            case(results, f"montecarlo {into} --from-fit (a fit of {fit_ship})",
                 ["montecarlo", into, "--from-fit", f"r_{fit_ship}.json", "--n", "2", "--out", "mc.csv"], d, 2,
                 needles=(f"'{fit_ship}'", f"'{into}'"))
        rep = fit_report("sr108")
        rep["coefficients"]["N_r"]["estimate"] = float("nan")
        (d / "r_nan.json").write_text(json.dumps(rep))
        case(results, "montecarlo --from-fit with a NaN estimate",
             ["montecarlo", "sr108", "--from-fit", "r_nan.json", "--n", "2", "--out", "mc.csv"], d, 2,
             needles=("not a finite number",))
        mc = ["montecarlo", "sr108", "--n", "60", "--chunk", "10", "--duration", "2", "--dt", "0.5",
              "--perturb", "N_r=gauss:0.1"]
        case(results, "montecarlo into --out-dir", mc + ["--out-dir", "mcrun", "--out", "first.csv"], d, 0)
        shutil.copy(d / "mcrun" / "chunk_000000.npz", d / "mcrun" / "chunk_000005.npz")
        same = (lambda: [] if (d / "again.csv").read_bytes() == (d / "first.csv").read_bytes()
                else ["the resumed CSV differs from the first run's"])
        case(results, "montecarlo resume with chunk 0 copied as chunk 5", mc + ["--out-dir", "mcrun", "--out",
                                                                                   "again.csv"], d, 0,
             needles=("chunk_000005.npz: is chunk 0",), check=same)
        for turn in ("360", "1e9"):
            case(results, f"linearize sr108 --turn {turn}", ["linearize", "sr108", "--turn", turn], d, 2,
                 needles=("--turn", "-35 .. 35 deg"), env={"PYTHONWARNINGS": "error::RuntimeWarning"})
        # --- tracebacks ------------------------------------------------------------------------------
        case(results, "montecarlo --seed 99999999999999999999999",
             ["montecarlo", "sr108", "--seed", "99999999999999999999999"], d, 2, needles=("--seed",))
        case(results, "simulate --dt 1e-320", ["simulate", "sr108", "--dt", "1e-320"], d, 2, needles=("--dt",))
        case(results, "log import /dev/zero", ["log", "import", "/dev/zero", "--map", "map.toml", "--out", "z"], d, 2,
             needles=("NUL byte",), timeout=60)
        # --- unchecked options -----------------------------------------------------------------------
        for opt in ("--current", "--wind"):
            case(results, f"manoeuvre {opt} nan/90", ["manoeuvre", "sr108", "turning", opt, "nan/90"], d, 2,
                 needles=(opt,))
        case(results, "manoeuvre --u0 steady --rpm 0", ["manoeuvre", "sr108", "turning", "--u0", "steady", "--rpm",
                                                        "0"], d, 2, needles=("--rpm 0",))
        case(results, "fit --prior-rel 0", ["fit", "sr108", "--prior-rel", "0"], d, 2, needles=("--prior-rel",))
        case(results, "montecarlo --execute -5", ["montecarlo", "sr108", "--manoeuvre", "turning", "--execute",
                                                  "-5"], d, 2, needles=("--execute",))
        # --- the coordinator -------------------------------------------------------------------------
        with socket.socket() as taken:
            taken.bind(("127.0.0.1", 0))
            taken.listen()
            port = taken.getsockname()[1]
            case(results, "montecarlo --coordinator on a taken port",
                 ["montecarlo", "sr108", "--n", "4", "--out-dir", "dist", "--coordinator", f"127.0.0.1:{port}",
                  "--num-processes", "2", "--process-id", "0"], d, 2, needles=(f"port {port} is already in use",),
                 timeout=60)
        # --- leftovers and error wording -------------------------------------------------------------
        from jaxship import atomic

        stale = d / f".run.{atomic._host()}.{2**22 + 12345}.abc.tmp.csv"
        stale.write_text("partial")
        case(results, "simulate --out run.csv after a killed run", ["simulate", "sr108", "--duration", "5", "--out",
                                                                     "run.csv"], d, 0,
             check=lambda: ["the stale temporary file is still there"] if stale.exists() else [])
        (d / "adir.csv").mkdir()
        case(results, "simulate --out to a folder", ["simulate", "sr108", "--duration", "5", "--out", "adir.csv"],
             d, 2, needles=("adir.csv: Is a directory",),
             check=lambda: [f"left {p.name}" for p in d.iterdir() if p.name.startswith(".adir")])
        # --- silent bad data in log import -----------------------------------------------------------
        text = rows([0.5 * i for i in range(20)] + [0.5 * i + 20 for i in range(20, 40)]).replace(",0.1,", ",nan,", 1)
        (d / "gappy.csv").write_text(text)
        case(results, "log import: nan cells and a 20 s rudder gap warned",
             ["log", "import", "gappy.csv", "--map", "map.toml", "--out", "gappy_log"], d, 0,
             needles=("nan or inf", "no rudder sample for 20.5 s"))
        (d / "typo.toml").write_text('delimter = ","\n' + MAP)
        case(results, "log import: map key typo", ["log", "import", "good.csv", "--map", "typo.toml", "--out", "t"],
             d, 2, needles=("'delimter'", "'delimiter'"))
        # --- fit and montecarlo warnings -------------------------------------------------------------
        from identification.trials import read_trial, write_trial

        lg = read_trial(LOG)
        lg.meta["ship"] = "kvlcc2-bj"
        write_trial(lg, d / "other.csv")
        case(results, "fit: options before the log, a sidecar and --truth of other ships",
             ["fit", "sr108", "--no-progress", "--truth", "sr108-bj", "other.csv"], d, "stopped",
             needles=("its sidecar names ship 'kvlcc2-bj'", "--truth is ship 'sr108-bj'"),
             stop_when=("jaxship fit: sr108,",), timeout=300)
        case(results, "montecarlo --duration 1e9", ["montecarlo", "sr108", "--duration", "1e9"], d, 2,
             needles=("the limit is 10,000,000 steps",))
        case(results, "montecarlo above n_max and delta_max",
             ["montecarlo", "sr108", "--rpm", "500", "--rudder", "50", "--n", "4", "--duration", "2", "--dt", "0.5",
              "--out", "env.csv"], d, 0, needles=("--rpm 500 rpm is above", "--rudder 50 deg is beyond"))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    doc = {"command": "python -m benchmarks.probe_rerun", "cases": len(results),
           "failed": [r["case"] for r in results if not r["ok"]], "results": results}
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"{len(results) - len(doc['failed'])} of {len(results)} cases hold; wrote {OUT}")
    return 1 if doc["failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
