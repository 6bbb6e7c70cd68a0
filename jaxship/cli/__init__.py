"""The `jaxship` command. Each subcommand lives in its own module of this
package exposing `add_parser(subparsers)`; add it to `commands()`. This is the
only place in jaxship that imports identification (fit does, when it runs:
importing identification switches JAX to float64)."""

from __future__ import annotations

import argparse
import sys

from jaxship.cli import fit, linearize, manoeuvre, montecarlo, ships, simulate

CONVENTIONS = """\
units and signs: SI units; angles in radians in files and the API (degrees
only where an option says _deg or 'deg'); shaft speed n in rpm. Axes are SNAME:
body x forward, y starboard, z down; earth x north, y east. Positive rudder
delta turns the ship to starboard (positive yaw rate r); positive roll phi is
starboard side down; heading psi is measured from north towards east.
"""


def build_parser():
    parser = argparse.ArgumentParser(
        prog="jaxship",
        description="Differentiable 4-DOF ship manoeuvring simulation and identification.",
        epilog=CONVENTIONS, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in commands():
        module.add_parser(sub)
    return parser


def commands():
    """The subcommand modules, in the order `jaxship --help` lists them."""
    return (simulate, ships, linearize, manoeuvre, montecarlo, fit)


def main(argv=None):
    import jaxship

    jaxship.enable_x64()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args) or 0
    except (jaxship.ShipFileError, jaxship.StateError, jaxship.TrialLogError,
            jaxship.NonFiniteRolloutError, ValueError, KeyError, OSError) as exc:
        print(f"jaxship {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
