"""Identify a Blanke & Jensen-structure 4-DOF model of the KVLCC2 tanker from
the MARIN free-running zigzags (SIMMAN 2008) and predict the mirrored ones.

    python -m datasets.fit_kvlcc2 [--data DIR] [--out jaxship/ships/kvlcc2-bj.toml]

Data: the MARIN KVLCC2 files in --data DIR, or $JAXSHIP_KVLCC2_DIR (default
shared/datasets/kvlcc2_marin beside the checkout; how to download them:
docs/kvlcc2.md, "Getting the data");
nothing of it is copied into the repository. Fitted on zz_10 and zz_20 (first
rudder to +10 / +20 deg in the files' SNAME sign, which turns the ship to
PORT; identification.trials.read_kvlcc2_dat negates the rudder into jaxship's
convention, positive delta = turn to starboard); predicted, not fitted:
zz_-10 and zz_-20. Writes jaxship/ships/kvlcc2-bj.toml (coefficients only),
docs/img/kvlcc2_fit.png, docs/img/kvlcc2_prediction.png and
docs/img/kvlcc2_results.json (the numbers docs/kvlcc2.md quotes).

Starting ship (STARTING ASSUMPTIONS, docs/kvlcc2.md):
  * main particulars from model_scale_ship_data.yml x 45.7 (lengths), volume
    x 45.7^3. The logs are Froude-scaled, so every prime quantity (m' = 2
    nabla/L^3, W' = 2 g nabla/(L^2 U^2), coefficients) is independent of rho:
    we keep rho = 1000 (the basin's fresh water, the yml's rho) so m = rho nabla
    is exactly the model mass x 45.7^3; a salt-water ship (x 1.025) would have
    the same prime model and the same motions.
  * I_z from the yml's I_z (k_zz = 0.25 L), I_x = m (0.4 B)^2 (assumed), added
    roll inertia K_pdot = -0.25 I_x (assumed); GM = 5.71 m and KG = 18.56 m
    (SIMMAN 2008 published full-scale KVLCC2 values, quoted from memory, not in
    the shared data: estimates). Vertical origin at G (z_G = 0).
  * linear sway/yaw velocity and acceleration derivatives from Clarke, Gedling
    & Hine (1983), "The application of manoeuvring criteria in hull design
    using linear theory", Trans. RINA 125 (the regression formulas in
    L, B, T, C_B quoted in Fossen 2011, Handbook of Marine Craft
    Hydrodynamics, sec. 6.4). Rudder: lift slope 6.13 Lambda / (Lambda + 2.25)
    (Fujii), A_R, H_R from the yml, inflow U_R = U, hull interaction a_H = 0.3,
    x_H = -0.45 L (assumed). Roll arms: hull lateral force at T/2, rudder
    force at its centre, both relative to G. Roll damping 5% of critical.
  * surge: X' = 0 at the approach (U_norm, n_norm from the training logs'
    first second), so the logged rpm holds the approach speed; X_u = -3 R',
    X_n = 2 R' with R' = C_T S / L^2, C_T = 0.0038 (model-scale total
    resistance, ITTC-57 friction x 1.3), S by Denny-Mumford.
  * every nonlinear term 0.
  * the rudder angle and the shaft speed are PRESCRIBED from the logs
    (identification prescribes the logged actual delta and n); the steering
    machine limits in the file (35 deg, the logged rudder rate) only matter
    when the ship is driven by commands.

The method (the pipeline, the starting-value formulas, the log preparation,
the prediction checks) is identification's: identification.workflow,
identification.starting_values, identification.trials.prepare_log. This file
is the configuration.

Preprocessing of each log (in memory): the yaw-rate channel minus its offset
against d(psi)/dt (mean of r - gradient(psi); ~0.005 deg/s, which over 500 s
would be 2.5 deg of heading), the initial state the mean of the first 1 s,
fitted channels psi, r, phi, p, u, v (x, y are integrals of these and are
quantised to 10 m past 1000 m) with channel weights (FIT_SIGMAS) that are
model-error scales, not noise levels.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

if __name__ == "__main__" and not __package__:   # run as a file: the imports need the repository root
    raise SystemExit("run it from the repository root as a module: python -m datasets.fit_kvlcc2")

import identification  # noqa: F401  (switches to float64)
from datasets.kvlcc2_data import (  # noqa: F401  (the data's names, also for old importers: fit_kvlcc2.data_dir)
    CHANNELS, DEFAULT_DIR, FIT_SIGMAS, PREDICT, TRAIN, YML_KEYS, data_dir, prepared, read_yml,
)
from identification import starting_values as sv, workflow
from jaxship.plots import trajectory

ROOT = Path(__file__).resolve().parents[1]
DEG_TO_RAD = math.pi / 180.0
OUT = ROOT / "jaxship" / "ships" / "kvlcc2-bj.toml"
IMG = ROOT / "docs" / "img"
COMMAND = "python -m datasets.fit_kvlcc2"

GM_FULL = 5.71     # m, SIMMAN 2008 KVLCC2 (estimate, see the header)
KG_FULL = 18.56    # m
C_T = 0.0038

TERMS = (
    ["X_u", "X_uu", "X_vr", "X_vv", "X_rr", "X_deltadelta"]
    + [f"{c}_{t}" for c in "YN" for t in ("0", "v", "r", "p", "phi", "vabsv", "rabsv", "vabsr", "rrr",
                                          "delta", "deltadeltadelta", "deltau", "deltav")]
    + [f"K_{t}" for t in ("0", "v", "r", "p", "phi", "vabsv", "rabsv", "vabsr", "rrr", "delta")]
)


def starting_data(yml, logs, rudder_rate_deg_s):
    """The starting ship as ship-file data (the assumptions of the header)."""
    s = yml["scale_factor"]
    L, B, T, CB = yml["L"] * s, yml["B"] * s, yml["T"] * s, yml["CB"]
    rho = yml["rho"]
    nabla = yml["volume"] * s**3
    m = rho * nabla
    norm_m, norm_I = 0.5 * rho * L**3, 0.5 * rho * L**5
    I_z = yml["I_z"] * s**5 * rho / yml["rho"]
    I_x = m * (0.4 * B) ** 2
    U0, n0 = sv.approach(logs)
    c = sv.clarke(L, B, T, CB)
    # rudder (Fujii lift slope), jaxship sign: positive delta pushes the stern to port, bow to starboard
    lift = sv.rudder_lift(yml["H_R"] ** 2 / yml["A_R"], yml["A_R"] * s**2, L)
    a_H, x_H, x_R = 0.3, -0.45, yml["x_r"] / yml["L"]
    z_R = (KG_FULL - 0.5 * yml["H_R"] * s) / L        # rudder centre below G
    z_H = (0.5 * T - (T - KG_FULL)) / L                # hull lateral force at T/2 below the waterline
    Y_d, N_d = -(1 + a_H) * lift, -(x_R + a_H * x_H) * lift
    J_x = 0.25 * I_x
    K_p = sv.roll_damping(0.05, rho, 9.81, nabla, GM_FULL, I_x + J_x, L, U0)   # 5% of critical
    R = sv.resistance(C_T, L, T, nabla)
    lin = {"Y_v": c["Y_v"], "Y_r": c["Y_r"], "Y_delta": Y_d,
           "N_v": c["N_v"], "N_r": c["N_r"], "N_delta": N_d,
           "K_v": -z_H * c["Y_v"], "K_r": -z_H * c["Y_r"], "K_p": K_p, "K_delta": -z_R * Y_d}
    data = {
        "name": "kvlcc2-bj",
        "model": "blanke_jensen",
        "description": "KVLCC2 tanker (full scale, 1:45.7 Froude-scaled model tests), Blanke & Jensen-structure "
                       "coefficients identified from the MARIN SIMMAN 2008 free-running zigzags",
        "source": f"identified by `{COMMAND}` (identification.OutputError + LM) from MARIN zz_10, zz_20",
        "particulars": {"L": L, "rho": rho, "g": 9.81, "nabla": nabla, "GM": GM_FULL, "U_norm": U0, "n_norm": n0},
        "mass": {"m": m / norm_m, "I_x": I_x / norm_I, "I_z": I_z / norm_I, "x_G": yml["x_G"] / yml["L"],
                 "z_G": 0.0},
        "added_mass": {"X_udot": -0.05 * m / norm_m, "Y_vdot": c["Y_vdot"], "Y_rdot": c["Y_rdot"],
                       "N_vdot": c["N_vdot"], "N_rdot": c["N_rdot"], "K_pdot": -J_x / norm_I},
        "surge": {"X_u": -3 * R, "X_n": 2 * R, **{t: 0.0 for t in TERMS if t.startswith("X_") and t != "X_u"}},
        "restoring": {"GZ_phi3": 0.0},
        "steering": {"delta_max_deg": 35.0, "delta_dot_max_deg": rudder_rate_deg_s, "T_rudder": 1.0},
        "shaft": {"n_max": 2 * n0, "T_m_coeff": 5.65, "T_m_low": 18.83, "n_low": 0.3},
    }
    for ch, section in (("Y", "sway"), ("K", "roll"), ("N", "yaw")):
        data[section] = {t: lin.get(t, 0.0) for t in TERMS if t.startswith(ch + "_")}
    return data


def comments(res, rate):
    return [
        "KVLCC2 tanker, full scale (Lpp 319.9 m = 7.0 m x 45.7), Blanke & Jensen structure",
        "(jaxship/models/blanke_jensen.py). Identified from the MARIN SIMMAN 2008 free-running zigzag model tests",
        "(Froude-scaled to full scale) by jaxship's identification tools (OutputError, Levenberg-Marquardt):",
        f"    {COMMAND}   (regenerates this file; needs the MARIN KVLCC2 files: docs/kvlcc2.md, \"Getting the data\")",
        f"Fitted on: {', '.join(TRAIN)}. Not used (predicted): {', '.join(PREDICT)}.",
        f"Fit: {len(res.free)} free terms, {res.status} after {res.result.iterations} LM iterations; "
        f"weighted residual RMS {res.rms_start:.3g} at the start -> {res.rms_end:.3g}.",
        "Priors (MAP; 30% relative sd on the start) on: " + (", ".join(res.priors) or "none") + ".",
        "Poorly identified (relative se > 10%): " + (", ".join(res.ident.poorly) or "none") + ".",
        "Not fitted (estimates): mass and inertias (I_x = m (0.4 B)^2, k_zz = 0.25 L), GM 5.71 m, added mass",
        "(Clarke et al. 1983; K_pdot = -0.25 I_x), the n'_a terms (rpm ~constant in the tests; X_n a guess).",
        f"Steering limits: 35 deg, rate {rate:.3g} deg/s (median rudder rate in the logs). rho = 1000 as in the",
        "basin (all prime quantities, hence the motions, are independent of rho). docs/kvlcc2.md.",
    ]


def plot(pairs, path, title):
    titles = [f"{Path(lg.path).stem.replace('MARIN_FREE_KVLCC2_', '')}: {lg.meta['manoeuvre']}" for lg, _ in pairs]
    trajectory.measured_vs_simulated(pairs, path, title=title, titles=titles, dpi=80,
                                     labels=("measured (MARIN)", "simulated (kvlcc2-bj)"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=None, help="folder with the MARIN .dat files (default: $JAXSHIP_KVLCC2_DIR "
                                                 "or shared/datasets/kvlcc2_marin beside the checkout; "
                                                 "download steps: docs/kvlcc2.md)")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--img", default=str(IMG))
    ap.add_argument("--dt", type=float, default=0.5)
    ap.add_argument("--max-iter", type=int, default=100)
    ap.add_argument("--tol", type=float, default=1e-7)
    ap.add_argument("--prior-sd", type=float, default=0.3)
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    d = data_dir(args.data)
    yml = read_yml(d / "model_scale_ship_data.yml")
    train, test = ([prepared(d / f) for f in files] for files in (TRAIN, PREDICT))
    rate = sv.rudder_rate(train + test)
    start = sv.ship_from_data(starting_data(yml, train, rate), "fit_kvlcc2")
    res = workflow.run(start, train, test, workflow.Options(
        free=list(TERMS), priors="minimal", prior_sd=args.prior_sd, threshold=0.1, dt=args.dt,
        max_iter=args.max_iter, tol=args.tol, progress=not args.no_progress, predict_fitted=True,
        predict_start=True,
        out=args.out, out_comments=lambda r: comments(r, rate), out_keep=tuple(TERMS) + ("GZ_phi3",),
        meta={k: v for k, v in start.meta.items() if k in ("name", "description", "source")}))
    results = {"command": COMMAND, "dt": args.dt, "status": res.status, "iterations": res.result.iterations,
               "free": list(res.free), "priors": list(res.priors), "poorly_identified": list(res.ident.poorly),
               "weighted_rms_start": res.rms_start, "weighted_rms_end": res.rms_end, "rudder_rate_deg_s": rate,
               "r_offsets_deg_s": {Path(lg.path).name: lg.meta["r_offset_rad_s"] / DEG_TO_RAD for lg in train + test},
               "fitted": res.fitted, "predicted": res.validation, "start_predicted": res.start_validation}
    img = Path(args.img)
    img.mkdir(parents=True, exist_ok=True)
    plot(res.simulations["fitted"], img / "kvlcc2_fit.png", "KVLCC2: fitted zigzags (measured vs kvlcc2-bj)")
    plot(res.simulations["validation"], img / "kvlcc2_prediction.png",
         "KVLCC2: predicted zigzags, NOT used in the fit (measured vs kvlcc2-bj)")
    results["elapsed_s"] = time.perf_counter() - t0
    (img / "kvlcc2_results.json").write_text(json.dumps(results, indent=1) + "\n")
    print(f"{res.status} after {res.result.iterations} iterations, weighted RMS {res.rms_start:.3g} -> "
          f"{res.rms_end:.3g}; priors on {list(res.priors)}; poorly identified: {res.ident.poorly}; "
          f"{results['elapsed_s']:.0f} s; wrote {args.out}")
    for key in ("fitted", "predicted", "start_predicted"):
        for r in results[key]:
            print(f"  {key:16s} " + workflow.prediction_text(r))
    return 0 if res.status == "converged" else 1


if __name__ == "__main__":
    sys.exit(main())
