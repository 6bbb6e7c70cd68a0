"""Identify the MMG model of the KVLCC2 (kvlcc2-mmg-fit) from the MARIN
free-running zigzags, starting from the published captive-test set
(kvlcc2-mmg), and predict the zigzags the fit did not see.

    python -m datasets.fit_kvlcc2_mmg [--data DIR] [--train zz_10,zz_20] [--out FILE]
    python -m datasets.fit_kvlcc2_mmg --loo        # leave-one-out over the four zigzags
    python -m datasets.fit_kvlcc2_mmg --published  # kvlcc2-mmg's own predictions, no fit

Data: the MARIN KVLCC2 files in --data DIR, or $JAXSHIP_KVLCC2_DIR (default
shared/datasets/kvlcc2_marin beside the checkout; how to download them:
docs/kvlcc2.md, "Getting the data");
nothing of it is copied into the repository. The logs' preparation is
datasets.kvlcc2_data's, shared with fit_kvlcc2 (the same reader, offsets,
averaged approach, channels and weights), so kvlcc2-bj and kvlcc2-mmg-fit
are fitted to the same data.

The start (every change from kvlcc2-mmg is listed in the written file):
  * the propeller of the MARIN model, not the captive model's: D_P 0.204 m x
    45.7 (model_scale_ship_data.yml) and K_T(J) the least-squares quadratic
    through MARIN's open-water curve (open_water_characteristics.csv);
  * the self-propulsion point calibrated: R'_0 set so that the surge force is 0
    at the logs' approach speed and shaft speed (straight, rudder at the
    logs' mean approach angle). The published R'_0 (0.022) with either
    propeller leaves the ship 13-15% slow at the logged rpm (the captive tests
    used another model and propeller); R'_0 then stays free in the fit, held
    by the u channel;
  * with --asymmetry only, delta_0 (a static inflow-angle offset at the
    rudder, the propeller's asymmetry) is freed, started at 0: a coefficient
    that starts at 0 gets the prior scale 0.1 rad (losses.ParameterSet), so it
    is in effect free (started at -(approach rudder) with a relative prior it
    came out the same, +0.23 deg; docs/kvlcc2.md);
  * with --single-screw swirl|side|both, the model's single-screw terms
    (jaxship.models.mmg [propeller_rudder]: rotation +1, the KVLCC2's
    right-handed propeller) are switched on and swirl_delta (the
    loading-dependent inflow-angle offset) and/or kappa_side (the
    side-dependent slipstream) freed, started at 0 with physical priors
    (SINGLE_SCREW_PRIOR_SD: 1 deg and 0.1, the sizes momentum theory and
    the issue-14 k_side give), not the relative ones.
Priors: the captive-test values are real prior information. The fit puts
relative priors (sd 30%, centred on the published values) on the coefficients
identification.minimal_priors selects at the start: those without which some
other coefficient is not identified (relative se > 10%).
Free: the model's default free set (hull; wake and thrust deduction; rudder
inflow epsilon, kappa, l'_R, gamma_R; roll lever arms and damping) less FIXED
(plus delta_0 with --asymmetry); the exact products stay fixed.
--unfix NAMES frees coefficients of FIXED (e.g. the nonlinear yaw terms
N_vvr,N_vrr,N_rrr), with --unfix-sd REL a prior of sd REL x |captive value|
(fit_kvlcc2_mmg.unfix); docs/kvlcc2.md section 5, third round, has the
leave-one-out with them.
The output-error fit (identification.workflow, LM) prescribes the logged
rudder (the input the model saw). With --closed-loop, fit_closed_loop then
refines the heading-response coefficients on the same logs simulated as the
zigzags were run (closed loop, validation.zigzag_replay), the simulation the
closed-loop predictions use; not the default (leave-one-out, docs). Every
prediction is reported twice (identification.validation): with the logged
rudder prescribed, and as the zigzag manoeuvre closed loop (rudder="zigzag":
reversals triggered by the simulated heading through the steering machine,
from the log's approach and set-up; the held-out run's reversal instants are
its response, not an input). docs/kvlcc2.md gives both.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from pathlib import Path

if __name__ == "__main__" and not __package__:   # run as a file: the imports need the repository root
    raise SystemExit("run it from the repository root as a module: python -m datasets.fit_kvlcc2_mmg")

import numpy as np

import identification  # noqa: F401  (float64)
import jaxship
from datasets import kvlcc2_data
from datasets.kvlcc2_data import ZIGZAGS, read_logs  # noqa: F401  (old importers: fit_kvlcc2_mmg.read_logs)
from identification import losses, starting_values as sv, validation, workflow
from jaxship import models

ROOT = Path(__file__).resolve().parents[1]
DEG_TO_RAD = math.pi / 180.0
COMMAND = "python -m datasets.fit_kvlcc2_mmg"
OUT = ROOT / "jaxship" / "ships" / "kvlcc2-mmg-fit.toml"
IMG = ROOT / "docs" / "img"
EXTRA_FREE = ()          # ("delta_0",) with --asymmetry; + SINGLE_SCREW[...] with --single-screw
# --single-screw: which of jaxship.models.mmg's single-screw terms are fitted
SINGLE_SCREW = {"none": (), "swirl": ("swirl_delta",), "side": ("kappa_side",), "both": ("swirl_delta", "kappa_side"),
                "thrust": ("side_thrust",)}
SINGLE_SCREW_TERMS = ("swirl_delta", "kappa_side", "side_thrust")
# their priors (centre 0, absolute sd): a zero start has no relative scale. swirl_delta: the net swirl offset
# on the rudder is a fraction of the slipstream's swirl angle (~10 deg above and below the shaft at the
# KVLCC2's loading, J_P/(2.2 eta_0) of the axial increment): 1 deg; kappa_side: issue 14's k_side 0.05 is
# kappa_side ~0.06 at the approach loading: 0.1.
# side_thrust (the propeller's lateral force / its thrust): a single screw's transverse force ahead is a few
# percent of its thrust: 0.03.
SINGLE_SCREW_PRIOR_SD = {"swirl_delta": 1.0 * math.pi / 180.0, "kappa_side": 0.1, "side_thrust": 0.03}


def marin_propeller(d):
    """D_P (m, full scale) and K_T coefficients of MARIN's propeller (quadratic through the open-water curve)."""
    yml = kvlcc2_data.read_yml(Path(d) / "model_scale_ship_data.yml")
    ow = np.loadtxt(Path(d) / "open_water_characteristics.csv", delimiter=",", skiprows=1)
    k2, k1, k0 = np.polyfit(ow[:, 0], ow[:, 1], 2)
    fit_err = float(np.max(np.abs(np.polyval([k2, k1, k0], ow[:, 0]) - ow[:, 1])))
    return {"D_P": yml["D"] * yml["scale_factor"], "k_0": float(k0), "k_1": float(k1), "k_2": float(k2)}, fit_err


def surge_force(ship, u, n, delta):
    P = ship.params
    s = ship.initial_state(u=u, n=n, delta=delta)
    return float(ship.model.body_accelerations(P, s)[0])


def straight_speed(ship, n, delta=0.0, lo=1.0, hi=15.0):
    """The straight-running speed (m/s) at shaft speed n (rpm): bisection on u_dot(u) = 0."""
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if surge_force(ship, mid, n, delta) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def balanced_R0(ship, u, n, delta):
    """R'_0 that makes the surge force 0 at (u, n, delta), straight (X'_H is linear in R'_0)."""
    P = ship.params
    m, m_x = float(P["rho"] * P["nabla"]), float(P["m_x"]) * 0.5 * float(P["rho"] * P["L"] ** 2 * P["d"])
    X = surge_force(ship, u, n, delta) * (m + m_x)
    return float(P["R_0"]) + X / (0.5 * float(P["rho"] * P["L"] * P["d"]) * u**2)


def approach_rudder(logs):
    """The mean rudder angle (rad) of the logs' approaches: the samples before each log's execute."""
    return float(np.mean([np.mean(workflow.rudder(lg)[lg.t <= workflow.execute_time(lg)]) for lg in logs]))


def balanced_rpm_excess(ship, u, n, delta):
    """rpm_excess that makes the surge force 0 at (u, n, delta), straight (bisection)."""
    lo, hi = -0.5, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if surge_force(ship.replace(rpm_excess=np.float64(mid)), u, n, delta) > 0 else (mid, hi)
    return 0.5 * (lo + hi)


CALIBRATIONS = ("rpm", "resistance")


def start_ship(d, train, calibration="rpm"):
    """kvlcc2-mmg with the MARIN propeller, R'_0 balanced at the approach, delta_0 and the logged rudder rate
    (rotation +1, the right-handed propeller, when single-screw terms are fitted)."""
    pub = jaxship.load_ship("kvlcc2-mmg")
    if any(n in EXTRA_FREE for n in SINGLE_SCREW_TERMS):
        pub = pub.replace(rotation=np.float64(1.0))
    prop, kt_err = marin_propeller(d)
    U0, n0 = sv.approach(train)
    trim = approach_rudder(train)
    ship = pub.replace(delta_0=np.float64(0.0), delta_dot_max=np.float64(sv.rudder_rate(train) * DEG_TO_RAD))
    marin = ship.replace(**{k: np.float64(v) for k, v in prop.items()})
    info = {"calibration": calibration, "U0_m_s": U0, "n0_rpm": n0, "approach_rudder_deg": trim / DEG_TO_RAD,
            "kt_fit_max_err": kt_err, "published_speed_m_s": straight_speed(pub, n0),
            "marin_propeller_published_R0_speed_m_s": straight_speed(marin, n0, trim),
            "marin_propeller": prop, "R_0_balanced_marin_propeller": balanced_R0(marin, U0, n0, trim),
            "rpm_excess_balanced": balanced_rpm_excess(ship, U0, n0, trim)}
    if calibration == "resistance":
        ship = marin.replace(R_0=np.float64(info["R_0_balanced_marin_propeller"]))
    else:
        ship = ship.replace(rpm_excess=np.float64(info["rpm_excess_balanced"]))
    if START:
        ship = jaxship.load_ship(START).replace(rotation=pub.params["rotation"])
        info["start"] = START
    return pub, ship, info


TURN_KEYS = ("advance_m", "transfer_m", "tactical_diameter_m", "steady_diameter_m", "speed_loss_frac",
             "steady_drift_deg", "steady_rate_prime", "steady_heel_deg", "peak_outward_heel_deg")


def turning_predictions(ship, n0, trim, duration=1500.0, dt=0.5):
    """35 deg turning circles to starboard and port from straight running at n0 rpm (the ship's own
    approach speed, rudder at the approach angle trim): the IMO/ITTC figures in metres and L."""
    from jaxship.manoeuvres import runners
    from jaxship.manoeuvres.metrics import turning_metrics

    u0 = straight_speed(ship, n0, trim)
    x0 = ship.initial_state(u=u0, n=n0, delta=trim)
    out = {"approach_speed_m_s": u0, "n_rpm": n0, "approach_rudder_deg": trim / DEG_TO_RAD}
    L = float(ship.params["L"])
    for side, name in ((1, "starboard"), (-1, "port")):
        traj = runners.turning(ship, rudder_deg=35.0, side=side, n=n0, dt=dt, duration=duration, x0=x0)
        m = turning_metrics(traj, ship=ship, execute_time=0.0)
        out[name] = {k: float(m[k]) for k in TURN_KEYS}
        for k in ("advance_m", "tactical_diameter_m", "steady_diameter_m"):
            out[name][k[:-2] + "_L"] = float(m[k]) / L
    return out


# Held at the captive-test values (physics first): the nonlinear hull terms and the wake-in-manoeuvres
# constants describe drift and yaw beyond what the zigzags reach (r' <= 0.45, beta <= 14 deg, against
# r' 0.8 and beta 19 deg in a 35 deg turn), where the captive tests measured them; free, the fit trades
# them against each other and the mirrored zigzags are predicted worse. w_P0 trades with R'_0 and t_P
# (the self-propulsion point): free, both run to non-physical values (< 0); R'_0 alone calibrates it.
PRIOR_SD = 0.1
FIXED = ("w_P0", "t_P", "C_1", "C_2_pos", "C_2_neg", "X_vv", "X_vr", "X_rr", "X_vvvv",
         "Y_vvv", "Y_vvr", "Y_vrr", "Y_rrr", "N_vvv", "N_vvr", "N_vrr", "N_rrr")
BASE_FIXED = FIXED       # FIXED plus --fix


NAME = "kvlcc2-mmg-fit"  # --name: the written ship's name
START = None            # --start: a ship file to start from instead of the calibrated captive set
FREE_ONLY = ()          # --free-only: exactly these free (none of the default set)
UNFIX_PRIOR = {}        # --unfix with --unfix-sd: {name: absolute prior sd} (relative sd x |captive value|)


def free_names(ship, fixed=None):
    if FREE_ONLY:
        return list(FREE_ONLY)
    fixed = FIXED if fixed is None else fixed
    return [n for n in models.default_free(ship) if n not in fixed] + list(EXTRA_FREE)


def unfix(fixed, names, rel_sd=None):
    """(fixed less names, {name: absolute prior sd}) for --unfix / --unfix-sd: the named coefficients of
    `fixed` freed; with rel_sd each gets the prior sd rel_sd x |its captive (kvlcc2-mmg) value|, else
    none (the fit's relative prior). ValueError for a name that `fixed` does not hold."""
    not_fixed = [n for n in names if n not in fixed]
    if not_fixed:
        raise ValueError(f"--unfix: {not_fixed} are not held (FIXED: {', '.join(fixed)})")
    priors = {}
    if rel_sd is not None:
        captive = jaxship.load_ship("kvlcc2-mmg").params
        priors = {n: rel_sd * abs(float(captive[n])) for n in names}
    return tuple(n for n in fixed if n not in names), priors


@contextlib.contextmanager
def absolute_priors(sd_by_name):
    """While the block runs, the relative priors of the names in sd_by_name have these absolute sds
    (centred on the start, as before): a term that starts at 0 has no relative scale of its own."""
    relative_prior = losses.relative_prior

    def prior(params, names, rel_sd):
        out = relative_prior(params, names, rel_sd)
        for n in names:
            if n in sd_by_name:
                out[n] = (out[n][0], float(sd_by_name[n]))
        return out

    losses.relative_prior = prior
    try:
        yield
    finally:
        losses.relative_prior = relative_prior


# captive-test values (kvlcc2-mmg) of the rudder-inflow and wake coefficients, against which the fitted
# values are reported (captive_check): z = (fitted - captive) / (prior sd); a |z| above 2 is a finding.
CAPTIVE_CHECK = ("epsilon", "kappa", "l_R", "gamma_neg", "gamma_pos", "w_P0", "t_P", "C_2_pos", "C_2_neg")


def captive_check(ship, prior_sd=PRIOR_SD):
    """{name: {captive, fitted, z, outside}} for CAPTIVE_CHECK; z in prior sds (relative sd prior_sd)."""
    pub = jaxship.load_ship("kvlcc2-mmg")
    out = {}
    for n in CAPTIVE_CHECK:
        c, f = float(pub.params[n]), float(ship.params[n])
        z = (f - c) / (prior_sd * abs(c))
        out[n] = {"captive": c, "fitted": f, "z": z, "outside_2sd": abs(z) > 2.0}
    return out


def calibration_lines(info):
    if info.get("start"):
        return [f"STARTED FROM {info['start']} (--start; its file says how it was made, from the captive set): only the",
                "free terms below differ from it, with priors centred on its values."]
    if info["calibration"] == "resistance":
        p = info["marin_propeller"]
        return ["Changed from kvlcc2-mmg before the fit: the MARIN model's propeller (D_P 0.204 m x 45.7, K_T the quadratic",
                f"through MARIN's open-water curve: k_0 {p['k_0']:.4f}, k_1 {p['k_1']:.4f}, k_2 {p['k_2']:.4f}); R_0 balanced at "
                f"the logs' approach ({info['U0_m_s']:.3f} m/s at {info['n0_rpm']:.1f} rpm): {info['R_0_balanced_marin_propeller']:.4f};"]
    return ["Self-propulsion point calibrated (the one change from kvlcc2-mmg before the fit): rpm_excess "
            f"{info['rpm_excess_balanced']:.4f}, so that the",
            f"captive-test propeller balances the published R'_0 at the logs' approach ({info['U0_m_s']:.3f} m/s at "
            f"{info['n0_rpm']:.1f} rpm, rudder {info['approach_rudder_deg']:.2f} deg);",
            f"the published set as it is runs at {info['published_speed_m_s']:.3f} m/s there. The logged rudder rate."]


def comments(res, train, test, info):
    if info.get("start"):
        return started_comments(res, train, test, info)
    return [
        "KVLCC2 tanker, MMG standard method (jaxship/models/mmg.py), IDENTIFIED from the MARIN SIMMAN 2008",
        "free-running zigzags by jaxship's tools (OutputError + Levenberg-Marquardt), starting from kvlcc2-mmg (the",
        "published captive-test set, whose file gives the source of every starting value):",
        f"    {COMMAND}   (regenerates this file; needs the MARIN KVLCC2 files: docs/kvlcc2.md, \"Getting the data\")",
        f"Fitted on: {', '.join(ZIGZAGS[k] for k in train)}. Not used (predicted): "
        f"{', '.join(ZIGZAGS[k] for k in test) or 'none'}.",
        *calibration_lines(info),
        f"Free ({len(res.free)}): {', '.join(res.free)}.",
        f"Fit: {res.status} after {res.result.iterations} LM iterations; weighted residual RMS {res.rms_start:.3g} -> "
        f"{res.rms_end:.3g}.",
        f"Priors (MAP; {info['prior_sd']:g} relative sd, "
        "centred on the captive-test values: real prior information) on every free coefficient.",
        "Poorly identified (posterior relative se > 10%): " + (", ".join(res.ident.poorly) or "none") + ".",
        "Held at the captive-test values (datasets/fit_kvlcc2_mmg.py FIXED says why): the nonlinear hull terms, the",
        "wake (w_P0, t_P, C_1, C_2), the rudder and interaction (A_R, f_alpha, t_R, a_H, x_H), added masses.",
        *([f"Also held at the captive values (--fix): {', '.join(n for n in FIXED if n not in BASE_FIXED)} (the rudder "
           "inflow at a turn's drift and yaw rate, which the zigzags do not reach; docs/kvlcc2.md)."]
          if len(FIXED) > len(BASE_FIXED) else []),
        ("delta_0 (static rudder inflow offset) fitted. " if "delta_0" in res.free else "")
        + ("Single-screw terms ([propeller_rudder], right-handed propeller) fitted with priors of sd "
           + ", ".join(f"{SINGLE_SCREW_PRIOR_SD[n]:.4g} on {n}" for n in SINGLE_SCREW_TERMS if n in res.free)
           + " about 0. " if any(n in res.free for n in SINGLE_SCREW_TERMS) else "")
        + "Exact products (jaxship.models.mmg.IDENTIFICATION) would be fixed if their partners were free.",
        *closed_loop_lines(info.get("closed_loop")),
        "Roll: GM, k_xx (HSVA), KG (assumed) fixed; lever-arm depths z_H, z_R and zeta_roll fitted. docs/kvlcc2.md.",
    ]


def started_comments(res, train, test, info):
    """The header of a ship fitted from another (--start): what was fitted on what, and its status."""
    return [
        f"KVLCC2 tanker, MMG standard method (jaxship/models/mmg.py): {info['start']} (whose file says how it was",
        f"made) with only {', '.join(res.free)} fitted, every other value {info['start']}'s.",
        f"    {COMMAND} --start {info['start']} --free-only {','.join(res.free)} ...",
        f"Fitted on: {', '.join(ZIGZAGS[k] for k in train)}. Not used (predicted): "
        f"{', '.join(ZIGZAGS[k] for k in test) or 'none'}.",
        f"Fit: {res.status} after {res.result.iterations} LM iterations; weighted residual RMS {res.rms_start:.3g} -> "
        f"{res.rms_end:.3g}.",
        "Priors (MAP): " + ", ".join(f"sd {SINGLE_SCREW_PRIOR_SD[n]:.4g} on {n} about 0" if n in SINGLE_SCREW_PRIOR_SD
                                     else f"relative sd {info['prior_sd']:g} on {n}" for n in res.free) + ".",
        "EXPERIMENTAL when no run is held out: docs/kvlcc2.md, section 5.",
    ]


# The closed-loop stage (fit_closed_loop, --closed-loop): the coefficients that shape the heading response,
# refined on the zigzags simulated as they were run (validation.zigzag_replay), the same simulation as the
# closed-loop predictions; roll (z_H, z_R, zeta_roll) stays at the output-error fit (the closed-loop
# residuals are psi, r, u). Not the default: in the leave-one-out it improved two held-out logs and worsened
# two (docs/kvlcc2.md).
# Less any name held by --fix, plus the single-screw terms being fitted (with their physical priors).
CLOSED_LOOP_FREE = ("R_0", "Y_v", "Y_r", "N_v", "N_r", "epsilon", "kappa", "l_R", "gamma_neg", "gamma_pos")
CLOSED_LOOP_CHANNELS = {"psi": 0.5 * DEG_TO_RAD, "r": 0.01 * DEG_TO_RAD, "u": 0.05}     # the output-error fit's weights (SI)


def fit_closed_loop(ship, prior_ship, logs, prior_sd=PRIOR_SD, names=CLOSED_LOOP_FREE, max_nfev=40, dt=0.5):
    """Refine `names` of `ship` on zigzag `logs` simulated closed loop: least squares (scipy, finite
    differences of 1%, the switching is discrete) on the weighted psi, r, u residuals, with the
    output-error fit's priors (relative sd prior_sd, centred on prior_ship's values). -> (ship, info)."""
    from scipy.optimize import least_squares

    centre = np.array([float(prior_ship.params[n]) for n in names])
    # a term that starts at 0 (the single-screw terms) has its physical sd, as in the output-error fit
    sd = np.array([SINGLE_SCREW_PRIOR_SD[n] if c == 0 and n in SINGLE_SCREW_PRIOR_SD else prior_sd * abs(c)
                   for n, c in zip(names, centre)])
    if np.any(sd == 0):
        raise ValueError(f"fit_closed_loop: {[n for n, s in zip(names, sd) if s == 0]} have a captive value of 0 "
                         "(a relative prior needs a non-zero centre)")

    x0 = np.array([float(ship.params[n]) for n in names])
    scale = np.where(x0 != 0, np.abs(x0), sd)     # z = (x - x0) / scale: scipy's steps are absolute below |z| = 1

    def with_values(x):
        return ship.replace(**{n: np.float64(v) for n, v in zip(names, x)})

    def residuals(z):
        x = x0 + scale * np.asarray(z)
        s, out = with_values(x), []
        for lg in logs:
            sim = validation.zigzag_replay(s, lg, dt)
            t = np.asarray(sim.t)
            for name, sigma in CLOSED_LOOP_CHANNELS.items():
                y = np.interp(t, lg.t, lg.columns[name])
                out.append((np.asarray(getattr(sim.state, name)) - y) / sigma)
        return np.concatenate(out + [(x - centre) / sd])

    z0 = np.zeros(len(names))
    r0 = residuals(z0)
    sol = least_squares(residuals, z0, diff_step=0.01, max_nfev=max_nfev)
    x = x0 + scale * sol.x
    info = {"names": list(names), "status": int(sol.status), "evaluations": int(sol.nfev),
            "cost_start": float(0.5 * r0 @ r0), "cost_end": float(0.5 * sol.fun @ sol.fun),
            "before": dict(zip(names, map(float, x0))), "after": dict(zip(names, map(float, x)))}
    return with_values(x), info


def closed_loop_lines(cl):
    if not cl:
        return []
    return ["Then refined closed loop (fit_closed_loop: the zigzags simulated as run, heading-triggered reversals",
            f"through the steering machine; same priors): {', '.join(cl['names'])}; cost {cl['cost_start']:.4g} -> "
            f"{cl['cost_end']:.4g} in {cl['evaluations']} evaluations."]


RUDDER_ZERO = "logged"   # --rudder-zero: "approach" reads each log's rudder from its approach angle (rudder_zeroed)


def rudder_zeroed(logs):
    """--rudder-zero approach: each log's rudder read from its own approach angle (the angle held before
    execute, describe.approach_rudder, taken as the run's neutral rudder), i.e. the rudder columns shifted
    by it. The MARIN series held +0.82 deg (both 10/10 runs) and -0.14/-0.19 deg (the 20/20 runs) through
    the approach at the same speed and rpm: a neutral rudder that differs by 1 deg between two series of
    one ship. Part of the set-up, not of the response, so the held-out log's own value is used too."""
    from identification.trials import describe

    out = []
    for lg in logs:
        zero = describe.approach_rudder(lg)
        cols = {k: (v - zero if k in ("delta", "delta_c") else v) for k, v in lg.columns.items()}
        meta = dict(lg.meta)
        if meta.get("initial_state") and "delta" in meta["initial_state"]:
            meta["initial_state"] = {**meta["initial_state"], "delta": meta["initial_state"]["delta"] - zero}
        meta["rudder_zero_rad"] = zero
        fine = {k: ((tf, vf - zero) if k in ("delta", "delta_c") else (tf, vf)) for k, (tf, vf) in lg.fine_inputs.items()}
        out.append(type(lg)(lg.t, cols, meta, lg.path, fine))
    return out


def read_logs_as_run(d, keys):
    logs = read_logs(d, keys)
    return rudder_zeroed(logs) if RUDDER_ZERO == "approach" else logs


def fit(d, train, test, out=None, max_iter=60, tol=1e-7, progress=True, dt=0.5, prior_sd=PRIOR_SD, priors="relative",
        calibration="rpm", closed_loop=False):
    train_logs, test_logs = read_logs_as_run(d, train), read_logs_as_run(d, test)
    pub, start, info = start_ship(d, train_logs, calibration)
    info["prior_sd"] = prior_sd
    t0, c0 = time.perf_counter(), time.process_time()
    with absolute_priors({**{n: sd for n, sd in SINGLE_SCREW_PRIOR_SD.items() if n in EXTRA_FREE}, **UNFIX_PRIOR}):
        res = _run(start, train, train_logs, test_logs, max_iter, tol, progress, dt, prior_sd, priors)
    info["output_error_fit_s"] = time.perf_counter() - t0
    info["closed_loop"] = None
    if closed_loop:
        zigzags = [lg for lg in train_logs if workflow.is_zigzag(lg)]
        # the closed-loop names less those held (--fix), plus the single-screw terms being fitted
        names = tuple(n for n in CLOSED_LOOP_FREE if n not in FIXED) + tuple(
            n for n in EXTRA_FREE if n in SINGLE_SCREW_TERMS)
        ship, info["closed_loop"] = fit_closed_loop(res.ship, start, zigzags, prior_sd=prior_sd, dt=dt, names=names)
        ship.meta.update(res.ship.meta)
        res.ship = ship
    info["fit_s"] = time.perf_counter() - t0
    info["fit_cpu_s"] = time.process_time() - c0
    if out:
        workflow.write_ship(res.ship, out, comments(res, train, test, info))
        res.ship = jaxship.load_ship(out)   # predictions use the ship as written
    fitted = res.ship
    U0, n0 = info["U0_m_s"], info["n0_rpm"]
    info["fitted_speed_m_s"] = straight_speed(fitted, n0, info["approach_rudder_deg"] * DEG_TO_RAD)
    info["fitted_speed_error_frac"] = info["fitted_speed_m_s"] / U0 - 1.0
    info["captive_check"] = captive_check(fitted, prior_sd)
    return res, info, train_logs, test_logs


def _run(start, train, train_logs, test_logs, max_iter, tol, progress, dt, prior_sd, priors):
    return workflow.run(start, train_logs, test_logs, workflow.Options(
        free=free_names(start), priors=priors, prior_sd=prior_sd, threshold=0.1, dt=dt, max_iter=max_iter,
        tol=tol, progress=progress, out=None,
        meta={"name": NAME, "model": "mmg",
              "description": "KVLCC2 tanker (full scale, Froude-scaled 1:45.7), MMG standard method identified from "
                             "the MARIN SIMMAN 2008 free-running zigzags, starting from the captive-test set"
                             + (" (through kvlcc2-mmg-fit), with the single-screw terms" if START else ""),
              "source": f"identified by `{COMMAND}` from MARIN {', '.join(train)} (kvlcc2-mmg as the start and prior)"}))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=None)
    ap.add_argument("--train", default="zz_10,zz_20")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--img", default=str(IMG))
    ap.add_argument("--max-iter", type=int, default=60)
    ap.add_argument("--loo", action="store_true", help="leave-one-out over the four zigzags (no ship file written)")
    ap.add_argument("--published", action="store_true", help="predict all four with kvlcc2-mmg and kvlcc2-bj, no fit")
    ap.add_argument("--priors", default="relative", choices=("relative", "minimal", "none"),
                    help="relative: every free coefficient (the default; the captive values are prior "
                         "information); minimal: identification.minimal_priors")
    ap.add_argument("--prior-sd", type=float, default=PRIOR_SD, help="relative sd of the priors (default 0.1)")
    ap.add_argument("--calibration", default="rpm", choices=CALIBRATIONS,
                    help="self-propulsion point: rpm (rpm_excess, captive-test propeller; default) or resistance "
                         "(R'_0 with MARIN's propeller)")
    ap.add_argument("--asymmetry", action="store_true",
                    help="also fit delta_0 (a static rudder inflow-angle offset), started at 0 (in effect no prior)")
    ap.add_argument("--closed-loop", action="store_true",
                    help="add the closed-loop stage (fit_closed_loop) after the output-error fit; with --loo the "
                         "JSON is kvlcc2_mmg_loo_closed_loop.json (not the default: docs/kvlcc2.md)")
    ap.add_argument("--single-screw", default="none", choices=tuple(SINGLE_SCREW),
                    help="fit jaxship.models.mmg's single-screw terms (rotation +1): swirl (swirl_delta, the "
                         "loading-dependent inflow-angle offset), side (kappa_side, the side-dependent slipstream), "
                         "both, thrust (side_thrust, the propeller's lateral force per unit thrust); default none "
                         "(the symmetric terms of the paper)")
    ap.add_argument("--rudder-zero", default="logged", choices=("logged", "approach"),
                    help="approach: read each log's rudder from its approach angle (rudder_zeroed: the neutral "
                         "rudder of the run); default logged (the rudder as printed)")
    ap.add_argument("--fix", default="", help="comma-separated coefficients also held at the captive values")
    ap.add_argument("--unfix", default="", help="comma-separated coefficients of FIXED freed (e.g. the nonlinear "
                                                "yaw terms N_vvr,N_vrr,N_rrr), each with the relative captive "
                                                "prior (--prior-sd, or --unfix-sd) like every free coefficient")
    ap.add_argument("--unfix-sd", type=float, default=None,
                    help="relative prior sd of the --unfix coefficients about their captive values (default "
                         "--prior-sd)")
    ap.add_argument("--loo-folds", default="", help="with --loo: only these held-out logs (comma-separated; "
                                                    "default all four)")
    ap.add_argument("--loo-out", default=None, help="the --loo JSON (default docs/img/kvlcc2_mmg_loo.json, "
                                                    "kvlcc2_mmg_loo_closed_loop.json with --closed-loop)")
    ap.add_argument("--start", default=None, help="start from this ship file (e.g. kvlcc2-mmg-fit) instead of the "
                                                  "calibrated captive set; the priors are centred on it")
    ap.add_argument("--name", default="kvlcc2-mmg-fit", help="name of the written ship (default kvlcc2-mmg-fit)")
    ap.add_argument("--free-only", default="", help="comma-separated: exactly these coefficients free")
    ap.add_argument("--fit-json", default=None, help="the fit's JSON (default docs/img/kvlcc2_mmg_fit.json)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    global EXTRA_FREE, FIXED, START, FREE_ONLY, NAME, RUDDER_ZERO, UNFIX_PRIOR
    START, NAME, RUDDER_ZERO = args.start, args.name, args.rudder_zero
    FREE_ONLY = tuple(n.strip() for n in args.free_only.split(",") if n.strip())
    EXTRA_FREE = (("delta_0",) if args.asymmetry else ()) + SINGLE_SCREW[args.single_screw]
    extra_fixed = tuple(n.strip() for n in args.fix.split(",") if n.strip())
    unknown = [n for n in extra_fixed if n not in jaxship.load_ship("kvlcc2-mmg").params]
    if unknown:
        ap.error(f"--fix: {unknown} are not kvlcc2-mmg coefficients")
    try:
        FIXED, UNFIX_PRIOR = unfix(FIXED, [n.strip() for n in args.unfix.split(",") if n.strip()], args.unfix_sd)
    except ValueError as e:
        ap.error(str(e))
    FIXED = FIXED + extra_fixed
    d = kvlcc2_data.data_dir(args.data)
    img = Path(args.img)
    img.mkdir(parents=True, exist_ok=True)
    results = {"command": COMMAND + " " + " ".join(argv if argv is not None else sys.argv[1:])}
    if args.published:
        logs = read_logs(d, list(ZIGZAGS))
        pub, start, info = start_ship(d, read_logs(d, ["zz_10", "zz_20"]))
        results["approach"] = info
        for name, ship in (("kvlcc2-mmg", pub), ("kvlcc2-bj", jaxship.load_ship("kvlcc2-bj"))):
            results[name] = validation.validate(ship, logs, plot=img / f"kvlcc2_published_{name}.png")
            results[name + "_closed_loop"] = validation.validate(ship, logs, rudder="zigzag")
            print(validation.text(results[name], name + ", logged rudder"))
            print(validation.text(results[name + "_closed_loop"], name + ", zigzag closed loop"))
        results["turning_kvlcc2-mmg"] = turning_predictions(pub, info["n0_rpm"], 0.0)
        results["turning_kvlcc2-bj"] = turning_predictions(jaxship.load_ship("kvlcc2-bj"), info["n0_rpm"], 0.0)
        print(json.dumps({k: results[k] for k in ("approach", "turning_kvlcc2-mmg", "turning_kvlcc2-bj")}, indent=1))
        validation.write_json(results, img / "kvlcc2_mmg_published.json")
        return 0
    if args.loo:
        rows = []
        loo_out = args.loo_out or img / ("kvlcc2_mmg_loo_closed_loop.json" if args.closed_loop
                                         else "kvlcc2_mmg_loo.json")
        folds = [k.strip() for k in args.loo_folds.split(",")] if args.loo_folds else list(ZIGZAGS)
        for held in folds:
            train = [k for k in ZIGZAGS if k != held]
            res, info, _, test_logs = fit(d, train, [held], out=None, max_iter=args.max_iter,
                                          progress=not args.no_progress, priors=args.priors,
                                           prior_sd=args.prior_sd, calibration=args.calibration,
                                           closed_loop=args.closed_loop)
            v = validation.validate(res.ship, test_logs)
            vc = validation.validate(res.ship, test_logs, rudder="zigzag")
            row = vc["logs"][0]
            errors = [abs(row[k]["error"]) for k in ("overshoot_1_deg", "overshoot_2_deg")]
            # the zigzag as run (datasets.kvlcc2_mmg_data_check.replay): each reversal at the heading change at
            # which the run made it and each plateau's own rudder angle, read from the log's set-up
            from datasets.kvlcc2_mmg_data_check import replay as replay_as_run
            as_run = replay_as_run(res.ship, test_logs[0], as_run=True)
            measured = [row[k]["measured"] for k in ("overshoot_1_deg", "overshoot_2_deg")]
            as_run_errors = [a - m for a, m in zip(as_run, measured)]
            rows.append({"held_out": held, "train": train, "fit_s": info["fit_s"], "fit_cpu_s": info["fit_cpu_s"],
                         "load_average": list(__import__("os").getloadavg()), "rudder_zero": RUDDER_ZERO,
                         "status": res.status,
                         "iterations": res.result.iterations, "free": res.free,
                         "values": {n: float(res.ship.params[n]) for n in res.free},
                         "captive_check": info["captive_check"], "closed_loop_stage": info["closed_loop"],
                         "closed_loop_overshoot_errors_deg": errors,
                         "both_within_1_5_deg": bool(max(errors) <= 1.5),
                         "as_run_overshoots_deg": as_run, "as_run_overshoot_errors_deg": as_run_errors,
                         "as_run_both_within_1_5_deg": bool(max(map(abs, as_run_errors)) <= 1.5),
                         "validation": v, "validation_closed_loop": vc})
            print(f"held out {held}: {res.status}, {info['fit_s']:.0f} s; " + validation.text(v, "logged rudder")
                  + "\n" + validation.text(vc, "zigzag closed loop")
                  + f"\n  as run: overshoots {as_run[0]:.2f} / {as_run[1]:.2f} vs {measured[0]:.2f} / {measured[1]:.2f} deg",
                  flush=True)
            results["leave_one_out"] = rows
            results["folds_within_1_5_deg"] = sum(r["both_within_1_5_deg"] for r in rows)
            results["folds_run"] = len(rows)
            results["as_run_folds_within_1_5_deg"] = sum(r["as_run_both_within_1_5_deg"] for r in rows)
            validation.write_json(results, loo_out)     # after every fold: a stopped run keeps its folds
        print("folds with both held-out overshoots within 1.5 deg (closed loop): "
              f"{results['folds_within_1_5_deg']} of {len(rows)}")
        return 0
    train = [s.strip() for s in args.train.split(",")]
    test = [k for k in ZIGZAGS if k not in train]
    res, info, train_logs, test_logs = fit(d, train, test, out=args.out, max_iter=args.max_iter,
                                           progress=not args.no_progress, priors=args.priors,
                                           prior_sd=args.prior_sd, calibration=args.calibration,
                                           closed_loop=args.closed_loop)
    results.update({"approach": info, "free": res.free, "priors": list(res.priors), "status": res.status,
                    "iterations": res.result.iterations, "poorly_identified": list(res.ident.poorly),
                    "weighted_rms_start": res.rms_start, "weighted_rms_end": res.rms_end,
                    "values": {n: float(res.ship.params[n]) for n in res.free},
                    "start_values": {n: float(res.start.params[n]) for n in res.free},
                    "rel_se": dict(zip(res.ident.names, map(float, res.ident.rel_se)))
                    if hasattr(res.ident, "names") else None})
    results["captive_check"] = info["captive_check"]
    results["fitted"] = validation.validate(res.ship, train_logs, plot=img / "kvlcc2_mmg_fit.png")
    results["fitted_closed_loop"] = validation.validate(res.ship, train_logs, rudder="zigzag",
                                                        plot=img / "kvlcc2_mmg_fit_closed_loop.png" if not test_logs
                                                        else None)
    if test_logs:
        results["predicted"] = validation.validate(res.ship, test_logs, plot=img / "kvlcc2_mmg_prediction.png")
        results["predicted_closed_loop"] = validation.validate(res.ship, test_logs, rudder="zigzag",
                                                               plot=img / "kvlcc2_mmg_prediction_closed_loop.png")
    bj_ship = jaxship.load_ship("kvlcc2-bj")
    results["kvlcc2-bj_closed_loop"] = validation.validate(bj_ship, train_logs + test_logs, rudder="zigzag")
    print(f"{res.status} after {res.result.iterations} iterations in {info['fit_s']:.1f} s; straight speed at "
          f"{info['n0_rpm']:.1f} rpm {info['fitted_speed_m_s']:.4f} vs approach {info['U0_m_s']:.4f} m/s "
          f"({100 * info['fitted_speed_error_frac']:+.2f}%); priors on {list(res.priors)}; poorly {res.ident.poorly}")
    results["turning"] = turning_predictions(res.ship, info["n0_rpm"], info["approach_rudder_deg"] * DEG_TO_RAD)
    print(json.dumps(results["turning"], indent=1))
    print(json.dumps(results["captive_check"], indent=1))
    print(validation.text(results["fitted"], "fitted"))
    print(validation.text(results["fitted_closed_loop"], "fitted, zigzag closed loop"))
    if test_logs:
        print(validation.text(results["predicted"], "predicted"))
        print(validation.text(results["predicted_closed_loop"], "predicted, zigzag closed loop"))
    print(validation.text(results["kvlcc2-bj_closed_loop"], "kvlcc2-bj, zigzag closed loop"))
    validation.write_json(results, Path(args.fit_json) if args.fit_json else img / "kvlcc2_mmg_fit.json")
    return 0 if res.status == "converged" else 1


if __name__ == "__main__":
    sys.exit(main())
