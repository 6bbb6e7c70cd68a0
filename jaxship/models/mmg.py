"""MMG standard method (Yasukawa & Yoshimura 2015), 3-DOF, extended with roll
in the paper's 4-DOF frame.

Source: Yasukawa H., Yoshimura Y. (2015), "Introduction of MMG standard method
for ship maneuvering predictions", J. Mar. Sci. Technol. 20:37-52,
doi 10.1007/s00773-014-0293-y (eq. numbers below are the paper's, "Y&Y").
The roll extension is ours, in the paper's 4-DOF frame (paper eq. 14-19), with
the heeling moments of the hull and rudder lateral forces through vertical
lever arms (as Yasukawa's own 4-DOF extensions do).

State  [u v r x y psi p phi delta n] (jaxship.state): u surge (m/s) and v sway
       (m/s) at MIDSHIP (the MMG origin; v is Y&Y's v_m), r yaw rate (rad/s),
       x, y, psi the midship position and heading, p roll rate (rad/s), phi
       heel (rad, + starboard down), delta actual rudder angle (rad), n actual
       shaft speed (rpm; the paper's n_P in rps is n/60).
Control [delta_c (rad), n_c (rpm)] through the shared steering machine and
       shaft lag (jaxship.actuators); kinematics are jaxship.kinematics.
Signs: SNAME axes (x fwd, y stbd, z down), the same as Y&Y's Fig. 1. Y&Y's
       rudder angle is positive when it turns the ship to starboard (its
       N_R = -(x_R + a_H x_H) F_N cos(delta) > 0 for delta > 0, x_R < 0),
       which is jaxship's delta: no sign change. (MARIN's files print the
       SNAME rudder sign, + = port turn; identification.trials negates it.)

Prime system of the MMG standard (NOT jaxship.prime, which is 1/2 rho L^2 U^2):
forces / (1/2 rho L d U^2), moments / (1/2 rho L^2 d U^2), masses / (1/2 rho
L^2 d), inertia / (1/2 rho L^4 d), with U = sqrt(u^2 + v^2), d the draught:
v' = v/U, r' = r L/U; x'_P, x'_R, x'_H, l'_R are lengths / L. Everything else
in the ship file is SI (lengths in m, rpm).

Equations of motion (Y&Y eq. 4, midship origin, m = rho nabla, I_zG = m k_zz^2):

    (m + m_x) u_dot - (m + m_y) v r - x_G m r^2         = X_H + X_R + X_P
    (m + m_y) v_dot + (m + m_x) u r + x_G m r_dot        = Y_H + Y_R
    (I_zG + x_G^2 m + J_z) r_dot + x_G m (v_dot + u r)   = N_H + N_R

Hull (Y&Y eq. 7-9; X'_H with -R'_0 as the paper prints it, not -R'_0 u'^2):

    X'_H = -R'_0 + X'_vv v'^2 + X'_vr v' r' + X'_rr r'^2 + X'_vvvv v'^4
    Y'_H = Y'_v v' + Y'_R r' + Y'_vvv v'^3 + Y'_vvr v'^2 r' + Y'_vrr v' r'^2 + Y'_rrr r'^3
    N'_H = N'_v v' + N'_R r' + N'_vvv v'^3 + N'_vvr v'^2 r' + N'_vrr v' r'^2 + N'_rrr r'^3
           (+ Y'_phi phi and N'_phi phi: optional heel-induced terms, default 0)

Propeller (Y&Y eq. 10-16), n_P = (1 + rpm_excess) n/60 rps (rpm_excess: optional, default 0; a
calibration of the self-propulsion point: the shaft speed at which the captive-test propeller gives
the free-running model's thrust, when the two models' propellers differ):

    X_P = (1 - t_P) rho n_P^2 D_P^4 K_T(J_P),  K_T = k_0 + k_1 J_P + k_2 J_P^2
    J_P = u (1 - w_P) / (n_P D_P)
    beta = atan(-v'/u'),  beta_P = beta - x'_P r'
    1 - w_P = (1 - w_P0) [1 + (1 - exp(-C_1 |beta_P|)) (C_2 - 1)],
              C_2 = C_2_pos for beta_P > 0, C_2_neg for beta_P <= 0   (eq. 16)

  implemented with n_P^2 K_T(J_P) = k_0 n_P^2 + k_1 n_P u_P/D_P + k_2 u_P^2/D_P^2
  (u_P = (1 - w_P) u), which is the same expression and stays finite at n = 0.

Rudder (Y&Y eq. 17-30):

    X_R = -(1 - t_R) F_N sin(delta)
    Y_R = -(1 + a_H) F_N cos(delta)
    N_R = -(x_R + a_H x_H) F_N cos(delta)        (x_R = x'_R L, x_H = x'_H L)
    F_N = 1/2 rho A_R U_R^2 f_alpha sin(alpha_R),  U_R^2 = u_R^2 + v_R^2
    alpha_R = delta + delta_0 - atan(v_R / u_R)   (delta_0: optional static
              inflow-angle offset, e.g. propeller swirl; 0 in the paper)
    u_R = epsilon u_P sqrt(eta {1 + kappa (sqrt(1 + 8 K_T/(pi J_P^2)) - 1)}^2 + 1 - eta),
          eta = D_P / H_R
    v_R = U gamma_R beta_R,  beta_R = beta - l'_R r',
          gamma_R = gamma_neg for beta_R < 0, gamma_pos for beta_R >= 0

  (8 K_T/(pi J_P^2) = 8 n_P^2 K_T D_P^2 / (pi u_P^2), as for the thrust.)

Single-screw asymmetry (optional section [propeller_rudder], ours; every term is 0 by default, and
then the rudder force is the paper's to the last bit): the propeller's slipstream at the rudder
is not symmetric for one screw. In Y&Y that asymmetry appears only as gamma_R's two values
(beta_R < 0 and > 0, as the captive tests measured them); the terms below add a part that
follows the propeller loading, with sigma = rotation (+1 a right-handed propeller, turning
clockwise seen from astern; -1 left-handed; 0 none) and the slipstream factor
s = sqrt(1 + 8 K_T/(pi J_P^2)) of the actuator disc (s = 1 unloaded; s - 1 = 4 K_T/(pi J_P^2)
for light loading):

    delta_P = -sigma swirl_delta (1 - 1/s)            (propeller swirl: an inflow-angle offset)
    kappa_R = kappa (1 + sigma kappa_side sgn(delta)) (side-dependent slipstream; sgn(0) = +1)
    alpha_R = delta + delta_0 + delta_P - atan(v_R / u_R),  u_R with kappa_R for kappa

  * delta_P: the swirl of the slipstream turns the inflow at the rudder by an angle that grows
    with the propeller loading. By momentum theory the tangential velocity far behind the disc
    is v_t = Q / (mdot r_bar), the axial increment Delta u = T / mdot, so the swirl angle is
    v_t / u_inf = (K_Q D / (K_T r_bar)) (Delta u / u_inf) with Delta u / u_inf = 1 - 1/s. Above
    and below the shaft it has opposite signs; what is left on the whole rudder (its span above
    and below the shaft, the hull's vertical wake gradient) is a fraction that the ship's
    geometry fixes: swirl_delta (rad) lumps that fraction and K_Q D/(K_T r_bar) into one
    constant, the offset at infinite loading. Positive swirl_delta with a right-handed propeller
    turns the bow to port (the upper part of the rudder, in the swirl moving to starboard,
    dominating: the single-screw ship that needs starboard helm to hold a straight course).
  * kappa_R: the slipstream's contribution to the rudder inflow speed differs with the side to
    which the rudder is put (the rudder's suction side with or against the swirl). It
    multiplies only the propeller-induced part kappa (s - 1), so it too vanishes unloaded and
    grows with the loading. The issue-14 experiment (datasets/kvlcc2_mmg_asymmetry.py) found a
    rudder normal force 5% stronger to one side (k_side 0.050-0.057, split and in-sample
    alike); at the KVLCC2's approach loading (s ~ 2.8) that is kappa_side ~ 0.06.
  * Both change sign with the propeller's rotation (sigma): a left-handed ship is the mirror
    image of the right-handed one (tests/test_mmg.py).
  * side_thrust: the single screw's own lateral force (transverse thrust, the "paddle-wheel"
    effect of the blades in the hull's non-uniform wake), proportional to the propeller's thrust
    T = rho n_P^2 D_P^4 K_T(J_P) and acting at the propeller (x_P):

        Y_P = sigma side_thrust T,   N_P = x_P L Y_P      (added to Y and N of eq. 4)

    With sigma = +1 and side_thrust > 0 the stern is pushed to starboard and the bow to port, the
    seamanship rule for a right-handed screw going ahead. Y&Y (and the 4-DOF extension here) have
    no Y_P, N_P; the four-quadrant MMG codes (e.g. py-ship-simulator's get_propellerforce, after
    Hachii and Yasukawa, seen here through the code search) write them as 1/2 rho L d (n_P D_P)^2
    times a polynomial in J for the reversing quadrants and set them to 0 ahead (u > 0, n > 0).
    The proportionality to the thrust ahead is ours (the brief's form; no first-quadrant
    measurement of it was readable here); its roll moment is left out, as the thrust's torque is.
  Sources: the side-dependent flow straightening is Y&Y's (gamma_R); the dependence on the
  loading is the actuator disc's (the same s as in Y&Y's u_R). Kijima et al. (1990) and Khanfir,
  Hasegawa et al. (2011, J. Mar. Sci. Technol.) study the single-screw rudder inflow asymmetry,
  but neither was in the reference collection or the search corpus, so nothing here is
  transcribed from them: the two forms are ours, built on the MMG slipstream model, and their
  constants are meant to be identified from free-running trials. On the MARIN KVLCC2 zigzags they
  do not hold up in leave-one-out (docs/kvlcc2.md, section 5: side_thrust, like the other two,
  changes sign between folds); kvlcc2-mmg-asym carries swirl_delta and kappa_side.

Roll, the 4-DOF extension (paper eq. 14-19 with the body origin's vertical
position at G, so z_G = 0 and the rigid body has no sway-roll coupling; G
lies d - KG below the waterline):

    I_xx p_dot = K_H + K_R - rho g nabla GZ(phi) - 2 zeta_roll sqrt(I_xx rho g nabla GM) p
    I_xx = m k_xx^2     (k_xx: roll radius of gyration WITH the added inertia)
    K_H = -z'_H (Y_H - m_y v_dot - m_x u r),  z'_H = z_H - (d - KG)
    K_R = -z'_R Y_R,                          z'_R = z_R - (d - KG)
    GZ(phi) = GM phi + GZ_phi3 phi^3 + GZ_phi5 phi^5

  z_H and z_R are the depths (m, below the waterline) at which the hull's
  lateral force (its velocity and added-mass parts) and the rudder force act.
  A force Y to starboard below G heels to port (K = -z Y). The propeller
  thrust has no roll arm; its torque reaction (|K| ~ 0.02 deg of heel for the
  KVLCC2 at its approach rpm) is left out. With phi = p = 0 and the optional
  heel terms 0, u_dot, v_dot, r_dot are Y&Y's 3-DOF standard exactly
  (tests/test_mmg.py against the independent tests/mmg_numpy.py, to 1e-10).

Validity: ahead motion only (u > 0, n >= 0); singular at U = 0 (prime system)
and at u_P = 0 (the slipstream term). No four-quadrant propeller: no astern.

Hooks of the model contract (jaxship.models): body_accelerations,
validate_state, validate_params, inverse_mass_si (the SI masses for external
loads), IDENTIFICATION (hull; wake & thrust deduction; rudder inflow; roll;
exact products fixed), MANOEUVRE_HINTS, ASTERN_REASON; the actuators'
SHARED_SECTIONS, FAST (the same equations with the constants folded once per
rollout, U from one rsqrt, and F_N without the arctan: for u_R > 0,
sin(a - atan(v_R/u_R)) = (u_R sin a - v_R cos a) / sqrt(u_R^2 + v_R^2), a the
geometric rudder angle delta + delta_0 + delta_P; held to the readable form by
tests/test_backends.py for every ship).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

from jaxship.models import SHARED_SECTIONS, Bound, FastForm, IdentificationHints, Redundancy
from jaxship.numerics import pairwise_sum, sincos_small

from typing import TYPE_CHECKING

if TYPE_CHECKING:   # annotations only
    from collections.abc import Callable, Mapping
    from jax import Array
    from jax.typing import ArrayLike
    from jaxship.state import State
    from typing import Any

NAME = "mmg"
ASTERN_THRUST = False
ASTERN_REASON = ("the {model} standard method models the propeller by a one-quadrant K_T(J) (ahead, "
                 "n >= 0, u > 0) and the rudder inflow by the ahead slipstream, so a stopping or "
                 "crash-stop trial cannot be simulated with it")

HULL_X = ("R_0", "X_vv", "X_vr", "X_rr", "X_vvvv")
HULL_Y = ("Y_v", "Y_r", "Y_vvv", "Y_vvr", "Y_vrr", "Y_rrr")
HULL_N = ("N_v", "N_r", "N_vvv", "N_vvr", "N_vrr", "N_rrr")

PARAMETERS = {
    # L, d, x_G, k_zz in m; rho kg/m^3; nabla m^3. m = rho nabla, I_zG = m k_zz^2
    "particulars": ("L", "B", "d", "rho", "g", "nabla", "x_G", "k_zz"),
    "added_mass": ("m_x", "m_y", "J_z"),                     # MMG prime
    "hull": HULL_X + HULL_Y + HULL_N,                        # MMG prime
    "propeller": ("D_P", "x_P", "k_0", "k_1", "k_2"),        # D_P m; x_P prime
    "wake": ("w_P0", "t_P", "C_1", "C_2_pos", "C_2_neg"),
    "rudder": ("A_R", "H_R", "x_R", "f_alpha"),              # m^2, m, prime, -
    "interaction": ("t_R", "a_H", "x_H"),                    # -, -, prime
    "rudder_inflow": ("epsilon", "kappa", "l_R", "gamma_neg", "gamma_pos"),
    "stability": ("KG", "GM", "k_xx"),                       # m
    "roll": ("z_H", "z_R", "zeta_roll"),                     # m below the waterline, m, fraction of critical
    **SHARED_SECTIONS,   # [steering], [shaft]: the shared actuators (jaxship.actuators)
}

OPTIONAL = {
    "heel": ("Y_phi", "N_phi"),                              # MMG prime, per rad of heel
    "restoring": ("GZ_phi3", "GZ_phi5"),                     # m per rad^3, rad^5
    "asymmetry": ("delta_0",),                               # rad
    "propeller": ("rpm_excess",),                            # n_P = (1 + rpm_excess) n / 60
    # single-screw asymmetry: rotation +1 right-handed, -1 left-handed (0: none); swirl_delta rad, kappa_side -,
    # side_thrust - (the propeller's lateral force / its thrust)
    "propeller_rudder": ("rotation", "swirl_delta", "kappa_side", "side_thrust"),
}


# --------------------------------------------------------------------------
# Forces
# --------------------------------------------------------------------------

def _sign_select(x, negative, positive):
    """`negative` where x < 0, else `positive` (Y&Y's gamma_R, C_2 by the sign of the angle)."""
    return jnp.where(x < 0.0, negative, positive)


def propeller(P: Mapping[str, ArrayLike], u: ArrayLike, beta: ArrayLike, r_prime: ArrayLike, n_rps: ArrayLike) -> tuple[Any, Any, Any]:
    """(u_P m/s, X_P N, n_P^2 K_T 1/s^2): inflow, surge force and the thrust loading."""
    beta_P = beta - P["x_P"] * r_prime
    C_2 = jnp.where(beta_P > 0.0, P["C_2_pos"], P["C_2_neg"])
    one_minus_w = (1.0 - P["w_P0"]) * (1.0 + (1.0 - jnp.exp(-P["C_1"] * jnp.abs(beta_P))) * (C_2 - 1.0))
    u_P = one_minus_w * u
    D = P["D_P"]
    n2KT = P["k_0"] * n_rps**2 + P["k_1"] * n_rps * u_P / D + P["k_2"] * (u_P / D) ** 2   # n^2 K_T(J)
    X_P = (1.0 - P["t_P"]) * P["rho"] * D**4 * n2KT
    return u_P, X_P, n2KT


def propeller_asymmetry(P: Mapping[str, ArrayLike], slip: ArrayLike, delta: ArrayLike) -> tuple[Any, Any]:
    """(delta_P rad, kappa_R): the single-screw terms of the header, from the slipstream factor
    slip = sqrt(1 + 8 K_T/(pi J_P^2)) and the rudder angle; (0, kappa) when rotation is 0."""
    sigma = P["rotation"]
    delta_P = -sigma * P["swirl_delta"] * (1.0 - 1.0 / slip)
    kappa_R = P["kappa"] * (1.0 + sigma * P["kappa_side"] * jnp.where(delta < 0.0, -1.0, 1.0))
    return delta_P, kappa_R


def propeller_side_force(P: Mapping[str, ArrayLike], n2KT: ArrayLike) -> Array:
    """Y_P (N): the single screw's lateral force of the header, sigma side_thrust T with the thrust
    T = rho D_P^4 n_P^2 K_T(J_P); 0 when rotation or side_thrust is 0."""
    return P["rotation"] * P["side_thrust"] * P["rho"] * P["D_P"] ** 4 * n2KT


def rudder_normal_force(P: Mapping[str, ArrayLike], U: ArrayLike, u_P: ArrayLike, n2KT: ArrayLike, beta: ArrayLike, r_prime: ArrayLike, delta: ArrayLike) -> Array:
    """F_N (N) of Y&Y eq. 24-30 (with the optional single-screw terms of the header)."""
    D = P["D_P"]
    eta = D / P["H_R"]
    slip = jnp.sqrt(1.0 + 8.0 * n2KT * D**2 / (math.pi * u_P**2))          # sqrt(1 + 8 K_T/(pi J^2))
    delta_P, kappa_R = propeller_asymmetry(P, slip, delta)
    u_R = P["epsilon"] * u_P * jnp.sqrt(eta * (1.0 + kappa_R * (slip - 1.0)) ** 2 + 1.0 - eta)
    beta_R = beta - P["l_R"] * r_prime
    v_R = U * _sign_select(beta_R, P["gamma_neg"], P["gamma_pos"]) * beta_R
    alpha_R = delta + P["delta_0"] + delta_P - jnp.arctan(v_R / u_R)
    return 0.5 * P["rho"] * P["A_R"] * (u_R**2 + v_R**2) * P["f_alpha"] * jnp.sin(alpha_R)


def forces(P: Mapping[str, ArrayLike], s: State) -> dict[str, Any]:
    """SI hull, propeller and rudder forces: dict of X_H, Y_H, N_H, X_P, X_R, Y_R, N_R and U."""
    L, d, rho = P["L"], P["d"], P["rho"]
    U = jnp.sqrt(s.u**2 + s.v**2)
    v1, r1 = s.v / U, s.r * L / U
    beta = jnp.arctan(-s.v / s.u)
    q_force = 0.5 * rho * L * d * U**2
    X_H = q_force * (-P["R_0"] + P["X_vv"] * v1**2 + P["X_vr"] * v1 * r1 + P["X_rr"] * r1**2
                     + P["X_vvvv"] * v1**4)
    Y_H = q_force * (P["Y_v"] * v1 + P["Y_r"] * r1 + P["Y_vvv"] * v1**3 + P["Y_vvr"] * v1**2 * r1
                     + P["Y_vrr"] * v1 * r1**2 + P["Y_rrr"] * r1**3 + P["Y_phi"] * s.phi)
    N_H = q_force * L * (P["N_v"] * v1 + P["N_r"] * r1 + P["N_vvv"] * v1**3 + P["N_vvr"] * v1**2 * r1
                         + P["N_vrr"] * v1 * r1**2 + P["N_rrr"] * r1**3 + P["N_phi"] * s.phi)
    u_P, X_P, n2KT = propeller(P, s.u, beta, r1, (1.0 + P["rpm_excess"]) * s.n / 60.0)
    F_N = rudder_normal_force(P, U, u_P, n2KT, beta, r1, s.delta)
    Y_P = propeller_side_force(P, n2KT)
    N_P = P["x_P"] * L * Y_P
    sd, cd = jnp.sin(s.delta), jnp.cos(s.delta)
    X_R = -(1.0 - P["t_R"]) * F_N * sd
    Y_R = -(1.0 + P["a_H"]) * F_N * cd
    N_R = -(P["x_R"] + P["a_H"] * P["x_H"]) * L * F_N * cd
    return {"U": U, "X_H": X_H, "Y_H": Y_H, "N_H": N_H, "X_P": X_P, "X_R": X_R, "Y_R": Y_R, "N_R": N_R,
            "Y_P": Y_P, "N_P": N_P}


def masses(P: Mapping[str, ArrayLike]) -> tuple[Any, Any, Any, Any, Any]:
    """SI (m, m_x, m_y, J_z, I_zG)."""
    L, d, rho = P["L"], P["d"], P["rho"]
    m = rho * P["nabla"]
    q_mass = 0.5 * rho * L**2 * d
    return m, P["m_x"] * q_mass, P["m_y"] * q_mass, P["J_z"] * q_mass * L**2, m * P["k_zz"] ** 2


def inverse_mass_si(P: Mapping[str, ArrayLike]) -> Array:
    """Contract hook: the SI map from an external load [X, Y, K, N] to [u_dot, v_dot, p_dot, r_dot].
    Surge (m + m_x) u_dot = X; sway-yaw [[m + m_y, x_G m], [x_G m, I_zG + x_G^2 m + J_z]]
    [v_dot, r_dot] = [Y, N]; roll I_xx p_dot = K + z'_H m_y v_dot (the hull roll moment
    -z'_H (Y_H - m_y v_dot - ...) of body_accelerations sees the added-mass part of the change
    in v_dot that an external Y makes), z'_H = z_H - (d - KG) the arm below G."""
    m, m_x, m_y, J_z, I_zG = masses(P)
    x_G = P["x_G"]
    a11, a12, a22 = m + m_y, x_G * m, I_zG + x_G**2 * m + J_z
    det = a11 * a22 - a12 * a12
    I_xx = m * P["k_xx"] ** 2
    arm = P["z_H"] - (P["d"] - P["KG"])
    z = 0.0 * m
    v_row = jnp.stack([z, a22 / det, z, -a12 / det])
    r_row = jnp.stack([z, -a12 / det, z, a11 / det])
    p_row = (arm * m_y * v_row + jnp.stack([z, z, 1.0 + z, z])) / I_xx
    u_row = jnp.stack([1.0 / (m + m_x), z, z, z])
    return jnp.stack([u_row, v_row, p_row, r_row])


def gz(P: Mapping[str, ArrayLike], phi: ArrayLike) -> Array:
    """Righting arm GZ(phi), m."""
    return P["GM"] * phi + P["GZ_phi3"] * phi**3 + P["GZ_phi5"] * phi**5


def body_accelerations(P: Mapping[str, ArrayLike], s: State) -> tuple[Any, Any, Any, Any]:
    """SI (u_dot, v_dot, p_dot, r_dot)."""
    f = forces(P, s)
    m, m_x, m_y, J_z, I_zG = masses(P)
    x_G = P["x_G"]
    u_dot = (f["X_H"] + f["X_R"] + f["X_P"] + (m + m_y) * s.v * s.r + x_G * m * s.r**2) / (m + m_x)
    # sway-yaw: [[m + m_y, x_G m], [x_G m, I_zG + x_G^2 m + J_z]] [v_dot, r_dot] = [b_v, b_r]
    b_v = f["Y_H"] + f["Y_R"] + f["Y_P"] - (m + m_x) * s.u * s.r
    b_r = f["N_H"] + f["N_R"] + f["N_P"] - x_G * m * s.u * s.r
    a11, a12, a22 = m + m_y, x_G * m, I_zG + x_G**2 * m + J_z
    det = a11 * a22 - a12 * a12
    v_dot = (a22 * b_v - a12 * b_r) / det
    r_dot = (a11 * b_r - a12 * b_v) / det
    # roll (the extension): lateral hull and rudder forces through their arms below G
    below_G = P["d"] - P["KG"]
    weight = P["rho"] * P["g"] * P["nabla"]
    I_xx = m * P["k_xx"] ** 2
    hull_lateral = f["Y_H"] - m_y * v_dot - m_x * s.u * s.r
    K = (-(P["z_H"] - below_G) * hull_lateral - (P["z_R"] - below_G) * f["Y_R"] - weight * gz(P, s.phi)
         - 2.0 * P["zeta_roll"] * jnp.sqrt(I_xx * weight * P["GM"]) * s.p)
    p_dot = K / I_xx
    return u_dot, v_dot, p_dot, r_dot


# --------------------------------------------------------------------------
# Fast form: the equations above with every constant folded once per rollout
# (outside the time loop), U and 1/U from one rsqrt, and the rudder's effective
# inflow angle without arctan and sin (header). The wake's beta = atan(-v/u)
# stays: the exponential needs the angle itself.
# --------------------------------------------------------------------------

def fast_prepare(P: Mapping[str, ArrayLike]) -> dict[str, Any]:
    """Constants of the fast form (see body_accelerations for the equations they fold)."""
    L, d, rho, D = P["L"], P["d"], P["rho"], P["D_P"]
    m, m_x, m_y, J_z, I_zG = masses(P)
    x_G = P["x_G"]
    a11, a12, a22 = m + m_y, x_G * m, I_zG + x_G**2 * m + J_z
    det = a11 * a22 - a12 * a12
    weight = rho * P["g"] * P["nabla"]
    I_xx = m * P["k_xx"] ** 2
    below_G = P["d"] - P["KG"]
    sigma = P["rotation"]
    thrust = rho * D**4
    return {
        "L": L, "q0": 0.5 * rho * L * d,
        "X": [P["X_vv"], P["X_vr"], P["X_rr"], P["X_vvvv"]], "R_0": P["R_0"],
        "Y": [P[f"Y_{k}"] for k in ("v", "r", "vvv", "vvr", "vrr", "rrr", "phi")],
        "N": [P[f"N_{k}"] * L for k in ("v", "r", "vvv", "vvr", "vrr", "rrr", "phi")],
        "n_scale": (1.0 + P["rpm_excess"]) / 60.0, "x_P": P["x_P"], "C_1": P["C_1"],
        "wake0": 1.0 - P["w_P0"], "C_2m1_pos": P["C_2_pos"] - 1.0, "C_2m1_neg": P["C_2_neg"] - 1.0,
        "inv_D": 1.0 / D, "k_0": P["k_0"], "k_1": P["k_1"], "k_2": P["k_2"],
        "X_P": (1.0 - P["t_P"]) * thrust, "Y_P": sigma * P["side_thrust"] * thrust,
        "eta": D / P["H_R"], "slip": 8.0 * D**2 / math.pi, "swirl": -sigma * P["swirl_delta"],
        "kappa": P["kappa"], "kappa_side": sigma * P["kappa_side"], "epsilon": P["epsilon"],
        "l_R": P["l_R"], "gamma_neg": P["gamma_neg"], "gamma_pos": P["gamma_pos"],
        "sincos_delta_0": (jnp.sin(P["delta_0"]), jnp.cos(P["delta_0"])),
        "F_N": 0.5 * rho * P["A_R"] * P["f_alpha"],
        "X_R": -(1.0 - P["t_R"]), "Y_R": -(1.0 + P["a_H"]), "N_R": -(P["x_R"] + P["a_H"] * P["x_H"]) * L,
        "N_P": P["x_P"] * L,
        "inv_mu": 1.0 / (m + m_x), "m_uy": m + m_y, "m_xG": x_G * m, "m_ux": m + m_x,
        "vv": a22 / det, "vr": -a12 / det, "rr": a11 / det,
        "arm_H": P["z_H"] - below_G, "arm_R": P["z_R"] - below_G, "m_y": m_y, "m_x": m_x,
        "gz": [weight * P["GM"], weight * P["GZ_phi3"], weight * P["GZ_phi5"]],
        "damp": 2.0 * P["zeta_roll"] * jnp.sqrt(I_xx * weight * P["GM"]), "inv_Ixx": 1.0 / I_xx,
    }


def fast_body_accelerations(F: Mapping[str, Any], s: State, sincos: Callable[[ArrayLike], tuple[Array, Array]]) -> tuple[Any, Any, Any, Any]:
    """SI (u_dot, v_dot, p_dot, r_dot): body_accelerations with F = fast_prepare(P)."""
    u, v, r, phi = s.u, s.v, s.r, s.phi
    U2 = u * u + v * v
    inv_U = jax.lax.rsqrt(U2)
    U = U2 * inv_U
    v1, r1 = v * inv_U, r * (F["L"] * inv_U)
    beta = jnp.arctan(-v / u)
    q = F["q0"] * U2
    v2, r2 = v1 * v1, r1 * r1
    X_H = q * (pairwise_sum([F["X"][0] * v2, F["X"][1] * v1 * r1, F["X"][2] * r2, F["X"][3] * v2 * v2]) - F["R_0"])
    lateral = (v1, r1, v2 * v1, v2 * r1, v1 * r2, r2 * r1, phi)
    Y_H = q * pairwise_sum([c * x for c, x in zip(F["Y"], lateral)])
    N_H = q * pairwise_sum([c * x for c, x in zip(F["N"], lateral)])
    # propeller (Y&Y eq. 10-17)
    n_rps = F["n_scale"] * s.n
    beta_P = beta - F["x_P"] * r1
    C_2m1 = jnp.where(beta_P > 0.0, F["C_2m1_pos"], F["C_2m1_neg"])
    u_P = F["wake0"] * (1.0 + (1.0 - jnp.exp(-F["C_1"] * jnp.abs(beta_P))) * C_2m1) * u
    J_n = u_P * F["inv_D"]                                    # n J_P
    n2KT = F["k_0"] * n_rps * n_rps + F["k_1"] * n_rps * J_n + F["k_2"] * J_n * J_n
    X_P = F["X_P"] * n2KT
    Y_P = F["Y_P"] * n2KT
    # rudder (Y&Y eq. 24-30, single-screw terms of the header)
    # slip = sqrt(1 + 8 K_T/(pi J^2)) = Q / u_P with Q = sqrt(u_P^2 + 8 D^2 n^2 K_T / pi) (u_P > 0):
    # one rsqrt gives Q and 1/Q, and u_R needs no divide
    Q2 = u_P * u_P + F["slip"] * n2KT
    inv_Q = jax.lax.rsqrt(Q2)
    Q = Q2 * inv_Q
    sd, cd = sincos(s.delta)
    kappa_R = F["kappa"] * (1.0 + F["kappa_side"] * jnp.where(s.delta < 0.0, -1.0, 1.0))
    w = u_P + kappa_R * (Q - u_P)                               # u_P (1 + kappa_R (slip - 1))
    u_R = F["epsilon"] * jnp.sqrt(F["eta"] * w * w + (1.0 - F["eta"]) * u_P * u_P)
    beta_R = beta - F["l_R"] * r1
    v_R = U * jnp.where(beta_R < 0.0, F["gamma_neg"], F["gamma_pos"]) * beta_R
    # the angle added to delta: delta_0 + delta_P, with |delta_P| < |swirl_delta| <= pi/4 (validate_params)
    sP, cP = sincos_small(F["swirl"] * (Q - u_P) * inv_Q)
    s0, c0 = F["sincos_delta_0"]
    se, ce = s0 * cP + c0 * sP, c0 * cP - s0 * sP
    sa, ca = sd * ce + cd * se, cd * ce - sd * se                          # sin, cos of delta + that
    F_N = F["F_N"] * jnp.sqrt(u_R * u_R + v_R * v_R) * (u_R * sa - v_R * ca)
    X_R, Y_R, N_R = F["X_R"] * F_N * sd, F["Y_R"] * F_N * cd, F["N_R"] * F_N * cd
    # sway-yaw through the folded inverse of the 2x2 mass matrix; surge; roll
    ur = u * r
    u_dot = (X_H + X_R + X_P + F["m_uy"] * v * r + F["m_xG"] * r * r) * F["inv_mu"]
    b_v = Y_H + Y_R + Y_P - F["m_ux"] * ur
    b_r = N_H + N_R + F["N_P"] * Y_P - F["m_xG"] * ur
    v_dot = F["vv"] * b_v + F["vr"] * b_r
    r_dot = F["rr"] * b_r + F["vr"] * b_v
    phi2 = phi * phi
    GZ_weight = phi * (F["gz"][0] + phi2 * (F["gz"][1] + phi2 * F["gz"][2]))
    K = (-F["arm_H"] * (Y_H - F["m_y"] * v_dot - F["m_x"] * ur) - F["arm_R"] * Y_R - GZ_weight - F["damp"] * s.p)
    return u_dot, v_dot, K * F["inv_Ixx"], r_dot


FAST = FastForm(prepare=fast_prepare, body_accelerations=fast_body_accelerations)


# --------------------------------------------------------------------------
# Identification
# --------------------------------------------------------------------------

# Trials for the terms whose names are not monomials of the motion (identification.uncertainty).
_THRUST = "speed changes: rpm steps or an acceleration/deceleration (thrust deduction and wake at the propeller)"
_WAKE_ANGLE = ("turns to both sides at more than one rudder angle (the wake changes with the propeller's "
               "inflow angle beta_P: C_2_pos for beta_P > 0, C_2_neg otherwise)")
_INFLOW_SIDES = "turns and zigzags to both sides (gamma_R = gamma_neg for beta_R < 0, gamma_pos otherwise)"
_SLIPSTREAM = "rudder trials at more than one rpm (the slipstream epsilon, kappa sets the rudder inflow u_R)"
_ROLL = "a trial with large heel: a high-speed turning circle or 20/20 zigzag (the roll arms and roll damping)"
MANOEUVRE_HINTS = {
    "R_0": "straight runs at more than one speed (R_0 is the straight-ahead resistance)",
    "w_P0": _THRUST, "t_P": _THRUST,
    "C_1": _WAKE_ANGLE, "C_2_pos": _WAKE_ANGLE, "C_2_neg": _WAKE_ANGLE,
    "epsilon": _SLIPSTREAM, "kappa": _SLIPSTREAM,
    "l_R": "turns with a large yaw rate (l_R is the lever of r in the rudder's inflow angle)",
    "gamma_neg": _INFLOW_SIDES, "gamma_pos": _INFLOW_SIDES,
    "z_H": _ROLL, "z_R": _ROLL, "zeta_roll": _ROLL,
}

IDENTIFICATION = IdentificationHints(
    free_sections=("hull", "wake", "rudder_inflow", "roll"),
    skip_zero=True,
    redundant={
        "A_R": Redundancy(("f_alpha",), "enters only as A_R f_alpha in F_N: f_alpha is the free rudder-lift gain"),
        "epsilon": Redundancy(("f_alpha", "gamma_neg", "gamma_pos"),
                              "scaling epsilon by s, gamma_neg and gamma_pos by s and f_alpha by 1/s^2 "
                              "leaves F_N, hence every force, unchanged"),
        "a_H": Redundancy(("f_alpha", "t_R", "x_H"),
                          "the rudder forces are (1 - t_R) f_alpha, (1 + a_H) f_alpha and "
                          "(x_R + a_H x_H) f_alpha times one shape: with f_alpha, t_R, x_H free, a_H is absorbed"),
    },
)


# --------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------

# validate_params's ranges as a box, for the fit (jaxship.models.Bound; D_P <= H_R couples two and stays a check)
BOUNDS = {**{k: Bound(0.0) for k in ("L", "B", "d", "rho", "g", "nabla", "k_zz", "D_P", "H_R", "A_R", "GM", "k_xx",
                                      "C_1")},
          **{k: Bound(0.0, 1.0, lo_closed=True) for k in ("w_P0", "t_P", "t_R")},
          "zeta_roll": Bound(0.0, lo_closed=True),
          "swirl_delta": Bound(-math.pi / 4, math.pi / 4, lo_closed=True, hi_closed=True)}


SIDE_THRUST_MAX = 0.2     # |Y_P / T| checked below: a lateral force of a fifth of the thrust is no propeller's


def validate_params(P: Mapping[str, ArrayLike]) -> list[Any]:
    msgs = []
    for key in ("L", "B", "d", "rho", "g", "nabla", "k_zz", "D_P", "H_R", "A_R", "GM", "k_xx", "C_1"):
        if float(P[key]) <= 0:
            msgs.append(f"[{_section(key)}] {key} must be > 0 (got {float(P[key])})")
    if not float(P["D_P"]) <= float(P["H_R"]):
        msgs.append(f"[propeller] D_P ({float(P['D_P'])}) must not exceed [rudder] H_R ({float(P['H_R'])}): "
                    "eta = D_P/H_R is the share of the rudder in the slipstream (<= 1)")
    for key in ("w_P0", "t_P", "t_R"):
        if not 0.0 <= float(P[key]) < 1.0:
            msgs.append(f"[{_section(key)}] {key} must be in [0, 1) (got {float(P[key])})")
    if float(P["zeta_roll"]) < 0:
        msgs.append(f"[roll] zeta_roll must be >= 0 (got {float(P['zeta_roll'])})")
    rotation = float(P["rotation"])
    if rotation not in (-1.0, 0.0, 1.0):
        msgs.append(f"[propeller_rudder] rotation must be +1 (right-handed), -1 (left-handed) or 0 (no "
                    f"single-screw terms) (got {rotation})")
    elif rotation == 0.0:
        for key in ("swirl_delta", "kappa_side", "side_thrust"):
            if float(P[key]) != 0.0:
                msgs.append(f"[propeller_rudder] {key} = {float(P[key])} has no effect with rotation = 0: give "
                            "rotation = 1 (right-handed propeller) or -1 (left-handed)")
    if not abs(float(P["swirl_delta"])) <= math.pi / 4:
        msgs.append(f"[propeller_rudder] swirl_delta must be within +-pi/4 rad (got {float(P['swirl_delta'])}): "
                    "the propeller's swirl turns the rudder inflow by a few degrees, not by 45")
    if not abs(float(P["kappa_side"])) < 1.0:
        msgs.append(f"[propeller_rudder] kappa_side must be in (-1, 1) (got {float(P['kappa_side'])}): "
                    "kappa (1 +- kappa_side) is the slipstream factor of each side")
    side_thrust = float(P["side_thrust"])
    if not abs(side_thrust) < SIDE_THRUST_MAX:
        msgs.append(f"[propeller_rudder] side_thrust must be in (-{SIDE_THRUST_MAX:g}, {SIDE_THRUST_MAX:g}) (got "
                    f"{side_thrust}): it is the propeller's lateral force as a fraction of its thrust, a few "
                    "percent for a single screw ahead")
    return msgs


def _section(key):
    for section, names in {**PARAMETERS, **OPTIONAL}.items():
        if key in names:
            return section
    return "?"


def validate_state(P: Mapping[str, ArrayLike], s: State) -> list[Any]:
    problems = []
    if math.hypot(float(s.u), float(s.v)) <= 0.0:
        problems.append("u, v: speed U = sqrt(u^2 + v^2) must be > 0; the MMG model is non-dimensional "
                        "in U (prime system) and is singular at U = 0")
    elif float(s.u) <= 0.0:
        problems.append(f"u: surge speed must be > 0 m/s (got {float(s.u):g}); the MMG standard's propeller "
                        "and rudder inflow (u_P = (1 - w_P) u) are ahead-only and singular at u = 0")
    if float(s.n) < 0.0:
        problems.append(f"n: shaft speed must be >= 0 rpm (got {float(s.n):g}); the MMG standard's K_T(J) "
                        "is one-quadrant (ahead)")
    return problems
