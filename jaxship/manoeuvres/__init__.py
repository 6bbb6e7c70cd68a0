"""Standard manoeuvres: trial controllers, runners, metrics and the IMO criteria.

  controllers.py  each trial as a pure closed-loop controller for jaxship.simulate
  runners.py      turning, zigzag, pull-out, spirals, initial turning, stopping;
                  initial states (straight_state, approach_state from the one
                  trim solver in jaxship.linear.trim)
  metrics.py      measurements from a trajectory (jaxship.metrics is a shim)
  imo.py          IMO MSC.137(76): the criteria and the report (jaxship.imo is a shim)
  registry.py     the manoeuvre registry: each manoeuvre one Manoeuvre object
  library/        one module per manoeuvre, each registering itself (pkgutil)

A manoeuvre registered without a runner here (one added in library/ alone) is
still reachable as jaxship.manoeuvres.NAME: module __getattr__ asks the registry.

Units: controllers take rad, rad/s and rpm; runners take degrees in arguments
ending in _deg. Signs: positive rudder turns to starboard (positive yaw rate);
side = +1 is starboard, -1 port. docs/manoeuvres.md gives the trial rules.
"""

from jaxship.manoeuvres.controllers import (RateHoldState, ZigzagState, pull_out_controller,
                                            reverse_spiral_controller, spiral_controller, stopping_controller,
                                            turning_controller, zigzag_controller)
from jaxship.manoeuvres.runners import (ASTERN_REASON, DEFAULT_DT, ManoeuvreNotSupported, approach_state,
                                        astern_reason, initial_turning, pull_out, reverse_spiral, run_manoeuvre,
                                        spiral, spiral_schedule, steady_speed, stopping, straight_state,
                                        supports_astern, turning, zigzag)
from jaxship.manoeuvres import imo, metrics  # noqa: E402  (after runners: imo uses them)
from jaxship.manoeuvres import registry  # noqa: E402


def __getattr__(name):
    """A registered manoeuvre's runner (e.g. jaxship.manoeuvres.williamson) or controller
    factory (NAME_controller), found in the registry."""
    if not name.startswith("_"):
        for m in registry.all_manoeuvres():
            key = m.name.replace("-", "_")
            if name == key:
                return m.runner
            if name == f"{key}_controller":
                return m.controller
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = [
    "ZigzagState", "RateHoldState", "turning_controller", "zigzag_controller", "pull_out_controller",
    "stopping_controller", "spiral_controller", "reverse_spiral_controller",
    "DEFAULT_DT", "ManoeuvreNotSupported", "straight_state", "steady_speed", "approach_state", "run_manoeuvre",
    "turning", "zigzag", "pull_out", "spiral_schedule", "spiral", "reverse_spiral", "initial_turning",
    "supports_astern", "ASTERN_REASON", "astern_reason", "stopping", "metrics", "imo", "registry",
]
