"""The fast Son & Nomoto rollout: the readable model, transformed for speed.

This is the ONE place where the equations of jaxship.models.son_nomoto are
rewritten for throughput; tests/test_fast.py checks that it gives the same
trajectory as jaxship.simulate on the readable model (float64, ~1e-12
relative). Same Ship (params pytree), same State / Control / Trajectory, same
units and signs as jaxship.state. Change the physics in son_nomoto.py first,
then here, and run tests/test_fast.py.

The transformations (each exact in real arithmetic):

* Constants folded once per rollout, outside the scan (`fold`): the mass
  matrix (son_nomoto.mass_matrix, eq. 31) is inverted once, the surge row
  decouples, and the inverse, the -Y x_G row operation, the prime-to-SI scaling
  (U^2/L, U^2/L^2) and the hull coefficients are multiplied into one 3 x 15
  matrix acting on the monomials (v', r', p', phi, v'^3, ...). No linear solve
  in the step.
* The rudder inflow angle without atan and sin:
      (u_R^2 + v_R^2) sin(delta + atan(v_R/u_R)) = R (sin(delta) |u_R| + cos(delta) v_R sgn(u_R)),
  R = sqrt(u_R^2 + v_R^2).
* sin/cos(delta) are shared by the rudder force and its X/Y components;
  cos(phi) by the kinematics; U^2 = u^2 + v^2 replaces U/U' round trips; the
  thrust is written without 1/U^2 (the U^2 scaling cancels it); J and 1/J come
  from one division.
* sin and cos by `sincos` (Cody-Waite reduction + fdlibm polynomials): XLA's
  CPU sin/cos are scalar library calls, ~10 ns per float64 element, and were
  about 40% of the batched step; the polynomial vectorises (within 1 ulp).
* Batch-last structure of arrays: every state component is an array of shape
  (B,) (or any shape; all code is elementwise and broadcasts), so a batch of
  ships is one wide vector loop, not B small ones. Batches of parameters go
  through jax.vmap (each sample's folded constants are then vectors too).
* The scan carries the state stacked as one (10, ...) array and each RK4
  stage's derivative is stacked into one array: the stage arithmetic is one
  kernel instead of ten, and at B = 1 a step is about 62 kernels, not 127.
* The scan body is wrapped in jax.checkpoint, so reverse mode stores only the
  carry per step and recomputes the step in the backward pass.
* simulate(..., adjoint="parallel"): a reverse-mode rule that linearises all
  steps as one batch (see _rows_parallel_adjoint), about 2x the forward
  rollout instead of about 10x through the scan.

What is NOT shared: trigonometry across the four RK4 stages (each stage
evaluates at a different state, so sharing would change the result).

Only the Son & Nomoto model (NAME == "son_nomoto") is supported; other models
raise a ValueError naming the model and pointing to jaxship.simulate.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxship.integrate import get_stepper
from jaxship.models import son_nomoto
from jaxship.state import Control, State, Trajectory, as_state

_LATERAL = ("v", "r", "p", "phi", "vvv", "rrr", "vvr", "vrr", "vvphi", "vphiphi", "rrphi", "rphiphi")


class Folded(NamedTuple):
    """Constants of one ship, folded from its params (a pytree of scalars)."""

    L: jnp.ndarray
    surge: jnp.ndarray      # (6,) u_dot = U^2 (a . [u'^2, v'r', v'^2, r'^2, phi^2, F_N sd]) / 1 + a_T K_T n|n|
    a_T: jnp.ndarray        # thrust coefficient, n in rpm
    lat: jnp.ndarray        # (3, 15) rows v_dot, p_dot, r_dot on the lateral monomials (times U^2)
    lat_phi: jnp.ndarray    # (3,) restoring term, times phi (no U^2)
    gamma_pos: jnp.ndarray
    gamma_neg: jnp.ndarray
    c_Rr: jnp.ndarray
    c_Rrrr: jnp.ndarray
    c_Rrrv: jnp.ndarray
    one_minus_wp: jnp.ndarray
    tau: jnp.ndarray
    x_p: jnp.ndarray
    c_pv: jnp.ndarray
    c_pr: jnp.ndarray
    K_T0: jnp.ndarray
    K_T1: jnp.ndarray
    j_scale: jnp.ndarray    # J = j_scale u_P U / n  (n in rpm)
    ur_coeff: jnp.ndarray   # u_R = u_P eps sqrt(1 + ur_coeff K_T / J^2)
    epsilon: jnp.ndarray
    rudder_force: jnp.ndarray  # F_N = rudder_force R (sd |u_R| + cd v_R sgn u_R)
    delta_max: jnp.ndarray
    delta_dot_max: jnp.ndarray
    inv_T_rudder: jnp.ndarray
    n_max: jnp.ndarray
    inv_T_m_coeff: jnp.ndarray  # per rps
    inv_T_m_low: jnp.ndarray
    n_low_rpm: jnp.ndarray


def _check_model(ship):
    if getattr(ship.model, "NAME", None) != son_nomoto.NAME:
        raise ValueError(
            f"jaxship.fast implements the {son_nomoto.NAME!r} model only; ship {ship.name!r} uses "
            f"{getattr(ship.model, 'NAME', ship.model)!r}. Use jaxship.simulate for it.")


def _inv3(A):
    """Inverse of a 3x3 matrix by its adjugate: no LU, cheap to compile and differentiate."""
    (a, b, c), (d, e, f), (g, h, i) = [[A[r, k] for k in range(3)] for r in range(3)]
    cof = jnp.array([[e * i - f * h, c * h - b * i, b * f - c * e],
                     [f * g - d * i, a * i - c * g, c * d - a * f],
                     [d * h - e * g, b * g - a * h, a * e - b * d]])
    return cof / (a * cof[0, 0] + b * cof[1, 0] + c * cof[2, 0])


def fold(P) -> Folded:
    """Fold a Son & Nomoto params dict into the constants the fast step uses."""
    L = P["L"]
    M = son_nomoto.mass_matrix(P)
    m00 = M[0, 0]
    lat_inv = _inv3(M[1:, 1:])  # eq. 31: surge decouples from (sway, roll, yaw)
    # rows of tau_lat = [Y - (m+m_x) u'r', K + m_x l_x u'r' - W GM' phi, N - Y x_G]
    row_op = jnp.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-P["x_G"], 0.0, 1.0]])
    si = jnp.stack([1.0 / L, 1.0 / L**2, 1.0 / L**2])[:, None]
    G = si * (lat_inv @ row_op)  # (3, 3): [Y, K, N] -> SI accelerations / U^2
    C = jnp.array([[P[f"{side}_{name}"] for name in _LATERAL] for side in "YKN"])  # (3, 12)
    rud = jnp.stack([1.0 + P["a_H"], -(1.0 + P["a_H"]) * P["z_R"], P["x_R"] + P["a_H"] * P["x_H"]])
    coriolis = jnp.stack([-(P["m"] + P["m_x"]), P["m_x"] * P["l_x"], 0.0 * L])  # times u'r'
    lat = jnp.concatenate([G @ C, (G @ rud)[:, None], (si * (lat_inv @ coriolis[:, None]))], axis=1)
    # W' GM' phi with W' = 2 g nabla / (L^2 U^2): times U^2 it is U-free
    lat_phi = si[:, 0] * lat_inv[:, 1] * (-(2.0 * P["g"] * P["nabla"] / L**2) * (P["GM"] / L))
    scale_u = 1.0 / (m00 * L)
    surge = scale_u * jnp.stack([P["X_uu"], P["X_vr"] + P["m"] + P["m_y"], P["X_vv"], P["X_rr"],
                                 P["X_phiphi"], P["c_RX"]])
    a_T = scale_u * (1.0 - P["t"]) * 2.0 * P["D"] ** 4 / L**2 / 3600.0
    lam = P["aspect_ratio"]
    return Folded(
        L=L, surge=surge, a_T=a_T, lat=lat, lat_phi=lat_phi,
        gamma_pos=P["gamma_pos"], gamma_neg=P["gamma_neg"],
        c_Rr=P["c_Rr"], c_Rrrr=P["c_Rrrr"], c_Rrrv=P["c_Rrrv"],
        one_minus_wp=1.0 - P["w_p"], tau=P["tau"], x_p=P["x_p"], c_pv=P["c_pv"], c_pr=P["c_pr"],
        K_T0=P["K_T0"], K_T1=P["K_T1"], j_scale=60.0 / P["D"],
        ur_coeff=8.0 * P["k"] / math.pi, epsilon=P["epsilon"],
        rudder_force=-(6.13 * lam / (lam + 2.25)) * (P["A_R"] / L**2),
        delta_max=P["delta_max"], delta_dot_max=P["delta_dot_max"], inv_T_rudder=1.0 / P["T_rudder"],
        n_max=P["n_max"], inv_T_m_coeff=1.0 / (60.0 * P["T_m_coeff"]), inv_T_m_low=1.0 / P["T_m_low"],
        n_low_rpm=60.0 * P["n_low"],
    )

# sin and cos for the trig of the step: XLA's CPU sin/cos are scalar library
# calls (about 10 ns per float64 element here, 60 multiplies); this is Cody-Waite
# reduction by pi/2 and fdlibm's kernel polynomials, all elementwise arithmetic
# that vectorises (within 1 ulp of numpy's sin/cos; for |x| < 1e5 rad in float64,
# |x| < 1e3 in float32, far beyond any heading or rudder angle of a trial).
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


def sincos(x):
    """(sin x, cos x), elementwise, from one range reduction."""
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



def derivatives(F: Folded, s: State, c: Control) -> State:
    """dx/dt of the Son & Nomoto model + kinematics + actuators, elementwise."""
    U2 = s.u * s.u + s.v * s.v
    inv_U = jax.lax.rsqrt(U2)
    U = U2 * inv_U
    u = s.u * inv_U
    v = s.v * inv_U
    r = s.r * (F.L * inv_U)
    p = s.p * (F.L * inv_U)
    phi = s.phi
    sd, cd = sincos(s.delta)

    # rudder and propeller (eq. 25-30)
    gamma = jnp.where(v > 0, F.gamma_pos, F.gamma_neg)
    r2 = r * r
    v_R = gamma * v + F.c_Rr * r + F.c_Rrrr * r2 * r + F.c_Rrrv * r2 * v
    vxr = v + F.x_p * r
    u_P = u * (F.one_minus_wp + F.tau * (vxr * vxr + F.c_pv * v + F.c_pr * r))
    a = F.j_scale * u_P * U                   # J = a / n
    inv_an = 1.0 / (a * s.n)
    J = a * a * inv_an
    inv_J = s.n * s.n * inv_an
    K_T = F.K_T0 + F.K_T1 * J
    u_R = u_P * F.epsilon * jnp.sqrt(1.0 + F.ur_coeff * K_T * inv_J * inv_J)
    R = jnp.sqrt(u_R * u_R + v_R * v_R)
    v_R_signed = jnp.where(u_R < 0, -v_R, v_R)
    F_N = F.rudder_force * R * (sd * jnp.abs(u_R) + cd * v_R_signed)
    FNc = F_N * cd

    # body accelerations (eq. 20-24, 31) through the folded inverse mass matrix
    v2 = v * v
    phi2 = phi * phi
    vr = v * r
    a_s = F.surge
    u_dot = (U2 * (a_s[0] * u * u + a_s[1] * vr + a_s[2] * v2 + a_s[3] * r2 + a_s[4] * phi2 + a_s[5] * F_N * sd)
             + F.a_T * K_T * s.n * jnp.abs(s.n))
    mono = (v, r, p, phi, v2 * v, r2 * r, v2 * r, v * r2, v2 * phi, v * phi2, r2 * phi, r * phi2, FNc, u * r)
    lat = F.lat
    v_dot, p_dot, r_dot = (U2 * sum(lat[i, j] * mono[j] for j in range(len(mono))) + F.lat_phi[i] * phi
                           for i in range(3))

    # kinematics (4 DOF)
    cphi = sincos(phi)[1]
    spsi, cpsi = sincos(s.psi)
    vc = s.v * cphi
    # actuators (jaxship.actuators, with the divisions folded)
    commanded = jnp.clip(c.delta_c, -F.delta_max, F.delta_max)
    delta_dot = jnp.clip((commanded - s.delta) * F.inv_T_rudder, -F.delta_dot_max, F.delta_dot_max)
    n_cmd = jnp.clip(c.n_c, -F.n_max, F.n_max)
    rate = jnp.where(s.n > F.n_low_rpm, s.n * F.inv_T_m_coeff, F.inv_T_m_low)
    n_dot = (n_cmd - s.n) * rate
    return State(u=u_dot, v=v_dot, r=r_dot, x=s.u * cpsi - vc * spsi, y=s.u * spsi + vc * cpsi,
                 psi=s.r * cphi, p=p_dot, phi=s.p, delta=delta_dot, n=n_dot)


def rk4_stage_loop(f, x, c, dt):
    """The classical RK4 step of jaxship.integrate.rk4_step, with its four
    stages as a 4-iteration loop. Same arithmetic in the same order (bit for
    bit, given the same f). With the per-field state it stopped XLA's CPU
    fusion from recomputing each stage inside the next; with the stacked state
    (the default) inline stages are faster (B = 1: 12.8 vs 15.4 ms per 6000
    steps; B = 10^4: 4.9 vs 1.7 M ship-steps/s, float64), so it is optional."""
    offsets = jnp.stack([0.0 * dt, dt / 2, dt / 2, dt])   # stage s evaluates at x + offsets[s] k_(s-1)
    weights = jnp.array([0.0, 1.0, 2.0, 2.0], dtype=dt.dtype)  # k_(s-1) enters the sum at stage s

    def stage(s, carry):
        acc, k = carry
        acc = jax.tree.map(lambda a, ki: a + weights[s] * ki, acc, k)
        xs = jax.tree.map(lambda xi, ki: xi + offsets[s] * ki, x, k)
        return acc, f(xs, c)

    zeros = jax.tree.map(jnp.zeros_like, x)
    acc, k4 = jax.lax.fori_loop(0, 4, stage, (zeros, zeros))
    return jax.tree.map(lambda xi, a, d: xi + dt / 6 * (a + d), x, acc, k4)


def _stepper(method, stage_loop):
    return rk4_stage_loop if (method == "rk4" and stage_loop) else get_stepper(method)


def _as_float_state(x0):
    x0 = as_state(x0)
    dtype = jnp.result_type(float)
    fields = [jnp.asarray(f, dtype=dtype) for f in x0]
    shape = jnp.broadcast_shapes(*(f.shape for f in fields))
    return State(*(jnp.broadcast_to(f, shape) for f in fields))


def rollout(ship, x0, controls, dt=0.1, steps=6000, method="rk4", observe=None, unroll=1,
            controller_state=(), stage_loop=False, checkpoint=True):
    """Run `steps` steps; return (final State, stacked observe(state, control) or None).

    x0: a State whose fields have any (broadcastable) shape, e.g. (B,) for a
    batch. controls: a Control of scalars or per-ship arrays (held constant,
    no series is built), a Control of arrays over time with time first
    (steps or steps + 1 samples, optional trailing batch axes), or a
    controller (t, state, cstate) -> (Control, cstate) as in jaxship.simulate.
    A control field is a series when it has more axes than the state: for a
    batch of shape (B,), a series shared by all ships is (steps, 1) or
    (steps, B), and a field of shape (B,) is held constant per ship.
    observe(state, control) is recorded BEFORE each step (steps samples, time
    first); None records nothing, which is what throughput and Monte-Carlo of
    final states want. stage_loop=True runs the RK4 stages as a 4-iteration loop (rk4_stage_loop; slower with the stacked state).
    checkpoint=True wraps the scan body in jax.checkpoint (reverse mode then
    stores one carry per step and recomputes the step).
    Returns (x_end, observations, final controller state).
    """
    _check_model(ship)
    x0 = _as_float_state(x0)
    dtype = x0.u.dtype
    F = jax.tree.map(lambda a: jnp.asarray(a, dtype=dtype), fold(ship.params))
    step = _stepper(method, stage_loop)
    dt = jnp.asarray(dt, dtype=dtype)

    def f(v, c):   # on the stacked state: one (10, ...) array in, one out
        return jnp.stack(list(derivatives(F, State(*v), c)))

    v0 = jnp.stack(list(x0))
    steps = int(steps)
    remat = (lambda f: jax.checkpoint(f, prevent_cse=False)) if checkpoint else (lambda f: f)
    if callable(controls):
        def body(carry, k):
            v, cs = carry
            x = State(*v)
            c, cs = controls(k * dt, x, cs)
            c = Control(*(jnp.asarray(a, dtype=dtype) for a in c))
            y = None if observe is None else observe(x, c)
            return (step(f, v, c, dt), cs), y

        (v_end, cs_end), ys = jax.lax.scan(remat(body), (v0, controller_state),
                                           jnp.arange(steps), unroll=unroll)
        return State(*v_end), ys, cs_end

    c = controls if isinstance(controls, Control) else Control.from_vector(jnp.asarray(controls))
    c = Control(*(jnp.asarray(a, dtype=dtype) for a in c))
    if c.delta_c.ndim <= x0.u.ndim and c.n_c.ndim <= x0.u.ndim:   # held constant
        def body(v, _):
            y = None if observe is None else observe(State(*v), c)
            return step(f, v, c, dt), y

        v_end, ys = jax.lax.scan(remat(body), v0, None, length=steps, unroll=unroll)
        return State(*v_end), ys, ()

    # a field with no more axes than the state is held constant; the other is a series, time first
    c = Control(*(a if a.ndim > x0.u.ndim else jnp.broadcast_to(a, (steps,) + a.shape) for a in c))
    for name, a in zip(Control._fields, c):
        if a.shape[0] not in (steps, steps + 1):
            raise ValueError(f"control {name} must have {steps} or {steps + 1} samples over time "
                             f"(time first), got shape {a.shape}")
    c = jax.tree.map(lambda a: a[:steps], c)

    def body(v, ck):
        y = None if observe is None else observe(State(*v), ck)
        return step(f, v, ck, dt), y

    v_end, ys = jax.lax.scan(remat(body), v0, c, unroll=unroll)
    return State(*v_end), ys, ()


# Optional cache blocking (lax.map over blocks of ships). Off by default: at
# B = 10^5 it measured slower than one wide loop (6.1 vs 3.1 M ship-steps per
# CPU-second in float32, 2.7 vs 2.2 in float64, blocks of 8192, 1 device, 20 steps).
BLOCK = None


def final_state(ship, x0, controls, dt=0.1, steps=6000, method="rk4", unroll=1, controller_state=(),
                stage_loop=False, block=BLOCK):
    """The state after `steps` steps; nothing else is stored.

    A 1-D batch larger than `block`, with controls of scalars or per-ship
    arrays (held constant), runs in about-equal blocks of at most `block`
    ships (padded with copies of the first ship, then cut); None turns that off.
    """
    x0 = _as_float_state(x0)
    c = controls
    held = not callable(c) and isinstance(c, Control) and all(jnp.ndim(a) <= 1 for a in c)
    B = x0.u.shape[0] if x0.u.ndim == 1 else 0
    if block and held and B > block:
        nb = -(-B // block)
        size = -(-B // nb)
        pad = nb * size - B
        c = Control(*(jnp.broadcast_to(jnp.asarray(a, x0.u.dtype), (B,)) for a in c))

        def split(a):
            return jnp.concatenate([a, jnp.broadcast_to(a[:1], (pad,))]).reshape(nb, size)

        blocks = jax.lax.map(lambda xc: rollout(ship, xc[0], xc[1], dt, steps, method, None, unroll, (),
                                                stage_loop)[0],
                             (jax.tree.map(split, x0), jax.tree.map(split, c)))
        return jax.tree.map(lambda a: a.reshape(nb * size)[:B], blocks)
    return rollout(ship, x0, controls, dt, steps, method, None, unroll, controller_state, stage_loop)[0]


def _stacked_step(ship, dt, method, dtype):
    """step(params, v, c): one step of the stacked state v (10, ...) with params folded inside."""
    stepper = get_stepper(method)

    def step(params, v, c):
        F = jax.tree.map(lambda a: jnp.asarray(a, dtype=dtype), fold(params))
        return stepper(lambda w, cc: jnp.stack(list(derivatives(F, State(*w), cc))), v, c, dt)
    return step


def _rows_parallel_adjoint(ship, v0, cs, dt, steps, method):
    """The stacked states (steps + 1, 10, ...) of a rollout under given controls
    cs (Control of (steps, ...) series), with a reverse-mode rule that
    linearises all steps at once ("parallel-in-time linearisation"):

    1. the forward pass stores the states x_k (it has to, for the trajectory);
    2. the step Jacobians J_k = d x_(k+1) / d x_k of all steps come from 10 JVPs
       of ONE step evaluated on all `steps` states as a batch (batch-last,
       elementwise: the wide, vectorised case, not 6000 tiny sequential ones);
    3. the adjoint recursion lambda_k = g_k + J_k^T lambda_(k+1) is the only
       sequential part: a 10x10 matrix-vector product per step;
    4. the parameter and control cotangents are one batched VJP of the step on
       all states with cotangents lambda_(k+1) (the batch sum over k is the
       sum over time of the adjoint formula).

    Mathematically the same gradient as reverse mode through the scan (rounding
    differs); it does not support forward mode (it is a custom_vjp).
    """
    dtype = v0.dtype
    step = _stacked_step(ship, dt, method, dtype)
    batch = v0.shape[1:]

    def run(params, v0, cs):
        def body(v, c):
            return step(params, v, c), v
        v_end, ys = jax.lax.scan(body, v0, cs)
        return jnp.concatenate([ys, v_end[None]])

    def flat(rows):   # (steps, 10, *batch) -> (10, steps * prod(batch)): time and ships as one batch
        return jnp.moveaxis(rows, 1, 0).reshape(10, -1)

    def fwd(params, v0, cs):
        rows = run(params, v0, cs)
        return rows, (params, rows, cs)

    def bwd(res, g):
        params, rows, cs = res
        V = flat(rows[:-1])
        C = Control(*(a.reshape(-1) for a in cs))

        def jvp_dir(e):
            t = jnp.broadcast_to(e[:, None], V.shape)
            return jax.jvp(lambda w: step(params, w, C), (V,), (t,))[1]
        # Jt[k, j, i] = d x_(k+1)[i] / d x_k[j]  (rows j of J_k^T)
        Jt = jax.vmap(jvp_dir)(jnp.eye(10, dtype=dtype)).reshape((10, 10, steps) + batch)
        Jt = jnp.moveaxis(Jt, 2, 0)

        def back(lam, xs):
            Jk_t, gk = xs
            return gk + jnp.sum(Jk_t * lam[None], axis=1), lam
        lam0, lam_next = jax.lax.scan(back, g[-1], (Jt, g[:-1]), reverse=True)
        _, vjp = jax.vjp(lambda P, c: step(P, V, c), params, C)
        g_params, g_c = vjp(flat(lam_next))
        g_cs = Control(*(a.reshape((steps,) + batch) for a in g_c))
        return g_params, lam0, g_cs

    run_ad = jax.custom_vjp(run)
    run_ad.defvjp(fwd, bwd)
    return run_ad(ship.params, v0, cs)


def _scan_rows(ship, x0, controls, dt, steps, method, unroll, controller_state, stage_loop):
    """simulate's rollout through the scan: (x_end, state rows (steps, 10, ...), c_end, c_hist)."""
    batch, shape, dtype, n_state = x0.u.ndim, x0.u.shape, x0.u.dtype, len(x0)
    if callable(controls):
        def observe(x, c):
            return jnp.stack(list(x) + [jnp.broadcast_to(jnp.asarray(a, dtype), shape) for a in c])
    else:
        def observe(x, c):
            return jnp.stack(list(x))
    x_end, rows, cs_end = rollout(ship, x0, controls, dt, steps, method, observe, unroll, controller_state,
                                  stage_loop)
    if callable(controls):
        c_end, _ = controls(steps * jnp.asarray(dt, dtype), x_end, cs_end)
        c_end = Control(*(jnp.broadcast_to(jnp.asarray(a, dtype=dtype), shape) for a in c_end))
        c_hist = Control(*(rows[:, n_state + i] for i in range(len(Control._fields))))
    else:
        given = controls if isinstance(controls, Control) else Control.from_vector(jnp.asarray(controls))
        given = Control(*(jnp.asarray(a, dtype=dtype) for a in given))
        c_end = Control(*(a[-1] if a.ndim > batch else a for a in given))
        c_hist = Control(*(a[:steps] if a.ndim > batch else a for a in given))
    return x_end, rows, c_end, c_hist


def simulate(ship, x0, controls, dt=0.1, steps=6000, method="rk4", unroll=1, controller_state=(),
             stage_loop=False, adjoint="scan"):
    """Same contract and result as jaxship.simulate (a Trajectory of steps + 1
    samples, leading batch axes before time), without the finiteness check.

    Each step records one stacked state row (one buffer write per step, not
    one per field); given controls are not recorded but rebuilt from the input.

    adjoint: how reverse mode (jax.grad) differentiates the rollout. "scan"
    (default): JAX's own, through the checkpointed scan; supports every mode
    (jvp, jacfwd, grad, hessians). "parallel": _rows_parallel_adjoint, a
    custom reverse rule that linearises all steps as one batch (given
    controls only, not a controller; reverse mode only).
    """
    x0 = _as_float_state(x0)
    steps = int(steps)
    batch = x0.u.ndim
    shape = x0.u.shape
    dtype = x0.u.dtype
    if adjoint not in ("scan", "parallel"):
        raise ValueError(f"adjoint must be 'scan' or 'parallel', got {adjoint!r}")
    if adjoint == "parallel":
        if callable(controls):
            raise ValueError("adjoint='parallel' needs given controls (held or series), not a controller; "
                             "use adjoint='scan'")
        _check_model(ship)
        given = controls if isinstance(controls, Control) else Control.from_vector(jnp.asarray(controls))
        given = Control(*(jnp.asarray(a, dtype=dtype) for a in given))
        for name, a in zip(Control._fields, given):
            if a.ndim > batch and a.shape[0] not in (steps, steps + 1):
                raise ValueError(f"control {name} must have {steps} or {steps + 1} samples over time "
                                 f"(time first), got shape {a.shape}")
        cs = Control(*(jnp.broadcast_to(a[:steps] if a.ndim > batch else a, (steps,) + shape) for a in given))
        rows = _rows_parallel_adjoint(ship, jnp.stack(list(x0)), cs, jnp.asarray(dt, dtype), steps, method)
        x_end = State(*rows[-1])
        rows = rows[:-1]
        c_end = Control(*(a[-1] if a.ndim > batch else a for a in given))
        c_hist = Control(*(a[:steps] if a.ndim > batch else a for a in given))
    else:
        x_end, rows, c_end, c_hist = _scan_rows(ship, x0, controls, dt, steps, method, unroll, controller_state,
                                                stage_loop)

    def join(h, e):
        h = jnp.broadcast_to(h, (steps,) + shape)
        full = jnp.concatenate([h, jnp.broadcast_to(e, shape)[None]])
        return jnp.moveaxis(full, 0, -1) if batch else full

    states = State(*(join(rows[:, i], e) for i, e in enumerate(x_end)))
    control = jax.tree.map(join, c_hist, c_end)
    t = jnp.arange(steps + 1) * jnp.asarray(dt, dtype)
    return Trajectory(t=t, state=states, control=control)


__all__ = ["Folded", "fold", "derivatives", "rk4_stage_loop", "rollout", "final_state", "simulate"]
