"""The numerics added for a single ship's scalar step (issue 23): pairwise_sum and sincos_small,
held to independent references (NumPy's sum, sin and cos), and the single-trial benchmark's table
rendered from its committed results."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxship.numerics import pairwise_sum, sincos, sincos_small


@pytest.mark.parametrize("n", [0, 1, 2, 3, 7, 16, 41])
def test_pairwise_sum_is_the_sum(n):
    # catches: a term dropped or counted twice at an odd level, the start value lost
    terms = list(np.random.default_rng(n).standard_normal(n))
    got = float(pairwise_sum([jnp.asarray(t) for t in terms], jnp.asarray(0.5)))
    assert got == pytest.approx(0.5 + math.fsum(terms), rel=1e-14, abs=1e-14)


def test_pairwise_sum_adds_as_a_tree():
    # catches: a left-to-right chain kept (the depth is what the fast forms rely on)
    jaxpr = jax.make_jaxpr(lambda *x: pairwise_sum(list(x)))(*([1.0] * 16))
    adds = [e for e in jaxpr.jaxpr.eqns if e.primitive.name == "add"]
    inputs = set(jaxpr.jaxpr.invars)
    assert sum(all(v in inputs for v in e.invars) for e in adds) == 8   # 8 leaf pairs, not 1


def test_sincos_small_is_sin_and_cos_within_pi_over_4():
    x = np.linspace(-math.pi / 4, math.pi / 4, 20001)
    s, c = (np.asarray(a) for a in jax.jit(sincos_small)(jnp.asarray(x)))
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=2e-16)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=2e-16)
    s_full, c_full = (np.asarray(a) for a in sincos(jnp.asarray(x)))   # the same kernels as sincos there
    np.testing.assert_allclose(s, s_full, rtol=0, atol=1e-16)
    np.testing.assert_allclose(c, c_full, rtol=0, atol=1e-16)


def test_single_trial_table_renders_from_its_results():
    from benchmarks import render

    lines = render.single_trial_section()
    if not lines:
        pytest.skip("no benchmarks/results/single_trial.json")
    text = "\n".join(lines)
    for needle in ("sr108-mss final / numba", "kvlcc2-mmg / sr108-mss (final)", "one-kernel loop", "unroll=1"):
        assert needle in text, needle
