"""Identify a Blanke & Jensen-structure coefficient set for SR108 from Son &
Nomoto simulations, and write jaxship/ships/sr108-bj.toml.

    python -m datasets.fit_sr108_bj [--out jaxship/ships/sr108-bj.toml]

This is NOT Blanke & Jensen's ship (no public coefficient set of theirs
exists). It is the Blanke & Jensen structure (jaxship/models/blanke_jensen.py,
paper eq. 32-38) with coefficients identified by jaxship's own identification
tools (identification.OutputError + Levenberg-Marquardt) from simulations of
the Son & Nomoto SR108 model (jaxship/ships/sr108.toml).

Training trials (noise-free, 1 Hz, made by datasets.generate's make_log
from the sr108 ship at the 80 rpm approach): zigzag 10/10 (first to
starboard), zigzag 20/20 (first to port), and a pseudo-random rudder sequence
with levels within +-30 deg held 8-40 s (seed 205), 500/500/600 s. Turning
circles and the 15/15 zigzag are kept out for tests/test_sr108_bj.py.

Structure kept from SR108: L, rho, g, nabla, GM = 0.3 m (GZ = GM phi), mass
and inertias, added mass from Son & Nomoto's m_x, m_y, J_x, J_z and their arms,
steering machine and shaft. U_norm is the 80 rpm approach speed, n_norm 80 rpm.
Start (the rough guess): the linear terms that make the Blanke & Jensen linear
model equal Son & Nomoto's at the approach (its rudder linearised into the v,
r and delta terms, the Coriolis difference moved into Y_r, K_r), X_u and X_n
from the Son & Nomoto surge force's slopes, every nonlinear term 0. Free
terms: TERMS below. The shaft speed never leaves 80 rpm in the trials, so the
n'_a terms (only X_n, from the slope) are not identified: the set is for
manoeuvres at 80 rpm (or near it).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

if __name__ == "__main__" and not __package__:   # run as a file: the imports need the repository root
    raise SystemExit("run it from the repository root as a module: python -m datasets.fit_sr108_bj")

import identification  # noqa: F401  (switches to float64)
import jaxship
from datasets import generate
from identification import starting_values, workflow
from jaxship import linear

ROOT = Path(__file__).resolve().parents[1]
DEG_TO_RAD = math.pi / 180.0
RPM = 80.0
OUT = ROOT / "jaxship" / "ships" / "sr108-bj.toml"
COMMAND = "python -m datasets.fit_sr108_bj"

TRAINING = {
    "zigzag_10_10": None,
    "zigzag_20_20": None,
    "prbs_30": ("pseudo-random rudder, levels within +-30 deg held 8-40 s", 600.0,
                lambda: generate.prbs_controller(30 * DEG_TO_RAD, RPM, 205, 600.0, generate.EXECUTE)),
}

# The identified terms (Blanke & Jensen names: Y_vabsr is Y'_{v|r|} v'|r'|).
TERMS = (
    ["X_u", "X_uu", "X_vr", "X_vv", "X_rr", "X_deltadelta"]
    + [f"{c}_{t}" for c in "YN" for t in ("v", "r", "p", "phi", "vabsv", "rabsv", "vabsr", "rrr",
                                          "delta", "deltadeltadelta", "deltau", "deltav")]
    + [f"K_{t}" for t in ("v", "r", "p", "phi", "vabsv", "rabsv", "vabsr", "rrr", "delta", "deltadeltadelta")]
)
HEADER = {
    "name": "sr108-bj",
    "description": "Blanke & Jensen-STRUCTURE coefficients identified by jaxship from Son & Nomoto SR108 "
                   "simulations (NOT Blanke & Jensen's ship)",
    "source": f"identified by `{COMMAND}` (identification.OutputError + LM) from sr108 simulations",
}


def comments(res):
    return [
        "NOT Blanke & Jensen's ship. No public numeric coefficient set of Blanke & Jensen's ship exists.",
        "This is a Blanke & Jensen-STRUCTURE coefficient set (jaxship/models/blanke_jensen.py, paper eq. 32-38)",
        "identified by jaxship's own identification tools (identification.OutputError, Levenberg-Marquardt)",
        "from simulations of the Son & Nomoto SR108 model (jaxship/ships/sr108.toml).",
        f"Produced by: {COMMAND}   (datasets/fit_sr108_bj.py; regenerates this file)",
        f"Training trials (sr108, 80 rpm approach, noise-free 1 Hz): {', '.join(TRAINING)}.",
        f"Fit: {len(res.free)} free terms, {res.status} after {res.result.iterations} LM iterations; "
        f"residual RMS/sigma {res.rms_start:.3g} at the start -> {res.rms_end:.3g}.",
        "Poorly identified (relative se > 10%, values kept but not known from the trials): "
        + (", ".join(res.ident.poorly) or "none") + ".",
        "Valid near 80 rpm: the shaft speed never changed in the trials, so the n'_a terms are not identified",
        "(X_n is the Son & Nomoto surge-force slope). Added mass is Son & Nomoto's m_x, m_y, J_x, J_z.",
        "Its predictions against Son & Nomoto on manoeuvres not used here: tests/test_sr108_bj.py and",
        "docs/identification.md (\"Blanke & Jensen structure for SR108\").",
    ]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--dt", type=float, default=0.5, help="simulation step of the fit (s)")
    ap.add_argument("--max-iter", type=int, default=150)
    ap.add_argument("--tol", type=float, default=1e-7,
                    help="relative cost change that ends the fit (the structures differ, so the cost plateaus)")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    sn = jaxship.load_ship("sr108")
    start = starting_values.ship_from_data(
        starting_values.blanke_jensen_from_son_nomoto(sn, linear.straight_running(sn, n=RPM), TERMS, HEADER),
        "fit_sr108_bj")
    logs = [generate.make_log(sn, name, seed=None, trial=trial) for name, trial in TRAINING.items()]
    res = workflow.run(start, logs, options=workflow.Options(
        free=list(TERMS), dt=args.dt, max_iter=args.max_iter, tol=args.tol, progress=not args.no_progress,
        out=args.out, out_comments=comments, out_keep=tuple(TERMS) + ("GZ_phi3",),
        meta={k: v for k, v in start.meta.items() if k in ("name", "description", "source")}))
    print(f"{res.status} after {res.result.iterations} iterations, RMS/sigma {res.rms_start:.3g} -> "
          f"{res.rms_end:.3g}; poorly identified: {res.ident.poorly}; {time.perf_counter() - t0:.0f} s; "
          f"wrote {args.out}")
    return 0 if res.status == "converged" else 1


if __name__ == "__main__":
    sys.exit(main())
