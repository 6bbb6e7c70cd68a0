"""Forces to accelerations: tau_E (seed eq. 7) added to a model's equations.

A model returns body accelerations M^-1 tau(state); an external load tau_E =
[X N, Y N, K N m, N N m] adds M^-1 tau_E. The models' mass matrices are prime
(masses / (rho/2 L^3), inertias / (rho/2 L^5)) for nu' = [u' v' p' r'], so in
SI, with U cancelling,

    [u_dot v_dot p_dot r_dot] += diag(1/L, 1/L, 1/L^2, 1/L^2) (2/rho) M'^-1 diag(1/L^2, 1/L^2, 1/L^3, 1/L^3) tau_E.

Son & Nomoto's M' is constant. Blanke & Jensen's heeled M'(phi) is taken
upright (phi = 0) for tau_E: the loads are small and the heel coupling of the
mass matrix is second order in them; the steady equilibria (zero
accelerations) do not depend on M at all. The linear model has no mass
matrix, so only a current (kinematics) applies to it.

MMG (Yasukawa & Yoshimura 2015, jaxship/models/mmg.py) is solved in SI: surge
(m + m_x) u_dot = X; sway-yaw [[m + m_y, x_G m], [x_G m, I_zG + x_G^2 m + J_z]]
[v_dot, r_dot] = [Y, N]; roll I_xx p_dot = K + z'_H m_y v_dot (its hull roll
moment -z'_H (Y_H - m_y v_dot - ...) sees the added-mass part of the change in
v_dot that an external Y makes).
"""

from __future__ import annotations

import jax.numpy as jnp


def inverse_mass_si(ship):
    """4x4 SI matrix mapping [X Y K N] to [u_dot v_dot p_dot r_dot]."""
    P = ship.params
    name = ship.model.NAME
    if name == "son_nomoto":
        from jaxship.models.son_nomoto import mass_matrix
        M = mass_matrix(P)
    elif name == "blanke_jensen":
        from jaxship.models.blanke_jensen import mass_matrix
        M = mass_matrix(P, jnp.zeros_like(P["m"]))
    elif name == "mmg":
        return _mmg_inverse_mass(P)
    else:
        raise ValueError(f"environmental loads (wind, waves) need a model with a mass matrix (son_nomoto, "
                         f"blanke_jensen, mmg); ship {ship.name!r} runs the {name!r} model. A current alone works "
                         f"with every model.")
    L, rho = P["L"], P["rho"]
    left = jnp.stack([1.0 / L, 1.0 / L, 1.0 / L**2, 1.0 / L**2])
    right = jnp.stack([1.0 / L**2, 1.0 / L**2, 1.0 / L**3, 1.0 / L**3])
    return (2.0 / rho) * left[:, None] * jnp.linalg.inv(M) * right[None, :]


def _mmg_inverse_mass(P):
    from jaxship.models.mmg import masses

    m, m_x, m_y, J_z, I_zG = masses(P)
    x_G = P["x_G"]
    a11, a12, a22 = m + m_y, x_G * m, I_zG + x_G**2 * m + J_z
    det = a11 * a22 - a12 * a12
    I_xx = m * P["k_xx"] ** 2
    arm = P["z_H"] - (P["d"] - P["KG"])
    z = 0.0 * m
    v_row = jnp.stack([z, a22 / det, z, -a12 / det])
    r_row = jnp.stack([z, -a12 / det, z, a11 / det])
    p_row = (arm * m_y * v_row + jnp.stack([z, z, 1.0 + z, z])) / I_xx
    u_row = jnp.stack([1.0 / (m + m_x), z, z, z])
    return jnp.stack([u_row, v_row, p_row, r_row])
