"""Controllers for jaxship.simulate: a heading autopilot (PID, reference model,
anti-windup, rate limiter), LOS path following, rudder-roll damping, and their
tuning on the linear model (pole placement, LQ) and by gradient through
closed-loop simulation on a batch of sea states. docs/control.md.

  autopilot.py  AutopilotGains, heading_autopilot, the control law
  los.py        line-of-sight guidance over waypoints
  tuning.py     pole placement on Nomoto's model, LQ rudder-roll gains
  gradient.py   gradient tuning of the gains on sea-state samples
"""

from jaxship.control.autopilot import (AutopilotGains, AutopilotState, autopilot_rollout, heading_autopilot, ssa,
                                      steering_limits)
from jaxship.control.course_keeping import course_keeping, statistics
from jaxship.control.gradient import course_keeping_cost, tune_by_gradient
from jaxship.control.los import LOSState, cross_track, default_lookahead, los_autopilot
from jaxship.control.tuning import (lq_gain, nomoto_of, pole_placement, rudder_roll_gains, tune_autopilot)

__all__ = ["AutopilotGains", "AutopilotState", "autopilot_rollout", "heading_autopilot", "ssa", "steering_limits", "lq_gain",
           "nomoto_of", "pole_placement", "rudder_roll_gains", "tune_autopilot", "course_keeping_cost",
           "tune_by_gradient", "course_keeping", "statistics", "LOSState", "cross_track", "default_lookahead", "los_autopilot"]
