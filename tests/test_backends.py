"""Every backend against the readable equations, for every built-in ship: the
same trajectories, final states, observations, batches and gradients; and the
rollout's options (save=, adjoint=, backend=) and their errors."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import models
from jaxship.numerics import sincos
from jaxship.state import STATE_FIELDS
from tests.helpers import BACKENDS, ONE_SHIP_PER_MODEL, SHIPS, approach, initial_state, ship_by_name

DT = 0.1


def _rel_err(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b)) / max(np.max(np.abs(a)), 1e-300)


def _max_rel(ref, got):
    return max(_rel_err(getattr(ref, f), getattr(got, f)) for f in STATE_FIELDS)


def zigzag(t, x, cs):
    """A 20/20 zigzag as a controller: flip the rudder when the heading passes +-20 deg."""
    sign = jnp.where(x.psi > math.radians(20.0), -1.0, jnp.where(x.psi < -math.radians(20.0), 1.0, cs))
    return jaxship.Control(sign * math.radians(20.0), 0.0 * x.psi + x.n), sign


@pytest.mark.slow
@pytest.mark.parametrize("ship_name", SHIPS)
def test_fast_equals_readable_on_a_600_s_turn(ship_name):
    ship = ship_by_name(ship_name)
    x0 = initial_state(ship)
    c = jaxship.Control(math.radians(35.0), approach(ship)[1])
    ref = jaxship.simulate(ship, x0, c, DT, 6000, backend="readable")
    got = jaxship.simulate(ship, x0, c, DT, 6000, backend="fast")
    assert float(ref.psi[-1]) > math.radians(90.0)   # it did turn, to starboard
    assert _max_rel(ref, got) < 1e-9
    final = jaxship.simulate(ship, x0, c, DT, 6000, backend="fast", save="final")
    for f in STATE_FIELDS:
        np.testing.assert_allclose(getattr(final, f), getattr(got, f)[-1], rtol=1e-12, atol=1e-12, err_msg=f)


@pytest.mark.slow
@pytest.mark.parametrize("ship_name", [s for s in SHIPS if models.fast_form(ship_by_name(s).model)])
def test_fast_form_accelerations_equal_the_readable_equations(ship_name):
    """At random states, batched: the fast form against body_accelerations, sample by sample."""
    ship = ship_by_name(ship_name)
    u0, n0 = approach(ship)
    rng = np.random.default_rng(0)
    k = 300
    s = jaxship.State(u=rng.uniform(0.3, 1.4, k) * u0, v=rng.uniform(-0.3, 0.3, k) * u0,
                      r=rng.uniform(-0.02, 0.02, k), x=rng.uniform(-1e3, 1e3, k), y=rng.uniform(-1e3, 1e3, k),
                      psi=rng.uniform(-4, 4, k), p=rng.uniform(-0.03, 0.03, k), phi=rng.uniform(-0.4, 0.4, k),
                      delta=rng.uniform(-0.6, 0.6, k), n=rng.uniform(0.3, 1.8, k) * n0)
    form = models.fast_form(ship.model)
    P = {key: jnp.asarray(v) for key, v in ship.params.items()}
    got = form.body_accelerations(form.prepare(P), s, sincos)
    ref = jax.vmap(lambda st: ship.model.body_accelerations(P, st))(s)
    for name, a, b in zip(("u_dot", "v_dot", "p_dot", "r_dot"), got, ref):
        b = np.asarray(b)
        np.testing.assert_allclose(np.asarray(a), b, rtol=1e-10, atol=1e-12 * np.max(np.abs(b)), err_msg=name)


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("ship_name", SHIPS)
def test_a_batch_equals_single_runs(ship_name, backend):
    """x0 and controls with a batch shape: every ship of the batch equals its own single run,
    with a per-ship series (time last) and a per-ship held field mixed."""
    ship = ship_by_name(ship_name)
    u0, n0 = approach(ship)
    B, steps = 3, 120
    t = jnp.arange(steps) * DT
    x0 = jaxship.State(jnp.array([0.9, 1.0, 1.1]) * u0, *[jnp.zeros(B)] * 8, jnp.full(B, n0))
    delta_c = jnp.where(t[None, :] > 2.0, jnp.array([-0.3, 0.1, 0.4])[:, None], 0.0)   # (B, steps)
    n_c = jnp.array([0.9, 1.0, 1.05]) * n0                                              # (B,) held
    got = jaxship.simulate(ship, x0, jaxship.Control(delta_c, n_c), DT, steps, backend=backend)
    assert got.psi.shape == (B, steps + 1) and got.delta_c.shape == (B, steps + 1)
    for b in range(B):
        one = jaxship.simulate(ship, jax.tree.map(lambda a: a[b], x0), jaxship.Control(delta_c[b], n_c[b]),
                               DT, steps, backend="readable")
        assert _max_rel(one, jax.tree.map(lambda a: a[b], got.state)) < 1e-12, b
        np.testing.assert_allclose(np.asarray(one.delta_c), np.asarray(got.delta_c[b]), rtol=0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("ship_name", ONE_SHIP_PER_MODEL)
def test_controller_under_jit_and_vmap_over_ships(ship_name, backend):
    ship = ship_by_name(ship_name)
    x0 = initial_state(ship)
    dt, steps = 0.5, 400   # 200 s: even the tanker reaches 20 deg and reverses
    ref = jaxship.simulate(ship, x0, zigzag, dt, steps, controller_state=1.0, backend="readable")
    got = jax.jit(lambda s, x: jaxship.simulate(s, x, zigzag, dt, steps, controller_state=1.0,
                                                backend=backend))(ship, x0)
    assert _max_rel(ref, got) < 1e-10
    assert float(jnp.min(ref.delta_c)) < 0 < float(jnp.max(ref.delta_c))   # the controller did switch
    # a batch of ships (scaled yaw-rate-like coefficient) by vmap equals a Python loop
    key = next(k for k in ("N_r", "A_r_r") if k in ship.params)
    scales = jnp.array([0.9, 1.1])
    ships = jax.tree.map(lambda a: a * jnp.ones(2), ship).replace(**{key: ship.params[key] * scales})
    batched = jax.vmap(lambda s: jaxship.simulate(s, x0, zigzag, dt, steps, controller_state=1.0, check=False,
                                                  backend=backend, save="final"))(ships)
    for i in range(2):
        one = jaxship.simulate(ship.replace(**{key: ship.params[key] * scales[i]}), x0, zigzag, dt, steps,
                               controller_state=1.0, backend="readable")
        for f in STATE_FIELDS:
            np.testing.assert_allclose(getattr(batched, f)[i], getattr(one, f)[-1], rtol=1e-10, atol=1e-10)


@pytest.mark.slow
@pytest.mark.parametrize("ship_name", SHIPS)
def test_save_observe_records_the_trajectory_samples(ship_name):
    ship = ship_by_name(ship_name)
    x0 = initial_state(ship)
    c = jaxship.Control(0.2, approach(ship)[1])
    traj = jaxship.simulate(ship, x0, c, DT, 50)
    obs = jaxship.simulate(ship, x0, c, DT, 50, save=lambda s, cc: {"heel": s.phi, "cmd": cc.delta_c})
    np.testing.assert_allclose(obs["heel"], traj.phi, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(obs["cmd"], traj.delta_c, rtol=0, atol=0)


@pytest.mark.slow
@pytest.mark.parametrize("ship_name", ONE_SHIP_PER_MODEL)   # compiling three reverse passes is the cost
def test_adjoints_give_one_gradient(ship_name):
    """scan and the parallel adjoint (and, for one ship, checkpoint): the same gradient w.r.t.
    coefficients, initial state and the control series, and that gradient equals central
    finite differences."""
    ship = ship_by_name(ship_name)
    u0, n0 = approach(ship)
    steps = 60
    names = [n for n in models.default_free(ship) if n.startswith(("N_", "A_r_"))][:3]   # yaw terms move psi
    p0 = {n: jnp.asarray(ship.params[n]) for n in names}
    x0 = initial_state(ship)
    delta_c = jnp.where(jnp.arange(steps) * DT > 1.0, 0.3, 0.0)

    def loss(adjoint, params, x, d):
        tr = jaxship.simulate(ship.replace(**params), x, jaxship.Control(d, n0), DT, steps, adjoint=adjoint,
                              check=False)
        return jnp.sum(tr.psi ** 2) + jnp.sum(tr.r * tr.u) + jnp.sum(jnp.sin(tr.phi)) + jnp.sum(tr.y * 1e-3)

    grads = {a: jax.jit(jax.grad(lambda p, x, d, a=a: loss(a, p, x, d), argnums=(0, 1, 2)))(p0, x0, delta_c)
             for a in (("scan", "checkpoint", "parallel") if ship_name == "sr108" else ("scan", "parallel"))}
    for a in set(grads) - {"scan"}:
        for ref, got in zip(jax.tree.leaves(grads["scan"]), jax.tree.leaves(grads[a])):
            scale = max(float(jnp.max(jnp.abs(ref))), 1e-300)
            assert float(jnp.max(jnp.abs(ref - got))) <= 1e-9 * scale, a
    assert float(jnp.max(jnp.abs(grads["scan"][2]))) > 0   # the control series does enter
    name = names[0]
    h = 1e-6 * abs(float(ship.params[name]))
    f = jax.jit(lambda v: loss("scan", {**p0, name: v}, x0, delta_c))
    fd = (float(f(p0[name] + h)) - float(f(p0[name] - h))) / (2 * h)
    assert abs(float(grads["parallel"][0][name]) - fd) <= 1e-5 * abs(fd)


@pytest.mark.slow
def test_float32_runs_close_to_float64():
    ship = ship_by_name("sr108")
    x0 = ship.initial_state(u=8.0, n=80.0)
    ref = jaxship.simulate(ship, x0, jaxship.Control(0.3, 80.0), DT, 200, save="final")
    with jax.enable_x64(False):
        x32 = jaxship.State(*(jnp.asarray(np.asarray(f), dtype=jnp.float32) for f in x0))
        for backend in BACKENDS:
            got = jaxship.simulate(ship, x32, jaxship.Control(0.3, 80.0), DT, 200, save="final", backend=backend)
            assert got.psi.dtype == jnp.float32
            assert abs(float(got.psi) - float(ref.psi)) < 1e-4 * abs(float(ref.psi)), backend


def test_sincos_within_an_ulp_of_numpy():
    x = np.concatenate([np.linspace(-20.0, 20.0, 40001), np.random.default_rng(1).uniform(-1e5, 1e5, 20000),
                        np.arange(-8, 9) * (np.pi / 4)])   # octant boundaries: the quadrant selection
    s, c = jax.jit(sincos)(jnp.asarray(x))
    eps = np.finfo(np.float64).eps
    assert np.max(np.abs(np.asarray(s) - np.sin(x))) <= 2 * eps
    assert np.max(np.abs(np.asarray(c) - np.cos(x))) <= 2 * eps
    with jax.enable_x64(False):
        x32 = np.linspace(-50.0, 50.0, 20001, dtype=np.float32)
        s32, c32 = jax.jit(sincos)(jnp.asarray(x32))
        assert s32.dtype == jnp.float32
        ref = x32.astype(np.float64)
        assert np.max(np.abs(np.asarray(s32, np.float64) - np.sin(ref))) <= 2 * np.finfo(np.float32).eps
        assert np.max(np.abs(np.asarray(c32, np.float64) - np.cos(ref))) <= 2 * np.finfo(np.float32).eps
    g = jax.vmap(jax.grad(lambda t: sincos(t)[0]))(jnp.asarray(x[:50]))
    np.testing.assert_allclose(np.asarray(g), np.cos(x[:50]), rtol=0, atol=4 * eps)


def test_option_errors_name_the_option():
    ship = ship_by_name("sr108")
    x0 = ship.initial_state(u=8.0, n=80.0)
    c = jaxship.Control(0.1, 80.0)
    with pytest.raises(ValueError, match="controller"):
        jaxship.simulate(ship, x0, zigzag, DT, 10, controller_state=1.0, adjoint="parallel")
    with pytest.raises(ValueError, match="backend"):
        jaxship.simulate(ship, x0, c, DT, 10, backend="gpu-magic")
    with pytest.raises(ValueError, match="adjoint"):
        jaxship.simulate(ship, x0, c, DT, 10, adjoint="reverse")
    with pytest.raises(ValueError, match="save"):
        jaxship.simulate(ship, x0, c, DT, 10, save="everything")
    with pytest.raises(ValueError, match="delta_c.*11 samples"):
        jaxship.simulate(ship, x0, jaxship.Control(jnp.zeros(7), 80.0), DT, 10)
    with pytest.raises(jaxship.NonFiniteRolloutError, match="save='final'"):
        jaxship.simulate(ship.replace(m=jnp.nan), x0, c, DT, 10, save="final")


@pytest.mark.slow
def test_a_zero_coefficient_left_out_of_the_fast_step_still_has_its_gradient():
    """The B&J fast form drops terms whose coefficient is a known 0 at trace time; a traced
    (differentiated) coefficient keeps its term, so d/d(coefficient) is right even at 0."""
    ship = ship_by_name("kvlcc2-bj")
    absent = [k for k in ("N_vrr", "N_rrr", "Y_vrr") if float(ship.params[k]) == 0.0]
    assert absent, "kvlcc2-bj has these cubic terms; choose other absent ones"
    name = absent[0]
    x0 = initial_state(ship)
    c = jaxship.Control(0.3, approach(ship)[1])

    def heading(value, backend):
        return jaxship.simulate(ship.replace(**{name: value}), x0, c, 0.5, 120, backend=backend,
                                save="final", check=False).psi

    # forward mode (a JVP in the coefficient): cheaper to compile than grad, the same derivative
    g = {b: float(jax.jvp(lambda v, b=b: heading(v, b), (0.0,), (1.0,))[1]) for b in BACKENDS}
    assert g["fast"] != 0.0
    assert abs(g["fast"] - g["readable"]) <= 1e-9 * abs(g["readable"])


def test_fast_form_follows_a_gz_table():
    """A Blanke & Jensen ship with a GZ table (tests/data): the fast form's table branch equals the readable
    restoring at heel angles inside and beyond the table, both sides."""
    from pathlib import Path

    ship = jaxship.load_ship(Path(__file__).parent / "data" / "bj_gz_table.toml")
    assert float(ship.params["table_phi_1"]) > 0
    phi = jnp.linspace(-1.2, 1.2, 41)
    k = phi.shape[0]
    s = jaxship.State(u=jnp.full(k, 8.0), v=jnp.zeros(k), r=jnp.zeros(k), x=jnp.zeros(k), y=jnp.zeros(k),
                      psi=jnp.zeros(k), p=jnp.zeros(k), phi=phi, delta=jnp.zeros(k), n=jnp.full(k, 80.0))
    form = models.fast_form(ship.model)
    P = {key: jnp.asarray(v) for key, v in ship.params.items()}
    got = form.body_accelerations(form.prepare(P), s, sincos)[2]
    ref = jax.vmap(lambda st: ship.model.body_accelerations(P, st))(s)[2]
    assert float(jnp.max(jnp.abs(ref))) > 0
    np.testing.assert_allclose(np.asarray(got), np.asarray(ref), rtol=1e-10, atol=1e-14)
