"""Pieces shared by the subcommands of the `jaxship` command."""

from __future__ import annotations


def ship_help() -> str:
    """Help text for a SHIP argument, listing the built-in ships from the registry."""
    import jaxship

    return f"built-in ship name ({', '.join(jaxship.builtin_ships())}) or a ship .toml file"


def add_ship_argument(p, name="ship"):
    p.add_argument(name, help=ship_help())
