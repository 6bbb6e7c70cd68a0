"""Deprecated: jaxship.linear_plots moved to jaxship.plots.linear. Importing this name still works and warns
(DeprecationWarning); the library and the docs use jaxship.plots.linear. It will be removed in a later
release."""

import warnings

warnings.warn("jaxship.linear_plots is deprecated: import jaxship.plots.linear instead", DeprecationWarning, stacklevel=2)

from jaxship.plots.linear import *  # noqa: F401,F403
from jaxship.plots.linear import bode, compare, first_exceeding, linear_vs_nonlinear  # noqa: F401
