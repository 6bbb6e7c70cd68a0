"""`jaxship montecarlo SHIP`: final states of a constant-rudder run under
perturbed coefficients and initial speed, chunked and resumable."""

from __future__ import annotations

import argparse
import math

from jaxship import csvio
from jaxship.cli.common import add_open_loop_options, add_ship_argument
from jaxship.state import STATE_UNITS

HELP = """\
Draw --n samples of the ship with the --perturb'ed coefficients (relative:
NAME=gauss:SIGMA or NAME=uniform:HALFWIDTH, e.g. N_r=gauss:0.1) and optionally
a perturbed initial surge speed (--u0-sd, m/s), run each for --duration s with
a constant commanded rudder (degrees, + = starboard) and shaft speed (rpm), and
write the drawn values and the final states to --out (CSV, SI units, radians,
"name [unit]" headers). Columns: param:NAME [-] (the drawn coefficient, in the
ship file's units: prime coefficients are non-dimensional), state:u [m/s],
final_u [m/s] ... final_n [rpm].
With --out-dir the run keeps one file per chunk there and a rerun resumes.
"""


def add_parser(sub):
    p = sub.add_parser("montecarlo", help="Monte-Carlo of final states under perturbed coefficients",
                       description=HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_ship_argument(p)
    p.add_argument("--n", type=int, default=10_000, help="number of samples (default 10000)")
    p.add_argument("--perturb", action="append", default=[], metavar="NAME=KIND:SCALE",
                   help="a coefficient to perturb, relative; KIND gauss or uniform (repeatable)")
    add_open_loop_options(p, duration=60.0)
    p.add_argument("--u0-sd", type=float, default=0.0, help="standard deviation of the initial speed, m/s (default 0)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--chunk", type=int, default=10_000, help="samples per chunk (default 10000)")
    p.add_argument("--out-dir", help="keep per-chunk results here and resume from them")
    p.add_argument("--out", default="montecarlo.csv", help="CSV to write (default montecarlo.csv)")
    p.set_defaults(func=run)


def parse_perturb(text):
    from jaxship import montecarlo as mc

    try:
        name, spec = text.split("=", 1)
        kind, scale = spec.split(":", 1)
        scale = float(scale)
    except ValueError:
        raise ValueError(f"--perturb {text!r}: expected NAME=gauss:SIGMA or NAME=uniform:HALFWIDTH") from None
    kinds = {"gauss": mc.Gaussian, "gaussian": mc.Gaussian, "uniform": mc.Uniform}
    if kind not in kinds:
        raise ValueError(f"--perturb {text!r}: KIND must be gauss or uniform, got {kind!r}")
    return name.strip(), kinds[kind](scale)


def run(args):
    import numpy as np

    import jaxship
    from jaxship import montecarlo as mc

    ship = jaxship.load_ship(args.ship)
    steps = int(round(args.duration / args.dt))
    if steps < 1:
        raise ValueError("--duration must be at least one --dt")
    params = dict(parse_perturb(t) for t in args.perturb)
    state = {"u": mc.Gaussian(args.u0_sd, relative=False)} if args.u0_sd > 0 else {}
    sampler = mc.Sampler(ship, ship.initial_state(u=args.u0, n=args.rpm), params=params, state=state, seed=args.seed)
    fn = mc.final_state_metric(jaxship.Control(math.radians(args.rudder), args.rpm), dt=args.dt, steps=steps)
    res = mc.run(fn, sampler, n=args.n, chunk_size=args.chunk, out_dir=args.out_dir, progress=True,
                 label=f"final state, rudder {args.rudder} deg, {args.rpm} rpm, {args.duration} s, dt {args.dt}")
    cols, units = sample_columns(res.samples)
    for k, v in zip(jaxship.STATE_FIELDS, res.outputs):
        cols[f"final_{k}"], units[f"final_{k}"] = np.asarray(v), STATE_UNITS[k]
    csvio.write_columns(args.out, cols, units)
    psi = np.degrees(res.outputs.psi)
    phi = np.degrees(res.outputs.phi)
    print(f"{ship.name}: {args.n} samples, {args.duration:g} s, rudder {args.rudder:g} deg, {args.rpm:g} rpm "
          f"({len(res.computed)} of {res.n_chunks} chunks computed now)")
    print(f"  final heading {psi.mean():.3f} +- {psi.std():.3f} deg, heel {phi.mean():.3f} +- {phi.std():.3f} deg")
    print(f"  wrote {args.out}")


def sample_columns(samples):
    """(columns, units) of the drawn values: "param:N_r" -> "-", "state:u" -> "m/s"."""
    cols, units = {}, {}
    for name, v in samples.items():
        kind, _, field = name.partition(":")
        cols[name] = v
        units[name] = STATE_UNITS[field] if kind == "state" and field in STATE_UNITS else "-"
    return cols, units
