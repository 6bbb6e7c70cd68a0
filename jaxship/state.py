"""Named state, control and trajectory pytrees.

State (order follows MSS container.m, so vectors convert one-to-one):

    u      surge velocity, body x (forward)          m/s
    v      sway velocity, body y (starboard)         m/s
    r      yaw rate, about body z (down)             rad/s   (+ turns to starboard)
    x      north position, earth frame               m
    y      east position, earth frame                m
    psi    heading, from north towards east          rad
    p      roll rate, about body x                   rad/s   (+ starboard side down)
    phi    roll (heel) angle                         rad
    delta  actual rudder angle                       rad     (+ gives + yaw rate)
    n      actual propeller shaft speed              rpm

Control:

    delta_c  commanded rudder angle                  rad
    n_c      commanded shaft speed                   rpm

Axes are SNAME / Fossen: body x forward, y starboard, z down; earth x north,
y east, z down.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

STATE_FIELDS = ("u", "v", "r", "x", "y", "psi", "p", "phi", "delta", "n")
CONTROL_FIELDS = ("delta_c", "n_c")

STATE_UNITS = {
    "u": "m/s", "v": "m/s", "r": "rad/s", "x": "m", "y": "m", "psi": "rad",
    "p": "rad/s", "phi": "rad", "delta": "rad", "n": "rpm",
}
CONTROL_UNITS = {"delta_c": "rad", "n_c": "rpm"}


class State(NamedTuple):
    u: jnp.ndarray
    v: jnp.ndarray
    r: jnp.ndarray
    x: jnp.ndarray
    y: jnp.ndarray
    psi: jnp.ndarray
    p: jnp.ndarray
    phi: jnp.ndarray
    delta: jnp.ndarray
    n: jnp.ndarray

    @classmethod
    def from_vector(cls, vec) -> "State":
        """From an array whose last axis is [u v r x y psi p phi delta n]."""
        vec = jnp.asarray(vec)
        if vec.shape[-1] != len(STATE_FIELDS):
            raise ValueError(
                f"a state vector has {len(STATE_FIELDS)} entries "
                f"{list(STATE_FIELDS)}, got shape {vec.shape}")
        return cls(*(vec[..., i] for i in range(len(STATE_FIELDS))))

    def to_vector(self) -> jnp.ndarray:
        return jnp.stack([jnp.asarray(f) for f in self], axis=-1)

    @property
    def speed(self):
        """U = sqrt(u^2 + v^2), m/s."""
        return jnp.sqrt(self.u**2 + self.v**2)


class Control(NamedTuple):
    delta_c: jnp.ndarray
    n_c: jnp.ndarray

    @classmethod
    def from_vector(cls, vec) -> "Control":
        vec = jnp.asarray(vec)
        if vec.shape[-1] != 2:
            raise ValueError(f"a control vector is [delta_c (rad), n_c (rpm)], got shape {vec.shape}")
        return cls(vec[..., 0], vec[..., 1])

    def to_vector(self) -> jnp.ndarray:
        return jnp.stack([jnp.asarray(f) for f in self], axis=-1)


def as_state(x) -> State:
    return x if isinstance(x, State) else State.from_vector(x)


def as_control(c) -> Control:
    return c if isinstance(c, Control) else Control.from_vector(c)


class Trajectory(NamedTuple):
    """A rollout: t, the states and the controls applied, all over time.

    Fields of the state and control are reachable directly: ``traj.psi``,
    ``traj.delta_c``. Leading batch axes (from vmap) come before time.
    """

    t: jnp.ndarray
    state: State
    control: Control

    def __getattr__(self, name):
        if name in STATE_FIELDS:
            return getattr(self.state, name)
        if name in CONTROL_FIELDS:
            return getattr(self.control, name)
        raise AttributeError(name)

    @property
    def speed(self):
        return self.state.speed

    def columns(self) -> dict:
        """Column name -> NumPy array, SI units and radians (the CSV layout)."""
        cols = {"t": np.asarray(self.t)}
        for name in ("u", "v", "r", "p", "phi", "psi", "x", "y", "delta", "n"):
            cols[name] = np.asarray(getattr(self.state, name))
        cols["delta_c"] = np.asarray(self.control.delta_c)
        cols["n_c"] = np.asarray(self.control.n_c)
        return cols
