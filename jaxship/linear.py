"""Linearisation: the 5-state sway-roll-yaw model of seed eq. 39-42.

    x_dot = A x + B u,   x = [v p r phi psi],   u = [delta]            (eq. 39)

SI units throughout: v m/s, p and r rad/s, phi and psi rad, delta rad (the
actual rudder angle; the steering machine is outside the 5-state model, as in
the seed). Signs: SNAME axes, positive rudder gives positive yaw rate,
positive phi is starboard side down. Surge u is held at the operating point
(the seed drops the surge equation: its coupling is small at straight running
and zero to first order there).

Two routes give A and B:

* ``method="jacobian"``: jax.jacfwd of ship.derivatives at any operating point
  (straight running at any speed, a steady turn, a heeled ship). Exact for
  every model; traces under jit, vmap and grad.
* ``method="analytic"``: A = M^-1 F, B = M^-1 G (eq. 40-42) assembled from the
  model's linear coefficients in the prime system, then scaled to SI:

      A_SI = (U/L) T A' T^-1,  B_SI = (U/L) T B',  T = diag(U, U/L, U/L, 1, 1)

  (prime time t' = t U / L). Valid at straight running (v = p = r = phi =
  delta = 0). For Son & Nomoto the rudder force is not linear in the
  coefficients; its linearisation about alpha_R = 0 is

      F_N ~ -C u_R0^2 delta - C u_R0 (gamma v' + c_Rr r'),
      C = 6.13 Lambda / (Lambda + 2.25) A_R / L^2,
      u_R0 = (1 - w_p) eps sqrt(1 + 8 k K_T(J0) / (pi J0^2)),  J0 = (1 - w_p) U / (n D)

  entering Y, K, N through (1 + a_H), -(1 + a_H) z_R and (x_R + a_H x_H).
  G uses the delta term. ``method="seed"`` is eq. 41 as printed: F has only
  the hull coefficients, so it leaves out the rudder's inflow (gamma v',
  c_Rr r') terms that the jacobian has; ``method="analytic"`` adds them and
  agrees with the jacobian to rounding. docs/linear.md gives the difference.

Coriolis signs follow Newton's law as resolved in the SR108 note: the sway
row carries -(m + m_x) u' r' on the right (Son & Nomoto), -m u' r' for eq. 32.
"""

from __future__ import annotations

import math
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxship.ship import Ship
from jaxship.state import Control, State, as_control, as_state

STATES = ("v", "p", "r", "phi", "psi")
STATE_UNITS = ("m/s", "rad/s", "rad/s", "rad", "rad")
INPUT = "delta"


class OperatingPoint(NamedTuple):
    """Where to linearise: a full State and the Control held there."""

    state: State
    control: Control


class Linearization(NamedTuple):
    """A (5x5), B (5x1) for x = [v p r phi psi], u = [delta], SI units.

    f0 is x_dot at the operating point (zero at an equilibrium). A pytree, so
    it passes through jit and vmap.
    """

    A: jnp.ndarray
    B: jnp.ndarray
    f0: jnp.ndarray
    operating_point: OperatingPoint


# --------------------------------------------------------------------------
# Operating points
# --------------------------------------------------------------------------

def operating_point(state, control=None) -> OperatingPoint:
    """An OperatingPoint from a state; the control defaults to holding the
    state's rudder and shaft (delta_c = delta, n_c = n), which is an equilibrium
    of the actuators."""
    s = as_state(state)
    c = Control(s.delta, s.n) if control is None else as_control(control)
    return OperatingPoint(s, c)


def _state(u, n, **fields):
    z = 0.0 * jnp.asarray(u, dtype=float)
    values = {k: z for k in State._fields}
    values.update(u=jnp.asarray(u, dtype=float) + z, n=jnp.asarray(n, dtype=float) + z)
    for k, v in fields.items():
        values[k] = jnp.asarray(v, dtype=float) + z
    return State(**values)


def straight_running(ship, n=None, speed=None, froude=None, u_guess=8.0, n_guess=80.0, iterations=40):
    """Straight running at delta = 0: give the shaft speed n (rpm) and get the
    steady speed, or give the speed (m/s) or Froude number and get the rpm that
    holds it. Newton on du/dt = 0; traceable. Returns an OperatingPoint.

    For a model whose lateral forces are odd in (v, r, p, phi, delta) (Son &
    Nomoto; a mirror-symmetric Blanke & Jensen set) this is an equilibrium.
    """
    given = [a is not None for a in (n, speed, froude)]
    if sum(given) != 1:
        raise ValueError("straight_running: give exactly one of n (rpm), speed (m/s), froude")
    if froude is not None:
        speed = froude * jnp.sqrt(ship.params["g"] * ship.params["L"])

    if n is not None:
        u, rpm = _speed_at_rpm(ship, jnp.asarray(n, dtype=float), jnp.asarray(u_guess, dtype=float), iterations)
    else:
        u, rpm = _rpm_at_speed(ship, jnp.asarray(speed, dtype=float),
                               jnp.asarray(n_guess, dtype=float) * speed / 8.0, iterations)
    return operating_point(_state(u, rpm))


def _udot(ship, u, rpm):
    s = _state(u, rpm)
    return ship.derivatives(s, Control(0.0 * s.u, s.n)).u


@partial(jax.jit, static_argnums=3)
def _speed_at_rpm(ship, n, u_guess, iterations):
    def newton(_, u):
        f, df = jax.jvp(lambda a: _udot(ship, a, n), (u,), (jnp.ones_like(u),))
        return jnp.maximum(u - f / df, 0.05)
    return jax.lax.fori_loop(0, iterations, newton, u_guess), n


@partial(jax.jit, static_argnums=3)
def _rpm_at_speed(ship, u, n_guess, iterations):
    def newton(_, rpm):
        f, df = jax.jvp(lambda a: _udot(ship, u, a), (rpm,), (jnp.ones_like(rpm),))
        return jnp.maximum(rpm - f / df, 1.0)
    return u, jax.lax.fori_loop(0, iterations, newton, n_guess)


_TURN_FIELDS = ("u", "v", "r", "phi")


def equilibrium(ship, guess: State, control=None, free=_TURN_FIELDS, iterations=30):
    """Newton solve of u_dot = v_dot = p_dot = r_dot = 0 over the `free` state
    fields (default u, v, r, phi; p = 0 is kinematically required), from
    `guess`, with delta = delta_c and n = n_c held. Traceable. Returns an
    OperatingPoint; check `residual(ship, op)` if convergence matters."""
    guess = as_state(guess)
    op0 = operating_point(guess, control)
    s0 = op0.state._replace(delta=op0.control.delta_c, n=op0.control.n_c)
    return OperatingPoint(_newton(ship, s0, op0.control, tuple(free), iterations), op0.control)


@partial(jax.jit, static_argnums=(3, 4))
def _newton(ship, s0, control, free, iterations):
    def accel(z):
        s = s0._replace(**{k: z[i] for i, k in enumerate(free)})
        d = ship.derivatives(s, control)
        return jnp.stack([d.u, d.v, d.p, d.r])

    z0 = jnp.stack([jnp.asarray(getattr(s0, k), dtype=float) for k in free])

    def step(_, z):
        J = jax.jacfwd(accel)(z)
        return z - jnp.linalg.lstsq(J, accel(z))[0]

    z = jax.lax.fori_loop(0, iterations, step, z0)
    return s0._replace(**{k: z[i] for i, k in enumerate(free)})


def residual(ship, op: OperatingPoint):
    """|[u_dot v_dot p_dot r_dot]| at an operating point (SI), 0 at an equilibrium."""
    d = ship.derivatives(op.state, op.control)
    return jnp.linalg.norm(jnp.stack([d.u, d.v, d.p, d.r]))


def steady_turn(ship, rudder, n, settle_time=1500.0, dt=0.5, u0=None):
    """The steady turn at rudder angle `rudder` (rad) and shaft speed n (rpm):
    simulated from straight running towards steady state (rk4, dt, settle_time),
    then refined by Newton (`equilibrium`). Returns an OperatingPoint."""
    from jaxship.simulate import simulate

    start = straight_running(ship, n=n) if u0 is None else operating_point(_state(u0, n))
    steps = int(round(settle_time / dt))
    c = Control(jnp.asarray(rudder, dtype=float), jnp.asarray(n, dtype=float))
    traj = simulate(ship, start.state, c, dt=dt, steps=steps)
    last = jax.tree.map(lambda a: a[-1], traj.state)
    guess = last._replace(p=0.0 * last.p, x=0.0 * last.x, y=0.0 * last.y, psi=0.0 * last.psi)
    return equilibrium(ship, guess, c)


# --------------------------------------------------------------------------
# A, B
# --------------------------------------------------------------------------

def _reduced(ship, op):
    s0, c0 = op.state, op.control

    def f(x5, delta):
        s = s0._replace(v=x5[0], p=x5[1], r=x5[2], phi=x5[3], psi=x5[4], delta=delta)
        d = ship.derivatives(s, c0)
        return jnp.stack([d.v, d.p, d.r, d.phi, d.psi])

    x5 = jnp.stack([jnp.asarray(getattr(s0, k), dtype=float) for k in STATES])
    return f, x5, jnp.asarray(s0.delta, dtype=float)


@jax.jit
def _jacobian(ship, op):
    f, x5, delta = _reduced(ship, op)
    A = jax.jacfwd(f, argnums=0)(x5, delta)
    B = jax.jacfwd(f, argnums=1)(x5, delta)[:, None]
    return A, B, f(x5, delta)


def linearize(ship, op: OperatingPoint | None = None, method="jacobian") -> Linearization:
    """A, B of eq. 39 at `op` (default: straight running at the ship's Froude
    number 0.2). method: "jacobian" (any point), "analytic" (eq. 40-42 with the
    linearised rudder, straight running), "seed" (eq. 41 as printed, hull
    coefficients only in F). See the module docstring."""
    if op is None:
        op = straight_running(ship, froude=0.2)
    if method == "jacobian":
        A, B, f0 = _jacobian(ship, op)
        return Linearization(A, B, f0, op)
    if method in ("analytic", "seed"):
        _check_straight(op)
        if ship.model.NAME not in _ANALYTIC:
            analytic_prime(ship, op)  # raises, naming the models that have one
        A, B = _analytic_si(ship, op, method == "analytic")
        return Linearization(A, B, jnp.zeros(5), op)
    raise ValueError(f"unknown linearisation method {method!r}; choose 'jacobian', 'analytic' or 'seed'")


@partial(jax.jit, static_argnums=2)
def _analytic_si(ship, op, include_rudder_inflow):
    M, F, G, U = _ANALYTIC[ship.model.NAME](ship.params, op, include_rudder_inflow)
    return prime_to_si(M, F, G, U, ship.params["L"])


def prime_to_si(M, F, G, U, L):
    """A, B in SI from the prime M (3x3, rows/cols v p r), F (3x5), G (3,)."""
    Minv_F = jnp.linalg.solve(M, F)
    Minv_G = jnp.linalg.solve(M, G)
    kin = jnp.array([[0.0, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0, 0.0]])
    A_p = jnp.concatenate([Minv_F, kin], axis=0)
    B_p = jnp.concatenate([Minv_G, jnp.zeros(2)])
    T = jnp.array([U, U / L, U / L, 1.0, 1.0])
    A = (U / L) * T[:, None] * A_p / T[None, :]
    B = ((U / L) * T * B_p)[:, None]
    return A, B


def _check_straight(op):
    s = op.state
    values = {k: getattr(s, k) for k in ("v", "p", "r", "phi", "delta")}
    if any(isinstance(v, jax.core.Tracer) for v in values.values()):
        return
    bad = {k: float(v) for k, v in values.items() if abs(float(v)) > 1e-12}
    if bad:
        raise ValueError(
            f"the analytic A, B of eq. 40-42 are for straight running (v = p = r = phi = delta = 0); "
            f"this operating point has {bad}. Use method='jacobian' for turns and heeled ships.")


def analytic_prime(ship, op, include_rudder_inflow=True):
    """Prime (M, F, G, U) of eq. 40-42 for the ship's model at straight running."""
    _check_straight(op)
    try:
        build = _ANALYTIC[ship.model.NAME]
    except KeyError:
        raise ValueError(f"no analytic A, B for model {ship.model.NAME!r}; "
                         f"analytic forms exist for {sorted(_ANALYTIC)}; use method='jacobian'") from None
    return build(ship.params, op, include_rudder_inflow)


def son_nomoto_rudder_derivatives(P, U, u_prime, v0, n_rpm):
    """Linearised rudder normal force of eq. 25-30 at straight running:
    (dF_N'/d delta, dF_N'/dv', dF_N'/dr') in the prime system."""
    lam = P["aspect_ratio"]
    C = 6.13 * lam / (lam + 2.25) * P["A_R"] / P["L"] ** 2
    u_P = u_prime * (1.0 - P["w_p"])
    J = u_P * U / (n_rpm / 60.0 * P["D"])
    K_T = P["K_T0"] + P["K_T1"] * J
    u_R = u_P * P["epsilon"] * jnp.sqrt(1.0 + 8.0 * P["k"] * K_T / (math.pi * J**2))
    gamma = jnp.where(v0 > 0, P["gamma_pos"], P["gamma_neg"])  # same branch as the model at v = 0
    return -C * u_R**2, -C * u_R * gamma, -C * u_R * P["c_Rr"]


def _son_nomoto(P, op, include_rudder_inflow):
    from jaxship.models.son_nomoto import mass_matrix

    s = op.state
    U = jnp.sqrt(s.u**2 + s.v**2)
    L = P["L"]
    u1 = s.u / U
    M = mass_matrix(P)[1:, 1:]
    W = 2.0 * P["g"] * P["nabla"] / (L**2 * U**2)
    dF_d, dF_v, dF_r = son_nomoto_rudder_derivatives(P, U, u1, s.v, s.n)
    k_rud = 0.0 if not include_rudder_inflow else 1.0
    arms = {"Y": 1.0 + P["a_H"], "K": -(1.0 + P["a_H"]) * P["z_R"], "N": P["x_R"] + P["a_H"] * P["x_H"]}

    def hull(prefix):
        a = arms[prefix]
        return jnp.stack([P[f"{prefix}_v"] + k_rud * a * dF_v, P[f"{prefix}_p"],
                          P[f"{prefix}_r"] + k_rud * a * dF_r, P[f"{prefix}_phi"], 0.0 * U])

    Y, K, N = hull("Y"), hull("K"), hull("N")
    F = jnp.stack([
        Y.at[2].add(-(P["m"] + P["m_x"]) * u1),
        K.at[2].add(P["m_x"] * P["l_x"] * u1).at[3].add(-W * P["GM"] / L),
        N - P["x_G"] * Y,
    ])
    G_Y = arms["Y"] * dF_d
    G = jnp.stack([G_Y, arms["K"] * dF_d, arms["N"] * dF_d - P["x_G"] * G_Y])
    return M, F, G, U


def _blanke_jensen(P, op, include_rudder_inflow):
    from jaxship.models import blanke_jensen

    return blanke_jensen.linear_prime(P, op.state)


_ANALYTIC = {"son_nomoto": _son_nomoto, "blanke_jensen": _blanke_jensen}


# --------------------------------------------------------------------------
# What a control engineer wants from A, B
# --------------------------------------------------------------------------

def eigenvalues(lin: Linearization):
    """Eigenvalues of A (1/s); one is 0 (heading is an integrator)."""
    return np.linalg.eigvals(np.asarray(lin.A))


class RollMode(NamedTuple):
    eigenvalue: complex
    natural_frequency: float   # rad/s
    damping_ratio: float
    period: float              # damped period, s


def roll_mode(lin: Linearization) -> RollMode | None:
    """The oscillatory mode (the complex pair with the largest imaginary part,
    which for a ship is roll): omega_n = |lambda|, zeta = -Re(lambda)/|lambda|.
    None if A has no complex pair (roll overdamped)."""
    ev = eigenvalues(lin)
    cplx = ev[np.abs(ev.imag) > 1e-12]
    if cplx.size == 0:
        return None
    lam = cplx[np.argmax(cplx.imag)]
    wn = float(abs(lam))
    return RollMode(complex(lam), wn, float(-lam.real / wn), float(2 * math.pi / abs(lam.imag)))


def _output_index(output):
    try:
        return STATES.index(output)
    except ValueError:
        raise ValueError(f"unknown output {output!r}; outputs: {list(STATES)}") from None


def _minimal(lin, output):
    """Drop psi (nothing depends on it) unless psi is the output."""
    A = np.asarray(lin.A, dtype=float)
    B = np.asarray(lin.B, dtype=float)
    i = _output_index(output)
    if output != "psi" and np.allclose(A[:, 4], 0.0):
        return A[:4, :4], B[:4], i
    return A, B, i


class TransferFunction(NamedTuple):
    """num(s) / den(s) (highest power first), output per rad of rudder."""

    num: np.ndarray
    den: np.ndarray
    zeros: np.ndarray
    poles: np.ndarray
    dc_gain: float

    def __call__(self, s):
        return np.polyval(self.num, s) / np.polyval(self.den, s)


def transfer_function(lin: Linearization, output="r") -> TransferFunction:
    """SISO transfer function rudder delta (rad) -> output (SI) of the linear
    model. num = det(sI - A + B C) - det(sI - A) (D = 0). For output 'phi' the
    zero in the right half plane is the non-minimum-phase roll response."""
    A, B, i = _minimal(lin, output)
    C = np.zeros((1, A.shape[0]))
    C[0, i] = 1.0
    den = np.real(np.poly(A))
    num = np.real(np.poly(A - B @ C)) - den
    num = num[1:]
    scale = max(np.max(np.abs(num)), 1e-300)
    first = np.argmax(np.abs(num) > 1e-10 * scale)
    num = num[first:]
    zeros = np.roots(num) if num.size > 1 else np.array([])
    poles = np.roots(den)
    dc = float(np.polyval(num, 0.0) / np.polyval(den, 0.0)) if abs(den[-1]) > 0 else float("inf")
    return TransferFunction(num, den, zeros, poles, dc)


def frequency_response(lin: Linearization, output, omega):
    """Complex C (j omega I - A)^-1 B for the output, omega in rad/s (jnp, differentiable)."""
    i = _output_index(output)
    A = jnp.asarray(lin.A)
    B = jnp.asarray(lin.B)[:, 0]
    n = A.shape[0]
    omega = jnp.asarray(omega, dtype=float)

    def one(w):
        return jnp.linalg.solve(1j * w * jnp.eye(n) - A, B.astype(complex))[i]

    return jax.vmap(one)(omega)


def step_response(lin: Linearization, output="r", duration=300.0, dt=0.5, amplitude=1.0):
    """(t, y): response of the output to a step of `amplitude` rad in delta at t = 0,
    from the operating point, exact for the linear model (zero-order hold)."""
    steps = int(round(duration / dt))
    y = _step(jnp.asarray(lin.A), jnp.asarray(lin.B), jnp.asarray(dt, dtype=float),
              jnp.asarray(amplitude, dtype=float), _output_index(output), steps)
    return jnp.arange(steps + 1) * dt, y


@partial(jax.jit, static_argnums=(4, 5))
def _step(A, B, dt, amplitude, i, steps):
    n = A.shape[0]
    aug = jnp.zeros((n + 1, n + 1), A.dtype).at[:n, :n].set(A).at[:n, n].set(B[:, 0])
    E = jax.scipy.linalg.expm(aug * dt)
    Ad, Bd = E[:n, :n], E[:n, n]

    def body(x, _):
        return Ad @ x + Bd * amplitude, x[i]

    x_end, ys = jax.lax.scan(body, jnp.zeros(n, A.dtype), None, length=steps)
    return jnp.concatenate([ys, x_end[i][None]])


class Nomoto(NamedTuple):
    """Nomoto models of rudder -> yaw rate, fitted to the linear step response.

    first order:  K / (1 + T s);  second order: K (1 + T3 s) / ((1 + T1 s)(1 + T2 s)).
    K in 1/s (yaw rate per rad of rudder), T's in s. rms_* are the fit residuals
    relative to the steady yaw rate. K_dc and T_equivalent come from the full
    transfer function: K_dc = G(0), T_equivalent = sum T_poles - sum T_zeros.
    """

    K1: float
    T: float
    K2: float
    T1: float
    T2: float
    T3: float
    rms_first: float
    rms_second: float
    K_dc: float
    T_equivalent: float


def _first_order(p, t):
    K, T = p
    return K * (1.0 - jnp.exp(-t / T))


def _second_order(p, t):
    K, T1, T2, T3 = p
    return K * (1.0 + (T3 - T1) / (T1 - T2) * jnp.exp(-t / T1) + (T2 - T3) / (T1 - T2) * jnp.exp(-t / T2))


@partial(jax.jit, static_argnums=0)
def _fit_jit(model, p0, t, y, scale):
    import optimistix as optx

    def res(p, _):
        return (model(p * scale, t) - y) / jnp.max(jnp.abs(y))

    solver = optx.LevenbergMarquardt(rtol=1e-12, atol=1e-14)
    sol = optx.least_squares(res, solver, p0 / scale, max_steps=500, throw=False)
    return sol.value * scale, jnp.sqrt(jnp.mean(res(sol.value, None) ** 2))


def _fit(model, p0, t, y, scale):
    p, rms = _fit_jit(model, p0, t, y, scale)
    return np.asarray(p), float(rms)


_NOMOTO_SAMPLES = 800


def nomoto(lin: Linearization, duration=None) -> Nomoto:
    """Fit Nomoto's first- and second-order models to the linear model's
    rudder -> yaw-rate step response over `duration` (default 6x the slowest
    time constant of the sway-yaw-roll poles, at least 120 s), 800 samples."""
    tf = transfer_function(lin, "r")
    poles = tf.poles[np.abs(tf.poles) > 1e-9]
    T_eq = float(np.real(np.sum(-1.0 / poles) - (np.sum(-1.0 / tf.zeros) if tf.zeros.size else 0.0)))
    if duration is None:
        duration = max(120.0, 6.0 * float(np.max(1.0 / np.abs(poles.real))))
    t, y = step_response(lin, "r", duration=duration, dt=duration / _NOMOTO_SAMPLES)
    K0 = tf.dc_gain
    T0 = T_eq if T_eq > 0 else duration / 6.0
    p1, rms1 = _fit(_first_order, jnp.array([K0, T0]), t, y, jnp.array([abs(K0), abs(T0)]))
    # Start the second-order fit from the sway-yaw model without roll, whose
    # transfer function has exactly Nomoto's second-order form.
    A = np.asarray(lin.A)[np.ix_([0, 2], [0, 2])]
    B = np.asarray(lin.B)[[0, 2]]
    den = np.real(np.poly(A))
    num = (np.real(np.poly(A - B @ np.array([[0.0, 1.0]]))) - den)[1:]
    Ts = np.sort(-1.0 / np.roots(den).real)[::-1]
    # (b1 s + b0) / (s^2 + a1 s + a0) = (b0/a0)(1 + (b1/b0) s) / (...)
    T3 = num[0] / num[1] if abs(num[1]) > 0 else 0.1 * T0
    K2 = num[1] / den[2] if abs(den[2]) > 0 else K0
    p0 = jnp.array([K2, Ts[0], Ts[1], T3])
    p2, rms2 = _fit(_second_order, p0, t, y, jnp.abs(p0) + 1e-3)
    K2, T1, T2, T3 = (float(v) for v in p2)
    if abs(T2) > abs(T1):
        T1, T2 = T2, T1
    return Nomoto(float(p1[0]), float(p1[1]), K2, T1, T2, T3, rms1, rms2, K0, T_eq)


# --------------------------------------------------------------------------
# A linear ship
# --------------------------------------------------------------------------

def linear_ship(lin: Linearization, base: Ship, name=None) -> Ship:
    """A Ship running the linear model (jaxship.models.linear) with this A, B
    about the operating point, and the base ship's steering machine, shaft,
    L and g. Simulate it with jaxship.simulate like any ship."""
    from jaxship.models import linear as linear_model

    A = np.asarray(lin.A, dtype=float)
    B = np.asarray(lin.B, dtype=float)
    f0 = np.asarray(lin.f0, dtype=float)
    s = lin.operating_point.state
    params, groups = {}, {}
    for a, i in enumerate(linear_model.ROWS):
        for b, j in enumerate(linear_model.COLUMNS):
            params[f"A_{i}_{j}"] = np.float64(A[a, b])
            groups[f"A_{i}_{j}"] = "linear"
        params[f"B_{i}"] = np.float64(B[a, 0])
        groups[f"B_{i}"] = "linear"
        params[f"{i}_dot0"] = np.float64(f0[a])
        groups[f"{i}_dot0"] = "operating_point"
    for k in ("v", "p", "r", "phi", "psi", "delta"):
        params[f"{k}0"] = np.float64(np.asarray(getattr(s, k)))
        groups[f"{k}0"] = "operating_point"
    for section in ("steering", "shaft"):
        for k in linear_model.PARAMETERS[section]:
            params[k] = np.float64(np.asarray(base.params[k]))
            groups[k] = section
    for k in ("L", "g"):
        params[k] = np.float64(np.asarray(base.params[k]))
        groups[k] = "particulars"
    meta = {"name": name or f"{base.name}-linear",
            "description": f"linear 5-state model of {base.name} (seed eq. 39) about u = {float(s.u):.4g} m/s"}
    return Ship(linear_model, params, groups, meta)
