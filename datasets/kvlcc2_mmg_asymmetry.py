"""Why kvlcc2-mmg-fit, fitted on zz_10 and zz_20, does not predict zz_-10 and zz_-20:
the experiments behind docs/kvlcc2.md's "Port/starboard asymmetry" section.

    python -m datasets.kvlcc2_mmg_asymmetry [--data DIR] [--only NAME,...]

Writes docs/img/kvlcc2_mmg_asymmetry.json (no ship file). Every configuration is
an output-error fit (identification.workflow, LM, the same logs, weights and
priors as datasets/fit_kvlcc2_mmg.py) followed by the predictions of all four
zigzags, with the logged rudder and closed loop (identification.validation).

It also splits the measured overshoots into a side and an order effect
(side_and_order): the two training runs are both port-first, so in them the
side (port overshoots larger) and the order (second overshoot larger) are
aliased.

Two kinds of run:
  * split: fitted on zz_10 and zz_20 (both port-first), predicting zz_-10 and
    zz_-20: other losses (multiple shooting), stronger priors, l'_R fixed,
    extra asymmetry terms;
  * in-sample: fitted on all four, to see whether the structure can represent
    the four runs at once at all. A prediction is not expected to beat that.

Issue 24 (--single-screw): the model's own single-screw terms (jaxship.models.mmg
[propeller_rudder]: swirl_delta, the loading-dependent inflow-angle offset, and
kappa_side, the side-dependent slipstream) in leave-one-out over the four
zigzags, with and without them, with the filed free set and with the
rudder-inflow values that only turns see (l'_R, gamma_R) held at the captive
values; plus the fits on all four and their 35 deg turns both sides:

    python -m datasets.kvlcc2_mmg_asymmetry --single-screw [--run]

--run makes the fits (datasets/fit_kvlcc2_mmg.py --loo / --train all four,
each variant's JSON under docs/img/, LOO_VARIANTS and FULL_VARIANTS say which);
without it the committed JSONs are summarised into
docs/img/kvlcc2_mmg_single_screw.json.

The extra asymmetry terms below are an EXPERIMENT, not part of jaxship.models.mmg:
Y_0 and N_0 (constant sway force and yaw moment, MMG prime, as a single
screw's static side force) and k_side (the rudder normal force scaled by
1 + k_side sign(F_N): a different rudder effectiveness to port and to
starboard, as a propeller's swirl gives). They are added here by wrapping
mmg.forces and mmg.rudder_normal_force while each run lasts (extension()).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import time
from pathlib import Path

if __name__ == "__main__" and not __package__:   # run as a file: the imports need the repository root
    raise SystemExit("run it from the repository root as a module: python -m datasets.kvlcc2_mmg_asymmetry")

import numpy as np

import identification  # noqa: F401  (float64)
import jax.numpy as jnp
from datasets import fit_kvlcc2_mmg as F, kvlcc2_data
from identification import validation, workflow
from jaxship.models import mmg
from jaxship.ship import Ship

ROOT = Path(__file__).resolve().parents[1]

COMMAND = "python -m datasets.kvlcc2_mmg_asymmetry"
SPLIT = ("zz_10", "zz_20")
ALL = tuple(F.ZIGZAGS)
EXTENSION = ("Y_0", "N_0", "k_side")
_F_SIGN = 2.0e4     # N: tanh(F_N / _F_SIGN) is sign(F_N) beyond ~0.1 deg of inflow angle at full scale

_rudder_normal_force, _forces = mmg.rudder_normal_force, mmg.forces


def _rudder_normal_force_ext(P, U, u_P, n2KT, beta, r_prime, delta):
    f = _rudder_normal_force(P, U, u_P, n2KT, beta, r_prime, delta)
    return f * (1.0 + P.get("k_side", 0.0) * jnp.tanh(f / _F_SIGN))


def _forces_ext(P, s):
    f = dict(_forces(P, s))
    q = 0.5 * P["rho"] * P["L"] * P["d"] * f["U"] ** 2
    f["Y_H"] = f["Y_H"] + q * P.get("Y_0", 0.0)
    f["N_H"] = f["N_H"] + q * P["L"] * P.get("N_0", 0.0)
    return f


@contextlib.contextmanager
def extension():
    """The extra terms in jaxship.models.mmg while the block runs (importing this script changes nothing)."""
    mmg.rudder_normal_force, mmg.forces = _rudder_normal_force_ext, _forces_ext
    try:
        yield
    finally:
        mmg.rudder_normal_force, mmg.forces = _rudder_normal_force, _forces

# name: (training logs, free = "model" (the script's FIXED held) | "all" (only w_P0, t_P held),
#        extra free names, fixed extra, workflow option overrides)
CONFIGS = {
    "split_filed": (SPLIT, "model", (), (), {}),
    "split_multiple_shooting_4": (SPLIT, "model", (), (), {"loss": "multiple-shooting", "segments": 4}),
    "split_multiple_shooting_8": (SPLIT, "model", (), (), {"loss": "multiple-shooting", "segments": 8}),
    "split_prior_sd_0.03": (SPLIT, "model", (), (), {"prior_sd": 0.03}),
    "split_l_R_fixed": (SPLIT, "model", (), ("l_R",), {}),
    "split_extension": (SPLIT, "model", ("delta_0",) + EXTENSION, (), {}),
    "split_all_free_extension": (SPLIT, "all", ("delta_0",) + EXTENSION, (), {"prior_sd": 0.3}),
    "in_sample_filed": (ALL, "model", (), (), {}),
    "in_sample_all_free": (ALL, "all", ("delta_0",), (), {"prior_sd": 0.3}),
    "in_sample_all_free_static": (ALL, "all", ("delta_0", "Y_0", "N_0"), (), {"prior_sd": 0.3}),
    "in_sample_all_free_extension": (ALL, "all", ("delta_0",) + EXTENSION, (), {"prior_sd": 0.3}),
}


def with_extension(ship):
    params, groups = dict(ship.params), dict(ship.groups)
    for k in EXTENSION:
        params[k], groups[k] = np.float64(0.0), "asymmetry"
    return Ship(ship.model, params, groups, ship.meta)


def rows(report):
    out = {}
    for row in report["logs"]:
        key = next(k for k, f in F.ZIGZAGS.items() if f == row["log"])
        out[key] = {"rms_psi_deg": row["rms_psi_deg"],
                    "overshoot_1_deg": [row["overshoot_1_deg"]["predicted"], row["overshoot_1_deg"]["measured"]],
                    "overshoot_2_deg": [row["overshoot_2_deg"]["predicted"], row["overshoot_2_deg"]["measured"]]}
    return out


def run(d, name):
    with extension():
        return _run(d, name)


def _run(d, name):
    train, free_kind, extra, fix, opts = CONFIGS[name]
    logs = F.read_logs(d, ALL)
    train_logs = [lg for k, lg in zip(ALL, logs) if k in train]
    _, start, _ = F.start_ship(d, train_logs)
    start = with_extension(start)
    held = ("w_P0", "t_P") if free_kind == "all" else F.FIXED
    free = F.free_names(start, held + fix) + list(extra)
    kw = dict(free=free, priors="relative", prior_sd=F.PRIOR_SD, threshold=0.1, dt=0.5, max_iter=60, tol=1e-7,
              progress=False, out=None)
    kw.update(opts)
    t0 = time.perf_counter()
    res = workflow.run(start, train_logs, [], workflow.Options(**kw))
    fit_s = time.perf_counter() - t0
    return {"train": list(train), "free": res.free, "options": opts, "status": res.status,
            "iterations": res.result.iterations, "fit_s": fit_s, "weighted_rms_end": res.rms_end,
            "values": {n: float(res.ship.params[n]) for n in res.free},
            "logged_rudder": rows(validation.validate(res.ship, logs)),
            "closed_loop": rows(validation.validate(res.ship, logs, rudder="zigzag"))}


def line(name, r):
    def fmt(v):
        return f"{v['rms_psi_deg']:.2f} {v['overshoot_1_deg'][0]:.2f}/{v['overshoot_2_deg'][0]:.2f}"
    return (f"{name}: {r['status']}, {r['iterations']} it, {r['fit_s']:.0f} s\n"
            + "\n".join(f"  {how:13s} " + "  ".join(f"{k} {fmt(r[how][k])}" for k in ALL)
                        for how in ("logged_rudder", "closed_loop")))


def side_and_order(measured):
    """The measured overshoots split into a side effect and an order effect, per rudder angle.

    With o1, o2 the first and second overshoots, a port-first run gives o2 - o1 = order - side and a
    starboard-first run o2 - o1 = order + side, where side is how much larger a port overshoot is
    than a starboard one and order how much larger the second is than the first. Two port-first
    runs (zz_10, zz_20) measure only order - side: the two are aliased in the training set."""
    out = {}
    for angle in ("10", "20"):
        port_first, stbd_first = measured[f"zz_{angle}"], measured[f"zz_-{angle}"]
        dp = port_first["overshoot_2_deg"][1] - port_first["overshoot_1_deg"][1]
        ds = stbd_first["overshoot_2_deg"][1] - stbd_first["overshoot_1_deg"][1]
        out[f"{angle}/{angle}"] = {"order_minus_side_deg": dp, "order_plus_side_deg": ds,
                                   "side_deg": 0.5 * (ds - dp), "order_deg": 0.5 * (ds + dp)}
    return out


# issue 24: name -> (fit_kvlcc2_mmg options, JSON under docs/img). CAPTIVE_INFLOW: held at the captive values,
# because a zigzag never reaches the drift and yaw rate at which they shape a 35 deg turn (issue 24's warning:
# freed on all four zigzags, gamma_R goes to 1.45 / 1.63).
CAPTIVE_INFLOW = "l_R,gamma_neg,gamma_pos"
LOO_VARIANTS = {
    "filed": ([], "kvlcc2_mmg_loo.json"),
    "single_screw": (["--single-screw", "both"], "kvlcc2_mmg_loo_single_screw.json"),
    "captive_inflow": (["--fix", CAPTIVE_INFLOW], "kvlcc2_mmg_loo_captive_inflow.json"),
    "captive_inflow_single_screw": (["--single-screw", "both", "--fix", CAPTIVE_INFLOW],
                                    "kvlcc2_mmg_loo_captive_inflow_single_screw.json"),
}
FULL_VARIANTS = {
    "single_screw": (["--single-screw", "both"], "kvlcc2_mmg_fit4_single_screw.json"),
    "captive_inflow_single_screw": (["--single-screw", "both", "--fix", CAPTIVE_INFLOW],
                                    "kvlcc2_mmg_fit4_captive_inflow_single_screw.json"),
    # kvlcc2-mmg-fit as it is, only the two single-screw terms fitted on all four (kvlcc2-mmg-asym)
    "single_screw_only": (["--single-screw", "both", "--start", "kvlcc2-mmg-fit", "--name", "kvlcc2-mmg-asym",
                           "--free-only", "swirl_delta,kappa_side"], "kvlcc2_mmg_fit4_single_screw_only.json"),
}
TURN_SUMMARY = ("advance_L", "tactical_diameter_L", "steady_diameter_L", "speed_loss_frac", "steady_drift_deg")


def _turns(turning):
    return {side: {k: turning[side][k] for k in TURN_SUMMARY} for side in ("starboard", "port")}


def single_screw_study(d, run=False, img=F.IMG):
    """Leave-one-out with and without the single-screw terms (LOO_VARIANTS), the fits on all four
    (FULL_VARIANTS) and the 35 deg turns: a summary dict (every number from the variants' JSONs)."""
    if run:
        for opts, name in LOO_VARIANTS.values():
            F.main(["--data", str(d), "--loo", "--no-progress", "--loo-out", str(img / name)] + opts)
        for key, (opts, name) in FULL_VARIANTS.items():
            F.main(["--data", str(d), "--train", ",".join(ALL), "--no-progress", "--fit-json", str(img / name),
                    "--out", str(Path("/tmp") / f"kvlcc2-mmg-{key}.toml"), "--img", str(Path("/tmp") / key)] + opts)
    out = {"loo": {}, "full": {}, "turning": {}}
    for variant, (opts, name) in LOO_VARIANTS.items():
        path = img / name
        if not path.exists():
            out["loo"][variant] = {"missing": str(path)}
            continue
        res = json.loads(path.read_text())
        folds = []
        for row in res["leave_one_out"]:
            v = row["validation_closed_loop"]["logs"][0]
            o1, o2 = v["overshoot_1_deg"], v["overshoot_2_deg"]
            errors = [abs(o1["error"]), abs(o2["error"])]
            folds.append({"held_out": row["held_out"], "fit_s": row["fit_s"], "status": row["status"],
                          "rms_psi_deg": v["rms_psi_deg"],
                          "overshoot_1_deg": [o1["predicted"], o1["measured"]],
                          "overshoot_2_deg": [o2["predicted"], o2["measured"]],
                          "both_within_1_5_deg": max(errors) <= 1.5,
                          "values": {k: x for k, x in row.get("values", {}).items()
                                     if k in ("swirl_delta", "kappa_side", "gamma_neg", "gamma_pos", "l_R",
                                              "epsilon", "kappa", "Y_v", "N_v", "N_r")}})
        out["loo"][variant] = {"options": opts, "json": name, "command": res.get("command"),
                               "folds": folds, "folds_within_1_5_deg": sum(f["both_within_1_5_deg"] for f in folds)}
    for variant, (opts, name) in FULL_VARIANTS.items():
        path = img / name
        if path.exists():
            res = json.loads(path.read_text())
            out["full"][variant] = {"options": opts, "json": name, "values": res["values"],
                                    "captive_check": res["captive_check"], "weighted_rms_end": res["weighted_rms_end"],
                                    "fit_s": res["approach"]["fit_s"], "iterations": res["iterations"]}
            out["turning"][variant] = _turns(res["turning"])
    for ship, name, key in (("kvlcc2-mmg", "kvlcc2_mmg_published.json", "turning_kvlcc2-mmg"),
                            ("kvlcc2-mmg-fit", "kvlcc2_mmg_fit.json", "turning")):
        path = img / name
        if path.exists():
            out["turning"][ship] = _turns(json.loads(path.read_text())[key])
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=None)
    ap.add_argument("--only", default=None, help=f"comma-separated subset of {', '.join(CONFIGS)}")
    ap.add_argument("--out", default=None, help="the JSON (default docs/img/kvlcc2_mmg_asymmetry.json, with "
                                                "--single-screw docs/img/kvlcc2_mmg_single_screw.json)")
    ap.add_argument("--single-screw", action="store_true", help="issue 24's study of the model's single-screw terms "
                                                               "(summarises the committed JSONs; --run refits)")
    ap.add_argument("--run", action="store_true",
                    help="with --single-screw: make the fits (LOO_VARIANTS, FULL_VARIANTS)")
    args = ap.parse_args(argv)
    if args.single_screw:
        summary = single_screw_study(kvlcc2_data.data_dir(args.data) if args.run else None, run=args.run)
        summary["command"] = ("python -m datasets.kvlcc2_mmg_asymmetry "
                              + " ".join(argv if argv is not None else sys.argv[1:]))
        validation.write_json(summary, args.out or F.IMG / "kvlcc2_mmg_single_screw.json")
        for variant, r in summary["loo"].items():
            print(variant, r.get("folds_within_1_5_deg", r.get("missing")), "of 4 folds within 1.5 deg")
        return 0
    args.out = args.out or str(F.IMG / "kvlcc2_mmg_asymmetry.json")
    names = list(CONFIGS) if args.only is None else [s.strip() for s in args.only.split(",")]
    unknown = [n for n in names if n not in CONFIGS]
    if unknown:
        ap.error(f"--only: unknown configuration(s) {unknown}; known: {', '.join(CONFIGS)}")
    d = kvlcc2_data.data_dir(args.data)
    out = {"command": COMMAND + " " + " ".join(argv if argv is not None else sys.argv[1:]), "runs": {}}
    logs = F.read_logs(d, ALL)
    out["measured"] = {k: rows(validation.validate(F.jaxship.load_ship("kvlcc2-mmg-fit"), [lg]))[k]
                       for k, lg in zip(ALL, logs)}
    out["side_and_order"] = side_and_order(out["measured"])
    print("measured side and order effects:", json.dumps(out["side_and_order"]))
    for name in names:
        out["runs"][name] = run(d, name)
        print(line(name, out["runs"][name]), flush=True)
    validation.write_json(out, args.out)
    print("measured overshoots:", json.dumps({k: [v["overshoot_1_deg"][1], v["overshoot_2_deg"][1]]
                                             for k, v in out["measured"].items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
