"""Deprecated: jaxship.plot moved to jaxship.plots.trajectory. Importing this name still works and warns
(DeprecationWarning); the library and the docs use jaxship.plots.trajectory. It will be removed in a later
release."""

import warnings

warnings.warn("jaxship.plot is deprecated: import jaxship.plots.trajectory instead", DeprecationWarning, stacklevel=2)

from jaxship.plots.trajectory import *  # noqa: F401,F403
from jaxship.plots.trajectory import measured_vs_simulated, overview  # noqa: F401
