"""Deprecated: jaxship.metrics moved to jaxship.manoeuvres.metrics. Importing this name still works and warns
(DeprecationWarning); the library and the docs use jaxship.manoeuvres.metrics. It will be removed in a later
release."""

import warnings

warnings.warn("jaxship.metrics is deprecated: import jaxship.manoeuvres.metrics instead", DeprecationWarning, stacklevel=2)

from jaxship.manoeuvres.metrics import *  # noqa: F401,F403
from jaxship.manoeuvres.metrics import __all__  # noqa: F401
