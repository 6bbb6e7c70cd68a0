"""jaxship.fast against the readable model: the same trajectories, gradients and errors."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import fast
from jaxship.state import STATE_FIELDS

STEPS = 800
DT = 0.1


def zigzag(t, x, cs):
    """A 20/20 zigzag as a controller: flip the rudder when the heading passes +-20 deg."""
    sign = cs
    psi = x.psi
    sign = jnp.where(psi > math.radians(20.0), -1.0, jnp.where(psi < -math.radians(20.0), 1.0, sign))
    return jaxship.Control(sign * math.radians(20.0), 80.0 + 0.0 * psi), sign


def _rel_err(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-300)


@pytest.fixture(scope="module")
def rollouts(sr108):
    x0 = sr108.initial_state(u=8.0, n=80.0)
    ref = jax.jit(lambda s, x: jaxship.simulate(s, x, zigzag, DT, STEPS, controller_state=1.0, check=False))(sr108, x0)
    got = jax.jit(lambda s, x: fast.simulate(s, x, zigzag, DT, STEPS, controller_state=1.0))(sr108, x0)
    return ref, got


def test_zigzag_controller_matches_readable_model(rollouts):
    ref, got = rollouts
    # the zigzag drives v through zero (both gamma branches) and the rudder into its rate limit
    assert float(jnp.min(ref.v)) < 0 < float(jnp.max(ref.v))
    for name in STATE_FIELDS:
        assert getattr(got, name).shape == getattr(ref, name).shape
        assert _rel_err(getattr(ref, name), getattr(got, name)) < 1e-10, name
    assert _rel_err(ref.delta_c, got.delta_c) == 0.0
    np.testing.assert_array_equal(np.asarray(ref.t), np.asarray(got.t))


def test_control_series_and_inline_stages_match(sr108):
    x0 = sr108.initial_state(u=7.0, v=0.1, r=0.001, n=75.0)
    steps = 400
    t = jnp.arange(steps) * DT
    ctrl = jaxship.Control(jnp.where(t > 5.0, math.radians(-25.0), 0.0), jnp.where(t > 20.0, 100.0, 75.0))
    ref = jaxship.simulate(sr108, x0, ctrl, DT, steps)
    for stage_loop in (True, False):
        got = fast.simulate(sr108, x0, ctrl, DT, steps, stage_loop=stage_loop)
        for name in STATE_FIELDS:
            assert _rel_err(getattr(ref, name), getattr(got, name)) < 1e-10, (name, stage_loop)


def test_euler_matches(sr108):
    x0 = sr108.initial_state(u=8.0, n=80.0)
    ctrl = jaxship.Control(0.2, 80.0)
    ref = jaxship.simulate(sr108, x0, ctrl, 0.05, 400, method="euler")
    got = fast.simulate(sr108, x0, ctrl, 0.05, 400, method="euler")
    assert _rel_err(ref.psi, got.psi) < 1e-10


def test_batch_last_matches_vmapped_readable(sr108):
    B = 5
    u0 = jnp.linspace(5.0, 10.0, B)
    x0 = jaxship.State(u0, *[jnp.zeros(B)] * 8, jnp.full(B, 90.0))
    ctrl = jaxship.Control(jnp.linspace(-0.5, 0.5, B), jnp.full(B, 90.0))
    ref = jax.vmap(lambda x, c: jaxship.simulate(sr108, x, c, DT, 100, check=False))(x0, ctrl)
    got = fast.simulate(sr108, x0, ctrl, DT, 100)
    end = fast.final_state(sr108, x0, ctrl, DT, 100)
    for name in STATE_FIELDS:
        assert getattr(got, name).shape == (B, 101)
        assert _rel_err(getattr(ref, name), getattr(got, name)) < 1e-10, name
        assert _rel_err(getattr(ref, name)[:, -1], getattr(end, name)) < 1e-10, name


def test_derivatives_match_at_random_states(sr108):
    rng = np.random.default_rng(0)
    n = 200
    s = jaxship.State(u=rng.uniform(2, 12, n), v=rng.uniform(-2, 2, n), r=rng.uniform(-0.02, 0.02, n),
                      x=rng.uniform(-1e3, 1e3, n), y=rng.uniform(-1e3, 1e3, n), psi=rng.uniform(-4, 4, n),
                      p=rng.uniform(-0.02, 0.02, n), phi=rng.uniform(-0.3, 0.3, n),
                      delta=rng.uniform(-0.6, 0.6, n), n=rng.uniform(20, 160, n))
    c = jaxship.Control(rng.uniform(-0.7, 0.7, n), rng.uniform(0, 170, n))
    ref = jax.vmap(sr108.derivatives)(s, c)
    got = fast.derivatives(fast.fold(sr108.params), s, c)
    for name in STATE_FIELDS:
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=1e-11,
                                   atol=1e-14 * float(np.max(np.abs(getattr(ref, name)))), err_msg=name)


def test_gradient_matches_readable(sr108):
    x0 = sr108.initial_state(u=8.0, n=80.0)
    ctrl = jaxship.Control(0.3, 80.0)
    names = ["N_r", "x_R", "m"]

    def loss(sim, params):
        traj = sim(sr108.replace(**params), x0, ctrl, DT, 60)
        return jnp.sum(traj.psi ** 2) + jnp.sum(traj.phi ** 2)

    params = {n: jnp.asarray(sr108.params[n]) for n in names}
    # reverse mode through the fast (checkpointed) scan against forward mode through the readable one
    g_ref = jax.jit(jax.jacfwd(lambda p: loss(lambda *a: jaxship.simulate(*a, check=False), p)))(params)
    g_fast = jax.jit(jax.grad(lambda p: loss(fast.simulate, p)))(params)
    for n in names:
        assert abs(float(g_fast[n]) - float(g_ref[n])) <= 1e-8 * abs(float(g_ref[n])), n


def test_float32_runs_close_to_float64(sr108):
    x0 = sr108.initial_state(u=8.0, n=80.0)
    ref = fast.final_state(sr108, x0, jaxship.Control(0.3, 80.0), DT, 200)
    with jax.enable_x64(False):
        x32 = jaxship.State(*(jnp.asarray(np.asarray(f), dtype=jnp.float32) for f in x0))
        got = fast.final_state(sr108, x32, jaxship.Control(0.3, 80.0), DT, 200)
        assert got.psi.dtype == jnp.float32
    assert abs(float(got.psi) - float(ref.psi)) < 1e-4 * abs(float(ref.psi))


def test_other_models_are_refused(sr108):
    class Other:
        NAME = "blanke_jensen"

    ship = jaxship.Ship(Other, sr108.params, meta={"name": "other"})
    with pytest.raises(ValueError, match="son_nomoto.*blanke_jensen"):
        fast.final_state(ship, sr108.initial_state(u=8.0, n=80.0), jaxship.Control(0.1, 80.0), DT, 10)


def test_series_per_ship_and_held_fields_mix(sr108):
    B, steps = 3, 80
    x0 = jaxship.State(jnp.full(B, 8.0), *[jnp.zeros(B)] * 8, jnp.full(B, 80.0))
    t = jnp.arange(steps) * DT
    delta_c = jnp.where(t[:, None] > 2.0, jnp.array([-0.3, 0.1, 0.4]), 0.0)  # (steps, B): a series per ship
    n_c = jnp.array([70.0, 80.0, 95.0])                                       # (B,): held per ship
    got = fast.simulate(sr108, x0, jaxship.Control(delta_c, n_c), DT, steps)
    ref = jax.vmap(lambda x, d, n: jaxship.simulate(sr108, x, jaxship.Control(d, jnp.full(steps, n)), DT, steps,
                                                   check=False), in_axes=(0, 1, 0))(x0, delta_c, n_c)
    for name in ("psi", "n", "u"):
        assert _rel_err(getattr(ref, name), getattr(got, name)) < 1e-10, name


def test_blocked_final_state_matches_unblocked(sr108):
    B = 13   # blocks of at most 4: four blocks of 4 with 3 padded ships
    x0 = jaxship.State(jnp.linspace(6.0, 9.0, B), *[jnp.zeros(B)] * 8, jnp.full(B, 80.0))
    ctrl = jaxship.Control(jnp.linspace(-0.3, 0.3, B), 80.0)
    a = fast.final_state(sr108, x0, ctrl, DT, 50, block=4)
    b = fast.final_state(sr108, x0, ctrl, DT, 50, block=None)
    for name in STATE_FIELDS:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-13, atol=1e-15)


def test_sincos_within_an_ulp_of_numpy():
    x = np.concatenate([np.linspace(-20.0, 20.0, 40001), np.random.default_rng(1).uniform(-1e5, 1e5, 20000),
                        np.arange(-8, 9) * (np.pi / 4)])   # octant boundaries: the quadrant selection
    s, c = jax.jit(fast.sincos)(jnp.asarray(x))
    eps = np.finfo(np.float64).eps
    assert np.max(np.abs(np.asarray(s) - np.sin(x))) <= 2 * eps
    assert np.max(np.abs(np.asarray(c) - np.cos(x))) <= 2 * eps
    with jax.enable_x64(False):
        x32 = np.linspace(-50.0, 50.0, 20001, dtype=np.float32)
        s32, c32 = jax.jit(fast.sincos)(jnp.asarray(x32))
        assert s32.dtype == jnp.float32
        ref = x32.astype(np.float64)
        assert np.max(np.abs(np.asarray(s32, np.float64) - np.sin(ref))) <= 2 * np.finfo(np.float32).eps
        assert np.max(np.abs(np.asarray(c32, np.float64) - np.cos(ref))) <= 2 * np.finfo(np.float32).eps
    # its derivative is the cos / -sin it computes
    g = jax.vmap(jax.grad(lambda t: fast.sincos(t)[0]))(jnp.asarray(x[:50]))
    np.testing.assert_allclose(np.asarray(g), np.cos(x[:50]), rtol=0, atol=4 * eps)


def test_parallel_adjoint_gradient_matches_scan(sr108):
    """adjoint='parallel' (batched step Jacobians + adjoint recursion): the same forward trajectory and the
    same gradient w.r.t. coefficients, initial state and the control series as reverse mode through the scan."""
    B, steps = 2, 150
    t = jnp.arange(steps) * DT
    names = ["N_r", "Y_v", "x_R", "K_T1"]
    p0 = {n: jnp.asarray(sr108.params[n]) for n in names}
    x0 = jaxship.State(jnp.array([8.0, 6.5]), jnp.array([0.0, 0.2]), *[jnp.zeros(B)] * 7, jnp.array([80.0, 70.0]))
    delta_c = jnp.where(t[:, None] > 1.0, jnp.array([0.3, -0.2]), 0.0)   # a series per ship
    n_c = jnp.array([80.0, 75.0])                                        # held per ship

    def loss(adjoint, params, x, d):
        tr = fast.simulate(sr108.replace(**params), x, jaxship.Control(d, n_c), DT, steps, adjoint=adjoint)
        return jnp.sum(tr.psi ** 2) + jnp.sum(tr.r * tr.u) + jnp.sum(jnp.sin(tr.phi)) + jnp.sum(tr.x * 1e-3)

    grads = {a: jax.jit(jax.grad(lambda p, x, d, a=a: loss(a, p, x, d), argnums=(0, 1, 2)))(p0, x0, delta_c)
             for a in ("scan", "parallel")}
    for ref, got in zip(jax.tree.leaves(grads["scan"]), jax.tree.leaves(grads["parallel"])):
        scale = max(float(jnp.max(jnp.abs(ref))), 1e-300)
        assert float(jnp.max(jnp.abs(ref - got))) <= 1e-9 * scale
    assert float(jnp.max(jnp.abs(grads["scan"][2]))) > 0   # the control series does enter
    a = fast.simulate(sr108, x0, jaxship.Control(delta_c, n_c), DT, steps, adjoint="parallel")
    b = fast.simulate(sr108, x0, jaxship.Control(delta_c, n_c), DT, steps)
    for name in STATE_FIELDS:
        assert _rel_err(getattr(b, name), getattr(a, name)) < 1e-12, name
    with pytest.raises(ValueError, match="controller"):
        fast.simulate(sr108, sr108.initial_state(u=8.0, n=80.0), zigzag, DT, 10, adjoint="parallel")
