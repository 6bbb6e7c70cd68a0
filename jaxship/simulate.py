"""The one rollout path: simulate(ship, x0, controls, dt, steps, method).

`controls` is either
  * a Control of arrays over time (shape (steps,) or (steps + 1,)) or of
    scalars (held constant), or an array of shape (steps, 2) / (2,); or
  * a controller: a pure function (t, state, controller_state) ->
    (Control, controller_state), so a closed-loop manoeuvre runs inside one
    lax.scan. Pass its initial state as `controller_state` (default ()).

The result is a Trajectory of steps + 1 samples, t = 0, dt, ..., steps*dt;
control[k] is what was applied over [t_k, t_k+1) (the last sample repeats the
controller's output at the final state). Everything traces under jit, vmap and
grad; `steps` and `method` are static. When the result is concrete (not under
a transform), a rollout that went non-finite raises NonFiniteRolloutError
naming the first bad step and field.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxship.errors import NonFiniteRolloutError
from jaxship.integrate import get_stepper
from jaxship.state import STATE_FIELDS, Control, State, Trajectory, as_state


def _control_series(controls, steps):
    c = controls if isinstance(controls, Control) else Control.from_vector(jnp.asarray(controls))

    def series(a):
        a = jnp.asarray(a, dtype=float)
        if a.ndim == 0:
            return jnp.full((steps + 1,), a)
        if a.shape[0] == steps:
            return jnp.concatenate([a, a[-1:]])
        if a.shape[0] == steps + 1:
            return a
        raise ValueError(f"control arrays must have {steps} or {steps + 1} samples, got {a.shape[0]}")

    return Control(series(c.delta_c), series(c.n_c))


def simulate(ship, x0, controls, dt=0.1, steps=6000, method="rk4", controller_state=(), checkpoint=False, check=True):
    """Roll the ship forward from x0. See the module docstring."""
    x0 = as_state(x0)
    x0 = State(*(jnp.asarray(f, dtype=jnp.result_type(float)) for f in x0))
    if check:
        ship.check_state(x0)
    get_stepper(method)  # fail early, with the valid names
    steps = int(steps)
    dt = jnp.asarray(dt, dtype=x0.u.dtype)
    if callable(controls):
        controller, series = controls, None
    else:
        controller, series = None, _control_series(controls, steps)
    try:
        hash(controller)
        run = _rollout_jit
    except TypeError:  # an unhashable controller object cannot be a static argument
        run = _rollout
    traj = run(ship, x0, series, dt, controller_state, steps=steps, method=method,
               controller=controller, checkpoint=bool(checkpoint))
    if check:
        check_finite(traj, dt)
    return traj


def _rollout(ship, x0, series, dt, controller_state, *, steps, method, controller, checkpoint):
    step = get_stepper(method)
    f = ship.derivatives
    if controller is not None:
        def body(carry, k):
            x, cs = carry
            c, cs = controller(k * dt, x, cs)
            c = Control(*(jnp.asarray(v, dtype=x.u.dtype) for v in c))
            return (step(f, x, c, dt), cs), (x, c)

        body = jax.checkpoint(body) if checkpoint else body
        (x_end, cs_end), (xs, cs_hist) = jax.lax.scan(body, (x0, controller_state), jnp.arange(steps))
        c_end, _ = controller(steps * dt, x_end, cs_end)
        c_end = Control(*(jnp.asarray(v, dtype=x0.u.dtype) for v in c_end))
        control = jax.tree.map(lambda h, e: jnp.concatenate([h, e[None]]), cs_hist, c_end)
    else:
        control = series

        def body(x, c):
            return step(f, x, c, dt), x

        body = jax.checkpoint(body) if checkpoint else body
        x_end, xs = jax.lax.scan(body, x0, jax.tree.map(lambda a: a[:-1], control))

    states = jax.tree.map(lambda h, e: jnp.concatenate([h, e[None]]), xs, x_end)
    return Trajectory(t=jnp.arange(steps + 1) * dt, state=states, control=control)


# Compiled once per (ship structure, steps, method, controller); inlined when called under an outer transform.
_rollout_jit = jax.jit(_rollout, static_argnames=("steps", "method", "controller", "checkpoint"))


def check_finite(traj: Trajectory, dt=None):
    """Raise NonFiniteRolloutError at the first non-finite sample (concrete values only)."""
    leaves = list(traj.state)
    if any(isinstance(a, jax.core.Tracer) for a in leaves):
        return
    bad = np.stack([~np.isfinite(np.asarray(a)) for a in leaves], axis=-1)  # (..., T, fields)
    if not bad.any():
        return
    per_step = bad.reshape(-1, bad.shape[-2], bad.shape[-1]).any(axis=0)  # (T, fields)
    k = int(np.argmax(per_step.any(axis=1)))
    fields = [STATE_FIELDS[i] for i in np.flatnonzero(per_step[k])]
    t = float(np.asarray(traj.t).reshape(-1, bad.shape[-2])[0, k])
    raise NonFiniteRolloutError(
        f"rollout went non-finite at step {k} (t = {t:g} s) in field(s) {fields}; "
        f"the last finite state is at step {k - 1}. Reduce dt, check the parameters, "
        f"or keep speed U and shaft speed n away from 0 (the prime system is singular there).",
        step=k, fields=fields)
