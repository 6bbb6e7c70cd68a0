"""Deprecated: jaxship.manoeuvre_plots moved to jaxship.plots.manoeuvres. Importing this name still works and warns
(DeprecationWarning); the library and the docs use jaxship.plots.manoeuvres. It will be removed in a later
release."""

import warnings

warnings.warn("jaxship.manoeuvre_plots is deprecated: import jaxship.plots.manoeuvres instead", DeprecationWarning, stacklevel=2)

from jaxship.plots.manoeuvres import *  # noqa: F401,F403
from jaxship.plots.manoeuvres import histories_plot, imo_plots, spiral_plot, turning_plot, zigzag_plot  # noqa: F401
