"""Initial turning test: rudder (default 10 deg) to `side` at execute, held;
measured when the heading has changed by 10 deg.

State: the ship's (the controller holds none; it is the turning controller).
Inputs: rudder (deg), shaft at the approach rpm, execute time (s). Units: deg,
s, m. Equations: delta_c = side * rudder for t >= execute; track reach = the
distance along the track from execute to the 10 deg crossing (interpolated;
metrics.initial_turning_metrics). Sources: IMO MSC.137(76) (track reach <= 2.5 L).
"""

from jaxship.manoeuvres import imo, metrics, runners
from jaxship.manoeuvres.controllers import turning_controller
from jaxship.manoeuvres.registry import Criterion, Manoeuvre, register

_OTHER = {"starboard": "port", "port": "starboard"}
HEADING_CHANGE_DEG = 10.0   # IMO's measuring point


def settings(ship, o):
    return {"rudder": float(o["rudder"] if o["rudder"] is not None else 10.0),
            "duration": float(o["duration"] or 200.0)}


def run(ship, x0, n, s, env=None):
    return runners.turning(ship, s["rudder"], x0=x0, n=n, dt=s["dt"], duration=s["duration"], side=s["side"],
                           execute_time=s["execute_time"], method=s["method"], env=env)


def measure(traj, ship, s):
    return metrics.initial_turning_metrics(traj, HEADING_CHANGE_DEG, s["execute_time"], ship)


def criteria(s):
    return (Criterion("track reach at 10 deg heading change <= 2.5 L", "track_reach_L",
                      lambda L, V: imo.INITIAL_TURNING_LIMIT_L),)


def title(s, side):
    return f" {abs(s['rudder']):g} deg {side if s['rudder'] >= 0 else _OTHER[side]}"


def plot(traj, m, ship, path, title, s):
    from jaxship.plots import manoeuvres as plots

    return plots.histories_plot(traj, path, title=title)


register(Manoeuvre(
    name="initial", description="initial turning at --rudder (default 10 deg)", order=5,
    controller=turning_controller, runner=runners.initial_turning, settings=settings, run=run, metrics=measure,
    criteria=criteria, plot=plot, title=title, defaults={"rudder": 10.0, "duration": 200.0},
    summary_metrics=("time_s", "track_reach_L"), histogram_metrics=("track_reach_L",),
    environment=True, native_batch=True))
