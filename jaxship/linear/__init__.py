"""Linear analysis of a ship: trim, linearisation, control quantities.

    x_dot = A x + B delta,   x = [v p r phi psi]                       (paper eq. 39)

SI units: v m/s, p and r rad/s, phi and psi rad, delta rad; rpm for the shaft.
Signs: SNAME axes; positive rudder gives positive yaw rate (starboard turn);
positive phi is starboard side down.

  trim.py       straight running and equilibria, solved once (speed_at_rpm is
                the one du/dt = 0 solver; jaxship.manoeuvres uses it too)
  linearize.py  A, B by jacobian (any model, any point) or from the model's
                analytic linear form (the linear_prime hook, eq. 40-42)
  analysis.py   eigenvalues, roll mode, transfer functions, frequency and step
                responses, Nomoto models
  ship.py       linear_ship: a Ship running the linear model with A, B

`from jaxship import linear; linear.linearize(...)` reaches every public name
here. Note that `jaxship.linear.linearize` is the function (it shadows the
submodule of that name; import the module as `jaxship.linear.linearize` via
sys.modules or `from jaxship.linear.linearize import ...`).
"""

from jaxship.linear.trim import (RESIDUAL_TOL, OperatingPoint, equilibrium, operating_point, residual, rpm_at_speed,
                                 speed_at_rpm, steady_turn, straight_running, straight_state, straight_trim)
from jaxship.linear.linearize import (INPUT, METHODS, STATE_UNITS, STATES, Linearization, reduced_model,
                                      analytic_prime, linearize, prime_to_si)
from jaxship.linear.analysis import (Nomoto, RollMode, TransferFunction, eigenvalues, frequency_response,
                                     nomoto, roll_mode, step_response, transfer_function)
from jaxship.linear.ship import linear_ship
from jaxship.models.son_nomoto import rudder_derivatives as son_nomoto_rudder_derivatives

__all__ = [
    "OperatingPoint", "operating_point", "straight_state", "straight_running", "speed_at_rpm", "rpm_at_speed",
    "equilibrium", "residual", "steady_turn", "straight_trim", "RESIDUAL_TOL",
    "STATES", "STATE_UNITS", "INPUT", "METHODS", "Linearization", "linearize", "analytic_prime", "prime_to_si",
    "eigenvalues", "RollMode", "roll_mode", "TransferFunction", "transfer_function", "frequency_response",
    "step_response", "Nomoto", "nomoto", "linear_ship", "son_nomoto_rudder_derivatives",
]
