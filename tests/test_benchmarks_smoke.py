"""The benchmark code keeps running: each section of benchmarks/suite.py on its tiniest case
(B = 4, 20 steps), and the jaxship final state against the NumPy batch baseline
(benchmarks/numpy_batch.py, an independent NumPy implementation of Son & Nomoto) to 1e-9.
Timings are not checked; `python -m benchmarks` measures them."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from benchmarks import numpy_batch, suite

B, STEPS = 4, 20

TINY = {"batch_sizes": [B], "ship_step_budget": B * STEPS, "reps": 1, "reps_slow": 1, "reps_latency": 1,
        "reps_grad": 1, "numpy_steps": STEPS, "numpy_batch_steps": STEPS, "numpy_batch_B": B,
        "ivp_duration_s": 2.0, "readable_steps": STEPS, "readable_B": B, "trial_steps": STEPS,
        "grad_steps": STEPS, "cost_B": B, "matmul_n": 16, "mc_n": 2 * B, "mc_chunk": B, "mc_steps": STEPS,
        "with_fit": False, "mode": "smoke"}


@pytest.fixture(scope="module")
def ship():
    return jaxship.load_ship(suite.SHIP)


@pytest.fixture(scope="module")
def bj_ship():
    return jaxship.load_ship(suite.BJ_SHIP)


def test_numpy_batch_takes_the_model_term_list():
    from jaxship.models.son_nomoto import _LATERAL_TERMS

    assert numpy_batch.LATERAL_NAMES == tuple(name for name, _ in _LATERAL_TERMS)
    # each name spells the monomial the model evaluates
    v, r, p, phi = 0.3, -0.2, 0.05, 0.1
    mono = numpy_batch._monomials({"v": np.array(v), "r": np.array(r), "p": np.array(p), "phi": np.array(phi)})
    for (name, f), m in zip(_LATERAL_TERMS, mono):
        assert float(m) == pytest.approx(float(f(v, r, p, phi)), rel=1e-15), name


def test_final_state_matches_numpy_batch(ship):
    """The throughput rollout (simulate save='final', backend='fast') against the NumPy batch baseline."""
    x0, ctrl = suite.batch_inputs(B, jnp.float64)
    jax_end = np.stack([np.asarray(a) for a in suite.fast_final_fn(STEPS, 1, donate=False)(ship, x0, ctrl)])
    xb, cb = suite.numpy_batch_inputs(B)
    np_end = numpy_batch.NumpyShip(ship.params).final_state(xb, cb, suite.DT, STEPS)
    assert np_end.shape == (10, B)
    np.testing.assert_allclose(jax_end, np_end, rtol=1e-9, atol=1e-9)
    # the ships differ (a rudder spread), so the comparison is not of B copies of one trajectory
    assert np.ptp(np_end[5]) > 1e-6


@pytest.fixture(scope="module")
def baselines(ship):
    return suite.section_baselines(TINY, ship)


@pytest.fixture(scope="module")
def latency(ship):
    return suite.section_latency(TINY, ship)


@pytest.fixture(scope="module")
def cost(ship, bj_ship):
    return suite.section_cost(TINY, ship, bj_ship)


@pytest.mark.slow
def test_section_baselines(baselines):
    out = baselines
    assert out["numpy_per_step"]["max_rel_diff_vs_fast"] < 1e-9
    assert out["numpy_batch"]["max_rel_diff_vs_fast"] < 1e-9
    assert out["scipy_solve_ivp"]["rhs_evaluations"] > 0


@pytest.mark.slow
def test_section_throughput(ship, bj_ship):
    rows = suite.section_throughput(TINY, ship, bj_ship)
    fast = [r for r in rows if r["impl"] == suite.IMPL_FAST]
    assert {r["ship"] for r in fast} == {suite.SHIP, suite.BJ_SHIP}
    assert all(r["B"] == B and r["steps"] == STEPS and r["finite"] for r in fast)
    assert any(r["impl"] == suite.IMPL_READABLE for r in rows)


@pytest.mark.slow
def test_bj_rollout_matches_readable(bj_ship):
    """The B&J throughput case: the fast backend against the readable equations, same inputs."""
    x0, ctrl = suite.batch_inputs(B, jnp.float64, suite.BJ_SHIP)
    fast = suite.fast_final_fn(STEPS, 1, donate=False)(bj_ship, x0, ctrl)
    read = jaxship.simulate(bj_ship, x0, ctrl, suite.DT, STEPS, save="final", check=False, backend="readable")
    np.testing.assert_allclose(np.stack(list(fast)), np.stack(list(read)), rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_section_latency(latency):
    out = latency
    assert set(suite.LATENCY_CASES) <= set(out)
    assert out["kernels_per_step"]


# section_gradients is not smoke-tested: it compiles nine 64-coefficient gradients (about 36 s), and what
# it checks (parallel = scan = forward-mode gradients) is tested for every model in tests/test_backends.py.


@pytest.mark.slow
def test_section_montecarlo(ship):
    out = suite.section_montecarlo(TINY, ship)
    assert out["n"] == 2 * B and np.isfinite(out["psi_final_deg_mean_sd"]).all()


@pytest.mark.slow
def test_section_cost(cost):
    out = cost
    for key in ("fast", "readable", "fast " + suite.BJ_SHIP):
        assert out[key]["compiled_flops_per_ship_step"] > 0
        assert out[key]["jaxpr_per_derivative"]["elementwise_ops"] > 0


@pytest.mark.slow
def test_render_runs_on_a_tiny_result(ship, bj_ship, baselines, latency, cost):
    from benchmarks import render

    rows = [suite.throughput_row(s, name, "float64", 1, B, STEPS, 1) for name, s in ((suite.SHIP, ship),
                                                                                    (suite.BJ_SHIP, bj_ship))]
    res = {"command": "smoke", "config": TINY, "ship": suite.SHIP, "dt": suite.DT, "environment": suite.environment(),
           "baselines": baselines, "throughput": rows, "latency": latency, "cost": cost}
    md = render.render(res)
    assert "Blanke & Jensen beside Son & Nomoto" in md
