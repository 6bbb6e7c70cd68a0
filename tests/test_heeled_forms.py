"""The heeled rigid-body equations of Blanke & Jensen (paper eq. 32) written out by
hand, at states where every term is alive: heel phi != 0, yaw rate r != 0,
roll rate p != 0, and the centre of gravity off the origin (x_G, z_G != 0).

The other Blanke & Jensen tests exercise z_G != 0 only at r = 0, where the
cos(phi) factors of the u r terms cannot show. Here, in SI units (Newton's
sign for the sway Coriolis term, as the SR108 note resolves eq. 19):

    surge  m (u_dot - v r - x_G r^2 + z_G p r cos phi)         = X
    sway   m (v_dot + u r - z_G p_dot cos phi + x_G r_dot)     = Y
    roll   I_x p_dot - m z_G (u r + v_dot) cos phi             = K - rho g nabla GZ(phi)
    yaw    I_z r_dot + m x_G (u r + v_dot)                     = N

with X = Y = K = N = 0 (the hand-made restoring-only set in tests/data) and
GZ = GM phi + GZ_phi3 phi^3. The accelerations are solved with NumPy from
these four lines, with no jaxship code in the reference.
"""

import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import models, rigid_body
from jaxship.numerics import sincos

DATA = Path(__file__).resolve().parent / "data"
X_G, Z_G, GZ_PHI3 = 0.012, -0.01, 0.4   # prime (2.1 m forward, 1.75 m above the origin), m/rad^3


@pytest.fixture(scope="module")
def ship():
    base = jaxship.load_ship(DATA / "bj_restoring_only.toml")
    return base.replace(x_G=X_G, z_G=Z_G, GZ_phi3=GZ_PHI3)


def states(k=40, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([
        rng.uniform(5.0, 10.0, k),      # u
        rng.uniform(-1.0, 1.0, k),      # v
        rng.uniform(-0.06, 0.06, k),    # r
        rng.uniform(0.2, 0.5, k) * rng.choice([-1, 1], k),   # phi, well away from 0
        rng.uniform(-0.05, 0.05, k),    # p
    ])


def reference_accelerations(P, u, v, r, phi, p):
    """[u_dot v_dot p_dot r_dot] (SI) from eq. 32 written out above."""
    L, rho = P["L"], P["rho"]
    m = P["m"] * 0.5 * rho * L**3
    ix, iz = P["I_x"] * 0.5 * rho * L**5, P["I_z"] * 0.5 * rho * L**5
    xg, zg = P["x_G"] * L, P["z_G"] * L
    c = math.cos(phi)
    gz = P["GM"] * phi + P["GZ_phi3"] * phi**3
    M = np.array([
        [m, 0.0, 0.0, 0.0],
        [0.0, m, -m * zg * c, m * xg],
        [0.0, -m * zg * c, ix, 0.0],
        [0.0, m * xg, 0.0, iz],
    ])
    rhs = np.array([
        -m * (-v * r - xg * r**2 + zg * p * r * c),
        -m * u * r,
        m * zg * u * r * c - rho * P["g"] * P["nabla"] * gz,
        -m * xg * u * r,
    ])
    return np.linalg.solve(M, rhs)


def as_state(rows):
    z = np.zeros(len(rows))
    u, v, r, phi, p = rows.T
    return jaxship.State(u=u, v=v, r=r, x=z, y=z, psi=z, p=p, phi=phi, delta=z, n=z + 80.0)


def test_heeled_rigid_body_terms_by_hand():
    """The shared rigid-body pieces, term by term, at phi = 60 deg and r != 0."""
    m, xg, zg, ix, iz = 2.0, 0.3, -0.7, 5.0, 6.0
    u, v, p, r = 3.0, 0.4, 0.05, 0.1
    phi = math.pi / 3
    c = 0.5
    got = np.asarray(rigid_body.coriolis_forces_4dof_heeled(m, xg, zg, jnp.array([u, v, p, r]), phi))
    want = [m * (-v * r - xg * r**2 + zg * p * r * c), m * u * r, -m * zg * u * r * c, m * xg * u * r]
    np.testing.assert_allclose(got, want, rtol=1e-14)
    M = np.asarray(rigid_body.mass_matrix_4dof_heeled(m, xg, zg, ix, iz, phi))
    np.testing.assert_allclose(M, [[m, 0, 0, 0], [0, m, -m * zg * c, m * xg],
                                   [0, -m * zg * c, ix, 0], [0, m * xg, 0, iz]], rtol=1e-14)


@pytest.mark.slow   # compiles the 120-term Blanke & Jensen step (2-4 s)
@pytest.mark.parametrize("backend", ["readable", "fast"])
def test_heeled_turning_accelerations_match_eq_32_written_out(ship, backend):
    rows = states()
    s = as_state(rows)
    P = {key: jnp.asarray(v) for key, v in ship.params.items()}
    if backend == "readable":
        got = jax.jit(jax.vmap(ship.model.body_accelerations, in_axes=(None, 0)))(P, s)
    else:
        form = models.fast_form(ship.model)
        got = jax.jit(lambda P, s: form.body_accelerations(form.prepare(P), s, sincos))(P, s)
    got = np.stack([np.asarray(a) for a in got], axis=1)
    Pf = {k: float(v) for k, v in ship.params.items()}
    ref = np.array([reference_accelerations(Pf, *row) for row in rows])
    for k, name in enumerate(("u_dot", "v_dot", "p_dot", "r_dot")):
        np.testing.assert_allclose(got[:, k], ref[:, k], rtol=1e-10, atol=1e-13 * np.abs(ref[:, k]).max(),
                                   err_msg=name)
    # not trivial: the cos(phi) factors move p_dot by more than the tolerance
    zg = Pf["z_G"] * Pf["L"]
    u, v, r, phi, p = rows.T
    m = Pf["m"] * 0.5 * Pf["rho"] * Pf["L"] ** 3
    ix = Pf["I_x"] * 0.5 * Pf["rho"] * Pf["L"] ** 5
    assert np.median(np.abs(m * zg * u * r * (1 - np.cos(phi))) / ix / np.abs(ref[:, 2])) > 1e-3
