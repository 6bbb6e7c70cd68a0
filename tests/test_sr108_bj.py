"""The shipped Blanke & Jensen-structure set for SR108 (jaxship/ships/sr108-bj.toml,
identified by datasets/fit_sr108_bj.py from Son & Nomoto SR108 zigzag 10/10,
20/20 and a +-30 deg pseudo-random rudder sequence) against the Son & Nomoto
model on manoeuvres that were NOT used for the fit: 35 deg turning circles
both ways and a 15/15 zigzag.

Measured (dt 0.5 s, both models; docs/identification.md): tactical diameter
-6.7% (starboard) and -9.0% (port); 15/15 zigzag first and second overshoot
-4.9% and -3.4%. The tolerance is 10% (the structures differ: Blanke &
Jensen has no rudder inflow model, so its speed loss in a tight turn is
smaller)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import manoeuvres
from jaxship.manoeuvres import metrics

TOL = 0.10
DT = 0.5


@pytest.fixture(scope="module")
def pair(sr108):
    bj = jaxship.load_ship("sr108-bj")
    return sr108, bj, float(manoeuvres.approach_state(sr108, 80.0).u)


def test_ship_file_says_what_it_is(pair):
    _, bj, _ = pair
    text = (jaxship.ships.resolve("sr108-bj")).read_text()
    assert "NOT Blanke & Jensen's ship" in text and "datasets/fit_sr108_bj.py" in text
    assert bj.model.NAME == "blanke_jensen" and float(bj.params["GM"]) == 0.3


@pytest.mark.slow
@pytest.mark.parametrize("side", [+1, -1])
def test_unseen_turning_circle_tactical_diameter(pair, side):
    sn, bj, u0 = pair
    td = []
    for ship in (sn, bj):
        traj = manoeuvres.turning(ship, 35.0, u0=u0, n=80.0, dt=DT, duration=500.0, side=side, execute_time=10.0)
        td.append(float(metrics.turning_metrics(traj, ship, execute_time=10.0)["tactical_diameter_m"]))
    assert abs(td[1] / td[0] - 1) < TOL, td


@pytest.mark.slow
def test_unseen_zigzag_15_15_overshoots(pair):
    sn, bj, u0 = pair
    ov = []
    for ship in (sn, bj):
        traj = manoeuvres.zigzag(ship, 15.0, 15.0, u0=u0, n=80.0, dt=DT, duration=300.0, execute_time=10.0)
        m = metrics.zigzag_metrics(traj, 15.0, execute_time=10.0)
        ov.append(np.array([float(m["overshoot_1_deg"]), float(m["overshoot_2_deg"])]))
    assert np.all(np.abs(ov[1] / ov[0] - 1) < TOL), ov


@pytest.mark.slow
def test_batches_and_differentiates(pair):
    """vmap over rudder angles and grad of the final heading w.r.t. N_delta."""
    _, bj, u0 = pair
    x0 = bj.initial_state(u=u0, n=80.0)

    def heading(ship, rudder):
        c = jaxship.Control(jnp.full(60, rudder), jnp.full(60, 80.0))
        return jaxship.simulate(ship, x0, c, dt=DT, steps=60, check=False).psi[-1]

    psi = jax.jit(jax.vmap(heading, in_axes=(None, 0)))(bj, jnp.radians(jnp.array([-10.0, 0.0, 10.0])))
    assert abs(float(psi[1])) < 1e-9 and float(psi[2]) > 0.05
    assert float(psi[0]) == pytest.approx(-float(psi[2]), rel=0.05)

    def f(nd):
        return heading(bj.replace(N_delta=nd), jnp.radians(10.0))

    nd = jnp.asarray(bj.params["N_delta"])
    vg = jax.jit(jax.value_and_grad(f))   # one compile for the gradient and the differences
    g = float(vg(nd)[1])
    h = 1e-3 * abs(float(nd))
    fd = (float(vg(nd + h)[0]) - float(vg(nd - h)[0])) / (2 * h)
    assert np.isfinite(g) and g == pytest.approx(fd, rel=1e-4)
