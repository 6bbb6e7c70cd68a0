"""The losses for identification, in one import (each lives in its own module).

A loss is a residual vector r(z) over a flat vector z of scaled free
parameters (the cost is 0.5 |r|^2); see identification/loss_base.py for the
contract and its compile cache.

    identification/parameters.py        ParameterSet (scaling, bounds, priors), free_names,
                                        relative_prior, redundant_terms, STATE_SCALES
    identification/checks.py            check_positive, check_dt (option checks)
    identification/initial_state.py     initial_fields: the estimate_initial spec parser
    identification/loss_base.py         Loss (formerly _Loss): compiled(), with_data, with_sigmas, ...
    identification/output_error.py      OutputError: simulate every trial from its logged inputs
                                        and approach state, compare every measured channel
    identification/multiple_shooting.py MultipleShooting: the same, each trial cut into segments
                                        with free initial states and continuity defects
    identification/equation_error.py    EquationError: model accelerations against smoothed
                                        numerical derivatives (a fast initial guess)
    identification/filter_error.py      FilterError: an extended Kalman filter in the likelihood

Every name this module exported before the split is still importable from it.
"""

from __future__ import annotations

from identification.checks import check_dt, check_positive
from identification.equation_error import EquationError, smooth_derivative
from identification.initial_state import ESTIMABLE_INITIAL, initial_fields
from identification.loss_base import Loss, _Loss  # noqa: F401  (_Loss: the old name)
from identification.multiple_shooting import MultipleShooting
from identification.output_error import Batch, LogInputs, OutputError
from identification.parameters import (
    OPEN_INSET, STATE_SCALES, ParameterSet, free_names, redundant_terms, relative_prior,
)
from identification.trials.prepare import PreparedLog, PrescribedInputs  # noqa: F401  (old import path)

__all__ = ["Loss", "OutputError", "MultipleShooting", "EquationError", "FilterError", "ParameterSet",
           "free_names", "relative_prior", "redundant_terms", "initial_fields", "check_positive", "check_dt",
           "smooth_derivative", "STATE_SCALES", "ESTIMABLE_INITIAL", "OPEN_INSET", "Batch", "LogInputs",
           "PreparedLog", "PrescribedInputs"]


def __getattr__(name):
    # FilterError lives in identification/filter_error.py (it builds on OutputError); lazily, so
    # either module may be imported first
    if name == "FilterError":
        from identification.filter_error import FilterError
        return FilterError
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
