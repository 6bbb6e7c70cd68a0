"""Moved to jaxship/cli/fit.py; this shim keeps old imports working."""
from jaxship.cli.fit import add_parser, run  # noqa: F401
