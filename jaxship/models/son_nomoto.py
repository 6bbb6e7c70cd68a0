"""Son & Nomoto (1981) 4-DOF model of the SR108 high-speed container ship.

Seed: eq. 20-31, Tables 2-3, read through shared/reference/son_nomoto_sr108.md
(the damaged labels and values resolved there; the same equations as MSS
container.m, the reference implementation).

State  [u v r x y psi p phi delta n]: m/s, m/s, rad/s, m, m, rad, rad/s, rad,
       rad, rpm (see jaxship.state). Control [delta_c (rad), n_c (rpm)].
Signs: SNAME axes (x fwd, y stbd, z down). Positive rudder gives positive yaw
       rate (turn to starboard); roll positive starboard down.

Everything below is in the prime system of jaxship.prime, with L and the
instantaneous U = sqrt(u^2 + v^2): u' = u/U, v' = v/U, r' = rL/U, p' = pL/U.

Equations of motion (eq. 20, eq. 31 with the sway row ordered as the note
resolves it), nu' = [u' v' p' r']:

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
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from jaxship import prime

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
    "steering": ("delta_max", "delta_dot_max", "T_rudder"),
    "shaft": ("n_max", "T_m_coeff", "T_m_low", "n_low"),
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


def mass_matrix(P):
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


def rudder_and_propeller(P, U, u, v, r, delta, n_rps):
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


def forces(P, s):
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


def body_accelerations(P, s):
    """SI (u_dot, v_dot, p_dot, r_dot) from the state."""
    tau, U = forces(P, s)
    acc = jnp.linalg.solve(mass_matrix(P), tau)
    return prime.accelerations_from_prime(acc, U, P["L"])


def validate_state(P, s):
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
