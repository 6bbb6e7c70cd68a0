"""Identification of hydrodynamic coefficients from trial logs, by differentiating
through jaxship.simulate.

Importing this package switches JAX to float64 (jaxship.enable_x64()): the
residual jacobians span many orders of magnitude and float32 loses the
small coefficients. Import it before creating any JAX array.

    from identification import fit, OutputError
    problem = OutputError(ship, logs, free=ship.names("hull", "rudder"))
    result = fit(problem, method="lm")
    print(result.report_text())
"""

import jaxship

jaxship.enable_x64()

from identification.losses import (  # noqa: E402
    EquationError, MultipleShooting, OutputError, ParameterSet, free_names, redundant_terms,
)
from identification.fit import FitResult, fit  # noqa: E402
from identification.uncertainty import Identifiability, analyse, crlb, minimal_priors  # noqa: E402

__all__ = ["OutputError", "MultipleShooting", "EquationError", "ParameterSet", "free_names",
           "fit", "FitResult", "analyse", "crlb", "Identifiability", "minimal_priors", "redundant_terms"]
