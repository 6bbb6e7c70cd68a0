"""Zigzags read as they were run (issue 24, item 1), on sr108, through every report.

    python -m benchmarks.zigzag_reading [--ship sr108] [--out benchmarks/results/zigzag_reading.json]

The 20/10, 10/5, 35/5 and 5/1 zigzags of the ship (jaxship.manoeuvres.zigzag, rk4 dt 0.5 s,
400 s, execute at 5 s, from straight running at 7 m/s and 80 rpm; first side alternating) are
logged at every step, written and read back through the trial format (write_trial / read_trial)
and through the MARIN .dat layout (write_kvlcc2_dat / read_kvlcc2_dat, six significant digits),
and reported by

  * validation.validate, logged rudder and closed loop (rudder="zigzag");
  * the fit workflow (workflow.run, max_iter 0 on the ship itself: the fit report's prediction
    rows and its validation section),

against jaxship.manoeuvres.metrics.zigzag_metrics of the runner's trajectory. The JSON holds, per
case and report, the first and second overshoots and their largest difference from the runner's;
and what the old rule (the largest rudder rounded to 10 deg as the switching angle) reported.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CASES = ((20.0, 10.0, 1.0), (10.0, 5.0, -1.0), (35.0, 5.0, 1.0), (5.0, 1.0, -1.0))
DT, DURATION, EXECUTE, U0, RPM = 0.5, 400.0, 5.0, 7.0, 80.0
CHANNELS = ("u", "v", "r", "x", "y", "psi", "p", "phi", "delta")
KEYS = ("overshoot_1_deg", "overshoot_2_deg")
SIDE = {1.0: "starboard", -1.0: "port"}


def logs_of(traj, r, s, side, folder):
    from identification.trials import from_trajectory, read_kvlcc2_dat, read_trial, write_kvlcc2_dat, write_trial

    name = f"zz_{r:g}_{s:g}"
    meta = {"name": name, "manoeuvre": f"zigzag {r:g}/{s:g}, first to {SIDE[side]}"}
    sig = {k: 0.01 for k in CHANNELS}
    command = from_trajectory(traj, CHANNELS, sigmas=sig, meta=dict(meta))
    actual = from_trajectory(traj, CHANNELS, sigmas=sig, meta=dict(meta), inputs=("delta", "n"))
    trial = read_trial(write_trial(command, folder / f"{name}.csv"))
    marin = read_kvlcc2_dat(write_kvlcc2_dat(folder / f"MARIN_FREE_KVLCC2_{name}_m.dat", actual,
                                             f"Zig-zag manoeuvring for KVLCC2 : {-side * r:g} / {side * s:g}"))
    return {"trial format": trial, "MARIN .dat": marin}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ship", default="sr108")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "zigzag_reading.json"))
    args = ap.parse_args(argv)

    import jaxship
    from identification import validation, workflow
    from identification.trials import describe
    from jaxship import atomic
    from jaxship.manoeuvres import runners
    from jaxship.manoeuvres.metrics import zigzag_metrics

    jaxship.enable_x64()
    t_start = time.time()
    ship = jaxship.load_ship(args.ship)
    rudders, switches, sides = (np.array(c) for c in zip(*CASES))
    runs = runners.zigzag(ship, rudders, switches, u0=U0, n=RPM, dt=DT, duration=DURATION, first_side=sides,
                          execute_time=EXECUTE)
    folder = Path(tempfile.mkdtemp(prefix="zigzag_reading."))
    cases, refs, all_logs = [], [], []
    for i, (r, s, side) in enumerate(CASES):
        traj = jax.tree.map(lambda a: np.asarray(a[i]), runs)
        refs.append({k: float(v) for k, v in zigzag_metrics(traj, s, side, EXECUTE).items() if k in KEYS})
        all_logs.append(logs_of(traj, r, s, side, folder))
    # the fit report: one workflow.run (max_iter 0: the ship itself) trained on the trial-format logs,
    # predicting them (prediction rows) and validating on every log (its validation section)
    trial_logs = [forms["trial format"] for forms in all_logs]
    fit = workflow.run(ship, trial_logs, [lg for forms in all_logs for lg in forms.values()], free="N_r", dt=DT,
                       max_iter=0, progress=False, predict_fitted=True)
    fit_rows = {(row["log"], k): row for k, rows in (("validation", fit.validation_report["logs"]),
                                                     ("fitted", fit.fitted)) for row in rows}
    worst = 0.0
    for (r, s, side), ref, forms in zip(CASES, refs, all_logs):
        old_switch = float(round(r / 10.0) * 10.0)
        case = {"zigzag": f"{r:g}/{s:g}", "first_side": SIDE[side], "runner": ref, "reports": {}}
        for form, log in forms.items():
            zz = describe.describe_zigzag(log)
            old = zigzag_metrics(describe.log_trajectory(log), old_switch, side, zz.execute_time_s)
            key = Path(log.path).name
            reports = {"validate, logged rudder": validation.validate(ship, [log], dt=DT)["logs"][0],
                       "validate, closed loop": validation.validate(ship, [log], dt=DT, rudder="zigzag")["logs"][0],
                       "fit report, validation section": fit_rows[(key, "validation")]}
            if (key, "fitted") in fit_rows:
                reports["fit report, prediction row"] = fit_rows[(key, "fitted")]
            rows = {}
            for name, row in reports.items():
                got = {k: {"measured": row[k]["measured"],
                           "predicted": row[k].get("predicted", row[k].get("simulated"))} for k in KEYS}
                diff = max(abs(got[k][c] - ref[k]) for k in KEYS for c in ("measured", "predicted"))
                worst = max(worst, diff)
                rows[name] = {**got, "max_abs_difference_deg": diff}
            case["reports"][form] = {"read_as": zz.text(), "warnings": zz.warnings, "rows": rows,
                                     "old_rule": {"switch_deg": old_switch, **{k: float(old[k]) for k in KEYS}}}
            print(f"{args.ship} {r:g}/{s:g} {SIDE[side]} first, {form}: read as {zz.text()}")
            for name, row in rows.items():
                print(f"  {name:32s} " + "  ".join(f"{k[:11]} {row[k]['measured']:.4f}/{row[k]['predicted']:.4f}"
                                                    for k in KEYS)
                      + f"  (runner {ref['overshoot_1_deg']:.4f}/{ref['overshoot_2_deg']:.4f}; "
                        f"max |diff| {row['max_abs_difference_deg']:.2e} deg)")
            print(f"  old rule (switch {old_switch:g} deg): overshoots {float(old['overshoot_1_deg']):.4f} / "
                  f"{float(old['overshoot_2_deg']):.4f} deg")
        cases.append(case)
    out = {"ship": args.ship, "dt_s": DT, "duration_s": DURATION, "execute_time_s": EXECUTE, "u0_m_s": U0,
           "rpm": RPM, "cases": cases, "max_abs_difference_deg": worst, "elapsed_s": time.time() - t_start,
           "command": "python -m benchmarks.zigzag_reading" + (f" --ship {args.ship}" if args.ship != "sr108" else "")}
    atomic.write_json(args.out, out)
    print(f"largest |overshoot - runner's| over every case, form and report: {worst:.3g} deg; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
