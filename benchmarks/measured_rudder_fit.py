"""Issue 22's measured-rudder-only must-show: four 2 Hz logs of an independent
simulator, exported as a ship's logger writes them, imported with
`jaxship log import --map` and fitted with the defaults.

    python -m benchmarks.measured_rudder_fit [--work DIR] [--seed N] [--max-iter N]

Generator (NOT the fitted code path): tests/mss_container.py, the plain-NumPy
transcription of MSS container.m, integrated here by RK4 on a 0.02 s step
(each step split at a command switch, so the switch instants are exact and
fall between the log's samples). The truth is the `sr108-mss` preset (the
same ship, as tests/test_core_model.py checks); the fit starts from it with
10 hull coefficients divided by identification.acceptance.FACTORS (x0.71 to
x1.25), the same offsets as issue 10's acceptance logs.

Manoeuvres (80 rpm approach, container.m's 10 deg rudder limit, 5 deg/s):
zigzag 10/10 and 10/5 (closed loop on the heading, switching on the fine
step), a 10 deg turn reversed after 150 s, a +-10 deg PRBS. Logger export
(what a bridge logger writes): ISO timestamps, lat/lon, compass heading
0-360 deg, SOG (kn) and COG (deg) over ground, rate of turn (deg/min), roll
(deg), the measured rudder (deg), shaft rpm; no rudder command, no sway
speed, no roll rate. Noise: position 1 m, heading 0.1 deg, COG 0.1 deg, SOG
0.02 m/s, ROT 0.6 deg/min, roll 0.02 deg, rudder 0.1 deg, rpm 0.1 (seeded).

Then, as a user would: `jaxship log import RAW --map map.toml --out NAME`
for each log (sigmas estimated by the importer), and `jaxship fit start.toml
LOGS --free FREE --truth truth.toml --report report.json --no-progress`
(every other option its default: rudder input auto -> rebuilt, initial state
auto -> estimated, dt 0.5, LM), with JAXSHIP_NO_CACHE=1. Writes
benchmarks/results/measured_rudder_fit.json: iterations, status, the fit time
(the report's elapsed_s, compilation included), wall time, the load average
at the start of the fit, and each coefficient's error in SE. --code DIR runs
another source tree's jaxship (e.g. `git archive` of main) on the same logs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEG_TO_RAD = math.pi / 180.0
KNOT = 1852.0 / 3600.0
EARTH_RADIUS_M = 6371008.8
FINE_DT = 0.02          # s, generator step
RATE_HZ = 2.0
RPM = 80.0
FREE = ["Y_v", "Y_r", "N_v", "N_r", "Y_vvv", "Y_rrr", "Y_vrr", "N_vvv", "N_rrr", "N_vvr"]
FACTORS = [1.12, 0.9, 1.15, 0.88, 0.8, 1.3, 1.25, 1.4, 0.7, 1.2]   # identification.acceptance.FACTORS
NOISE = {"pos_m": 1.0, "hdg_deg": 0.1, "cog_deg": 0.1, "sog_m_s": 0.02, "rot_deg_min": 0.6, "roll_deg": 0.02,
         "rudder_deg": 0.1, "rpm": 0.1}
RAW_COLUMNS = ("timestamp", "lat", "lon", "hdg_deg", "sog_kn", "cog_deg", "rot_deg_min", "roll_deg", "rudder_deg",
               "rpm")
MAP = """\
# a bridge logger's export (benchmarks/measured_rudder_fit.py)
time = "timestamp"
[columns]
psi = "hdg_deg [deg]"
r = "rot_deg_min [deg/min]"
phi = "roll_deg [deg]"
delta = "rudder_deg [deg]"      # the measured rudder only: no command logged
n = "rpm [rpm]"
[position]
lat = "lat"
lon = "lon"
[velocity]
sog = "sog_kn [kn]"
cog = "cog_deg [deg]"
[meta]
ship = "sr108-mss"
"""


def _container():
    sys.path.insert(0, str(ROOT))
    from tests.mss_container import container
    return container


def _rk4(f, x, u, h):
    k1 = f(x, u)
    k2 = f(x + h / 2 * k1, u)
    k3 = f(x + h / 2 * k2, u)
    k4 = f(x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def approach(container, steps=3000):
    """container.m's steady straight run at RPM (from 8 m/s, settled over steps x 0.5 s)."""
    x = np.array([8.0, 0, 0, 0, 0, 0, 0, 0, 0, RPM])
    for _ in range(steps):
        x = _rk4(container, x, (0.0, RPM), 0.5)
    x[3:6] = 0.0
    return x


def simulate(container, x0, duration, command, settle_s=20.0):
    """RK4 on FINE_DT; command(t, x, c_old) -> (c, t_switch or None): a switch
    inside the next step splits the step there. Returns the states at 2 Hz,
    ending before a switch made in the last settle_s s (a log that ends
    mid-move leaves the last command unknown)."""
    every = int(round(1.0 / (RATE_HZ * FINE_DT)))
    steps = int(round(duration / FINE_DT))
    x, c, t = x0.copy(), 0.0, 0.0
    out, switches = [x.copy()], []
    for k in range(steps):
        c_new, t_s = command(t, x, c)
        if t_s is not None and t < t_s < t + FINE_DT:
            x = _rk4(container, x, (c, RPM), t_s - t)
            x = _rk4(container, x, (c_new, RPM), t + FINE_DT - t_s)
        else:
            x = _rk4(container, x, (c_new, RPM), FINE_DT)
        if c_new != c:
            switches.append(t if t_s is None else t_s)
        c, t = c_new, (k + 1) * FINE_DT
        if (k + 1) % every == 0:
            out.append(x.copy())
    end = duration if not switches or duration - switches[-1] >= settle_s else switches[-1]
    return np.array(out)[: int(math.floor(end * RATE_HZ)) + 1]


def scheduled(switches):
    """A command from [(t_s, delta_c)]: the switch inside the coming step, exactly."""
    def command(t, x, c):
        for t_s, level in switches:
            if t < t_s <= t + FINE_DT + 1e-12:
                return level, t_s
        later = [lv for t_s, lv in switches if t_s <= t]
        return (later[-1] if later else 0.0), None
    return command


def zigzag(rudder_deg, heading_deg, start_s):
    """Closed-loop zigzag: rudder to starboard at start_s, reversed when the heading passes
    +-heading_deg from the approach (tested on the generator's fine step)."""
    state = {"side": 0.0}

    def command(t, x, c):
        if state["side"] == 0.0:
            if t < start_s <= t + FINE_DT:
                state["side"] = 1.0
                return rudder_deg * DEG_TO_RAD, start_s
            return 0.0, None
        if state["side"] * x[5] >= heading_deg * DEG_TO_RAD:
            state["side"] = -state["side"]
        return state["side"] * rudder_deg * DEG_TO_RAD, None
    return command


def prbs(seed, duration, min_step_deg=3.0):
    """Levels within +-10 deg held 8-30 s, each at least min_step_deg from the last (a smaller step
    is an exponential creep under the sample-to-sample threshold of switches.infer_plan)."""
    r = np.random.default_rng(seed)
    sw, t, last = [], 5.37, 0.0
    while t < duration:
        level = r.uniform(-10.0, 10.0)
        if abs(level - last) < min_step_deg:
            continue
        sw.append((t, level * DEG_TO_RAD))
        last = level
        t += r.uniform(8, 30) + 0.13
    return sw


def manoeuvres(seed):
    return {"zz10": (zigzag(10.0, 10.0, 6.21), 300.0),
            "zz10_5": (zigzag(10.0, 5.0, 5.83), 300.0),
            "turn10": (scheduled([(7.77, 10 * DEG_TO_RAD), (160.31, -10 * DEG_TO_RAD)]), 320.0),
            "prbs": (scheduled(prbs(3 + seed, 400.0)), 400.0)}


def logger_rows(states, rng, lat0=53.5, lon0=9.9):
    """The raw export's rows: what a bridge logger records, with noise. Ground velocity from
    container.m's kinematics (north: cos psi u - sin psi cos phi v; east: sin psi u + cos psi cos phi v)."""
    start = datetime(2026, 5, 1, 12, 0, 0, tzinfo=timezone.utc)
    n = len(states)
    t = np.arange(n) / RATE_HZ
    u, v, r, xn, ye, psi, p, phi, delta, rpm = states.T
    vn = np.cos(psi) * u - np.sin(psi) * np.cos(phi) * v
    ve = np.sin(psi) * u + np.cos(psi) * np.cos(phi) * v
    g = lambda s: rng.normal(0.0, s, n)  # noqa: E731
    sog = np.hypot(vn, ve) + g(NOISE["sog_m_s"])
    cog = np.degrees(np.arctan2(ve, vn)) + g(NOISE["cog_deg"])
    lat = lat0 + (xn + g(NOISE["pos_m"])) / EARTH_RADIUS_M / DEG_TO_RAD
    lon = lon0 + (ye + g(NOISE["pos_m"])) / (EARTH_RADIUS_M * math.cos(lat0 * DEG_TO_RAD)) / DEG_TO_RAD
    cols = [lat, lon, (np.degrees(psi) + g(NOISE["hdg_deg"])) % 360.0, sog / KNOT, cog % 360.0,
            np.degrees(r) * 60.0 + g(NOISE["rot_deg_min"]), np.degrees(phi) + g(NOISE["roll_deg"]),
            np.degrees(delta) + g(NOISE["rudder_deg"]), rpm + g(NOISE["rpm"])]
    fmt = ["{:.8f}", "{:.8f}", "{:.3f}", "{:.4f}", "{:.3f}", "{:.3f}", "{:.4f}", "{:.3f}", "{:.2f}"]
    rows = []
    for k in range(n):
        stamp = (start + timedelta(seconds=float(t[k]))).isoformat(timespec="milliseconds").replace("+00:00", "Z")
        rows.append(",".join([stamp] + [f.format(c[k]) for f, c in zip(fmt, cols)]))
    return ",".join(RAW_COLUMNS) + "\n" + "\n".join(rows) + "\n"


def generate(work, seed=0):
    """Raw exports, map file, start and truth ship files under `work`."""
    import identification  # noqa: F401  (float64)
    import jaxship

    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    container = _container()
    x0 = approach(container)
    raws = []
    for i, (name, (command, duration)) in enumerate(manoeuvres(seed).items()):
        states = simulate(container, x0, duration, command)
        rng = np.random.default_rng(1000 + 100 * seed + i)
        path = work / f"{name}_raw.csv"
        path.write_text(logger_rows(states, rng))
        raws.append(path)
    (work / "map.toml").write_text(MAP)
    truth = jaxship.load_ship("sr108-mss")
    truth.to_toml(work / "truth.toml")
    start = truth.replace(**{n: np.float64(float(truth.params[n]) / f) for n, f in zip(FREE, FACTORS)})
    start.to_toml(work / "start.toml")
    return raws


def _cli(args, env):
    return subprocess.run([sys.executable, "-m", "jaxship.cli", *args], env=env, check=True,
                          capture_output=True, text=True)


def run(work, seed=0, max_iter=None, code=ROOT):
    work = Path(work)
    raws = generate(work, seed)
    # no persistent compilation cache: the fit time includes compilation, as on a first run (and an
    # earlier run of the other code cannot lend this one its compiled functions)
    env = dict(os.environ, PYTHONPATH=str(code) + os.pathsep + os.environ.get("PYTHONPATH", ""), JAXSHIP_NO_CACHE="1")
    logs = []
    for raw in raws:
        stem = work / raw.name.replace("_raw.csv", "")
        _cli(["log", "import", str(raw), "--map", str(work / "map.toml"), "--out", str(stem), "--force"], env)
        logs.append(str(stem) + ".csv")
    cmd = ["fit", str(work / "start.toml"), *logs, "--free", ",".join(FREE), "--truth", str(work / "truth.toml"),
           "--report", str(work / "report.json"), "--no-progress"]
    if max_iter is not None:
        cmd += ["--max-iter", str(max_iter)]
    load = os.getloadavg()
    t0 = time.perf_counter()
    proc = _cli(cmd, env)
    wall = time.perf_counter() - t0
    rep = json.loads((work / "report.json").read_text())
    return summarise(rep, wall, load, cmd, proc.stderr)


def summarise(rep, wall, load, cmd, stderr=""):
    coef = {}
    for name in FREE:
        row = rep["coefficients"][name]
        err = row["estimate"] - row["true"]
        coef[name] = {"estimate": row["estimate"], "true": row["true"], "start": row["start"],
                      "error_rel": row["error_rel"], "se": row["se"], "error_over_se": err / row["se"]}
    ratios = [abs(c["error_over_se"]) for c in coef.values()]
    return {"command": "python -m benchmarks.measured_rudder_fit", "fit_command": "jaxship " + " ".join(cmd),
            "iterations": rep["iterations"], "status": rep["status"], "message": rep["message"],
            "fit_seconds": rep["elapsed_s"], "wall_seconds": wall, "load_average_1_5_15": list(load),
            "cores": os.cpu_count(), "verdict": rep.get("verdict"),
            "reduced_chi2": (rep.get("adequacy") or {}).get("reduced_chi2"),
            "rudder_input": [r.get("rudder_input") for r in rep.get("rudder_input") or []],
            "n_data": rep["n_data"], "n_free": rep["n_free"],
            "max_abs_error_over_se": max(ratios), "all_within_3_se": max(ratios) <= 3.0, "coefficients": coef,
            "fit_stderr_tail": stderr.strip().splitlines()[-5:]}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.measured_rudder_fit", description=__doc__.split("\n")[0])
    ap.add_argument("--work", default=None, help="folder for the raw exports and imported logs (default: a temp dir)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-iter", type=int, default=None, help="passed to jaxship fit (default: its default)")
    ap.add_argument("--code", default=str(ROOT),
                    help="source tree whose jaxship and identification the CLI runs (default: this one; "
                         "e.g. an export of main, for before/after timings)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "measured_rudder_fit.json"))
    args = ap.parse_args(argv)
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        out = run(args.work or tmp, args.seed, args.max_iter, args.code)
    out["code"] = args.code
    out["seed"] = args.seed
    from jaxship import atomic
    atomic.write_text(args.out, json.dumps(out, indent=1) + "\n")
    print(json.dumps({k: v for k, v in out.items() if k != "coefficients"}, indent=1))
    for n, c in out["coefficients"].items():
        print(f"  {n:8s} error {100 * (c['error_rel'] or 0):+.3f} %  ({c['error_over_se']:+.2f} se)")


if __name__ == "__main__":
    main()
