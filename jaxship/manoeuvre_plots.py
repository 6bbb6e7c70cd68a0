"""Moved to jaxship.plots.manoeuvres; this name is kept for existing imports."""
from jaxship.plots.manoeuvres import *  # noqa: F401,F403
from jaxship.plots.manoeuvres import histories_plot, imo_plots, spiral_plot, turning_plot, zigzag_plot  # noqa: F401
