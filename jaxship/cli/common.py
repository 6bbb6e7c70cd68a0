"""Pieces shared by the subcommands of the `jaxship` command."""

from __future__ import annotations

import argparse
import math


def ship_help() -> str:
    """Help text for a SHIP argument, listing the built-in ships from the registry."""
    from jaxship.ships import builtin_ships

    return (f"built-in ship name ({', '.join(builtin_ships())}) or a ship .toml file "
            f"(a built-in name always means the built-in ship; use ./NAME for a file of that name)")


def add_ship_argument(p, name="ship"):
    p.add_argument(name, help=ship_help())


def _number(text):
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None


def finite_float(text):
    """argparse type: a finite number."""
    v = _number(text)
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return v


def positive_float(text):
    """argparse type: a finite number > 0 (time steps, durations, speeds)."""
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def nonnegative_float(text):
    """argparse type: a finite number >= 0 (times, rpm)."""
    v = finite_float(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def positive_int(text):
    """argparse type: a whole number >= 1 (sample counts, chunk sizes)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return v


def add_open_loop_options(p, duration):
    """The start and the constant commands of an open-loop run (simulate, montecarlo)."""
    p.add_argument("--u0", type=positive_float, default=8.0, help="initial surge speed, m/s (default 8)")
    p.add_argument("--rpm", type=nonnegative_float, default=80.0,
                   help="initial and commanded shaft speed, rpm (default 80)")
    p.add_argument("--rudder", type=finite_float, default=10.0,
                   help="commanded rudder angle, degrees (+ = starboard, default 10)")
    p.add_argument("--duration", type=positive_float, default=duration,
                   help=f"simulated time, s (default {duration:g})")
    p.add_argument("--dt", type=positive_float, default=0.1, help="time step, s (> 0, default 0.1)")
