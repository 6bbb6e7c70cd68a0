"""Shim: the IMO MSC.137(76) criteria and report live in jaxship.manoeuvres.imo.
`from jaxship import imo` keeps working."""

from jaxship.manoeuvres.imo import *  # noqa: F401,F403
from jaxship.manoeuvres.imo import __all__  # noqa: F401
