"""The test matrix: every built-in ship (and a linear ship) and every backend.

Parametrise a test with `@pytest.mark.parametrize("ship_name", SHIPS)` and
`@pytest.mark.parametrize("backend", BACKENDS)`, and build the ship with
`ship_by_name`, so that a tool that serves one model and not another fails CI
(as diffrax parametrises its tests over every solver).
"""

from __future__ import annotations

import functools

import jaxship
from jaxship import backends

# the linear 5-state model of sr108 about Fn 0.2: a fifth ship of another model
LINEAR = "sr108-linear"
SHIPS = tuple(jaxship.builtin_ships()) + (LINEAR,)
BACKENDS = tuple(sorted(backends.BACKENDS))


def _first_of_each_model(names):
    seen, out = set(), []
    for name in names:
        model = ship_by_name(name).model.NAME
        if model not in seen:
            seen.add(model)
            out.append(name)
    return tuple(out)


@functools.lru_cache(maxsize=None)
def ship_by_name(name):
    if name == LINEAR:
        from jaxship import linear

        base = jaxship.load_ship("sr108")
        return linear.linear_ship(jaxship.linearize(base), base, name=LINEAR)
    return jaxship.load_ship(name)


def approach(ship):
    """(u0 m/s, n rpm): where the ship's coefficients are valid (its normalisation
    speed and rpm when the model has them; 8 m/s and 80 rpm for SR108)."""
    p = ship.params
    if "U_norm" in p:
        return float(p["U_norm"]), float(p["n_norm"])
    return 8.0, 80.0


def initial_state(ship):
    u0, n = approach(ship)
    return ship.initial_state(u=u0, n=n)


# for the costliest checks (reverse-mode compiles, fits, a tool's whole pipeline): the
# first ship of each model. Ships that share a model differ only in data (sr108-mss,
# kvlcc2-mmg-fit), which the cheaper checks over SHIPS still load and run, so every
# model still meets every tool while CI stays under 15 minutes.
ONE_SHIP_PER_MODEL = _first_of_each_model(SHIPS)
