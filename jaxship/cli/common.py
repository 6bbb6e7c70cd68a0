"""Pieces shared by the subcommands of the `jaxship` command."""

from __future__ import annotations


def ship_help() -> str:
    """Help text for a SHIP argument, listing the built-in ships from the registry."""
    import jaxship

    return f"built-in ship name ({', '.join(jaxship.builtin_ships())}) or a ship .toml file"


def add_ship_argument(p, name="ship"):
    p.add_argument(name, help=ship_help())


def add_open_loop_options(p, duration):
    """The start and the constant commands of an open-loop run (simulate, montecarlo)."""
    p.add_argument("--u0", type=float, default=8.0, help="initial surge speed, m/s (default 8)")
    p.add_argument("--rpm", type=float, default=80.0, help="initial and commanded shaft speed, rpm (default 80)")
    p.add_argument("--rudder", type=float, default=10.0,
                   help="commanded rudder angle, degrees (+ = starboard, default 10)")
    p.add_argument("--duration", type=float, default=duration, help=f"simulated time, s (default {duration:g})")
    p.add_argument("--dt", type=float, default=0.1, help="time step, s (default 0.1)")
