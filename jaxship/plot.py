"""Moved to jaxship.plots.trajectory; this name is kept for existing imports."""
from jaxship.plots.trajectory import *  # noqa: F401,F403
from jaxship.plots.trajectory import measured_vs_simulated, overview  # noqa: F401
