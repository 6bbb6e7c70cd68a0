"""Identify a Blanke & Jensen-structure coefficient set for SR108 from Son &
Nomoto simulations, and write jaxship/ships/sr108-bj.toml.

    .venv/bin/python datasets/fit_sr108_bj.py [--out jaxship/ships/sr108-bj.toml]

This is NOT Blanke & Jensen's ship (no public coefficient set of theirs
exists). It is the Blanke & Jensen structure (jaxship/models/blanke_jensen.py,
seed eq. 32-38) with coefficients identified by jaxship's own identification
tools (identification.OutputError + Levenberg-Marquardt) from simulations of
the Son & Nomoto SR108 model (jaxship/ships/sr108.toml).

Training trials (noise-free, 1 Hz, made by datasets/generate.py's make_log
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

import jax

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import identification as idf  # noqa: E402  (switches to float64)
import jaxship  # noqa: E402
from datasets import generate  # noqa: E402
from jaxship import linear, ships  # noqa: E402
from jaxship.models import son_nomoto  # noqa: E402
from jaxship.ship import Ship  # noqa: E402

DEG = math.pi / 180.0
RPM = 80.0
OUT = ROOT / "jaxship" / "ships" / "sr108-bj.toml"
COMMAND = ".venv/bin/python datasets/fit_sr108_bj.py"

TRAINING = {
    "zigzag_10_10": None,
    "zigzag_20_20": None,
    "prbs_30": ("pseudo-random rudder, levels within +-30 deg held 8-40 s", 600.0,
                lambda: generate.prbs_controller(30 * DEG, RPM, 205, 600.0, generate.EXECUTE)),
}

# The identified terms (Blanke & Jensen names: Y_vabsr is Y'_{v|r|} v'|r'|).
TERMS = (
    ["X_u", "X_uu", "X_vr", "X_vv", "X_rr", "X_deltadelta"]
    + [f"{c}_{t}" for c in "YN" for t in ("v", "r", "p", "phi", "vabsv", "rabsv", "vabsr", "rrr",
                                          "delta", "deltadeltadelta", "deltau", "deltav")]
    + [f"K_{t}" for t in ("v", "r", "p", "phi", "vabsv", "rabsv", "vabsr", "rrr", "delta", "deltadeltadelta")]
)


def surge_slopes(sn, U0, n0):
    """dX'/du'_a and dX'/dn'_a of the Son & Nomoto surge force (straight running)."""
    P = sn.params

    def X(ua, na):
        U = U0 / (1.0 - ua)
        z = 0.0 * ua
        s = jaxship.State(u=U, v=z, r=z, x=z, y=z, psi=z, p=z, phi=z, delta=z, n=n0 * (1.0 + na))
        return son_nomoto.forces(P, s)[0][0]

    return float(jax.grad(X, 0)(0.0, 0.0)), float(jax.grad(X, 1)(0.0, 0.0))


def starting_data(sn, op):
    """The rough guess as ship-file data (sections -> {key: value})."""
    P = {k: float(v) for k, v in sn.params.items()}
    U, n = float(op.state.u), float(op.state.n)
    dFd, dFv, dFr = (float(a) for a in linear.son_nomoto_rudder_derivatives(sn.params, U, 1.0, 0.0, n))
    arm = {"Y": 1 + P["a_H"], "K": -(1 + P["a_H"]) * P["z_R"], "N": P["x_R"] + P["a_H"] * P["x_H"]}
    coriolis = {"Y": -P["m_x"], "K": P["m_x"] * P["l_x"], "N": 0.0}
    X_u, X_n = surge_slopes(sn, U, n)
    my = P["m_y"]
    data = {
        "name": "sr108-bj",
        "model": "blanke_jensen",
        "description": "Blanke & Jensen-STRUCTURE coefficients identified by jaxship from Son & Nomoto SR108 "
                       "simulations (NOT Blanke & Jensen's ship)",
        "source": f"identified by `{COMMAND}` (identification.OutputError + LM) from sr108 simulations",
        "particulars": {"L": P["L"], "rho": P["rho"], "g": P["g"], "nabla": P["nabla"], "GM": P["GM"],
                        "U_norm": U, "n_norm": n},
        "mass": {"m": P["m"], "I_x": P["I_x"], "I_z": P["I_z"], "x_G": P["x_G"], "z_G": 0.0},
        "added_mass": {"X_udot": -P["m_x"], "Y_vdot": -my, "Y_pdot": my * P["l_y"], "Y_rdot": -my * P["alpha_y"],
                       "K_vdot": my * P["l_y"], "K_pdot": -P["J_x"], "N_vdot": -my * P["alpha_y"],
                       "N_rdot": -P["J_z"]},
        "surge": {"X_u": X_u, "X_n": X_n, **{t: 0.0 for t in TERMS if t.startswith("X_") and t != "X_u"}},
        "restoring": {"GZ_phi3": 0.0},
        "steering": {"delta_max_deg": P["delta_max"] / DEG, "delta_dot_max_deg": P["delta_dot_max"] / DEG,
                     "T_rudder": P["T_rudder"]},
        "shaft": {k: P[k] for k in ("n_max", "T_m_coeff", "T_m_low", "n_low")},
    }
    for c, section in (("Y", "sway"), ("K", "roll"), ("N", "yaw")):
        lin = {f"{c}_v": P[f"{c}_v"] + arm[c] * dFv, f"{c}_p": P[f"{c}_p"],
               f"{c}_r": P[f"{c}_r"] + arm[c] * dFr + coriolis[c], f"{c}_phi": P[f"{c}_phi"],
               f"{c}_delta": arm[c] * dFd}
        data[section] = {t: lin.get(t, 0.0) for t in TERMS if t.startswith(c + "_")}
    return data


def ship_from(data, origin="fit_sr108_bj"):
    model, params, groups, meta = ships.parse(data, origin)
    return Ship(model, params, groups, meta)


def training_logs(sn):
    return [generate.make_log(sn, name, seed=None, trial=trial) for name, trial in TRAINING.items()]


def write_ship(fitted, result, ident, path, start_rms, end_rms):
    """Only the structure's required parameters and the non-zero terms."""
    keep = {n for n in fitted.params if fitted.groups[n] in fitted.model.PARAMETERS}
    keep |= {n for n in fitted.params if float(fitted.params[n]) != 0.0} | set(TERMS) | {"GZ_phi3"}
    # the model's own order (the loader's dict order is not stable between runs)
    order = [n for names in (*fitted.model.PARAMETERS.values(), *fitted.model.OPTIONAL.values()) for n in names]
    params = {n: fitted.params[n] for n in order if n in keep}
    poorly = [n for n in ident.poorly]
    comments = [
        "NOT Blanke & Jensen's ship. No public numeric coefficient set of Blanke & Jensen's ship exists.",
        "This is a Blanke & Jensen-STRUCTURE coefficient set (jaxship/models/blanke_jensen.py, seed eq. 32-38)",
        "identified by jaxship's own identification tools (identification.OutputError, Levenberg-Marquardt)",
        "from simulations of the Son & Nomoto SR108 model (jaxship/ships/sr108.toml).",
        f"Produced by: {COMMAND}   (regenerates this file)",
        f"Training trials (sr108, 80 rpm approach, noise-free 1 Hz): {', '.join(TRAINING)}.",
        f"Fit: {len(result.names)} free terms, {result.status} after {result.iterations} LM iterations; "
        f"residual RMS/sigma {start_rms:.3g} at the start -> {end_rms:.3g}.",
        "Poorly identified (relative se > 10%, values kept but not known from the trials): "
        + (", ".join(poorly) or "none") + ".",
        "Valid near 80 rpm: the shaft speed never changed in the trials, so the n'_a terms are not identified",
        "(X_n is the Son & Nomoto surge-force slope). Added mass is Son & Nomoto's m_x, m_y, J_x, J_z.",
        "Its predictions against Son & Nomoto on manoeuvres not used here: tests/test_sr108_bj.py and",
        "docs/identification.md (\"Blanke & Jensen structure for SR108\").",
    ]
    text = ships.dump(fitted.model, params, fitted.groups, fitted.meta, comments)
    Path(path).write_text(text)
    return text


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
    op = linear.straight_running(sn, n=RPM)
    start = ship_from(starting_data(sn, op))
    logs = training_logs(sn)
    problem = idf.OutputError(start, logs, free=list(TERMS), dt=args.dt)
    n = problem.n_data
    start_rms = math.sqrt(2 * float(problem.cost(problem.z0())) / n)
    res = idf.fit(problem, method="lm", max_iter=args.max_iter, tol=args.tol, progress=not args.no_progress)
    ident = idf.analyse(problem, res.z)
    end_rms = math.sqrt(2 * res.cost / n)
    fitted = res.ship()
    fitted.meta.update({k: v for k, v in start.meta.items() if k in ("name", "description", "source")})
    write_ship(fitted, res, ident, args.out, start_rms, end_rms)
    jaxship.load_ship(args.out)
    print(f"{res.status} after {res.iterations} iterations, RMS/sigma {start_rms:.3g} -> {end_rms:.3g}; "
          f"poorly identified: {ident.poorly}; {time.perf_counter() - t0:.0f} s; wrote {args.out}")
    return 0 if res.status == "converged" else 1


if __name__ == "__main__":
    sys.exit(main())
