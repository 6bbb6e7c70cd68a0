"""Windage and hull data for the environmental loads, by ship.

The built-in ship files give the hull's equations but not its above-water
geometry, so these defaults are ASSUMED, typical of the ship type, and are
stated here so that a user can replace them (`Environment(ship=ShipData(...))`
or `for_ship(ship).replace(A_L=...)`):

SR108 container ship (L = 175 m, B = 25.4 m, d = 8.5 m, seed Table 2): L_oa =
  183 m; about 15 m of hull and deck containers above water over 80 % of the
  length: A_L = 2100 m^2, A_F = 25.4 x 16 = 406 m^2, superstructure A_SS = 250
  m^2, perimeter S = 400 m, centroid C = 0.50 L_oa from the bow, M = 1 mast
  group, h_wind = 12 m above the roll axis (centroid 7.5 m above water, axis
  about 4.5 m below it).
KVLCC2 tanker (L = 320 m, B = 58 m, T = 20.8 m, SIMMAN 2008): L_oa = 333 m; about
  9 m freeboard and an aft superstructure about 40 m x 25 m: A_L = 3900 m^2,
  A_F = 1200 m^2, A_SS = 1000 m^2, S = 760 m, C = 0.55 L_oa, M = 1, h_wind = 18 m.

For every ship: r_e = 0.73 (IMO weather criterion with OG = 0) and z_fk = T/2.
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxship.environment.core import ShipData


def _data(L_oa, B, T, A_L, A_F, A_SS, S, C, M, h_wind, r_e=0.73, z_fk=None):
    values = dict(L_oa=L_oa, B=B, T=T, A_L=A_L, A_F=A_F, A_SS=A_SS, S=S, C=C, M=M, h_wind=h_wind, r_e=r_e,
                  z_fk=T / 2.0 if z_fk is None else z_fk)
    return ShipData(**{k: jnp.asarray(v, float) for k, v in values.items()})


DEFAULTS = {
    "sr108": dict(L_oa=183.0, B=25.4, T=8.5, A_L=2100.0, A_F=406.0, A_SS=250.0, S=400.0, C=0.50 * 183.0, M=1.0,
                  h_wind=12.0),
    "kvlcc2": dict(L_oa=333.0, B=58.0, T=20.8, A_L=3900.0, A_F=1200.0, A_SS=1000.0, S=760.0, C=0.55 * 333.0, M=1.0,
                   h_wind=18.0),
}


def for_ship(ship) -> ShipData:
    """The default ShipData for a built-in ship (by the family its name starts with)."""
    name = getattr(ship, "name", "") or ""
    for family, values in DEFAULTS.items():
        if name.startswith(family):
            return _data(**values)
    raise ValueError(f"no windage/hull data for ship {name!r} (defaults exist for {sorted(DEFAULTS)}); pass "
                     f"Environment(..., ship=jaxship.environment.ShipData(L_oa=..., B=..., ...)) with the ship's "
                     f"projected areas and lever arms")
