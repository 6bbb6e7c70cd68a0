"""Standard manoeuvres as closed-loop controllers, and runners that roll them out.

Every manoeuvre is a controller for `jaxship.simulate`: a pure function
(t, state, controller_state) -> (Control, controller_state) plus its initial
controller state, so the whole trial runs inside one lax.scan and traces under
jit, vmap and grad. Switching logic lives in the controller state and uses
jnp.where, never Python branches on traced values.

Units: the controller factories take radians and rpm (the API convention);
the convenience runners take degrees in arguments whose names end in _deg.
Signs: positive rudder turns to starboard (positive yaw rate); side = +1 is
starboard, -1 is port.

Trial conventions (docs/manoeuvres.md gives them in full):
  * initial state: ship.initial_state(u=u0, n=n) (all else zero, rudder 0), or
    `approach_state(ship, n)` for the straight-running steady state at n rpm;
  * the shaft is commanded at the initial rpm throughout (rudder trials);
  * execute at t = execute_time (default 0): the rudder command steps from 0;
  * zigzag: command side*delta at execute; at each sample where the heading
    change psi - psi_ref has reached +switch (while the rudder is to
    starboard) command -delta, where it has reached -switch (rudder to port)
    command +delta; psi_ref is the heading at execute;
  * rk4, dt = 0.1 s, the control held over each step (zero-order hold).

Stopping / crash stop needs astern thrust. A model declares it with a module
attribute ASTERN_THRUST = True; Son & Nomoto does not have it (J = u_P U/(n D)
is singular at n = 0 and K_T has no astern branch), so `stopping` raises
ManoeuvreNotSupported for it.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxship.errors import StateError
from jaxship.simulate import check_finite, simulate
from jaxship.state import Control, State

DEFAULT_DT = 0.1
_T_EPS = 1e-6  # t = k*dt is compared with execute times; absorb rounding.


class ManoeuvreNotSupported(ValueError):
    """The ship's model cannot run this manoeuvre (e.g. no astern thrust)."""


# --------------------------------------------------------------------------
# Controllers
# --------------------------------------------------------------------------

class ZigzagState(NamedTuple):
    side: jnp.ndarray       # +1 rudder to starboard, -1 to port (after execute)
    psi_ref: jnp.ndarray    # heading at execute, rad
    executed: jnp.ndarray   # bool: execute time reached
    reversals: jnp.ndarray  # number of rudder reversals so far


def turning_controller(rudder, n_c, execute_time=0.0):
    """Turning circle: rudder (rad, + starboard) from execute_time on, shaft at n_c rpm.

    Returns (controller, controller_state0) for simulate(..., controller_state=cs0).
    """
    def controller(t, x, cs):
        on = t >= execute_time - _T_EPS
        return Control(jnp.where(on, rudder, 0.0) + 0.0 * x.u, jnp.asarray(n_c) + 0.0 * x.u), cs

    return controller, ()


def zigzag_controller(rudder, switch_heading, n_c, first_side=+1, execute_time=0.0, psi0=None):
    """Zigzag delta/psi: rudder and switch_heading in rad (magnitudes), n_c in rpm.

    At execute the rudder goes to first_side * |rudder|. Whenever the heading
    change psi - psi_ref reaches +|switch_heading| with the rudder to
    starboard, the rudder is reversed to port, and vice versa. psi_ref is psi0
    if given, else the heading at the execute sample (latched in the state).
    The reversal is commanded at the first sample at which the heading has
    reached the switch value (the control is then held for that step).
    """
    amp = jnp.abs(jnp.asarray(rudder, dtype=float))
    switch = jnp.abs(jnp.asarray(switch_heading, dtype=float))
    side0 = jnp.sign(jnp.asarray(first_side, dtype=float))
    fixed_ref = psi0 is not None
    psi0 = jnp.asarray(0.0 if psi0 is None else psi0, dtype=float)
    cs0 = ZigzagState(side=side0 + 0.0 * amp, psi_ref=psi0 + 0.0 * amp,
                      executed=jnp.asarray(False), reversals=jnp.asarray(0, dtype=jnp.int32))

    def controller(t, x, cs):
        executed = cs.executed | (t >= execute_time - _T_EPS)
        ref_now = psi0 if fixed_ref else x.psi
        psi_ref = jnp.where(cs.executed, cs.psi_ref, ref_now).astype(cs.psi_ref.dtype)
        dpsi = x.psi - psi_ref
        flip = executed & (((cs.side > 0) & (dpsi >= switch)) | ((cs.side < 0) & (dpsi <= -switch)))
        side = jnp.where(flip, -cs.side, cs.side)
        delta_c = jnp.where(executed, side * amp, 0.0)
        new = ZigzagState(side=side.astype(cs.side.dtype), psi_ref=psi_ref, executed=executed,
                          reversals=cs.reversals + flip.astype(cs.reversals.dtype))
        return Control(delta_c.astype(x.u.dtype), (jnp.asarray(n_c) + 0.0 * x.u)), new

    return controller, cs0


def pull_out_controller(rudder, n_c, release_time, execute_time=0.0):
    """Pull-out: rudder (rad) from execute_time until release_time, then 0."""
    def controller(t, x, cs):
        on = (t >= execute_time - _T_EPS) & (t < release_time - _T_EPS)
        return Control(jnp.where(on, rudder, 0.0) + 0.0 * x.u, jnp.asarray(n_c) + 0.0 * x.u), cs

    return controller, ()


def stopping_controller(n_ahead, n_astern, execute_time=0.0):
    """Crash stop: rudder 0, shaft commanded n_ahead rpm until execute_time, then n_astern."""
    def controller(t, x, cs):
        on = t >= execute_time - _T_EPS
        return Control(0.0 * x.u, jnp.where(on, n_astern, n_ahead) + 0.0 * x.u), cs

    return controller, ()


def spiral_controller(rudders, hold_time, n_c, execute_time=0.0):
    """Dieudonné spiral: the rudder angles (rad, 1-D array, static length) each held hold_time s."""
    rudders = jnp.asarray(rudders, dtype=float)
    k_last = rudders.shape[-1] - 1

    def controller(t, x, cs):
        k = jnp.clip(jnp.floor((t - execute_time + _T_EPS) / hold_time), 0, k_last).astype(jnp.int32)
        on = t >= execute_time - _T_EPS
        return Control(jnp.where(on, rudders[k], 0.0) + 0.0 * x.u, jnp.asarray(n_c) + 0.0 * x.u), cs

    return controller, ()


class RateHoldState(NamedTuple):
    integral: jnp.ndarray   # integral of the yaw-rate error, rad
    t_prev: jnp.ndarray     # last sample time, s


def reverse_spiral_controller(yaw_rates, hold_time, n_c, gain, integral_time, delta_max,
                              execute_time=0.0):
    """Bech's reverse spiral: a PI autopilot holds each commanded yaw rate (rad/s)
    for hold_time s; the mean rudder it needs gives the r-delta curve, unstable
    branch included. delta_c = gain * (e + integral(e)/integral_time), e = r_c - r,
    gain in s (rad of rudder per rad/s of error); the integral is clamped so the
    command stays within +-delta_max (anti-windup).
    """
    yaw_rates = jnp.asarray(yaw_rates, dtype=float)
    k_last = yaw_rates.shape[-1] - 1
    cs0 = RateHoldState(integral=jnp.asarray(0.0), t_prev=jnp.asarray(0.0))

    def controller(t, x, cs):
        k = jnp.clip(jnp.floor((t - execute_time + _T_EPS) / hold_time), 0, k_last).astype(jnp.int32)
        on = t >= execute_time - _T_EPS
        err = yaw_rates[k] - x.r
        h = jnp.maximum(t - cs.t_prev, 0.0)
        limit = delta_max * integral_time / gain
        integral = jnp.clip(cs.integral + jnp.where(on, err * h, 0.0), -limit, limit)
        delta_c = jnp.clip(gain * (err + integral / integral_time), -delta_max, delta_max)
        new = RateHoldState(integral=integral.astype(cs.integral.dtype), t_prev=jnp.asarray(t, cs.t_prev.dtype))
        return Control(jnp.where(on, delta_c, 0.0).astype(x.u.dtype), jnp.asarray(n_c) + 0.0 * x.u), new

    return controller, cs0


# --------------------------------------------------------------------------
# Initial states
# --------------------------------------------------------------------------

def straight_state(u0, n):
    """State with surge u0 (m/s) and shaft n (rpm), everything else zero. Traceable."""
    u0 = jnp.asarray(u0, dtype=float)
    n = jnp.asarray(n, dtype=float)
    z = jnp.zeros(jnp.broadcast_shapes(u0.shape, n.shape), dtype=u0.dtype)
    return State(u=u0 + z, v=z, r=z, x=z, y=z, psi=z, p=z, phi=z, delta=z, n=n + z)


def steady_speed(ship, n, u_guess=8.0, iterations=30):
    """Straight-running steady surge speed (m/s) at shaft speed n rpm: solves
    du/dt = 0 with v = r = p = phi = delta = 0 by Newton's method. Traceable,
    vmappable over ship params and n, differentiable."""
    n = jnp.asarray(n, dtype=float)

    def udot(u):
        s = straight_state(u, n)
        return ship.derivatives(s, Control(jnp.zeros_like(u), n)).u

    def newton(_, u):
        f, df = jax.jvp(udot, (u,), (jnp.ones_like(u),))
        return jnp.maximum(u - f / df, 0.1)

    return jax.lax.fori_loop(0, iterations, newton, jnp.asarray(u_guess, dtype=float) + 0.0 * n)


def approach_state(ship, n, u_guess=8.0):
    """The straight-running steady state at n rpm (approach for IMO trials)."""
    return straight_state(steady_speed(ship, n, u_guess), n)


# --------------------------------------------------------------------------
# Runners (one compiled scan per manoeuvre; batched by vmap)
# --------------------------------------------------------------------------

def _steps(duration, dt):
    steps = int(round(float(duration) / float(dt)))
    if steps < 1:
        raise ValueError(f"duration ({duration} s) must be at least one time step dt ({dt} s)")
    return steps


def _check_positive(name, value, why):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, jax.errors.TracerArrayConversionError):
        return
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise StateError(f"{name} must be finite and > 0 ({why}); got {value}")


def _batch_shape(tree):
    shapes = [np.shape(a) for a in jax.tree.leaves(tree)]
    try:
        return np.broadcast_shapes(*shapes) if shapes else ()
    except ValueError:
        raise ValueError(f"batched arguments have incompatible leading shapes {sorted(set(shapes))}") from None


@partial(jax.jit, static_argnames=("kind", "dt", "steps", "method", "batched"))
def _run_jit(kind, ship, x0, args, fixed, dt, steps, method, batched):
    def one(ship, x0, args):
        ctrl, cs0 = _FACTORIES[kind](*fixed, *args)
        return simulate(ship, x0, ctrl, dt=dt, steps=steps, method=method, controller_state=cs0, check=False)

    return jax.vmap(one)(ship, x0, args) if batched else one(ship, x0, args)


def run_manoeuvre(kind, ship, x0, args, dt, duration, method="rk4", check=True, fixed=()):
    """Roll out manoeuvre `kind` with controller arguments `args` (a tuple of
    arrays). ship params, x0 fields and args may carry the same leading batch
    shape (broadcast); the result then has that shape before the time axis.
    `fixed` arguments (schedules) come first and are shared by the whole batch."""
    steps = _steps(duration, dt)
    tree = (ship, x0, args)
    batch = _batch_shape(tree)
    if batch:
        size = int(np.prod(batch))
        flat = jax.tree.map(lambda a: jnp.reshape(jnp.broadcast_to(jnp.asarray(a), batch), (size,)), tree)
        traj = _run_jit(kind, *flat, fixed, dt=float(dt), steps=steps, method=method, batched=True)
        traj = jax.tree.map(lambda a: jnp.reshape(a, batch + a.shape[1:]), traj)
    else:
        traj = _run_jit(kind, ship, x0, args, fixed, dt=float(dt), steps=steps, method=method, batched=False)
    if check:
        check_finite(traj, dt)
    return traj


def _x0(ship, x0, u0, n):
    if x0 is not None:
        return x0
    _check_positive("u0", u0, "the Son & Nomoto prime system is singular at U = 0")
    _check_positive("n", n, "J = u_P U/(n D) is singular at n = 0")
    return straight_state(u0, n)


def _n_of(x0, n):
    return x0.n if n is None else n


def _turning_factory(rudder, n_c, execute_time):
    return turning_controller(rudder, n_c, execute_time)


def _zigzag_factory(rudder, switch, n_c, first_side, execute_time):
    return zigzag_controller(rudder, switch, n_c, first_side, execute_time)


def _pull_out_factory(rudder, n_c, release_time, execute_time):
    return pull_out_controller(rudder, n_c, release_time, execute_time)


def _spiral_factory(rudders, hold_time, n_c, execute_time):
    return spiral_controller(rudders, hold_time, n_c, execute_time)


def _reverse_spiral_factory(rates, hold_time, n_c, gain, integral_time, delta_max, execute_time):
    return reverse_spiral_controller(rates, hold_time, n_c, gain, integral_time, delta_max, execute_time)


def _stopping_factory(n_ahead, n_astern, execute_time):
    return stopping_controller(n_ahead, n_astern, execute_time)


_FACTORIES = {
    "stopping": _stopping_factory,
    "turning": _turning_factory, "zigzag": _zigzag_factory, "pull_out": _pull_out_factory,
    "spiral": _spiral_factory, "reverse_spiral": _reverse_spiral_factory,
}


def turning(ship, rudder_deg=35.0, u0=8.0, n=80.0, dt=DEFAULT_DT, duration=1200.0, side=+1,
            execute_time=0.0, x0=None, method="rk4"):
    """Turning circle: commanded rudder side*|rudder_deg| from execute_time. -> Trajectory.

    rudder_deg, u0, n (and ship params, x0) may be arrays with a leading batch shape.
    A negative rudder_deg with side=+1 turns to port (the sign of side*rudder counts).
    """
    x0 = _x0(ship, x0, u0, n)
    rudder = jnp.deg2rad(jnp.asarray(rudder_deg, dtype=float)) * jnp.sign(jnp.asarray(side, dtype=float))
    args = (rudder, jnp.asarray(_n_of(x0, n), dtype=float), jnp.asarray(execute_time, dtype=float))
    return run_manoeuvre("turning", ship, x0, args, dt, duration, method)


def zigzag(ship, rudder_deg=10.0, switch_deg=10.0, u0=8.0, n=80.0, dt=DEFAULT_DT, duration=600.0,
           first_side=+1, execute_time=0.0, x0=None, method="rk4"):
    """Zigzag rudder_deg/switch_deg (e.g. zigzag(ship, 10, 10)), first to first_side. -> Trajectory."""
    x0 = _x0(ship, x0, u0, n)
    args = (jnp.deg2rad(jnp.asarray(rudder_deg, dtype=float)), jnp.deg2rad(jnp.asarray(switch_deg, dtype=float)),
            jnp.asarray(_n_of(x0, n), dtype=float), jnp.asarray(first_side, dtype=float),
            jnp.asarray(execute_time, dtype=float))
    return run_manoeuvre("zigzag", ship, x0, args, dt, duration, method)


def pull_out(ship, rudder_deg=20.0, u0=8.0, n=80.0, dt=DEFAULT_DT, turn_time=600.0, release_time=None,
             duration=None, side=+1, execute_time=0.0, x0=None, method="rk4"):
    """Pull-out: turn with rudder side*rudder_deg until release_time (default
    execute_time + turn_time), then rudder 0 until duration (default release + 600 s)."""
    x0 = _x0(ship, x0, u0, n)
    release = execute_time + turn_time if release_time is None else release_time
    duration = release + 600.0 if duration is None else duration
    rudder = jnp.deg2rad(jnp.asarray(rudder_deg, dtype=float)) * jnp.sign(jnp.asarray(side, dtype=float))
    args = (rudder, jnp.asarray(_n_of(x0, n), dtype=float), jnp.asarray(release, dtype=float),
            jnp.asarray(execute_time, dtype=float))
    return run_manoeuvre("pull_out", ship, x0, args, dt, duration, method)


def spiral_schedule(max_deg=15.0):
    """Rudder angles (deg) for a Dieudonné spiral: from +max down to -max and back
    up to +max, finer near zero where the loop of an unstable ship lies."""
    coarse = [a for a in (25.0, 20.0, 15.0, 10.0) if a <= max_deg]
    fine = [5.0, 3.0, 2.0, 1.0, 0.5]
    down = coarse + fine + [0.0] + [-a for a in fine[::-1]] + [-a for a in coarse[::-1]]
    down = np.asarray(down, dtype=float)
    return np.concatenate([down, down[-2::-1]])


def spiral(ship, angles_deg=None, hold_time=500.0, u0=8.0, n=80.0, dt=0.5, execute_time=0.0, x0=None,
           method="rk4"):
    """Dieudonné spiral: each rudder angle (default spiral_schedule()) held hold_time s.

    Returns (Trajectory, angles_deg). dt defaults to 0.5 s (long, slow trial)."""
    angles = spiral_schedule() if angles_deg is None else np.asarray(angles_deg, dtype=float)
    x0 = _x0(ship, x0, u0, n)
    args = (jnp.asarray(hold_time, dtype=float), jnp.asarray(_n_of(x0, n), dtype=float),
            jnp.asarray(execute_time, dtype=float))
    duration = execute_time + hold_time * len(angles)
    return run_manoeuvre("spiral", ship, x0, args, dt, duration, method,
                         fixed=(jnp.deg2rad(jnp.asarray(angles)),)), angles


def reverse_spiral(ship, rates_deg_s=None, hold_time=300.0, u0=8.0, n=80.0, dt=0.5, gain=None,
                   integral_time=None, execute_time=0.0, x0=None, method="rk4"):
    """Reverse (Bech) spiral: yaw rates (deg/s) each held hold_time s by a PI autopilot.

    gain defaults to 4 L/U0 s per rad/s, integral_time to 2 L/U0 s (scaled with the
    ship's time constant L/U). Returns (Trajectory, rates_deg_s)."""
    x0 = _x0(ship, x0, u0, n)
    U0 = float(np.max(np.asarray(x0.u)))
    L = float(np.max(np.asarray(ship.params["L"])))
    if rates_deg_s is None:
        rates_deg_s = np.array([0.6, 0.45, 0.3, 0.2, 0.1, 0.05, 0.0, -0.05, -0.1, -0.2, -0.3, -0.45, -0.6])
    rates = np.asarray(rates_deg_s, dtype=float)
    gain = 4.0 * L / U0 if gain is None else gain
    integral_time = 2.0 * L / U0 if integral_time is None else integral_time
    args = (jnp.asarray(hold_time, dtype=float), jnp.asarray(_n_of(x0, n), dtype=float), jnp.asarray(gain, dtype=float),
            jnp.asarray(integral_time, dtype=float), jnp.asarray(ship.params["delta_max"], dtype=float),
            jnp.asarray(execute_time, dtype=float))
    duration = execute_time + hold_time * len(rates)
    return run_manoeuvre("reverse_spiral", ship, x0, args, dt, duration, method,
                         fixed=(jnp.deg2rad(jnp.asarray(rates)),)), rates


def initial_turning(ship, rudder_deg=10.0, u0=8.0, n=80.0, dt=DEFAULT_DT, duration=200.0, side=+1,
                    execute_time=0.0, x0=None, method="rk4"):
    """Initial turning test: rudder side*rudder_deg (IMO: 10 deg) from straight running."""
    return turning(ship, rudder_deg, u0, n, dt, duration, side, execute_time, x0, method)


def supports_astern(ship) -> bool:
    return bool(getattr(ship.model, "ASTERN_THRUST", False))


ASTERN_REASON = ("the {model} model does not declare astern thrust (ASTERN_THRUST = True), "
                 "so a stopping or crash-stop trial cannot be simulated with it")


def astern_reason(ship) -> str:
    """Why a crash stop cannot be run: the model's own ASTERN_REASON, else the generic one."""
    return getattr(ship.model, "ASTERN_REASON", ASTERN_REASON).format(model=ship.model.NAME)


def stopping(ship, n_astern=None, u0=8.0, n=80.0, dt=DEFAULT_DT, duration=1200.0, execute_time=0.0,
             x0=None, method="rk4"):
    """Crash stop: shaft commanded from ahead to n_astern (rpm, < 0) at execute, rudder 0.

    Only for models declaring ASTERN_THRUST = True; raises ManoeuvreNotSupported otherwise."""
    if not supports_astern(ship):
        raise ManoeuvreNotSupported(astern_reason(ship))
    x0 = _x0(ship, x0, u0, n)
    n_astern = -abs(float(np.max(np.asarray(_n_of(x0, n))))) if n_astern is None else n_astern
    args = (jnp.asarray(_n_of(x0, n), dtype=float), jnp.asarray(n_astern, dtype=float),
            jnp.asarray(execute_time, dtype=float))
    return run_manoeuvre("stopping", ship, x0, args, dt, duration, method)
