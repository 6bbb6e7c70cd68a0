"""Son & Nomoto (1981) 4-DOF model of the SR108 high-speed container ship.

Sources: E. Lopez, F. J. Velasco, E. Moyano, T. M. Rueda, "Mathematical models
of ships for manoeuvring simulation and control", Journal of Maritime Research
1(2), 2004 ("the paper"): eq. 20-31, Tables 2-3. Its tables' damaged labels and
values are read against K. Son, K. Nomoto, "On the coupled motion of steering
and rolling of a high speed container ship", J. Soc. Naval Arch. Japan 150
(1981; in English in Naval Architecture and Ocean Engineering 20:73-83, 1982)
and container.m of T. I. Fossen's Marine Systems Simulator (MSS,
github.com/cybergalactic/MSS), the reference implementation with the same
equations (the corrections are listed in jaxship/ships/sr108.toml and the README).

State  [u v r x y psi p phi delta n]: m/s, m/s, rad/s, m, m, rad, rad/s, rad,
       rad, rpm (see jaxship.state). Control [delta_c (rad), n_c (rpm)].
Signs: SNAME axes (x fwd, y stbd, z down). Positive rudder gives positive yaw
       rate (turn to starboard); roll positive starboard down.

Everything below is in the prime system of jaxship.prime, with L and the
instantaneous U = sqrt(u^2 + v^2): u' = u/U, v' = v/U, r' = rL/U, p' = pL/U.

Equations of motion (eq. 20, eq. 31 with the sway row ordered as container.m
has it), nu' = [u' v' p' r']:

    [[m+m_x, 0,        0,         0       ],      [X + (m+m_y) v'r'                    ]
     [0,     m+m_y,   -m_y l_y,   m_y a_y ],  nu'_dot = [Y - (m+m_x) u'r'          ]
     [0,    -m_y l_y,  I_x+J_x,   0       ],      [K + m_x l_x u'r' - W' GM' phi       ]
     [0,     m_y a_y,  0,         I_z+J_z ]]      [N - Y x_G                           ]

    W' = rho g nabla / (rho/2 L^2 U^2), GM' = GM / L.

Hydrodynamic forces (eq. 21-24):

    X = X_uu u'^2 + (1-t) T' + X_vr v'r' + X_vv v'^2 + X_rr r'^2 + X_phiphi phi^2
        + c_RX F_N sin(delta)
    Y = Y_v v' + Y_r r' + Y_p p' + Y_phi phi + Y_vvv v'^3 + Y_rrr r'^3 + Y_vvr v'^2 r'
        + Y_vrr v' r'^2 + Y_vvphi v'^2 phi + Y_vphiphi v' phi^2 + Y_rrphi r'^2 phi
        + Y_rphiphi r' phi^2 + (1 + a_H) F_N cos(delta)
    K = (same terms with K_...) - (1 + a_H) z_R F_N cos(delta)
    N = (same terms with N_...) + (x_R + a_H x_H) F_N cos(delta)

Rudder (eq. 25-30), n in rps:

    F_N   = -(6.13 Lambda / (Lambda + 2.25)) (A_R / L^2) (u_R^2 + v_R^2) sin(alpha_R)
    alpha_R = delta + atan(v_R / u_R)
    v_R   = gamma v' + c_Rr r' + c_Rrrr r'^3 + c_Rrrv r'^2 v'
            (gamma = gamma_pos for v > 0, gamma_neg for v <= 0; Table 3 b)
    u_R   = u_P epsilon sqrt(1 + 8 k K_T / (pi J^2))
    u_P   = u' [(1 - w_p) + tau ((v' + x_p r')^2 + c_pv v' + c_pr r')]
    J     = u_P U / (n D),  K_T = K_T0 + K_T1 J
    T'    = rho D^4 K_T n|n| / (rho/2 L^2 U^2)

The model is singular at U = 0 and at n = 0 (J = u_P U / (n D)).

Hooks of the model contract (jaxship.models): body_accelerations (the readable
equations above), validate_state, FAST (the same equations with constants
folded once per rollout and the rudder inflow without atan; checked against
body_accelerations by tests/test_backends.py), linear_prime (eq. 40-42 with
the linearised rudder), inverse_mass_si (the mass matrix for external loads),
IDENTIFICATION (default free set, exact products), MANOEUVRE_HINTS,
ASTERN_REASON; the actuators' SHARED_SECTIONS.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxship import prime
from jaxship.numerics import pairwise_sum
from jaxship.models import SHARED_SECTIONS, FastForm, IdentificationHints, Redundancy, prime_inverse_mass_si

from typing import TYPE_CHECKING

if TYPE_CHECKING:   # annotations only
    from collections.abc import Callable
    from collections.abc import Mapping
    from jax import Array
    from jax.typing import ArrayLike
    from jaxship.state import State
    from typing import Any

NAME = "son_nomoto"
ASTERN_REASON = ("the {model} model has no astern thrust: the advance ratio J = u_P U/(n D) is "
                 "singular at n = 0 and K_T and the rudder inflow are only valid ahead (n > 0), "
                 "so a stopping or crash-stop trial cannot be simulated with it")

# Parameter names by ship-file section. Every one is a differentiable leaf.
PARAMETERS = {
    "particulars": ("L", "rho", "g", "nabla", "GM"),
    "mass": ("m", "m_x", "m_y", "I_x", "J_x", "I_z", "J_z", "alpha_y", "l_x", "l_y", "x_G"),
    "hull": (
        "X_uu", "X_vr", "X_vv", "X_rr", "X_phiphi",
        "Y_v", "Y_r", "Y_p", "Y_phi", "Y_vvv", "Y_rrr", "Y_vvr", "Y_vrr",
        "Y_vvphi", "Y_vphiphi", "Y_rrphi", "Y_rphiphi",
        "N_v", "N_r", "N_p", "N_phi", "N_vvv", "N_rrr", "N_vvr", "N_vrr",
        "N_vvphi", "N_vphiphi", "N_rrphi", "N_rphiphi",
    ),
    "roll": (
        "K_v", "K_r", "K_p", "K_phi", "K_vvv", "K_rrr", "K_vvr", "K_vrr",
        "K_vvphi", "K_vphiphi", "K_rrphi", "K_rphiphi",
    ),
    "rudder": (
        "A_R", "aspect_ratio", "c_RX", "a_H", "x_H", "x_R", "z_R",
        "gamma_pos", "gamma_neg", "c_Rr", "c_Rrrr", "c_Rrrv", "epsilon", "k",
    ),
    "propeller": ("D", "t", "w_p", "tau", "x_p", "c_pv", "c_pr", "K_T0", "K_T1"),
    **SHARED_SECTIONS,   # [steering], [shaft]: the shared actuators (jaxship.actuators)
}

# Polynomial hull terms shared by Y, K, N: suffix -> monomial in (v', r', p', phi).
_LATERAL_TERMS = (
    ("v", lambda v, r, p, f: v),
    ("r", lambda v, r, p, f: r),
    ("p", lambda v, r, p, f: p),
    ("phi", lambda v, r, p, f: f),
    ("vvv", lambda v, r, p, f: v**3),
    ("rrr", lambda v, r, p, f: r**3),
    ("vvr", lambda v, r, p, f: v**2 * r),
    ("vrr", lambda v, r, p, f: v * r**2),
    ("vvphi", lambda v, r, p, f: v**2 * f),
    ("vphiphi", lambda v, r, p, f: v * f**2),
    ("rrphi", lambda v, r, p, f: r**2 * f),
    ("rphiphi", lambda v, r, p, f: r * f**2),
)


def mass_matrix(P: Mapping[str, ArrayLike]) -> Array:
    """Prime 4x4 mass matrix for nu' = [u' v' p' r'] (eq. 31, sway row as resolved)."""
    m = P["m"]
    m_y = P["m_y"]
    a = m_y * P["alpha_y"]
    b = -m_y * P["l_y"]
    zero = 0.0
    return jnp.array([
        [m + P["m_x"], zero, zero, zero],
        [zero, m + m_y, b, a],
        [zero, b, P["I_x"] + P["J_x"], zero],
        [zero, a, zero, P["I_z"] + P["J_z"]],
    ])


def inverse_mass_si(P: Mapping[str, ArrayLike]) -> Array:
    """Contract hook: the SI map from an external load [X, Y, K, N] to [u_dot, v_dot, p_dot, r_dot]
    (the constant prime mass matrix of eq. 31, inverted and scaled to SI)."""
    return prime_inverse_mass_si(mass_matrix(P), P["L"], P["rho"])


def rudder_and_propeller(P: Mapping[str, ArrayLike], U: ArrayLike, u: ArrayLike, v: ArrayLike, r: ArrayLike, delta: ArrayLike, n_rps: ArrayLike) -> tuple[Any, Any]:
    """(F_N', T') in the prime system: rudder normal force and propeller thrust."""
    L = P["L"]
    gamma = jnp.where(v > 0, P["gamma_pos"], P["gamma_neg"])
    v_R = gamma * v + P["c_Rr"] * r + P["c_Rrrr"] * r**3 + P["c_Rrrv"] * r**2 * v
    u_P = u * ((1.0 - P["w_p"]) + P["tau"] * ((v + P["x_p"] * r) ** 2 + P["c_pv"] * v + P["c_pr"] * r))
    J = u_P * U / (n_rps * P["D"])
    K_T = P["K_T0"] + P["K_T1"] * J
    u_R = u_P * P["epsilon"] * jnp.sqrt(1.0 + 8.0 * P["k"] * K_T / (math.pi * J**2))
    alpha_R = delta + jnp.arctan(v_R / u_R)
    lam = P["aspect_ratio"]
    F_N = -(6.13 * lam / (lam + 2.25)) * (P["A_R"] / L**2) * (u_R**2 + v_R**2) * jnp.sin(alpha_R)
    T = 2.0 * P["D"] ** 4 / (U**2 * L**2) * K_T * n_rps * jnp.abs(n_rps)
    return F_N, T


def forces(P: Mapping[str, ArrayLike], s: State) -> tuple[Array, Array]:
    """Prime generalised forces [X Y K N] (right-hand side of eq. 31) and U."""
    L = P["L"]
    U, u, v, p, r = prime.to_prime(s.u, s.v, s.p, s.r, L)
    phi, delta = s.phi, s.delta
    F_N, T = rudder_and_propeller(P, U, u, v, r, delta, s.n / 60.0)
    cd, sd = jnp.cos(delta), jnp.sin(delta)

    def lateral(prefix):
        return sum(P[f"{prefix}_{name}"] * mono(v, r, p, phi) for name, mono in _LATERAL_TERMS)

    X = (P["X_uu"] * u**2 + (1.0 - P["t"]) * T + P["X_vr"] * v * r + P["X_vv"] * v**2
         + P["X_rr"] * r**2 + P["X_phiphi"] * phi**2 + P["c_RX"] * F_N * sd)
    Y = lateral("Y") + (1.0 + P["a_H"]) * F_N * cd
    K = lateral("K") - (1.0 + P["a_H"]) * P["z_R"] * F_N * cd
    N = lateral("N") + (P["x_R"] + P["a_H"] * P["x_H"]) * F_N * cd

    W = 2.0 * P["g"] * P["nabla"] / (L**2 * U**2)  # rho cancels
    m = P["m"]
    tau = jnp.stack([
        X + (m + P["m_y"]) * v * r,
        Y - (m + P["m_x"]) * u * r,
        K + P["m_x"] * P["l_x"] * u * r - W * (P["GM"] / L) * phi,
        N - Y * P["x_G"],
    ])
    return tau, U


def body_accelerations(P: Mapping[str, ArrayLike], s: State) -> tuple[Any, Any, Any, Any]:
    """SI (u_dot, v_dot, p_dot, r_dot) from the state."""
    tau, U = forces(P, s)
    acc = jnp.linalg.solve(mass_matrix(P), tau)
    return prime.accelerations_from_prime(acc, U, P["L"])


def validate_state(P: Mapping[str, ArrayLike], s: State) -> list[Any]:
    """Names the field that makes the prime system or J singular (concrete values)."""
    problems = []
    if math.hypot(float(s.u), float(s.v)) <= 0.0:
        problems.append(
            "u, v: speed U = sqrt(u^2 + v^2) must be > 0; the Son & Nomoto model is "
            "non-dimensional in U (prime system) and is singular at U = 0")
    elif float(s.u) <= 0.0:
        problems.append(
            f"u: surge speed must be > 0 m/s (got {float(s.u):g}); the propeller and rudder "
            "inflow (u_P = u' ..., J = u_P U/(n D)) vanish at u = 0 and the model has no astern motion")
    if float(s.n) <= 0.0:
        problems.append(
            "n: shaft speed must be > 0 rpm; the propeller advance ratio J = u_P U/(n D) is "
            "singular at n = 0 and the model has no astern thrust")
    return problems


# --------------------------------------------------------------------------
# Analytic linear form (paper eq. 40-42), for linearize(method="analytic")
# --------------------------------------------------------------------------

def rudder_derivatives(P: Mapping[str, ArrayLike], U: ArrayLike, u_prime: ArrayLike, v0: ArrayLike, n_rpm: ArrayLike) -> tuple[Any, Any, Any]:
    """Linearised rudder normal force of eq. 25-30 at straight running:
    (dF_N'/d delta, dF_N'/dv', dF_N'/dr') in the prime system, about alpha_R = 0:

        F_N ~ -C u_R0^2 delta - C u_R0 (gamma v' + c_Rr r'),  C = 6.13 Lambda/(Lambda + 2.25) A_R/L^2
    """
    lam = P["aspect_ratio"]
    C = 6.13 * lam / (lam + 2.25) * P["A_R"] / P["L"] ** 2
    u_P = u_prime * (1.0 - P["w_p"])
    J = u_P * U / (n_rpm / 60.0 * P["D"])
    K_T = P["K_T0"] + P["K_T1"] * J
    u_R = u_P * P["epsilon"] * jnp.sqrt(1.0 + 8.0 * P["k"] * K_T / (math.pi * J**2))
    gamma = jnp.where(v0 > 0, P["gamma_pos"], P["gamma_neg"])  # same branch as the model at v = 0
    return -C * u_R**2, -C * u_R * gamma, -C * u_R * P["c_Rr"]


def linear_prime(P: Mapping[str, ArrayLike], s: State, include_rudder_inflow: bool = True) -> tuple[Array, Array, Array, Array]:
    """Prime (M, F, G, U) of eq. 40-42 at straight running (v = p = r = phi = delta = 0).

    F rows Y, K, N (after the -Y x_G row operation of eq. 31), columns v', p',
    r', phi, psi; G the rudder column. include_rudder_inflow=False is eq. 41 as
    printed: the hull coefficients only, without the rudder's gamma v' and
    c_Rr r' inflow terms that the jacobian has."""
    U = jnp.sqrt(s.u**2 + s.v**2)
    L = P["L"]
    u1 = s.u / U
    M = mass_matrix(P)[1:, 1:]
    W = 2.0 * P["g"] * P["nabla"] / (L**2 * U**2)
    dF_d, dF_v, dF_r = rudder_derivatives(P, U, u1, s.v, s.n)
    k_rud = 1.0 if include_rudder_inflow else 0.0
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


# --------------------------------------------------------------------------
# Fast form: the same accelerations, constants folded once per rollout
# --------------------------------------------------------------------------
# Each transformation is exact in real arithmetic (tests/test_backends.py holds
# the result to the readable equations above):
#  * the mass matrix (eq. 31) is inverted once; the surge row decouples, and
#    the inverse, the -Y x_G row operation, the prime-to-SI scaling (U^2/L,
#    U^2/L^2) and the hull coefficients fold into one 3 x 14 matrix acting on
#    the monomials (v', r', p', phi, v'^3, ...): no linear solve in the step;
#  * the rudder inflow angle without atan and sin:
#      (u_R^2 + v_R^2) sin(delta + atan(v_R/u_R)) = R (sin(delta)|u_R| + cos(delta) v_R sgn(u_R)),
#    R = sqrt(u_R^2 + v_R^2);
#  * U^2 = u^2 + v^2 replaces U/U' round trips; the thrust is written without
#    1/U^2 (the U^2 scaling cancels it); J and 1/J come from one division.

class Folded(NamedTuple):
    """Constants of one ship, folded from its params (a pytree of scalars)."""

    L: jnp.ndarray
    surge: jnp.ndarray      # (6,) on [u'^2, v'r', v'^2, r'^2, phi^2, F_N sin(delta)], times U^2
    a_T: jnp.ndarray        # thrust coefficient, n in rpm
    lat: jnp.ndarray        # (3, 14) rows v_dot, p_dot, r_dot on the lateral monomials, times U^2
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


def fold(P: Mapping[str, ArrayLike]) -> Folded:
    """Fold a Son & Nomoto params dict into the constants of the fast form."""
    from jaxship.numerics import inv3

    L = P["L"]
    M = mass_matrix(P)
    lat_inv = inv3(M[1:, 1:])  # eq. 31: surge decouples from (sway, roll, yaw)
    # rows of tau_lat = [Y - (m+m_x) u'r', K + m_x l_x u'r' - W GM' phi, N - Y x_G]
    row_op = jnp.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-P["x_G"], 0.0, 1.0]])
    si = jnp.stack([1.0 / L, 1.0 / L**2, 1.0 / L**2])[:, None]
    G = si * (lat_inv @ row_op)  # (3, 3): [Y, K, N] -> SI accelerations / U^2
    C = jnp.array([[P[f"{side}_{name}"] for name, _ in _LATERAL_TERMS] for side in "YKN"])  # (3, 12)
    rud = jnp.stack([1.0 + P["a_H"], -(1.0 + P["a_H"]) * P["z_R"], P["x_R"] + P["a_H"] * P["x_H"]])
    coriolis = jnp.stack([-(P["m"] + P["m_x"]), P["m_x"] * P["l_x"], 0.0 * L])  # times u'r'
    lat = jnp.concatenate([G @ C, (G @ rud)[:, None], (si * (lat_inv @ coriolis[:, None]))], axis=1)
    # W' GM' phi with W' = 2 g nabla / (L^2 U^2): times U^2 it is U-free
    lat_phi = si[:, 0] * lat_inv[:, 1] * (-(2.0 * P["g"] * P["nabla"] / L**2) * (P["GM"] / L))
    scale_u = 1.0 / (M[0, 0] * L)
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
    )


def fast_body_accelerations(F: Folded, s: State, sincos: Callable[[ArrayLike], tuple[Array, Array]]) -> tuple[Any, Any, Any, Any]:
    """SI (u_dot, v_dot, p_dot, r_dot) from folded constants, elementwise over the batch."""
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

    # body accelerations (eq. 20-24, 31) through the folded inverse mass matrix
    v2 = v * v
    phi2 = phi * phi
    vr = v * r
    a_s = F.surge
    u_dot = (U2 * (a_s[0] * u * u + a_s[1] * vr + a_s[2] * v2 + a_s[3] * r2 + a_s[4] * phi2 + a_s[5] * F_N * sd)
             + F.a_T * K_T * s.n * jnp.abs(s.n))
    mono = (v, r, p, phi, v2 * v, r2 * r, v2 * r, v * r2, v2 * phi, v * phi2, r2 * phi, r * phi2, F_N * cd, u * r)
    lat = F.lat
    v_dot, p_dot, r_dot = (U2 * pairwise_sum([lat[i, j] * mono[j] for j in range(len(mono))]) + F.lat_phi[i] * phi
                           for i in range(3))
    return u_dot, v_dot, p_dot, r_dot


FAST = FastForm(prepare=fold, body_accelerations=fast_body_accelerations)


# --------------------------------------------------------------------------
# Identification hints
# --------------------------------------------------------------------------

# Trials for the rudder terms, whose names are not monomials of the motion (identification.uncertainty).
_BOTH_SIDES = "turns and zigzags to both sides (gamma_pos acts while v > 0, gamma_neg while v <= 0)"
_SLIPSTREAM = "rudder trials at more than one rpm (the slipstream epsilon, k sets the rudder inflow)"
MANOEUVRE_HINTS = {
    "gamma_pos": _BOTH_SIDES, "gamma_neg": _BOTH_SIDES,
    "epsilon": _SLIPSTREAM, "k": _SLIPSTREAM,
    "c_Rr": "steady turns at several rudder angles (the yaw-rate terms of the rudder inflow angle)",
    "c_Rrrr": "steady turns at several rudder angles (the yaw-rate terms of the rudder inflow angle)",
    "c_Rrrv": "steady turns at several rudder angles (the yaw-rate terms of the rudder inflow angle)",
    "c_RX": "the speed loss in a turn (c_RX scales the rudder drag F_N sin delta in surge)",
    "z_R": "a trial with large heel (z_R is the rudder's roll arm)",
}

IDENTIFICATION = IdentificationHints(
    free_sections=("hull", "rudder"),
    redundant={
        "aspect_ratio": Redundancy(("A_R",), "enters only as 6.13 L/(L + 2.25) * A_R: A_R is the free "
                                             "effective rudder-lift gain"),
        "a_H": Redundancy(("A_R", "c_RX", "x_R"), "enters as (1 + a_H) F_N with F_N ~ A_R and as a_H x_H: "
                                                   "absorbed exactly by A_R, c_RX, x_R"),
        "x_H": Redundancy(("x_R",), "enters only as x_R + a_H x_H: absorbed by x_R (the free rudder yaw lever)"),
        "epsilon": Redundancy(("A_R", "gamma_pos", "gamma_neg", "c_Rr", "c_Rrrr", "c_Rrrv"),
                              "scaling epsilon by s, gamma_pos, gamma_neg, c_Rr, c_Rrrr, c_Rrrv by s and A_R "
                              "by 1/s^2 leaves every force unchanged"),
    },
)
