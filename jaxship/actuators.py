"""Actuators: Van Amerongen's steering machine and the propeller shaft.

Steering machine (seed, "Rudder saturation and dynamics"; Van Amerongen 1982):
the commanded angle delta_c (rad) is limited to +-delta_max, the servo follows
as a first-order lag with time constant T_rudder (s), and the resulting rate is
limited to +-delta_dot_max (rad/s):

    delta_dot = clip((clip(delta_c, +-delta_max) - delta) / T_rudder, +-delta_dot_max)

Shaft (as MSS container.m): commanded speed n_c (rpm) limited to +-n_max, then a
first-order lag with Tm = T_m_coeff / n (n in rps) above n_low rps, else T_m_low:

    n_dot (rpm/s) = (clip(n_c, +-n_max) - n) / Tm

All saturations are jnp.clip / jnp.where, so they trace under jit, vmap, grad.
The time constants enter as reciprocals of the (scalar) parameters, so a
batched step multiplies instead of dividing elementwise (same values, to rounding).
"""

from __future__ import annotations

import jax.numpy as jnp


def steering_rate(delta, delta_c, delta_max, delta_dot_max, T_rudder):
    commanded = jnp.clip(delta_c, -delta_max, delta_max)
    return jnp.clip((commanded - delta) * (1.0 / T_rudder), -delta_dot_max, delta_dot_max)


def shaft_rate(n, n_c, n_max, T_m_coeff, T_m_low, n_low):
    """n, n_c in rpm; returns rpm/s."""
    commanded = jnp.clip(n_c, -n_max, n_max)
    # 1/Tm = n_rps / T_m_coeff above n_low rps, 1/T_m_low below
    inv_Tm = jnp.where(n > 60.0 * n_low, n * (1.0 / (60.0 * T_m_coeff)), 1.0 / T_m_low)
    return (commanded - n) * inv_Tm
