"""jaxship: differentiable 4-DOF ship manoeuvring models in JAX.

Precision: jaxship follows JAX's global setting. Simulation works in float32
and float64; identification and linearisation need float64, and
`jaxship.enable_x64()` (called by `import identification` and by the CLI)
switches it on. Call it before creating any array.

XLA: imported before JAX starts its CPU backend, jaxship adds one option to XLA_FLAGS, so that one
ship's time loop compiles as one kernel (a single trial 6-8x faster); see
jaxship.xla_options (opt out with JAXSHIP_XLA_LOOPS=0; `jaxship.xla_options.status()` says what
happened).
"""

from jaxship import xla_options as _xla_options

_xla_options.apply()   # before anything creates an array: XLA reads XLA_FLAGS once

import jax  # noqa: E402

from jaxship._version import version as _installed_version
from jaxship.errors import (CSVFormatError, JaxshipError, NonFiniteRolloutError, ParameterError, ShipFileError,
                            StateError, TrialLogError)
from jaxship.ship import Ship, constant_control, load_ship
from jaxship.linear import linearize
from jaxship.ships import builtin_ships
from jaxship.simulate import simulate
from jaxship.environment import Environment
from jaxship.state import CONTROL_FIELDS, STATE_FIELDS, Control, State, Trajectory


__version__ = _installed_version()


def enable_x64(enabled: bool = True) -> None:
    """Switch JAX to double precision (needed for identification and linearisation)."""
    jax.config.update("jax_enable_x64", enabled)


__all__ = [
    "Control", "State", "Trajectory", "Ship", "load_ship", "simulate", "constant_control", "Environment",
    "builtin_ships", "enable_x64", "linearize", "STATE_FIELDS", "CONTROL_FIELDS",
    "NonFiniteRolloutError", "ShipFileError", "StateError", "TrialLogError",
    "JaxshipError", "ParameterError", "CSVFormatError", "__version__",
]
