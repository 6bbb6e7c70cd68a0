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


# Ishigami & Homma (1990), a = 7, b = 0.1: the literature values (e.g. Saltelli et al.,
# Global Sensitivity Analysis: The Primer, 2008; Sobol' & Levitan 1999), not the module's formula.
ISHIGAMI_S = np.array([0.3139, 0.4424, 0.0])
ISHIGAMI_ST = np.array([0.5576, 0.4424, 0.2437])


def ishigami_by_hand(x):
    """sin x1 + 7 sin^2 x2 + 0.1 x3^4 sin x1 on [-pi, pi]^3, written out here."""
    return np.sin(x[:, 0]) + 7.0 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])


def test_sobol_ishigami_against_the_literature():
    # the module's analytic helper and test function agree with the literature and the formula
    S_exact, ST_exact = se.ishigami_indices()
    np.testing.assert_allclose(S_exact, ISHIGAMI_S, atol=5e-5)
    np.testing.assert_allclose(ST_exact, ISHIGAMI_ST, atol=5e-5)
    x = np.random.default_rng(0).uniform(-np.pi, np.pi, (100, 3))
    np.testing.assert_allclose(se.ishigami(x), ishigami_by_hand(x), rtol=1e-14)
    # the estimator, on the hand-written function, against the literature values
    res = se.sobol_indices(lambda u: ishigami_by_hand(-np.pi + 2 * np.pi * u), 3, 20_000, seed=1)
    assert res.first_order_se.max() < 0.02 and res.total_se.max() < 0.02
    np.testing.assert_allclose(res.first_order, ISHIGAMI_S, atol=3 * res.first_order_se.max())
    np.testing.assert_allclose(res.total, ISHIGAMI_ST, atol=3 * res.total_se.max())
    # the bootstrap standard errors are honest: within 3 se, and not so wide that anything passes
    assert np.all(np.abs(res.first_order - ISHIGAMI_S) <= 3 * res.first_order_se + 1e-12)
    assert np.all(np.abs(res.total - ISHIGAMI_ST) <= 3 * res.total_se + 1e-12)


def test_sobol_additive_function():
    c = np.array([1.0, 2.0, 0.5, 0.0])
    res = se.sobol_indices(lambda u: u @ c, 4, 20_000, seed=2)
    want = c**2 / np.sum(c**2)  # uniform inputs, equal variances: S_i = ST_i = c_i^2 / sum c^2
    np.testing.assert_allclose(res.first_order, want, atol=0.02)
    np.testing.assert_allclose(res.total, want, atol=0.02)
    assert res.total[3] == 0.0


def _sobol_fn(ship, x):
    return simulate(ship, x, CTRL, 0.1, 100, save="final", check=False).psi


@pytest.mark.slow
def test_sobol_ship_on_montecarlo(sr108, x0, tmp_path, monkeypatch):
    """sobol_ship equals the estimator applied to single runs at the same design points
    (a plain vmap, no Monte-Carlo machinery), and a second call resumes from the chunk
    files on disk: it must not evaluate the model at all."""
    from jaxship.montecarlo import core

    ranges = {"A_R": 0.2, "Y_p": 0.2, "N_r": 0.2}   # Y_p = 0 for SR108: varying it does nothing
    n, k = 500, 3
    evaluated = []
    real_batched = core.batched

    def counting(fn, sampler, devices=None):
        evaluate = real_batched(fn, sampler, devices)

        def run(idx):
            evaluated.append(int(idx.shape[0]))
            return evaluate(idx)
        return run

    monkeypatch.setattr(core, "batched", counting)
    res = se.sobol_ship(_sobol_fn, sr108, x0, ranges, n=n, chunk_size=1000, out_dir=tmp_path)
    assert sum(evaluated) >= n * (k + 2) and len(sorted(tmp_path.glob("chunk_*.npz"))) == len(evaluated)
    assert res.names == list(ranges)
    assert res.total[1] == 0.0 and res.first_order[1] == 0.0

    # the same design evaluated directly, one ship per point
    _, _, design = se.saltelli_design(n, k, 0)
    values = {name: sr108.params[name] * (1.0 + w * (2.0 * design[:, i] - 1.0)) for i, (name, w) in enumerate(ranges.items())}
    direct = jax.jit(jax.vmap(lambda v: _sobol_fn(sr108.replace(**v), x0)))(values)
    ref = se.indices_from_values(np.asarray(direct), n, k, list(ranges), seed=0)
    np.testing.assert_allclose(res.first_order, ref.first_order, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res.total, ref.total, rtol=1e-9, atol=1e-12)
    assert res.total[0] > 0.2 and res.total[2] > 0.05   # the rudder area and yaw damping matter

    def refuse(*args, **kwargs):
        raise AssertionError("the resumed run evaluated the model instead of reading the chunks")

    monkeypatch.setattr(core, "batched", refuse)
    written = {p: p.stat().st_mtime_ns for p in tmp_path.glob("chunk_*.npz")}
    again = se.sobol_ship(_sobol_fn, sr108, x0, ranges, n=n, chunk_size=1000, out_dir=tmp_path)
    # and no chunk file was written again (whatever compiled function a recompute would use)
    assert {p: p.stat().st_mtime_ns for p in tmp_path.glob("chunk_*.npz")} == written
    np.testing.assert_array_equal(again.total, res.total)
    np.testing.assert_array_equal(again.first_order, res.first_order)


def test_unknown_coefficient_is_named(sr108, x0):
    with pytest.raises(KeyError, match="N_rx"):
        se.elasticities(final_heading(x0), sr108, ["N_rx"])
