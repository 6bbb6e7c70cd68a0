"""Generate the shipped synthetic SR108 trial logs (datasets/sr108/*.csv + .json).

    python -m datasets.generate            # all logs into datasets/sr108
    python -m datasets.generate --out DIR --only zigzag_10_10

"True" coefficients: the sr108 preset (jaxship/ships/sr108.toml), unchanged.
Every trial starts from the straight-running steady state at 80 rpm
(jaxship.manoeuvres.approach_state), runs 10 s straight, then executes the
manoeuvre; the shaft is commanded at 80 rpm throughout. Simulation: RK4,
dt = 0.1 s. The log is sampled at 1 Hz and the rudder command is decided at
the log's sample instants and held in between (a 1 Hz autopilot), so
replaying the logged delta_c with a zero-order hold reproduces the true
inputs exactly.

Sensor noise (Gaussian, white, independent per channel; sigmas in SI):
    x, y    GPS position                 1.0 m
    psi     compass heading              0.1 deg
    r       gyro yaw rate                0.01 deg/s
    p       gyro roll rate               0.02 deg/s
    phi     inclinometer roll            0.02 deg
    u, v    speed log (surge, sway)      0.02 m/s
    delta   rudder angle indicator       0.1 deg
    n       shaft tachometer             0.1 rpm
Inputs delta_c (commanded rudder) and n_c (commanded rpm) are exact.

Seeds are fixed per log (SEEDS), so regenerating reproduces the files bit for
bit on the same platform (tests/test_datasets.py checks one).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

if __name__ == "__main__" and not __package__:   # run as a file: the imports need the repository root
    raise SystemExit("run it from the repository root as a module: python -m datasets.generate")

import jax.numpy as jnp

import jaxship
from identification.synthetic import prbs_switches
from identification.trials import from_trajectory, write_trial
from jaxship import manoeuvres
from jaxship.state import Control

jaxship.enable_x64()   # the logs are float64 (importing identification above has switched it on too)

ROOT = Path(__file__).resolve().parents[1]

DEG_TO_RAD = math.pi / 180.0
SIGMAS = {"x": 1.0, "y": 1.0, "psi": 0.1 * DEG_TO_RAD, "r": 0.01 * DEG_TO_RAD, "p": 0.02 * DEG_TO_RAD, "phi": 0.02 * DEG_TO_RAD,
          "u": 0.02, "v": 0.02, "delta": 0.1 * DEG_TO_RAD, "n": 0.1}
CHANNELS = ("u", "v", "r", "x", "y", "psi", "p", "phi", "delta", "n")
RPM = 80.0
EXECUTE = 10.0
DT = 0.1
LOG_EVERY = 10        # 1 Hz
SEEDS = {"turning_35_stbd": 101, "zigzag_10_10": 102, "zigzag_20_20": 103, "prbs_15": 104}


def held(controller, period, dt):
    """Sample-and-hold wrapper: the inner controller's command is taken only at
    t = k*period and held in between (controller state (inner, command))."""
    every = int(round(period / dt))

    def wrapped(t, x, cs):
        inner_cs, cmd = cs
        c, inner_cs = controller(t, x, inner_cs)
        k = jnp.round(t / dt).astype(jnp.int32)
        take = (k % every) == 0
        cmd = Control(jnp.where(take, c.delta_c, cmd.delta_c), jnp.where(take, c.n_c, cmd.n_c))
        return cmd, (inner_cs, cmd)

    return wrapped


def prbs_controller(amplitude, n_c, seed, duration, execute_time, min_hold=8.0, max_hold=40.0):
    """Pseudo-random rudder (identification.synthetic.prbs_switches): levels
    uniform in [-amplitude, amplitude] (rad), each held a random time in
    [min_hold, max_hold] s, from execute_time on."""
    switches = prbs_switches(amplitude, duration, seed, execute_time, (min_hold, max_hold))
    times, levels = jnp.asarray([t for t, _ in switches]), jnp.asarray([v for _, v in switches])

    def controller(t, x, cs):
        k = jnp.clip(jnp.searchsorted(times, t + 1e-6, side="right") - 1, 0, len(levels) - 1)
        on = t >= execute_time - 1e-6
        return Control(jnp.where(on, levels[k], 0.0) + 0.0 * x.u, jnp.asarray(n_c) + 0.0 * x.u), cs

    return controller, ()


TRIALS = {
    # name: (manoeuvre text, duration s, factory(ship, x0) -> (controller, cs0))
    "turning_35_stbd": ("turning circle 35 deg starboard", 400.0,
                        lambda: manoeuvres.turning_controller(35 * DEG_TO_RAD, RPM, EXECUTE)),
    "zigzag_10_10": ("zigzag 10/10, first to starboard", 500.0,
                     lambda: manoeuvres.zigzag_controller(10 * DEG_TO_RAD, 10 * DEG_TO_RAD, RPM, +1, EXECUTE)),
    "zigzag_20_20": ("zigzag 20/20, first to port", 500.0,
                     lambda: manoeuvres.zigzag_controller(20 * DEG_TO_RAD, 20 * DEG_TO_RAD, RPM, -1, EXECUTE)),
    "prbs_15": ("pseudo-random rudder, levels within +-15 deg held 8-40 s", 600.0,
                lambda: prbs_controller(15 * DEG_TO_RAD, RPM, SEEDS["prbs_15"], 600.0, EXECUTE)),
}


def simulate_trial(ship, name, duration=None, dt=DT, log_every=LOG_EVERY, x0=None, trial=None):
    """The true trajectory of a named trial (commands held at the log rate);
    trial: a (text, duration, factory) tuple instead of TRIALS[name]."""
    text, default_duration, factory = TRIALS[name] if trial is None else trial
    duration = default_duration if duration is None else duration
    controller, cs0 = factory()
    period = dt * log_every
    x0 = manoeuvres.approach_state(ship, RPM) if x0 is None else x0
    c0 = Control(jnp.asarray(0.0), jnp.asarray(RPM))
    steps = int(round(duration / dt))
    traj = jaxship.simulate(ship, x0, held(controller, period, dt), dt=dt, steps=steps,
                            controller_state=(cs0, c0))
    return traj, text


def make_log(ship, name, seed=None, duration=None, dt=DT, log_every=LOG_EVERY, channels=CHANNELS, sigmas=None,
             trial=None):
    """A TrialLog of a named trial: noisy with `seed`, noise-free with seed=None."""
    traj, text = simulate_trial(ship, name, duration, dt, log_every, trial=trial)
    sig = dict(SIGMAS if sigmas is None else sigmas)
    x0 = {f: float(getattr(traj.state, f)[0]) for f in jaxship.STATE_FIELDS}
    meta = {"name": name, "ship": ship.name, "manoeuvre": text,
            "true_ship": f"{ship.name} (jaxship/ships/{ship.name}.toml)",
            "initial_state": x0, "seed": seed, "sigmas": {k: sig[k] for k in channels},
            "generator": "datasets/generate.py", "sample_rate": 1.0 / (dt * log_every),
            "simulation": f"rk4 dt={dt:g} s, commands held at the log rate"}
    return from_trajectory(traj, channels, every=log_every, sigmas=sig, seed=seed, meta=meta)


def generate(out, only=None):
    ship = jaxship.load_ship("sr108")
    out = Path(out)
    written = []
    for name in TRIALS:
        if only and name not in only:
            continue
        log = make_log(ship, name, seed=SEEDS[name])
        written.append(write_trial(log, out / f"{name}.csv"))
    return written


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "datasets" / "sr108"))
    ap.add_argument("--only", nargs="*", choices=sorted(TRIALS))
    args = ap.parse_args(argv)
    for p in generate(args.out, args.only):
        print(f"wrote {p} ({p.stat().st_size} bytes) and {p.with_suffix('.json').name}")


if __name__ == "__main__":
    main()
