"""Rudder-command switch instants as fit parameters (rudder input "estimated",
identification.trials.switches): the exact steering-machine replay against a
fine-step NumPy integration, its derivative in the switch instant against the
rate limit, and the bounded Levenberg-Marquardt step. (The block jacobian of
output error against central differences and the choices around "estimated"
are in tests/test_fit_adequacy.py, on its compiled acceptance case.)"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import identification as idf
from identification import losses
from identification.trials.switches import rudder_on_grid

DEG_TO_RAD = math.pi / 180.0
RATE, T, DMAX = 5 * DEG_TO_RAD, 1.0, 35 * DEG_TO_RAD          # sr108's steering machine


def _euler(t, command, delta0, substeps=2):
    """An independent reference: the steering machine's equation, Euler-integrated in NumPy with the
    command held over each interval of t."""
    out, d = np.empty_like(command), delta0
    for i in range(len(t)):
        out[i] = d
        if i + 1 < len(t):
            h = (t[i + 1] - t[i]) / substeps
            c = min(max(command[i], -DMAX), DMAX)
            for _ in range(substeps):
                d += h * min(max((c - d) / T, -RATE), RATE)
    return out


@pytest.mark.slow
def test_exact_replay_matches_a_fine_numpy_integration():
    ts = np.array([3.13, 9.71, 10.2])             # two switches 0.49 s apart share a step
    levels = np.array([0.0, 20.0, -10.0, 40.0]) * DEG_TO_RAD   # 40 deg is clipped to delta_max
    d = np.asarray(rudder_on_grid(0.0, 0.5, 40, 0.0, levels, ts, DMAX, RATE, T,
                                  plan={"lo": ts - 0.5, "hi": ts + 0.01}))
    tf = np.arange(0.0, 20.0 + 1e-9, 0.002)
    cmd = levels[np.searchsorted(ts, tf + 1e-12, side="right")]
    ref = np.interp(0.5 * np.arange(41), tf, _euler(tf, cmd, 0.0))
    assert np.max(np.abs(d - ref)) < 0.002 * DEG_TO_RAD


@pytest.mark.slow
def test_switch_derivative_is_minus_the_rate_limit_on_the_ramp():
    # from rest at 0, a 20 deg command at t_s: on the ramp delta(t) = RATE (t - t_s), so d delta / d t_s = -RATE
    def at_grid(t_s):
        return rudder_on_grid(0.0, 0.5, 10, 0.0, jnp.array([0.0, 20 * DEG_TO_RAD]), t_s[None], DMAX, RATE, T,
                              plan={"lo": np.array([1.0]), "hi": np.array([1.5])})
    t_s = jnp.array(1.23)
    deriv = np.asarray(jax.jacfwd(at_grid)(t_s))
    np.testing.assert_allclose(deriv[3:6], -RATE, rtol=1e-12)   # t = 1.5, 2.0, 2.5 s: on the ramp
    np.testing.assert_allclose(deriv[:3], 0.0, atol=0)           # before the switch
    fd = (np.asarray(at_grid(t_s + 1e-6)) - np.asarray(at_grid(t_s - 1e-6))) / 2e-6
    np.testing.assert_allclose(deriv, fd, atol=1e-7)             # also in the exponential tail


class _Box(losses._Loss):
    """r = z - target: a problem whose optimum lies outside the box [-1, 1] in z_0."""

    kind = "test"

    def __init__(self, ship):
        self.params = losses.ParameterSet(ship, ["Y_v", "N_r"])
        self.size, self.n_data, self.logs = 2, 2, []
        self.target = jnp.array([3.0, 0.5])

    def data_residuals(self, z, data=None):
        return jnp.stack([z[0] - self.target[0] + 0.1 * z[1] ** 2, 2.0 * (z[1] - self.target[1])])

    def z0(self):
        return np.zeros(2)

    def z_bounds(self):
        return np.array([-1.0, -np.inf]), np.array([1.0, np.inf])


def test_lm_holds_a_parameter_on_its_bound_and_converges(sr108):
    res = idf.fit(_Box(sr108), method="lm", progress=False, max_iter=50, tol=1e-12)
    assert res.status == "converged"
    assert res.z[0] == 1.0                                 # on its bound, not past it
    # with z_0 = 1: d/dz_1 [(0.1 z_1^2 - 2)^2 + 4 (z_1 - 0.5)^2] = 0, i.e. 0.04 z^3 + 7.2 z - 4 = 0
    roots = np.roots([0.04, 0.0, 7.2, -4.0])
    z1 = float(roots[np.abs(roots.imag) < 1e-12].real[0])
    assert abs(res.z[1] - z1) < 1e-6 and res.iterations < 15
