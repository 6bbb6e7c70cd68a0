"""Shared numerics for the fast backend: vectorisable sin/cos and small
elementwise linear algebra (no LAPACK call inside the time loop).

All functions are elementwise over any batch shape of their array entries, so
they serve a batch-last structure of arrays (one wide vector loop per
operation), and trace under jit, vmap and grad.
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from typing import TYPE_CHECKING

if TYPE_CHECKING:   # annotations only
    from collections.abc import Sequence
    from jax import Array
    from jax.typing import ArrayLike

# XLA's CPU sin/cos are scalar library calls (about 10 ns per float64 element
# here, 60 multiplies). This is Cody-Waite reduction by pi/2 and fdlibm's kernel
# polynomials: elementwise arithmetic that vectorises, within 1 ulp of numpy's
# sin/cos for |x| < 1e5 rad in float64 (|x| < 1e3 in float32), far beyond any
# heading or rudder angle of a trial.
_PIO2 = {"float64": (1.57079632673412561417e+00, 6.07710050630396597660e-11, 2.02226624879595063154e-21),
         "float32": (1.5703125, 4.837512969970703125e-4, 7.54978995489188216e-8)}
_SIN = {"float64": (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
                    2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10),
        "float32": (-1.6666654611e-1, 8.3321608736e-3, -1.9515295891e-4)}
_COS = {"float64": (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
                    -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11),
        "float32": (4.166664568298827e-2, -1.388731625493765e-3, 2.443315711809948e-5)}


def _horner(coeffs, z):
    acc = coeffs[-1]
    for a in coeffs[-2::-1]:
        acc = a + z * acc
    return acc


def sincos(x: ArrayLike) -> tuple[Array, Array]:
    """(sin x, cos x), elementwise, from one range reduction."""
    x = jnp.asarray(x)
    kind = "float64" if x.dtype == jnp.float64 else "float32"
    c1, c2, c3 = _PIO2[kind]
    k = jnp.round(x * (2 / math.pi))              # x = k pi/2 + r, |r| <= pi/4
    r = ((x - k * c1) - k * c2) - k * c3
    z = r * r
    s = r + r * z * _horner(_SIN[kind], z)
    c = 1.0 - 0.5 * z + z * z * _horner(_COS[kind], z)
    q = k - 4.0 * jnp.floor(k * 0.25)             # quadrant 0..3
    odd = (q == 1.0) | (q == 3.0)
    sin = jnp.where(odd, c, s)
    cos = jnp.where(odd, s, c)
    return jnp.where(q >= 2.0, -sin, sin), jnp.where(odd ^ (q >= 2.0), -cos, cos)


def sincos_small(x: ArrayLike) -> tuple[Array, Array]:
    """(sin x, cos x) for |x| <= pi/4 only: sincos's polynomial kernels without the range reduction
    (the same values there; beyond pi/4 the error grows). For an angle a model bounds that way."""
    x = jnp.asarray(x)
    kind = "float64" if x.dtype == jnp.float64 else "float32"
    z = x * x
    return x + x * z * _horner(_SIN[kind], z), 1.0 - 0.5 * z + z * z * _horner(_COS[kind], z)


def inv3(A: ArrayLike) -> Array:
    """Inverse of a 3x3 matrix by its adjugate: no LU, cheap to compile and differentiate."""
    (a, b, c), (d, e, f), (g, h, i) = [[A[r, k] for k in range(3)] for r in range(3)]
    cof = jnp.array([[e * i - f * h, c * h - b * i, b * f - c * e],
                     [f * g - d * i, a * i - c * g, c * d - a * f],
                     [d * h - e * g, b * g - a * h, a * e - b * d]])
    return cof / (a * cof[0, 0] + b * cof[1, 0] + c * cof[2, 0])


def pairwise_sum(terms: Sequence[ArrayLike], start: ArrayLike = 0.0) -> ArrayLike:
    """start + the sum of terms, added as a balanced tree.

    Why: a polynomial's terms summed left to right are one chain of dependent adds, which a
    single ship's step (one scalar each, compiled as one kernel: jaxship.xla_options) runs at
    the adder's latency; a tree exposes the independent adds (depth log2(n), not n). XLA does
    not reorder floating-point adds itself. The result differs from the chain's in the last bits."""
    level = list(terms)
    if not level:
        return start
    while len(level) > 1:
        level = [level[i] + level[i + 1] if i + 1 < len(level) else level[i] for i in range(0, len(level), 2)]
    return level[0] + start


def solve_elementwise(M: Sequence[Sequence[ArrayLike]], b: Sequence[ArrayLike]) -> list[None]:
    """x with M x = b, where M is a nested list (n x n) and b a list (n) of arrays
    that broadcast elementwise (e.g. a heeled mass matrix per ship of a batch).
    Gaussian elimination without pivoting, unrolled: for the diagonally dominant,
    positive definite mass matrices of ship models."""
    n = len(b)
    M = [list(row) for row in M]
    b = list(b)
    for k in range(n):
        inv = 1.0 / M[k][k]
        for i in range(k + 1, n):
            if isinstance(M[i][k], float) and M[i][k] == 0.0:   # a structural zero: nothing to eliminate
                continue
            f = M[i][k] * inv
            for j in range(k + 1, n):
                M[i][j] = M[i][j] - f * M[k][j]
            b[i] = b[i] - f * b[k]
    x = [None] * n
    for i in reversed(range(n)):
        acc = b[i]
        for j in range(i + 1, n):
            acc = acc - M[i][j] * x[j]
        x[i] = acc / M[i][i]
    return x
