"""identification.sensitivity: elasticities against finite differences, Sobol
indices against functions whose indices are known analytically."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from identification import sensitivity as se
from jaxship.simulate import simulate

STEPS = 150
CTRL = jaxship.Control(0.35, 80.0)
NAMES = ["N_r", "N_v", "Y_v", "x_R", "A_R", "K_phi"]


@pytest.fixture(scope="module")
def x0(sr108):
    return sr108.initial_state(u=8.0, n=80.0)


def final_heading(x0):
    return jax.jit(lambda ship: simulate(ship, x0, CTRL, 0.1, STEPS, save="final", check=False).psi)


@pytest.mark.slow
def test_elasticities_match_central_differences(sr108, x0):
    fn = final_heading(x0)
    el = se.elasticities(fn, sr108, NAMES)
    y0 = float(fn(sr108))
    for name in NAMES:
        theta = sr108.params[name]
        h = 1e-5
        up = float(fn(sr108.replace(**{name: theta * (1 + h)})))
        down = float(fn(sr108.replace(**{name: theta * (1 - h)})))
        fd = (up - down) / (2 * h) / y0
        assert abs(float(el[name]) - fd) < 1e-6 * max(1.0, abs(fd)), (name, float(el[name]), fd)
    # the rudder drives the turn, yaw damping opposes it: signs as physics says
    assert float(el["A_R"]) > 0 and float(el["N_r"]) < 0


@pytest.mark.slow
def test_normalised_histories_match_differences(sr108, x0):
    fn = jax.jit(lambda ship: simulate(ship, x0, CTRL, 0.1, STEPS, check=False).psi)
    hist = se.normalised_histories(fn, sr108, ["N_r", "c_pv"])
    y = np.asarray(fn(sr108))
    assert hist["N_r"].shape == y.shape
    h = 1e-5
    theta = sr108.params["N_r"]
    fd = (np.asarray(fn(sr108.replace(N_r=theta * (1 + h)))) - np.asarray(fn(sr108.replace(N_r=theta * (1 - h))))) / (2 * h)
    np.testing.assert_allclose(hist["N_r"], fd / np.max(np.abs(y)), atol=1e-7)
    assert np.all(np.asarray(hist["c_pv"]) == 0.0)  # c_pv = 0 for SR108: a zero coefficient has no scaled effect
    assert se.ranking(hist)[0] == "N_r"


def test_sobol_ishigami_analytic():
    S, ST = se.ishigami_indices()
    res = se.sobol_indices(lambda u: se.ishigami(-np.pi + 2 * np.pi * u), 3, 20_000, seed=1)
    np.testing.assert_allclose(res.first_order, S, atol=max(0.03, 3 * res.first_order_se.max()))
    np.testing.assert_allclose(res.total, ST, atol=max(0.03, 3 * res.total_se.max()))
    assert res.first_order_se.max() < 0.02


def test_sobol_additive_function():
    c = np.array([1.0, 2.0, 0.5, 0.0])
    res = se.sobol_indices(lambda u: u @ c, 4, 20_000, seed=2)
    want = c**2 / np.sum(c**2)  # uniform inputs, equal variances: S_i = ST_i = c_i^2 / sum c^2
    np.testing.assert_allclose(res.first_order, want, atol=0.02)
    np.testing.assert_allclose(res.total, want, atol=0.02)
    assert res.total[3] == 0.0


@pytest.mark.slow
def test_sobol_ship_on_montecarlo(sr108, x0, tmp_path):
    fn = lambda ship, x: simulate(ship, x, CTRL, 0.1, 100, save="final", check=False).psi
    ranges = {"A_R": 0.2, "Y_p": 0.2, "N_r": 0.2}   # Y_p = 0 for SR108: varying it does nothing
    res = se.sobol_ship(fn, sr108, x0, ranges, n=500, chunk_size=1000, out_dir=tmp_path)
    assert res.names == list(ranges)
    assert res.total[1] == 0.0 and res.first_order[1] == 0.0
    assert res.total[0] > 0.2 and res.total[2] > 0.05
    assert np.all(res.total >= -1e-12) and np.sum(res.first_order) < 1.1
    again = se.sobol_ship(fn, sr108, x0, ranges, n=500, chunk_size=1000, out_dir=tmp_path)  # resumes from disk
    np.testing.assert_array_equal(again.total, res.total)


def test_unknown_coefficient_is_named(sr108, x0):
    with pytest.raises(KeyError, match="N_rx"):
        se.elasticities(final_heading(x0), sr108, ["N_rx"])
