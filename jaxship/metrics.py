"""Shim: the manoeuvre metrics live in jaxship.manoeuvres.metrics (turning
circle, zigzag, pull-out, spirals, initial turning, stopping; key names carry
their unit). `from jaxship import metrics` keeps working."""

from jaxship.manoeuvres.metrics import *  # noqa: F401,F403
from jaxship.manoeuvres.metrics import __all__  # noqa: F401
