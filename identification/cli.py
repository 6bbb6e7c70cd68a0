"""Deprecated: identification.cli moved to jaxship.cli.fit. Importing this name still works and warns
(DeprecationWarning); the library and the docs use jaxship.cli.fit. It will be removed in a later
release."""

import warnings

warnings.warn("identification.cli is deprecated: import jaxship.cli.fit instead", DeprecationWarning, stacklevel=2)

from jaxship.cli.fit import add_parser, run  # noqa: F401
