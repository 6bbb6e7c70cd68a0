"""The environment: current, wind and waves (tau_E of the seed's eq. 7).

    env = Environment(current=Current(speed, towards),
                      wind=Wind(speed, from_direction, gust=spectra.norsok_gust(speed, seed)),
                      waves=Waves(Hs, Tp, from_direction, spectra.realise_waves(Hs, Tp, seed)))
    jaxship.simulate(ship, x0, controls, ..., env=env)

  core.py      the pytrees (Environment, Current, Wind, Waves, Components, ShipData, DriftTable)
  spectra.py   JONSWAP / Pierson-Moskowitz and NORSOK spectra, moments, seeded realisations
  wind.py      Isherwood (1972) wind loads, relative wind
  waves.py     mean drift (wall asymptote or a user table), first-order roll / sway / yaw excitation
  shipdata.py  windage and hull defaults for the built-in ships (stated assumptions)
  loads.py     tau_E -> accelerations through the model's mass matrix
  rollout.py   simulate(..., env=...) (held per step; the current in the kinematics)

docs/environment.md has the conventions, equations, sources and limits.
"""

from jaxship.environment import spectra, waves, wind
from jaxship.environment.core import (Components, Current, DriftTable, Environment, ShipData, Waves, Wind,
                                      current)
from jaxship.environment.shipdata import for_ship
from jaxship.environment.spectra import jonswap, norsok_gust, norsok_wind, pierson_moskowitz, realise_waves


def sea_state(Hs, Tp, from_direction, seed=0, n=80, gamma=3.3):
    """Waves(Hs, Tp, from_direction) with a seeded JONSWAP realisation of n components."""
    import jax.numpy as jnp

    Hs, Tp, b = (jnp.asarray(a, float) for a in (Hs, Tp, from_direction))
    return Waves(Hs, Tp, b, realise_waves(Hs, Tp, seed, n=n, gamma=gamma))


def over_ground(traj, env):
    """(x_dot, y_dot) over ground (m/s, north/east) of a Trajectory's samples in a constant current env:
    the water-relative velocity rotated to the earth frame plus the current."""
    import jax.numpy as jnp

    s = traj.state if hasattr(traj, "state") else traj
    x_dot = s.u * jnp.cos(s.psi) - s.v * jnp.sin(s.psi) * jnp.cos(s.phi)
    y_dot = s.u * jnp.sin(s.psi) + s.v * jnp.cos(s.psi) * jnp.cos(s.phi)
    if env is not None and env.current is not None:
        cn, ce = env.current.velocity()
        x_dot, y_dot = x_dot + jnp.asarray(cn)[..., None], y_dot + jnp.asarray(ce)[..., None]
    return x_dot, y_dot


__all__ = ["Environment", "Current", "Wind", "Waves", "Components", "ShipData", "DriftTable", "current",
           "sea_state", "for_ship", "over_ground", "jonswap", "pierson_moskowitz", "norsok_wind", "norsok_gust",
           "realise_waves", "spectra", "waves", "wind"]
