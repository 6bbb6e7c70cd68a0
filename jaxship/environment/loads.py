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
    else:
        raise ValueError(f"environmental loads (wind, waves) need a model with a mass matrix (son_nomoto, "
                         f"blanke_jensen); ship {ship.name!r} runs the {name!r} model. A current alone works "
                         f"with every model.")
    L, rho = P["L"], P["rho"]
    left = jnp.stack([1.0 / L, 1.0 / L, 1.0 / L**2, 1.0 / L**2])
    right = jnp.stack([1.0 / L**2, 1.0 / L**2, 1.0 / L**3, 1.0 / L**3])
    return (2.0 / rho) * left[:, None] * jnp.linalg.inv(M) * right[None, :]
