"""`jaxship ships`: list the built-in ships, or print one as a ship file."""

from __future__ import annotations

from jaxship.cli.common import ship_help


def add_parser(sub):
    p = sub.add_parser("ships", help="list built-in ships or print one as TOML",
                       description="List the built-in ships; with SHIP, print its full, editable ship file. "
                                   "Coefficients are prime (non-dimensional), particulars SI; keys ending "
                                   "in _deg are degrees (deg/s for rates), everything else radians.")
    p.add_argument("ship", nargs="?", help=f"{ship_help()}, to print in full")
    p.set_defaults(func=run)


def run(args):
    import jaxship

    if args.ship is None:
        for name in jaxship.builtin_ships():
            ship = jaxship.load_ship(name)
            print(f"{name:12s} {ship.model.NAME:14s} {ship.meta.get('description', '')}")
        return
    print(jaxship.load_ship(args.ship).to_toml(), end="")
