"""Moved to jaxship.plots.linear; this name is kept for existing imports."""
from jaxship.plots.linear import *  # noqa: F401,F403
from jaxship.plots.linear import bode, compare, first_exceeding, linear_vs_nonlinear  # noqa: F401
