"""The filter-error method: output error with an extended Kalman filter in
the likelihood, so that unmodelled forcing (gusts, waves, current) is process
noise and the residuals are the filter's innovations (Jategaonkar, Flight
Vehicle System Identification, 2nd ed., ch. 5; Maine & Iliff 1985).

    problem = FilterError(ship, logs, free=..., process_noise=("u", "v", "r", "p"))
    res = identification.fit(problem)            # the same LM as output error
    smoothed = problem.smooth(res.z)            # RTS: states with their sd

Model (per log, on the simulation grid t_k = t0 + k dt):

    x_{k+1} = phi(x_k, c_k) + w_k,   w_k ~ N(0, Q dt),   Q = diag(q_f)
    y_s     = (1 - w_s) x_k[f] + w_s x_{k+1}[f] + v_s,   v_s ~ N(0, sigma_f^2)

phi is the problem's own discrete step (the integrator `method` over dt, the
model through the chosen backend, prescribed inputs as output error has them);
its jacobian F = jax.jacfwd(phi) is the filter's linearisation. A sample s of
channel f at t_k + w_s dt (0 <= w_s < 1) is the interpolation output error
uses, so the filter sees exactly output error's samples; all samples of
[t_k, t_k+1) update at node k (H = (1 - w) e_f + w e_f F), and every node
k = 0 .. steps has its update (a log sampled on the grid needs only the
jacobian of the posterior's step). The process-noise
intensities q_f (continuous, per state field; SI units^2 / s) are free
parameters, log-parametrised: q_f = q0_f exp(z_f), z_f in [-30, 30].

Residuals (the least-squares form of the negative log-likelihood): at each
node the innovation nu = y - y_hat, S = H P H^T + R = L L^T (Cholesky), and

    e = L^-1 nu                       (normalised innovations: one per sample,
                                       in output error's row order)
    rho_j = sqrt(1 + 2 log(L_jj / sigma_j))   (one per sample, after all e)

so that 0.5 |r|^2 = 0.5 sum (e^2 + log det S - log det R) + n/2: the
negative log-likelihood up to a constant. L_jj^2 is the conditional variance
of sample j given the earlier ones of its node, which is >= sigma_j^2, so the
root is real. Why 1 + ...: the Gauss-Newton matrix J^T J of these rows is
then, to first order in the log terms, the Fisher information of the
innovations' likelihood (dnu^T S^-1 dnu + 0.5 tr(S^-1 dS S^-1 dS)): e's rows
give sum_ij M_ij^2 of M = L^-1 dL and rho's rows sum_j M_jj^2. So the CRLB,
`analyse` and the report's covariance of the coefficients keep their meaning
(and the process-noise intensities get theirs). n_data counts the innovations
only; the adequacy check (whiteness, chi-square) is applied to e.

R comes from the logs' sigmas (TrialLog.sigma). To use other sigmas (an
estimate of R, e.g. a relaxation step between Gauss-Newton iterations),
`with_sigmas({channel: sigma})` or `with_sigmas([{...} per log])` returns a
copy whose R is replaced; R enters the compiled residuals as data, so the copy
shares the compilation.

The smoother (smooth): Rauch-Tung-Striebel over the filter's nodes, giving
the smoothed state and its sd at every node of every log.

Held against dynamax's linear-Gaussian Kalman filter and RTS smoother
(tests/test_filter_error.py): log-likelihood and smoothed moments to 1e-8.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp
import numpy as np

from jaxship import backends
from jaxship.integrate import get_stepper
from jaxship.state import STATE_FIELDS, Control

from identification.loss_base import Loss
from identification.output_error import OutputError
from identification.parameters import STATE_SCALES
from identification.trials.prepare import PrescribedInputs

if TYPE_CHECKING:
    from pathlib import Path

    from jax.typing import ArrayLike

    from identification.fit import FitResult
    from identification.trials.log import TrialLog
    from jaxship.ship import Ship

# a model's derivative f(x, c), an integrator stepper(f, x, c, dt), a discrete step(x, c)
Derivative = Callable[..., jax.Array]

# The fields forcing enters (body velocities): the default process-noise set.
DEFAULT_PROCESS_NOISE = ("u", "v", "r", "p")
NOISE_FIELDS = ("u", "v", "r", "p", "phi", "psi", "x", "y")
# Starting intensities q0 (SI^2/s): (STATE_SCALES)^2 x 1e-2 per second.
Q0_FACTOR = 1e-2
Z_Q_BOUND = 30.0
# An intensity within this of its lower bound (q < q0 e^-25: none, physically) is held in J^T J.
Z_Q_HELD = 5.0
KIND = "filter-error"
LINEARISATIONS = ("step", "continuous")
# Disturbance states (accelerations, SI) may enter these velocity equations.
DISTURBANCE_FIELDS = ("u", "v", "r", "p")
# Their reference sd (SI/s): STATE_SCALES x DIST_SD_FACTOR per second, the default sd of their
# initial prior; the reference intensity is that sd^2 per DIST_Q_TIME seconds (a random walk that
# wanders one reference sd in DIST_Q_TIME).
DIST_SD_FACTOR = 1e-1
DIST_Q_TIME = 100.0
# Wave states (a shaping filter: a narrowband acceleration at the encounter frequency):
# damping ratio (fixed), the bound of the fitted log(omega / omega_start).
WAVE_DAMPING = 0.2
WAVE_PERIOD = 6.0
Z_OMEGA_BOUND = 1.5


def polynomial_jacobian(f: Derivative, stepper: Callable[..., jax.Array], method: str,
                        dt: float) -> Callable[[jax.Array, jax.Array], tuple[jax.Array, jax.Array]]:
    """jacobian(x, c) -> (F, step(x, c)) with F the integrator's amplification
    polynomial of A = df/dx at x: I + dt A (euler), sum_{j<=4} (dt A)^j / j! (rk4)."""
    order = {"euler": 1, "rk4": 4}[method]

    def jacobian(v, c):
        cc = Control(c[0], c[1])
        A = jax.jacfwd(lambda u: f(u, cc))(v)
        eye = jnp.eye(v.shape[0], dtype=v.dtype)
        F = eye
        for j in range(order, 0, -1):      # Horner: I + hA/1 (I + hA/2 (I + ...))
            F = eye + (dt / j) * A @ F
        return F, stepper(f, v, cc, dt)
    return jacobian


def reference_intensity(field: str) -> float:
    """q0 of a state field (SI^2 / s): the start and scale of its process-noise intensity."""
    return STATE_SCALES[field] ** 2 * Q0_FACTOR


def disturbance_sd(field: str) -> float:
    """The reference sd (SI / s: an acceleration) of a disturbance state on `field`'s equation."""
    return STATE_SCALES[field] * DIST_SD_FACTOR


def disturbance_intensity(field: str) -> float:
    """q0 of a disturbance state (SI^2 / s^3): its reference sd^2 per DIST_Q_TIME."""
    return disturbance_sd(field) ** 2 / DIST_Q_TIME


def wave_intensity(field: str, omega: float = 2 * math.pi / WAVE_PERIOD, zeta: float = WAVE_DAMPING) -> float:
    """q0 of a wave state's white noise: the intensity whose stationary acceleration sd is
    disturbance_sd(field) (var eta = q / (4 zeta omega))."""
    return 4.0 * zeta * omega * disturbance_sd(field) ** 2


def augmented_derivative(f: Derivative, fields: Sequence[int], time_constant: float | None = None,
                         wave_fields: Sequence[int] = (), omega: ArrayLike | None = None,
                         zeta: float = WAVE_DAMPING) -> Derivative:
    """The derivative of the state augmented with disturbance states b (one per
    field of `fields`, indices into the state): x' = f(x, c) + E b + E_w eta,
    b' = -b / T_b (T_b = time_constant; None: a random walk, b' = 0), and per
    field of `wave_fields` a wave shaping filter (Fossen's linear wave model, as
    a force): xi' = eta, eta' = -omega^2 xi - 2 zeta omega eta (+ white noise,
    the filter's Q, on eta), eta an acceleration on that field's equation.
    Shapes: x_aug = [x (n), b (len(fields)), (xi, eta) per wave field]."""
    idx = np.asarray(fields, dtype=int)
    widx = np.asarray(wave_fields, dtype=int)
    nd, nw = len(idx), len(widx)

    def f_aug(xa, c):
        n = xa.shape[0] - nd - 2 * nw
        x, b, wv = xa[:n], xa[n: n + nd], xa[n + nd:].reshape(nw, 2)
        dx = f(x, c)
        if nd:
            dx = dx.at[idx].add(b)
        db = jnp.zeros_like(b) if time_constant is None else -b / time_constant
        parts = [dx, db]
        if nw:
            dx = dx.at[widx].add(wv[:, 1])
            parts = [dx, db, jnp.stack([wv[:, 1], -omega**2 * wv[:, 0] - 2.0 * zeta * omega * wv[:, 1]], -1).ravel()]
        return jnp.concatenate(parts)
    return f_aug


# --- the filter, generic over a discrete step ---------------------------------

def filter_scan(step: Derivative, x0: ArrayLike, P0: ArrayLike, ctrl: ArrayLike, Y: ArrayLike, field: ArrayLike,
                w: ArrayLike, sigma: ArrayLike, valid: ArrayLike, wrap: ArrayLike, Qd: ArrayLike, keep: bool = False,
                interpolate: bool = True, jacobian: Callable[..., tuple[jax.Array, jax.Array]] | None = None
                ) -> tuple[jax.Array, ...]:
    """The extended Kalman filter over one log, in one lax.scan.

    step(x, c) -> x_next (the discrete model); x0, P0: prior of node 0;
    ctrl (steps, nc): the input over [t_k, t_k+1); per node k and slot j
    (steps, M): Y the sample, field its state index, w its position in the
    interval, sigma its noise sd, valid whether the slot holds a sample, wrap
    whether its innovation is an angle (wrapped to (-pi, pi]); Qd (n, n) the
    discrete process-noise covariance. interpolate=False when every w is 0
    (the prior's jacobian is then not needed). jacobian(x, c) -> (F, step(x, c)):
    default jax.jacfwd of step.

    Returns (e, rho, nu) of shape (steps, M): normalised innovations, log-det
    rows, raw innovations (0 in empty slots); with keep, also the filtered
    and predicted moments and F per node for the smoother."""
    n = x0.shape[0]
    eye = jnp.eye(n)

    def jac(x, c):
        if jacobian is not None:
            return jacobian(x, c)
        return jax.jacfwd(lambda v: (step(v, c),) * 2, has_aux=True)(x)

    def node(carry, inp):
        x, P = carry
        c, y, f, wk, sk, ok, wr = inp
        sel = jax.nn.one_hot(f, n, dtype=x.dtype)                      # (M, n)
        if interpolate:
            F_prior, phi_prior = jac(x, c)
            H = (1.0 - wk)[:, None] * sel + wk[:, None] * (sel @ F_prior)
            y_hat = (1.0 - wk) * x[f] + wk * phi_prior[f]
        else:
            H, y_hat = sel, x[f]
        H = H * ok[:, None]
        nu = y - y_hat
        nu = jnp.where(wr, jnp.arctan2(jnp.sin(nu), jnp.cos(nu)), nu)
        nu = jnp.where(ok, nu, 0.0)
        r_diag = jnp.where(ok, sk**2, 1.0)
        S = H @ P @ H.T + jnp.diag(r_diag)
        S = 0.5 * (S + S.T)
        L = jnp.linalg.cholesky(S)
        e = jax.scipy.linalg.solve_triangular(L, nu, lower=True)
        ell = 2.0 * (jnp.log(jnp.diagonal(L)) - 0.5 * jnp.log(r_diag))
        rho = jnp.sqrt(1.0 + ell)
        K = jax.scipy.linalg.cho_solve((L, True), H @ P).T           # P H^T S^-1
        x_post = x + K @ nu
        A = eye - K @ H                                                 # Joseph form
        P_post = A @ P @ A.T + (K * r_diag) @ K.T
        F, x_next = jac(x_post, c)
        P_next = F @ P_post @ F.T + Qd
        P_next = 0.5 * (P_next + P_next.T)
        out = (e, rho, nu)
        if keep:
            out = out + (x_post, P_post, x_next, P_next, F)
        return (x_next, P_next), out

    _, outs = jax.lax.scan(node, (x0, P0), (ctrl, Y, field, w, sigma, valid, wrap))
    return outs


def rts_smoother(x_post: jax.Array, P_post: jax.Array, x_next: jax.Array, P_next: jax.Array, F: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Rauch-Tung-Striebel smoother over filter_scan's kept moments (N nodes,
    each with its update; the prediction after the last is not used): the
    smoothed means (N, n) and covariances (N, n, n)."""
    def back(carry, inp):
        xs, Ps = carry
        xf, Pf, xp, Pp, Fk = inp
        # G = Pf F^T Pp^-1; Pp may be singular in fields with no variance at all (pinv)
        G = Pf @ Fk.T @ jnp.linalg.pinv(Pp, rtol=1e-13, hermitian=True)
        x_s = xf + G @ (xs - xp)
        P_s = Pf + G @ (Ps - Pp) @ G.T
        P_s = 0.5 * (P_s + P_s.T)
        return (x_s, P_s), (x_s, P_s)

    last = (x_post[-1], P_post[-1])
    _, (xs, Ps) = jax.lax.scan(back, last, (x_post[:-1], P_post[:-1], x_next[:-1], P_next[:-1], F[:-1]),
                               reverse=True)
    return jnp.concatenate([xs, last[0][None]]), jnp.concatenate([Ps, last[1][None]])


def log_likelihood(e: jax.Array, rho: jax.Array, sigma: jax.Array, valid: jax.Array) -> jax.Array:
    """The Gaussian log-likelihood of a log's samples from filter_scan's rows:
    -0.5 sum (e^2 + log det S + log 2 pi) with log det S = sum (rho^2 - 1 + log sigma^2)."""
    ok = np.asarray(valid)
    e, rho = jnp.asarray(e)[ok], jnp.asarray(rho)[ok]
    logdet = jnp.sum(rho**2 - 1.0) + np.sum(np.log(np.asarray(sigma)[ok] ** 2))
    return -0.5 * (jnp.sum(e**2) + logdet + ok.sum() * math.log(2 * math.pi))


# --- the loss ------------------------------------------------------------------

class FilterError(Loss):
    """Filter-error loss over one or more trial logs (see the module docstring).

    Arguments as OutputError's (ship, logs, free, dt, method, channels,
    priors, bounds, estimate_initial, estimate_switches), or an OutputError
    problem as `ship` (its logs, free set, priors, nuisance parameters),
    and:
      process_noise   state fields with a fitted process-noise intensity
                      (default u, v, r, p: where unmodelled forces enter)
      initial_sd      {field: sd} of the initial state's prior (SI); default:
                      the channel's sigma for measured fields, 0 for fields
                      estimated as nuisance parameters or not measured
      backend         the model's backend for the step (jaxship.backends)
      linearisation   "step" (default): F = jax.jacfwd of the discrete step
                      (the exact EKF of the discretised model); "continuous":
                      F = the integrator's polynomial in dt A, A = df/dx at the
                      node (exact for a linear model; about half the compile
                      and run time, the linearisation error O(dt^2 f''))
      sigmas          replace the logs' sigmas (see with_sigmas)
    z = [coefficients, output error's nuisance parameters, log(q / q0) per
    process-noise field]."""

    kind = KIND

    def __init__(self, ship, logs=None, free=None, dt=0.1, method="rk4", channels=None, priors=None, bounds=None,
                 estimate_initial=None, estimate_switches="auto", process_noise=DEFAULT_PROCESS_NOISE,
                 initial_sd=None, backend="auto", sigmas=None, linearisation="step", disturbance=(),
                 disturbance_time=None, disturbance_initial_sd=None, waves=(), wave_period=WAVE_PERIOD,
                 wave_damping=WAVE_DAMPING):
        if isinstance(ship, OutputError):
            base = ship
        else:
            if logs is None:
                raise ValueError("FilterError needs logs (or an OutputError problem as its first argument)")
            base = OutputError(ship, logs, free, dt, method, channels, priors, bounds,
                               estimate_initial=estimate_initial, estimate_switches=estimate_switches)
        self.base = base
        self.params = base.params
        self.dt, self.method = base.dt, base.method
        self.backend = backend
        if linearisation not in LINEARISATIONS:
            raise ValueError(f"linearisation {linearisation!r}: one of {LINEARISATIONS}")
        self.linearisation = linearisation
        noise = tuple(process_noise or ())
        bad = [f for f in noise if f not in NOISE_FIELDS]
        if bad or len(set(noise)) != len(noise):
            raise ValueError(f"process_noise {list(noise)!r}: state fields, each once, among {NOISE_FIELDS}")
        self.noise_fields = noise
        self.q0 = np.array([reference_intensity(f) for f in noise])
        dist = tuple(disturbance or ())
        bad = [f for f in dist if f not in DISTURBANCE_FIELDS]
        if bad or len(set(dist)) != len(dist):
            raise ValueError(f"disturbance {list(dist)!r}: velocity fields, each once, among {DISTURBANCE_FIELDS}")
        if disturbance_time is not None and not (math.isfinite(disturbance_time) and disturbance_time > 0):
            raise ValueError(f"disturbance_time {disturbance_time!r}: a time constant > 0 s (None: random walk)")
        self.disturbance_fields = dist
        self.disturbance_time = None if disturbance_time is None else float(disturbance_time)
        self.qd0 = np.array([disturbance_intensity(f) for f in dist])
        sd_d = disturbance_initial_sd
        if sd_d is None:
            sd_d = {f: disturbance_sd(f) for f in dist}
        elif not isinstance(sd_d, dict):
            sd_d = {f: float(sd_d) for f in dist}
        self.disturbance_initial_sd = {f: float(sd_d[f]) for f in dist}
        wv = tuple(waves or ())
        bad = [f for f in wv if f not in DISTURBANCE_FIELDS]
        if bad or len(set(wv)) != len(wv):
            raise ValueError(f"waves {list(wv)!r}: velocity fields, each once, among {DISTURBANCE_FIELDS}")
        if not (math.isfinite(wave_period) and wave_period > 0 and 0 < wave_damping):
            raise ValueError(f"wave_period {wave_period!r} s, wave_damping {wave_damping!r}: both must be > 0")
        self.wave_fields, self.wave_period, self.wave_damping = wv, float(wave_period), float(wave_damping)
        self.omega0 = 2 * math.pi / self.wave_period
        self.qw0 = np.array([wave_intensity(f, self.omega0, self.wave_damping) for f in wv])
        self.n_data = base.n_data
        self._initial_sd = dict(initial_sd) if isinstance(initial_sd, dict) else initial_sd
        self._layouts = [self._layout(b) for b in base._batches]
        self.interpolate = any(bool(np.any(lay["w"][lay["valid"]] > 0)) for lay in self._layouts)
        self.logs, self.prepared = base.logs, base.prepared
        # the measurements and R enter the compiled residuals as data (with_data, with_sigmas share it)
        self.data = {"y": base.data, "sigma": self._sigma_arrays(sigmas or {})}

    # the output-error problem's attributes (layout, nuisance parameters)
    init_fields = property(lambda self: self.base.init_fields)
    switch_plans = property(lambda self: self.base.switch_plans)
    n_init = property(lambda self: self.base.n_init)
    n_switch = property(lambda self: self.base.n_switch)

    n_level = property(lambda self: self.base.n_level)

    def switch_offsets(self) -> list[int]:
        return self.base.switch_offsets()

    def level_offsets(self) -> list[int | None]:
        return self.base.level_offsets()

    def command_levels(self, z: np.ndarray | jax.Array) -> list[np.ndarray | None]:
        return self.base.command_levels(z)

    def fitted_plans(self, z: np.ndarray | jax.Array) -> list[dict | None]:
        return self.base.fitted_plans(z)

    def switch_times(self, z: np.ndarray | jax.Array) -> list[np.ndarray | None]:
        return self.base.switch_times(z)

    def initial_states(self, z: np.ndarray | jax.Array) -> list[dict[str, float]]:
        return self.base.initial_states(z)

    def initial_state_report(self, z: np.ndarray | jax.Array | None = None) -> dict[str, Any]:
        return self.base.initial_state_report(None if z is None else np.asarray(z)[: self.base.size])

    @property
    def n_noise(self) -> int:
        return len(self.noise_fields)

    @property
    def n_disturbance(self) -> int:
        return len(self.disturbance_fields)

    @property
    def n_waves(self) -> int:
        return len(self.wave_fields)

    @property
    def n_q(self) -> int:
        """The fitted log-intensities: process noise, disturbance states, wave states."""
        return self.n_noise + self.n_disturbance + self.n_waves

    @property
    def n_omega(self) -> int:
        """1 with wave states (their log(omega / omega0), shared), else 0."""
        return 1 if self.n_waves else 0

    @property
    def size(self) -> int:
        return self.base.size + self.n_q + self.n_omega

    def z0(self) -> np.ndarray:
        return np.concatenate([self.base.z0(), np.zeros(self.n_q + self.n_omega)])

    def z_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self.base.z_bounds()
        return (np.concatenate([lo, np.full(self.n_q, -Z_Q_BOUND), np.full(self.n_omega, -Z_OMEGA_BOUND)]),
                np.concatenate([hi, np.full(self.n_q, Z_Q_BOUND), np.full(self.n_omega, Z_OMEGA_BOUND)]))

    def wave_intensities(self, z: np.ndarray | jax.Array) -> dict[str, float]:
        """{field: q (SI^2/s^3)} at z: the white noise of each wave state."""
        k = self.base.size + self.n_noise + self.n_disturbance
        zq = np.asarray(z, dtype=float)[k: k + self.n_waves]
        return {f: float(q * math.exp(v)) for f, q, v in zip(self.wave_fields, self.qw0, zq)}

    def wave_frequency(self, z: np.ndarray | jax.Array) -> float | None:
        """The wave states' natural frequency omega (rad/s) at z (None without wave states)."""
        if not self.n_waves:
            return None
        return float(self.omega0 * math.exp(float(np.asarray(z, dtype=float)[self.base.size + self.n_q])))

    def output_error_view(self) -> FilterError:
        """The filter-error problem itself: its report, adequacy check and
        covariance are of the innovations (the output-error view of the same
        coefficients would be inadequate by construction under process noise).
        Its open-loop simulation is `self.base`."""
        return self

    def intensities(self, z: np.ndarray | jax.Array) -> dict[str, float]:
        """{field: q (SI^2/s)} at z (the process noise on the state fields)."""
        zq = np.asarray(z, dtype=float)[self.base.size: self.base.size + self.n_noise]
        return {f: float(q * math.exp(v)) for f, q, v in zip(self.noise_fields, self.q0, zq)}

    def disturbance_intensities(self, z: np.ndarray | jax.Array) -> dict[str, float]:
        """{field: q_b (SI^2/s^3)} at z: the white noise driving each disturbance state."""
        k = self.base.size + self.n_noise
        zq = np.asarray(z, dtype=float)[k: k + self.n_disturbance]
        return {f: float(q * math.exp(v)) for f, q, v in zip(self.disturbance_fields, self.qd0, zq)}

    # --- layout: the samples on the filter's nodes ---
    def _layout(self, batch):
        """Per log of a batch, the slots (steps, M) of its samples: the state
        field, position w in the interval, sigma, validity and angle flag, and
        for each sample (in output error's row order) its node and slot."""
        idx, steps = batch.log_index, batch.steps
        nodes_n = steps + 1                  # the grid's nodes t_0 .. t_steps, each with an update
        per_log = []
        for i in idx:
            p = self.base.prepared[i]
            slots, off = [], 0
            node_of, slot_of, w_of = [], [], []
            for c in p.channels:
                # output error puts the sample at t_end on (steps - 1, w = 1): the filter on node steps
                at_end = c["w"] >= 1.0 - 1e-9
                node = c["idx"] + at_end
                w = np.where(at_end, 0.0, c["w"])
                count = np.bincount(node, minlength=nodes_n)
                m = int(count.max()) if len(node) else 0
                # rank of each sample among those of its node (samples come in time order)
                first = np.searchsorted(node, node, side="left")
                node_of.append(node)
                slot_of.append(off + np.arange(len(node)) - first)
                w_of.append(w)
                slots.append((c, off, m))
                off += m
            per_log.append((node_of, slot_of, w_of, slots, off))
        M = max(1, max(m for *_, m in per_log))
        B = len(idx)
        shape = (B, nodes_n, M)
        lay = {"field": np.zeros(shape, dtype=int), "w": np.zeros(shape), "sigma": np.ones(shape),
               "valid": np.zeros(shape, dtype=bool), "wrap": np.zeros(shape, dtype=bool),
               "node": [], "slot": [], "P0": []}
        for b, (i, (node_of, slot_of, w_of, slots, _)) in enumerate(zip(idx, per_log)):
            for (c, _, _), nodes, sl, w in zip(slots, node_of, slot_of, w_of):
                lay["field"][b, nodes, sl] = c["field"]
                lay["w"][b, nodes, sl] = w
                lay["sigma"][b, nodes, sl] = c["sigma"]
                lay["valid"][b, nodes, sl] = True
                lay["wrap"][b, nodes, sl] = c["name"] == "psi"
            lay["node"].append(np.concatenate(node_of) if node_of else np.zeros(0, int))
            lay["slot"].append(np.concatenate(slot_of) if slot_of else np.zeros(0, int))
            lay["P0"].append(self._prior_cov(i))
        lay["P0"] = np.stack(lay["P0"])
        return lay

    def _prior_cov(self, i):
        p = self.base.prepared[i]
        sd = np.zeros(len(STATE_FIELDS))
        estimated = set(self.base.init_fields[i])
        if isinstance(self._initial_sd, dict):
            for f, v in self._initial_sd.items():
                sd[STATE_FIELDS.index(f)] = float(v)
        elif self._initial_sd is None:
            for c in p.channels:
                if c["name"] not in estimated:
                    sd[c["field"]] = c["sigma"]
        else:
            sd[:] = float(self._initial_sd)
        sd = np.concatenate([sd, [self.disturbance_initial_sd[f] for f in self.disturbance_fields]])
        for f in self.wave_fields:      # (xi, eta) at their stationary sd with the reference intensity
            sd = np.concatenate([sd, [disturbance_sd(f) / self.omega0, disturbance_sd(f)]])
        return np.diag(sd**2)

    def _sigma_arrays(self, sigmas):
        """Per batch, the sigma slots for other sigmas ({channel: sd}, or one dict per log)."""
        per_log = sigmas if isinstance(sigmas, (list, tuple)) else [sigmas] * len(self.base.prepared)
        if len(per_log) != len(self.base.prepared):
            raise ValueError(f"with_sigmas: {len(per_log)} dicts for {len(self.base.prepared)} logs")
        out = []
        for batch, lay in zip(self.base._batches, self._layouts):
            s = lay["sigma"].copy()
            for b, i in enumerate(batch.log_index):
                p = self.base.prepared[i]
                for c in p.channels:
                    if c["name"] in per_log[i]:
                        v = float(per_log[i][c["name"]])
                        if not (math.isfinite(v) and v > 0):
                            raise ValueError(f"with_sigmas: sigma of {p.log.name}:{c['name']} = {v!r}, "
                                             "must be a finite number > 0")
                        hit = lay["valid"][b] & (lay["field"][b] == c["field"])
                        s[b][hit] = v
            out.append(jnp.asarray(s))
        return out

    def with_sigmas(self, sigmas: Mapping[str, float] | Sequence[Mapping[str, float]]) -> FilterError:
        """A copy whose measurement noise R uses these sigmas ({channel: sd SI},
        or a list of such dicts, one per log; channels not named keep theirs).
        The copy shares the compiled residuals (R is data, not a constant)."""
        self.compiled()
        new = copy.copy(self)
        new.data = {"y": self.data["y"], "sigma": self._sigma_arrays(sigmas)}
        return new

    def with_data(self, logs: Sequence[TrialLog]) -> Loss:
        """A copy whose measurements come from other logs of the same layout
        (as OutputError.with_data; the sigmas in use are kept)."""
        self.compiled()
        new = copy.copy(self)
        new.data = self.data["y"]
        new = Loss.with_data(new, logs)
        new.data = {"y": new.data, "sigma": self.data["sigma"]}
        return new

    def sigmas(self) -> list[dict[str, float]]:
        """Per log, {channel: sigma} in use (the logs' or with_sigmas')."""
        out = []
        arrays = self.data["sigma"]
        found = {}
        for batch, lay, s in zip(self.base._batches, self._layouts, arrays):
            s = np.asarray(s)
            for b, i in enumerate(batch.log_index):
                p = self.base.prepared[i]
                found[i] = {c["name"]: float(s[b][lay["valid"][b] & (lay["field"][b] == c["field"])][0])
                            for c in p.channels if len(c["y"])}
        for i in range(len(self.base.prepared)):
            out.append(found[i])
        return out

    # --- residuals ---
    def compiled(self) -> tuple[Callable[..., jax.Array], Callable[..., tuple[jax.Array, jax.Array]]]:
        """Loss.compiled's (residuals, jacobian), with one more row per
        intensity (process noise, disturbance and wave states): residual 0
        (the cost is unchanged), jacobian w e_q with w = 1 when z_q is within
        Z_Q_HELD of its lower bound (q < q0 e^-25), else 0. It holds that
        direction in J^T J, as the LM active set holds a parameter on its
        bound: an intensity driven to ~0 has a ~0 jacobian column, which would
        otherwise make the covariance of the coefficients (analyse, the
        report) ill-conditioned. (Held only ON the bound, an intensity that
        stopped at e^-29.7 q0 inflated the coefficients' se 100-fold: 2 of 18
        study fits.)"""
        res, jac = super().compiled()
        k, lo, m = self.base.size, -Z_Q_BOUND, self.n_q

        def anchor(z):
            zq = np.asarray(z, dtype=float)[k: k + m]
            w = (zq <= lo + Z_Q_HELD).astype(float)
            rows = np.zeros((m, self.size))
            rows[np.arange(m), k + np.arange(m)] = w
            return rows, np.zeros(m)

        def residuals(z):
            return jnp.concatenate([res(z), jnp.asarray(anchor(z)[1])])

        def jacobian(z):
            J, r = jac(z)
            rows, vals = anchor(z)
            return jnp.concatenate([J, jnp.asarray(rows)]), jnp.concatenate([r, jnp.asarray(vals)])

        return residuals, jacobian

    def _filter_all(self, z, data, keep=False):
        """Per batch, filter_scan's outputs (vmapped over the batch's logs)."""
        base = self.base
        ship = self.params.ship_at(z[: self.params.size])
        qvec = jnp.zeros(len(STATE_FIELDS))
        if self.n_noise:
            zq = z[base.size: base.size + self.n_noise]
            qvec = qvec.at[np.array([STATE_FIELDS.index(f) for f in self.noise_fields])].set(
                jnp.asarray(self.q0) * jnp.exp(zq))
        if self.n_disturbance:
            zd = z[base.size + self.n_noise:]
            qvec = jnp.concatenate([qvec, jnp.asarray(self.qd0) * jnp.exp(zd[: self.n_disturbance])])
        omega = None
        if self.n_waves:
            kw = base.size + self.n_noise + self.n_disturbance
            qw = jnp.asarray(self.qw0) * jnp.exp(z[kw: kw + self.n_waves])
            qvec = jnp.concatenate([qvec, jnp.stack([jnp.zeros_like(qw), qw], -1).ravel()])
            omega = self.omega0 * jnp.exp(z[kw + self.n_waves])
        wave_idx = [STATE_FIELDS.index(f) for f in self.wave_fields]
        n_aug = self.n_disturbance + 2 * self.n_waves
        Qd = jnp.diag(qvec) * self.dt
        dist_idx = [STATE_FIELDS.index(f) for f in self.disturbance_fields]
        ys_all, sig_arrays = data["y"], data["sigma"]
        stepper = get_stepper(self.method)
        outs = []
        for k, (batch, lay) in enumerate(zip(base._batches, self._layouts)):
            idx = batch.log_index
            pd, pn = batch.prescribe_delta, batch.prescribe_n
            model = PrescribedInputs(ship, pd, pn) if (pd or pn) else ship
            f = backends.get(self.backend, model).derivative(model)
            if n_aug:
                f = augmented_derivative(f, dist_idx, self.disturbance_time, wave_idx, omega, self.wave_damping)
            dt = self.dt

            def step(v, c, f=f):
                return stepper(f, v, Control(c[0], c[1]), dt)

            x0, ctrl = base.batch_inputs(batch, ship, z)   # output error's start of each log at z
            if n_aug:                                        # the disturbances start at 0 (their prior's mean)
                x0 = jnp.concatenate([x0, jnp.zeros(x0.shape[:-1] + (n_aug,), x0.dtype)], axis=-1)
            ctrl = jnp.concatenate([ctrl, ctrl[:, -1:]], axis=1)   # node `steps`: its prediction is not used
            Y = jnp.zeros(lay["w"].shape, dtype=x0.dtype)
            for b, i in enumerate(idx):
                ys = jnp.concatenate(list(ys_all[i])) if len(ys_all[i]) else jnp.zeros(0)
                Y = Y.at[b, lay["node"][b], lay["slot"][b]].set(ys)
            sigma = sig_arrays[k]
            interp = self.interpolate

            jacobian = (polynomial_jacobian(f, stepper, self.method, dt) if self.linearisation == "continuous"
                        else None)

            def run(x0v, P0, c, y, fld, w, s, ok, wr, step=step, jacobian=jacobian):
                return filter_scan(step, x0v, P0, c, y, fld, w, s, ok, wr, Qd, keep=keep, interpolate=interp,
                                   jacobian=jacobian)

            outs.append(jax.vmap(run)(x0, jnp.asarray(lay["P0"]), ctrl, Y, jnp.asarray(lay["field"]),
                                      jnp.asarray(lay["w"]), sigma, jnp.asarray(lay["valid"]),
                                      jnp.asarray(lay["wrap"])))
        return outs

    def _gather(self, outs, which):
        """Per log (index order), output `which` of filter_scan at its samples, in output error's row order."""
        parts = {}
        for batch, lay, out in zip(self.base._batches, self._layouts, outs):
            for b, i in enumerate(batch.log_index):
                parts[i] = out[which][b][lay["node"][b], lay["slot"][b]]
        return [parts[i] for i in range(len(self.base.prepared))]

    def data_residuals(self, z: np.ndarray | jax.Array, data: Mapping[str, Any] | None = None) -> jax.Array:
        data = self.data if data is None else data
        outs = self._filter_all(z, data)
        e = self._gather(outs, 0)
        rho = self._gather(outs, 1)
        return jnp.concatenate(e + rho)

    def _outputs(self, z):
        """(normalised innovations, raw innovations) per log at z: one compiled function for both."""
        fn = self.__dict__.get("_out_fn")
        if fn is None:
            def outputs(z, d):
                outs = self._filter_all(z, d)
                return self._gather(outs, 0), self._gather(outs, 2)
            fn = self._out_fn = jax.jit(outputs)
        e, nu = fn(jnp.asarray(z), self.data)
        return [np.asarray(a) for a in e], [np.asarray(a) for a in nu]

    def score_groups(self) -> tuple[np.ndarray, np.ndarray]:
        """(log index, filter node) of each data row (the normalised innovations,
        then the log-det rows, in data_residuals' order): the grouping of the
        per-node scores for the sandwich covariance (uncertainty.sandwich_se)."""
        parts = {}
        for batch, lay in zip(self.base._batches, self._layouts):
            for b, i in enumerate(batch.log_index):
                parts[i] = np.asarray(lay["node"][b], dtype=int)
        nodes = [parts[i] for i in range(len(self.base.prepared))]
        logs = [np.full(len(n), i, dtype=int) for i, n in enumerate(nodes)]
        log_ids, node_ids = np.concatenate(logs), np.concatenate(nodes)
        return np.concatenate([log_ids, log_ids]), np.concatenate([node_ids, node_ids])

    def innovations(self, z: np.ndarray | jax.Array) -> list[np.ndarray]:
        """Per log, the normalised innovations at its samples (output error's row order)."""
        return self._outputs(z)[0]

    def residual_series(self, z: np.ndarray | jax.Array) -> list[tuple[str, str, int, np.ndarray]]:
        """[(log name, channel, row offset, normalised innovations)] in the row
        order of data_residuals, for identification.adequacy."""
        out, offset = [], 0
        for p, e in zip(self.base.prepared, self.innovations(z)):
            k = 0
            for c in p.channels:
                n = len(c["y"])
                out.append((p.log.name, c["name"], offset, e[k: k + n]))
                offset += n
                k += n
        return out

    def predict(self, z: np.ndarray | jax.Array) -> list[dict[str, np.ndarray]]:
        """The filter's one-step-ahead predictions at every sample: per log, {channel: array}."""
        nus = self._outputs(z)[1]
        out = []
        for p, nu in zip(self.base.prepared, nus):
            nu, k, row = np.asarray(nu), 0, {}
            for c in p.channels:
                n = len(c["y"])
                row[c["name"]] = np.asarray(c["y"]) - nu[k: k + n]
                k += n
            out.append(row)
        return out

    def log_likelihood(self, z: np.ndarray | jax.Array) -> float:
        """The innovations' Gaussian log-likelihood of all logs at z."""
        r = np.asarray(self.compiled()[0](jnp.asarray(z)))[: 2 * self.n_data]
        e, rho = r[: self.n_data], r[self.n_data:]
        sig = np.concatenate([np.full(len(c["y"]), self.sigmas()[i][c["name"]])
                              for i, p in enumerate(self.base.prepared) for c in p.channels])
        return float(-0.5 * (e @ e + np.sum(rho**2 - 1.0) + np.sum(np.log(sig**2))
                             + self.n_data * math.log(2 * math.pi)))

    def smooth(self, z: np.ndarray | jax.Array) -> list[dict[str, np.ndarray]]:
        """RTS-smoothed states: per log {"t": grid (steps + 1,), "mean": (steps + 1, 10),
        "sd": (steps + 1, 10)} in STATE_FIELDS order, and with disturbance states
        "disturbance": {field: {"mean", "sd"}} (accelerations, SI)."""
        fn = self.__dict__.get("_smooth")
        if fn is None:
            def smooth_all(z, d):
                res = []
                for out in self._filter_all(z, d, keep=True):
                    res.append(jax.vmap(rts_smoother)(*out[3:]))
                return res
            fn = self._smooth = jax.jit(smooth_all)
        res = fn(jnp.asarray(z), self.data)
        logs = {}
        for batch, (xs, Ps) in zip(self.base._batches, res):
            for b, i in enumerate(batch.log_index):
                p = self.base.prepared[i]
                n, m = p.steps + 1, len(STATE_FIELDS)
                sd = np.sqrt(np.maximum(np.diagonal(np.asarray(Ps[b]), axis1=-2, axis2=-1), 0.0))
                mean = np.asarray(xs[b])
                logs[i] = {"t": np.asarray(p.grid), "mean": mean[:n, :m], "sd": sd[:n, :m]}
                if self.n_disturbance:
                    logs[i]["disturbance"] = {f: {"mean": mean[:n, m + j], "sd": sd[:n, m + j]}
                                              for j, f in enumerate(self.disturbance_fields)}
                if self.n_waves:
                    k = m + self.n_disturbance + 1
                    logs[i]["waves"] = {f: {"mean": mean[:n, k + 2 * j], "sd": sd[:n, k + 2 * j]}
                                        for j, f in enumerate(self.wave_fields)}
        return [logs[i] for i in range(len(self.base.prepared))]

    def residuals_by_channel(self, z: np.ndarray | jax.Array) -> dict:
        """{(log index, channel): SI residuals whose mean square estimates the
        channel's R} at z, for the noise relaxation (identification.noise):
        d = sign(e) sqrt(e^2 + var), e = smoothed prediction - sample and var
        the smoothed prediction's variance, so that mean(d^2) is the EM
        (Shumway & Stoffer 1982) update R = mean[(y - H x_s)^2 + H P_s H^T].
        Its fixed point is a stationary point of the innovations' likelihood
        in R. The innovations themselves would not do: their variance
        H P H^T + R exceeds R by the state's prediction variance."""
        return em_residuals(self.base.prepared, self.smooth(z))

    def process_noise_report(self, z: np.ndarray | jax.Array, ident: Any = None) -> dict[str, dict[str, Any]]:
        """{field: {"q", "q_se", "sd_per_sqrt_s", "unit"}}: the fitted intensities
        (se from the full covariance by the delta method, when ident is given)."""
        q = self.intensities(z)
        sd = getattr(ident, "nuisance_sd_z", None)
        units = {"u": "m/s", "v": "m/s", "r": "rad/s", "p": "rad/s", "phi": "rad", "psi": "rad", "x": "m", "y": "m"}
        out = {}
        for j, (f, v) in enumerate(q.items()):
            k = self.base.size - self.params.size + j
            at_bound = bool(math.log(v / reference_intensity(f)) < -Z_Q_BOUND + Z_Q_HELD)
            se = None if sd is None or k >= len(sd) or at_bound else float(v * sd[k])
            out[f] = {"q": v, "q_se": se, "sd_per_sqrt_s": math.sqrt(v), "unit": f"({units[f]})^2/s",
                      "at_bound": at_bound}
        for j, (f, v) in enumerate(self.disturbance_intensities(z).items()):
            k = self.base.size - self.params.size + self.n_noise + j
            at_bound = bool(math.log(v / disturbance_intensity(f)) < -Z_Q_BOUND + Z_Q_HELD)
            se = None if sd is None or k >= len(sd) or at_bound else float(v * sd[k])
            out[f"disturbance_{f}"] = {"q": v, "q_se": se, "sd_per_sqrt_s": math.sqrt(v),
                                       "unit": f"({units[f]}/s)^2/s", "at_bound": at_bound,
                                       "time_constant_s": self.disturbance_time}
        for j, (f, v) in enumerate(self.wave_intensities(z).items()):
            k = self.base.size - self.params.size + self.n_noise + self.n_disturbance + j
            at_bound = bool(math.log(v / self.qw0[j]) < -Z_Q_BOUND + Z_Q_HELD)
            se = None if sd is None or k >= len(sd) or at_bound else float(v * sd[k])
            out[f"waves_{f}"] = {"q": v, "q_se": se, "sd_per_sqrt_s": math.sqrt(v), "unit": f"({units[f]}/s)^2/s",
                                 "at_bound": at_bound, "wave_period_s": 2 * math.pi / self.wave_frequency(z),
                                 "damping": self.wave_damping}
        return out

    def with_params(self, ship: Ship | None = None, free: list[str] | None = None, logs: list[TrialLog] | None = None,
                    priors: dict[str, Any] | None = None) -> FilterError:
        return FilterError(self.base.with_params(ship, free, logs, priors), process_noise=self.noise_fields,
                           initial_sd=self._initial_sd, backend=self.backend, linearisation=self.linearisation,
                           disturbance=self.disturbance_fields, disturbance_time=self.disturbance_time,
                           disturbance_initial_sd=self.disturbance_initial_sd, waves=self.wave_fields,
                           wave_period=self.wave_period, wave_damping=self.wave_damping)


def start_at_wave_period(problem: FilterError, period: float, z0: ArrayLike | None = None) -> np.ndarray:
    """z0 (default problem.z0()) with the wave states' frequency set to 2 pi / period: its
    log(omega / omega_start) entry, which must lie within the bound +-Z_OMEGA_BOUND."""
    if not problem.n_waves:
        raise ValueError("start_at_wave_period: the problem has no wave states (waves=...)")
    z = np.array(problem.z0() if z0 is None else z0, dtype=float)
    v = math.log(problem.wave_period / float(period))
    if not (math.isfinite(v) and abs(v) <= Z_OMEGA_BOUND):
        lo, hi = problem.wave_period * math.exp(-Z_OMEGA_BOUND), problem.wave_period * math.exp(Z_OMEGA_BOUND)
        raise ValueError(f"wave period start {period!r} s: outside the fitted range {lo:.3g}..{hi:.3g} s "
                         f"(wave_period {problem.wave_period:g} s x exp(+-{Z_OMEGA_BOUND:g}))")
    z[problem.base.size + problem.n_q] = v
    return z


def fit_wave_starts(problem: FilterError, periods: Sequence[float], z0: ArrayLike | None = None,
                    **fit_kwargs: Any) -> FitResult:
    """Multi-start over the wave states' period: one fit (identification.fit,
    fit_kwargs passed on) from each starting period of `periods` (s), the
    other parameters from z0; returns the fit with the least cost (the
    innovations' negative log-likelihood plus the priors'), its
    `message` naming every start's period, final period and cost.

    Why: the wave state's frequency makes the likelihood multimodal. On
    sr108-bj with roll measured, fits started at 5 s (the true encounter
    period) stopped at 2.5-2.7 s in 2 of 4 logs (benchmarks/filter_error_study,
    --wave-period-starts). The compiled residuals are shared by every start
    (the frequency is a parameter, not a constant)."""
    from identification.fit import fit as fit_problem

    if not len(periods):
        raise ValueError("fit_wave_starts: no starting periods")
    best, notes = None, []
    for period in periods:
        res = fit_problem(problem, z0=start_at_wave_period(problem, float(period), z0), **fit_kwargs)
        notes.append(f"{float(period):g} s -> {2 * math.pi / problem.wave_frequency(res.z):.3g} s "
                     f"cost {res.cost:.6g} ({res.status})")
        if best is None or (math.isfinite(res.cost) and not res.cost >= best.cost):
            best = res
    best.message = (best.message + "; " if best.message else "") + "wave-period starts: " + ", ".join(notes)
    return best


def em_residuals(prepared: list, smoothed: list) -> dict:
    """FilterError.residuals_by_channel from the prepared logs and their
    RTS-smoothed states (FilterError.smooth). A sample between nodes k and
    k + 1 (weight w) is predicted by (1 - w) x_k + w x_k+1, its variance
    taken as ((1 - w) sd_k + w sd_k+1)^2 (the nodes fully correlated: an
    upper bound, exact on the grid)."""
    out = {}
    for i, (p, sm) in enumerate(zip(prepared, smoothed)):
        mean, sd = np.asarray(sm["mean"]), np.asarray(sm["sd"])
        last = mean.shape[0] - 1
        for c in p.channels:
            k, w, f = np.asarray(c["idx"]), np.asarray(c["w"]), c["field"]
            k1 = np.minimum(k + 1, last)
            y_s = (1.0 - w) * mean[k, f] + w * mean[k1, f]
            var = ((1.0 - w) * sd[k, f] + w * sd[k1, f]) ** 2
            e = y_s - np.asarray(c["y"])
            if c["name"] == "psi":
                e = np.arctan2(np.sin(e), np.cos(e))
            out[(i, c["name"])] = np.where(e < 0, -1.0, 1.0) * np.sqrt(e**2 + var)
    return out


def smoothed_csv(problem: FilterError, z: np.ndarray | jax.Array, path: str | os.PathLike) -> str | os.PathLike:
    """Write the RTS-smoothed states and their sd of every log (one CSV:
    log, t, then each state field and field_sd), atomically."""
    from jaxship import atomic

    cols = ["log", "t"] + [x for f in STATE_FIELDS for x in (f, f + "_sd")]
    lines = [",".join(cols)]
    for lg, sm in zip(problem.logs, problem.smooth(z)):
        for k, t in enumerate(sm["t"]):
            vals = [f"{v:.10g}" for f in range(len(STATE_FIELDS)) for v in (sm["mean"][k, f], sm["sd"][k, f])]
            lines.append(",".join([lg.name, f"{t:.6g}"] + vals))
    atomic.write_text(path, "\n".join(lines) + "\n")
    return path


def report_lines(rep_noise: dict[str, dict[str, float]]) -> list:
    """Text lines for the report's process_noise section."""
    lines = ["process noise (filter error: fitted intensities q, continuous white noise per state field):"]
    for f, row in rep_noise.items():
        se = "" if row["q_se"] is None else f" +- {row['q_se']:.3g}"
        what = ("disturbance state (random walk)" if row.get("time_constant_s", 0) is None else
                f"disturbance state (Gauss-Markov, T {row['time_constant_s']:g} s)") if "time_constant_s" in row else ""
        if "wave_period_s" in row:
            what = f"wave state (period {row['wave_period_s']:.3g} s, damping {row['damping']:g})"
        lines.append(f"  {f}: q = {row['q']:.4g}{se} {row['unit']} (sd {row['sd_per_sqrt_s']:.3g} per sqrt(s))"
                     + (f" {what}" if what else "")
                     + (" at its lower bound: none found in this field" if row["at_bound"] else ""))
    return lines


# --- the fit workflow's hooks (identification.workflow, `jaxship fit --loss filter-error`) ---

def _option_fields(opts: Any, key: str, allowed: tuple, what: str) -> list:
    """opts.<key> (a comma string or a list) as a list of field names, each one of `allowed`, or a
    ParameterError naming the option (--process-noise, --disturbance, --waves) and the bad names."""
    spec = getattr(opts, key, "") or ""
    names = [f.strip() for f in spec.split(",") if f.strip()] if isinstance(spec, str) else list(spec)
    bad = [f for f in names if f not in allowed]
    if bad:
        from jaxship.errors import ParameterError
        raise ParameterError(f"{key} (--{key.replace('_', '-')}) {','.join(bad)}: {what}; "
                             f"choose among {','.join(allowed)}")
    return names


def from_options(oe: OutputError, opts: Any) -> FilterError:
    """The FilterError of workflow.run: over its output-error problem (logs, free set,
    priors, nuisance parameters), with opts.process_noise, opts.disturbance and opts.waves (comma
    strings or lists), opts.wave_period, opts.linearisation; opts.wave_period_starts checked against the wave period's range."""
    fields = _option_fields(opts, "process_noise", NOISE_FIELDS, "not state fields with process noise")
    dist = _option_fields(opts, "disturbance", DISTURBANCE_FIELDS, "not velocity fields")
    wv = _option_fields(opts, "waves", DISTURBANCE_FIELDS, "not velocity fields")
    period = float(getattr(opts, "wave_period", WAVE_PERIOD) or WAVE_PERIOD)
    problem = FilterError(oe, process_noise=tuple(fields), disturbance=tuple(dist), waves=tuple(wv),
                          wave_period=period, linearisation=getattr(opts, "linearisation", "step") or "step")
    starts = wave_starts_of(opts)
    if starts and not wv:
        from jaxship.errors import ParameterError
        raise ParameterError("wave_period_starts (--wave-period-starts): needs wave states (--waves)")
    for p in starts:
        try:
            start_at_wave_period(problem, p)
        except ValueError as exc:
            from jaxship.errors import ParameterError
            raise ParameterError(f"--wave-period-starts: {exc}") from None
    return problem


def wave_starts_of(opts: Any) -> tuple[float, ...]:
    """opts.wave_period_starts (a comma string of seconds, or a sequence) as a tuple of floats."""
    spec = getattr(opts, "wave_period_starts", "") or ""
    items = [s.strip() for s in spec.split(",") if s.strip()] if isinstance(spec, str) else list(spec)
    try:
        return tuple(float(v) for v in items)
    except ValueError:
        from jaxship.errors import ParameterError
        raise ParameterError(f"wave_period_starts (--wave-period-starts) {spec!r}: comma list of periods in s") from None


def smoothed_path(report_path: str | os.PathLike) -> Path:
    """STEM_smoothed.csv beside the JSON report."""
    from pathlib import Path

    from identification.report import report_paths
    json_path, _ = report_paths(report_path)
    return Path(json_path).with_name(Path(json_path).stem + "_smoothed.csv")


def add_to_report(result: FitResult, ident: Any, rep: dict[str, Any],
                  report_path: str | os.PathLike | None = None) -> list[str]:
    """Put the process-noise estimates (rep["process_noise"]) and, with a report
    path, the RTS-smoothed states (STEM_smoothed.csv, rep["smoothed_states"])
    into a workflow report; returns the text lines."""
    problem = result.problem
    rep["process_noise"] = problem.process_noise_report(result.z, ident)
    rep["sigmas_used"] = {lg.name: s for lg, s in zip(problem.logs, problem.sigmas())}
    lines = report_lines(rep["process_noise"])
    if report_path:
        path = smoothed_csv(problem, result.z, smoothed_path(report_path))
        rep["smoothed_states"] = str(path)
        lines.append(f"  RTS-smoothed states with their sd: {path}")
    return lines
