"""Deprecated: jaxship.imo moved to jaxship.manoeuvres.imo. Importing this name still works and warns
(DeprecationWarning); the library and the docs use jaxship.manoeuvres.imo. It will be removed in a later
release."""

import warnings

warnings.warn("jaxship.imo is deprecated: import jaxship.manoeuvres.imo instead", DeprecationWarning, stacklevel=2)

from jaxship.manoeuvres.imo import *  # noqa: F401,F403
from jaxship.manoeuvres.imo import __all__  # noqa: F401
