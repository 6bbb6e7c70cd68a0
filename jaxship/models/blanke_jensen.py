"""Blanke & Jensen (1997) RPMM model structure: 4-DOF with cos(phi) couplings
and a GZ restoring curve.

Seed: eq. 32-38 (the structure only: no public numeric coefficient set of
Blanke & Jensen's ship exists, and none is shipped here; docs/blanke_jensen.md).

State  [u v r x y psi p phi delta n]: m/s, m/s, rad/s, m, m, rad, rad/s, rad,
       rad, rpm (jaxship.state). Control [delta_c (rad), n_c (rpm)] through the
       shared steering machine and shaft lag (jaxship.actuators); kinematics
       are the shared jaxship.kinematics.
Signs: SNAME axes (x fwd, y stbd, z down); positive rudder should give
       positive yaw rate (the coefficients decide); phi positive starboard down.

Prime system (jaxship.prime) with L and U = sqrt(u^2 + v^2) (eq. 33; our u is
the full surge speed, the paper's u0 + u): v' = v/U, r' = rL/U, p' = pL/U,
u' = u/U; angles (phi, delta) stay in radians. Masses / (rho/2 L^3),
inertias / (rho/2 L^5), x_G' = x_G/L, z_G' = z_G/L.

    u'_a = (U - U_norm) / U                         (eq. 34, relative surge speed)
    n'_a = (n - n_norm) / n_norm                    (relative propeller speed)

Equations of motion (eq. 32, rigid body from jaxship.rigid_body, with the sway
Coriolis sign of Newton's law as the SR108 note resolves eq. 19):

    (M_RB(phi) - M_A) nu'_dot + c_RB(nu', phi) = [X', Y', K' - W' GZ(phi)/L, N']
    M_A = [[X_udot, 0, 0, 0], [0, Y_vdot, Y_pdot, Y_rdot],
           [0, K_vdot, K_pdot, K_rdot], [0, N_vdot, N_pdot, N_rdot]]
    W' = rho g nabla / (rho/2 L^2 U^2)

The acceleration derivatives (added mass) are not printed in eq. 35-38 but a
model needs them; they are optional parameters (default 0). Added-mass
Coriolis terms are not separate: captive-model velocity derivatives contain them.

Hydrodynamics (eq. 35-38): X', Y', K', N' are sums of coefficient * monomial,
with every term eq. 35-38 prints (names spell the monomial, e.g. Y_vabsr is
Y'_{v|r|} v'|r'|; SURGE_TERMS and LATERAL_TERMS list them), plus the external
force X'_ext, ... (prime constants, section [external]). Our reading of the
printed equations (docs/blanke_jensen.md): the group printed twice in eq. 36-38
(Y'_u u'_a ... Y'_{ddd u} d'^3 u'^3) is read, the second time, as the
propeller-speed terms in n'_a; the repeated Y'_v v', Y'_r r' are the u'_a
couplings Y_vu, Y_ru that eq. 41 carries (Y'_uv Delta u'); Y'_0u u'_a is the
same monomial as Y'_u u'_a and is not repeated. Any coefficient a ship file
leaves out is 0.

Restoring GZ(phi) in metres, from section [restoring]:
  * polynomial: GZ = GM phi + GZ_phi3 phi^3 + GZ_phi5 phi^5, or
  * table: points table_phi_k (rad, or table_phi_k_deg) / table_GZ_k (m),
    k = 1..12, phi increasing; a cubic Hermite curve through (0, 0) with slope
    GM at 0, the points, slopes the mean of adjacent chords, extended past the
    last point along its chord and oddly to negative angles.
Either way the small-angle limit is GM phi.

The model is singular at U = 0 (prime system).

Hooks of the model contract (jaxship.models): body_accelerations (above),
validate_params, validate_state, FAST (the same equations with the coefficient
matrices and the GZ knots built once per rollout and the heeled mass matrix
solved elementwise; checked against body_accelerations by
tests/test_backends.py), linear_prime (eq. 40-42), inverse_mass_si (the upright
mass matrix for external loads), IDENTIFICATION (the hydrodynamic sections,
terms present in the ship file), ASTERN_REASON; the actuators' SHARED_SECTIONS.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxship import prime, rigid_body
from jaxship.models import SHARED_SECTIONS, Bound, FastForm, IdentificationHints, prime_inverse_mass_si
from jaxship.numerics import pairwise_sum, solve_elementwise

from typing import TYPE_CHECKING

if TYPE_CHECKING:   # annotations only
    from collections.abc import Callable
    from collections.abc import Mapping
    from jax import Array
    from jax.typing import ArrayLike
    from jaxship.state import State
    from typing import Any

NAME = "blanke_jensen"
ASTERN_REASON = ("the {model} structure as used here has no astern thrust model: its propeller "
                 "terms are polynomials in n'_a = (n - n_norm)/n_norm about the ahead approach, "
                 "with no four-quadrant propeller or astern rudder flow, so a stopping or "
                 "crash-stop trial cannot be simulated with it")

N_TABLE = 12

SURGE_TERMS = {
    "0": lambda q: 1.0,
    "u": lambda q: q["ua"], "uu": lambda q: q["ua"] ** 2, "uuu": lambda q: q["ua"] ** 3,
    "vr": lambda q: q["v"] * q["r"], "rr": lambda q: q["r"] ** 2,
    "delta": lambda q: q["d"], "deltadelta": lambda q: q["d"] ** 2,
    "deltau": lambda q: q["d"] * q["ua"], "deltadeltau": lambda q: q["d"] ** 2 * q["ua"],
    "deltauu": lambda q: q["d"] * q["ua"] ** 2,
    "v": lambda q: q["v"], "vv": lambda q: q["v"] ** 2,
    "deltav": lambda q: q["d"] * q["v"], "deltavv": lambda q: q["d"] * q["v"] ** 2,
    "vphi": lambda q: q["v"] * q["phi"], "vphiphi": lambda q: q["v"] * q["phi"] ** 2,
    "phi": lambda q: q["phi"], "phiphi": lambda q: q["phi"] ** 2, "phivv": lambda q: q["phi"] * q["v"] ** 2,
    "r": lambda q: q["r"], "pp": lambda q: q["p"] ** 2, "ppuu": lambda q: q["p"] ** 2 * q["ua"] ** 2,
    # propeller-speed terms (our reading; see the header)
    "n": lambda q: q["na"], "nn": lambda q: q["na"] ** 2, "nnn": lambda q: q["na"] ** 3,
    "un": lambda q: q["ua"] * q["na"],
}

LATERAL_TERMS = {
    "0": lambda q: 1.0,
    "u": lambda q: q["ua"], "uu": lambda q: q["ua"] ** 2, "uuu": lambda q: q["ua"] ** 3,
    "v": lambda q: q["v"], "r": lambda q: q["r"], "p": lambda q: q["p"], "phi": lambda q: q["phi"],
    "vu": lambda q: q["v"] * q["ua"], "ru": lambda q: q["r"] * q["ua"], "pu": lambda q: q["p"] * q["ua"],
    "vv": lambda q: q["v"] ** 2, "vabsv": lambda q: q["v"] * jnp.abs(q["v"]),
    "delta": lambda q: q["d"], "deltadelta": lambda q: q["d"] ** 2, "deltadeltadelta": lambda q: q["d"] ** 3,
    "deltau": lambda q: q["d"] * q["ua"], "deltadeltau": lambda q: q["d"] ** 2 * q["ua"],
    "deltav": lambda q: q["d"] * q["v"], "deltavv": lambda q: q["d"] * q["v"] ** 2,
    "phiphi": lambda q: q["phi"] ** 2, "vphi": lambda q: q["v"] * q["phi"],
    "vphiphi": lambda q: q["v"] * q["phi"] ** 2, "phivv": lambda q: q["phi"] * q["v"] ** 2,
    "rrr": lambda q: q["r"] ** 3, "rabsv": lambda q: q["r"] * jnp.abs(q["v"]),
    "vabsr": lambda q: q["v"] * jnp.abs(q["r"]), "vrr": lambda q: q["v"] * q["r"] ** 2,
    "pabsp": lambda q: q["p"] * jnp.abs(q["p"]), "ppp": lambda q: q["p"] ** 3,
    "puabspu": lambda q: q["p"] * q["ua"] * jnp.abs(q["p"] * q["ua"]),
    # propeller-speed terms (our reading; see the header)
    "n": lambda q: q["na"], "nn": lambda q: q["na"] ** 2, "nnn": lambda q: q["na"] ** 3,
    "deltan": lambda q: q["d"] * q["na"], "deltadeltann": lambda q: q["d"] ** 2 * q["na"] ** 2,
    "deltadeltadeltannn": lambda q: q["d"] ** 3 * q["na"] ** 3,
}

ADDED_MASS = ("X_udot", "Y_vdot", "Y_pdot", "Y_rdot", "K_vdot", "K_pdot", "K_rdot", "N_vdot", "N_pdot", "N_rdot")

PARAMETERS = {
    "particulars": ("L", "rho", "g", "nabla", "GM", "U_norm", "n_norm"),
    "mass": ("m", "I_x", "I_z", "x_G", "z_G"),
    **SHARED_SECTIONS,   # [steering], [shaft]: the shared actuators (jaxship.actuators)
}

OPTIONAL = {
    "added_mass": ADDED_MASS,
    "surge": tuple(f"X_{k}" for k in SURGE_TERMS),
    "sway": tuple(f"Y_{k}" for k in LATERAL_TERMS),
    "roll": tuple(f"K_{k}" for k in LATERAL_TERMS),
    "yaw": tuple(f"N_{k}" for k in LATERAL_TERMS),
    "external": ("X_ext", "Y_ext", "K_ext", "N_ext"),
    "restoring": ("GZ_phi3", "GZ_phi5") + tuple(f"table_phi_{k}" for k in range(1, N_TABLE + 1))
    + tuple(f"table_GZ_{k}" for k in range(1, N_TABLE + 1)),
}


# --------------------------------------------------------------------------
# Restoring
# --------------------------------------------------------------------------

def _table_knots(P):
    """Knots (x, y, slopes) of the Hermite GZ curve; unused slots continue the last chord."""
    phis = jnp.stack([P[f"table_phi_{k}"] for k in range(1, N_TABLE + 1)])
    gzs = jnp.stack([P[f"table_GZ_{k}"] for k in range(1, N_TABLE + 1)])
    valid = phis > 0
    n_valid = jnp.sum(valid)
    x = jnp.concatenate([jnp.zeros(1, phis.dtype), phis])
    y = jnp.concatenate([jnp.zeros(1, gzs.dtype), gzs])
    last = n_valid
    prev = jnp.maximum(last - 1, 0)
    dx_last = x[last] - x[prev]
    chord_last = jnp.where(dx_last > 0, (y[last] - y[prev]) / jnp.where(dx_last > 0, dx_last, 1.0), P["GM"])
    k = jnp.arange(N_TABLE + 1)
    pad = k > last
    x = jnp.where(pad, x[last] + (k - last) * 1.0, x)
    y = jnp.where(pad, y[last] + chord_last * (x - x[last]), y)
    h = x[1:] - x[:-1]
    chords = (y[1:] - y[:-1]) / h
    inner = 0.5 * (chords[:-1] + chords[1:])
    GM = jnp.reshape(jnp.asarray(P["GM"], dtype=chords.dtype), (1,))
    slopes = jnp.concatenate([GM, inner, chords[-1:]])
    slopes = jnp.where((k >= last) & (k > 0), chord_last, slopes)
    return x, y, slopes


def _hermite(x, y, m, a):
    """Cubic Hermite through (x, y) with slopes m, at a >= 0; linear past the end."""
    i = jnp.clip(jnp.searchsorted(x, a, side="right") - 1, 0, x.shape[0] - 2)
    h = x[i + 1] - x[i]
    s = a - x[i]
    d = (y[i + 1] - y[i]) / h
    c2 = (3.0 * d - 2.0 * m[i] - m[i + 1]) / h
    c3 = (m[i] + m[i + 1] - 2.0 * d) / h**2
    inside = y[i] + m[i] * s + c2 * s**2 + c3 * s**3
    beyond = y[-1] + m[-1] * (a - x[-1])
    return jnp.where(a > x[-1], beyond, inside)


def has_table(P: Mapping[str, ArrayLike]) -> Array:
    return P["table_phi_1"] > 0


def _gz(P, knots, phi):
    """GZ from the polynomial, or from the table when knots are given (None: no table, known when traced)."""
    poly = P["GM"] * phi + P["GZ_phi3"] * phi**3 + P["GZ_phi5"] * phi**5
    if knots is None:
        return poly
    x, y, m = knots

    def table():
        side = jax.lax.stop_gradient(jnp.where(phi >= 0, 1.0, -1.0))
        return side * _hermite(x, y, m, side * phi)

    present = has_table(P)
    if jnp.ndim(present) or jnp.shape(poly) != jnp.shape(phi):   # a batch of tables: select
        return jnp.where(present, table(), poly)
    # a branch, not a select: a ship without a table (the usual case) skips the spline's search
    return jax.lax.cond(present, table, lambda: poly)


def gz(P: Mapping[str, ArrayLike], phi: ArrayLike) -> Array:
    """Righting arm GZ(phi) in m (odd in phi, slope GM at 0)."""
    return _gz(P, _table_knots(P), phi)


# --------------------------------------------------------------------------
# Forces and accelerations
# --------------------------------------------------------------------------

def prime_variables(P: Mapping[str, ArrayLike], s: State) -> tuple[Array, dict[str, Any]]:
    """U and the prime variables the hydrodynamic terms use."""
    U, u, v, p, r = prime.to_prime(s.u, s.v, s.p, s.r, P["L"])
    q = {"u1": u, "v": v, "p": p, "r": r, "phi": s.phi, "d": s.delta,
         "ua": (U - P["U_norm"]) / U, "na": (s.n - P["n_norm"]) / P["n_norm"]}
    return U, q


def _monomials(terms, q, like):
    return jnp.stack([jnp.broadcast_to(jnp.asarray(f(q), like.dtype), like.shape) for f in terms.values()])


def hydrodynamic_forces(P: Mapping[str, ArrayLike], q: ArrayLike) -> Array:
    """Prime [X' Y' K' N'] of eq. 35-38 (with the external terms). The
    monomials are formed once and shared by Y, K and N (one small matvec)."""
    like = q["v"]
    lat = _monomials(LATERAL_TERMS, q, like)
    sur = _monomials(SURGE_TERMS, q, like)
    cx = jnp.stack([P[f"X_{k}"] for k in SURGE_TERMS])
    c = jnp.stack([jnp.stack([P[f"{a}_{k}"] for k in LATERAL_TERMS]) for a in "YKN"])
    X = cx @ sur + P["X_ext"]
    YKN = c @ lat + jnp.stack([P["Y_ext"], P["K_ext"], P["N_ext"]])
    return jnp.concatenate([X[None], YKN])


def added_mass_matrix(P: Mapping[str, ArrayLike]) -> Array:
    z = 0.0 * P["Y_vdot"]
    return jnp.array([
        [P["X_udot"], z, z, z],
        [z, P["Y_vdot"], P["Y_pdot"], P["Y_rdot"]],
        [z, P["K_vdot"], P["K_pdot"], P["K_rdot"]],
        [z, P["N_vdot"], P["N_pdot"], P["N_rdot"]],
    ])


def mass_matrix(P: Mapping[str, ArrayLike], phi: ArrayLike) -> Array:
    """Prime M_RB(phi) - M_A for nu' = [u' v' p' r']."""
    return rigid_body.mass_matrix_4dof_heeled(P["m"], P["x_G"], P["z_G"], P["I_x"], P["I_z"], phi) - added_mass_matrix(P)


def inverse_mass_si(P: Mapping[str, ArrayLike]) -> Array:
    """Contract hook: the SI map from an external load [X, Y, K, N] to [u_dot, v_dot, p_dot, r_dot].
    The heeled M'(phi) is taken upright (phi = 0): the loads are small and the heel coupling of the
    mass matrix is second order in them; the steady equilibria (zero accelerations) do not depend
    on M at all."""
    return prime_inverse_mass_si(mass_matrix(P, jnp.zeros_like(P["m"])), P["L"], P["rho"])


def body_accelerations(P: Mapping[str, ArrayLike], s: State) -> tuple[Any, Any, Any, Any]:
    """SI (u_dot, v_dot, p_dot, r_dot)."""
    U, q = prime_variables(P, s)
    L = P["L"]
    tau = hydrodynamic_forces(P, q)
    W = 2.0 * P["g"] * P["nabla"] / (L**2 * U**2)  # rho g nabla / (rho/2 L^2 U^2)
    tau = tau.at[2].add(-W * gz(P, s.phi) / L)
    nu = (q["u1"], q["v"], q["p"], q["r"])
    c = rigid_body.coriolis_forces_4dof_heeled(P["m"], P["x_G"], P["z_G"], nu, s.phi)
    acc = jnp.linalg.solve(mass_matrix(P, s.phi), tau - c)
    return prime.accelerations_from_prime(acc, U, L)


def linear_prime(P: Mapping[str, ArrayLike], s: State, include_rudder_inflow: bool = True) -> tuple[Any | Array, Array, Array, Array]:
    """(M, F, G, U) of eq. 40-42 at straight running (v = p = r = phi = delta = 0), prime.

    F rows Y, K, N; columns v', p', r', phi, psi. The Delta u' terms of eq. 41
    are the u'_a couplings (Y_vu, Y_pu, Y_ru, ...); the Coriolis terms are
    -m u' (Y), +m z_G u' (K), -m x_G u' (N) (eq. 32 with Newton's sign; the
    the paper prints +m x_G Delta u' in the N row). G adds the u'_a and n'_a
    couplings of the delta term. The rudder force is a polynomial in delta
    here, so include_rudder_inflow changes nothing."""
    U, q = prime_variables(P, s)
    ua, na, u1 = q["ua"], q["na"], q["u1"]
    L = P["L"]
    W = 2.0 * P["g"] * P["nabla"] / (L**2 * U**2)
    m = P["m"]
    coriolis = {"Y": -m * u1, "K": m * P["z_G"] * u1, "N": -m * P["x_G"] * u1}

    def row(c):
        return jnp.stack([P[f"{c}_v"] + P[f"{c}_vu"] * ua, P[f"{c}_p"] + P[f"{c}_pu"] * ua,
                          P[f"{c}_r"] + P[f"{c}_ru"] * ua + coriolis[c], P[f"{c}_phi"], 0.0 * U])

    F = jnp.stack([row("Y"), row("K").at[3].add(-W * P["GM"] / L), row("N")])
    G = jnp.stack([P[f"{c}_delta"] + P[f"{c}_deltau"] * ua + P[f"{c}_deltan"] * na for c in "YKN"])
    M = mass_matrix(P, 0.0 * U)[1:, 1:]
    return M, F, G, U


# --------------------------------------------------------------------------
# Fast form: coefficient lists and GZ knots once per rollout, the heeled mass
# matrix solved elementwise (no batched LAPACK call in the step). A term whose
# coefficient is known to be 0 when the rollout is traced (a concrete value,
# not a tracer: e.g. a term the ship file leaves out, in a Monte-Carlo that
# does not perturb it) is left out of the step; a traced coefficient always
# keeps its term, so gradients and vmapped parameters are unaffected.
# --------------------------------------------------------------------------

def _known_zero(c):
    return not isinstance(c, jax.core.Tracer) and not np.any(np.asarray(c))


def _terms(P, prefix, table):
    return [(P[f"{prefix}_{k}"], k) for k in table if not _known_zero(P[f"{prefix}_{k}"])]


def fast_prepare(P: Mapping[str, ArrayLike]) -> dict[str, Any]:
    """Constants of the fast form: the params, the non-zero terms of each force, the GZ knots."""
    poly_only = not isinstance(P["table_phi_1"], jax.core.Tracer) and float(P["table_phi_1"]) <= 0.0
    return {
        "P": P,
        "X": _terms(P, "X", SURGE_TERMS),
        "YKN": [_terms(P, a, LATERAL_TERMS) for a in "YKN"],
        "ext": [None if _known_zero(P[f"{a}_ext"]) else P[f"{a}_ext"] for a in "XYKN"],
        "knots": None if poly_only else _table_knots(P),
        "W0": 2.0 * P["g"] * P["nabla"] / P["L"] ** 2,   # W' U^2
        "inv_n_norm": 1.0 / P["n_norm"],
    }


def _force(terms, monomials, ext, like):
    total = pairwise_sum([c * monomials[k] for c, k in terms], 0.0 * like)
    return total if ext is None else total + ext


def fast_body_accelerations(F: Mapping[str, ArrayLike], s: State, sincos: Callable[[ArrayLike], tuple[Array, Array]]) -> tuple[Any, Any, Any, Any]:
    """SI (u_dot, v_dot, p_dot, r_dot), elementwise over the state's batch shape."""
    P = F["P"]
    L = P["L"]
    U2 = s.u * s.u + s.v * s.v
    inv_U = jax.lax.rsqrt(U2)
    U = U2 * inv_U
    q = {"u1": s.u * inv_U, "v": s.v * inv_U, "p": s.p * (L * inv_U), "r": s.r * (L * inv_U), "phi": s.phi,
         "d": s.delta, "ua": 1.0 - P["U_norm"] * inv_U, "na": (s.n - P["n_norm"]) * F["inv_n_norm"]}
    sur = {k: SURGE_TERMS[k](q) for _, k in F["X"]}
    lat = {k: LATERAL_TERMS[k](q) for row in F["YKN"] for _, k in row}
    X = _force(F["X"], sur, F["ext"][0], s.u)
    Y, K, N = (_force(row, lat, ext, s.u) for row, ext in zip(F["YKN"], F["ext"][1:]))
    K = K - F["W0"] * inv_U * inv_U * _gz(P, F["knots"], s.phi) / L
    cphi = sincos(s.phi)[1]
    nu = (q["u1"], q["v"], q["p"], q["r"])
    cor = rigid_body.coriolis_forces_4dof_heeled(P["m"], P["x_G"], P["z_G"], nu, s.phi, cos_phi=cphi)
    M = rigid_body.mass_matrix_4dof_heeled(P["m"], P["x_G"], P["z_G"], P["I_x"], P["I_z"], s.phi,
                                           cos_phi=cphi, as_rows=True)
    MA = added_mass_matrix(P)
    # surge decouples: M_A has structural zeros between surge and (sway, roll, yaw)
    M = [[M[i][j] - MA[i, j] if (i == 0) == (j == 0) else 0.0 for j in range(4)] for i in range(4)]
    acc = solve_elementwise(M, [X - cor[0], Y - cor[1], K - cor[2], N - cor[3]])
    return prime.accelerations_from_prime(acc, U, L)


FAST = FastForm(prepare=fast_prepare, body_accelerations=fast_body_accelerations)

IDENTIFICATION = IdentificationHints(free_sections=("surge", "sway", "roll", "yaw"), skip_zero=True)


# --------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------

# validate_params's ranges as a box, for the fit (jaxship.models.Bound)
BOUNDS = {k: Bound(0.0) for k in ("L", "rho", "g", "nabla", "U_norm", "n_norm", "m", "I_x", "I_z")}


def validate_params(P: Mapping[str, ArrayLike]) -> list[Any]:
    """Messages for a ship file whose values the structure cannot use."""
    msgs = []
    for key in ("L", "rho", "g", "nabla", "U_norm", "n_norm", "m", "I_x", "I_z"):
        if float(P[key]) <= 0:
            msgs.append(f"{key} must be > 0 (got {float(P[key])})")
    phis = [float(P[f"table_phi_{k}"]) for k in range(1, N_TABLE + 1)]
    used = [p > 0 for p in phis]
    n_used = sum(used)
    if n_used:
        if not all(used[:n_used]) or any(used[n_used:]):
            msgs.append("[restoring] table points must be table_phi_1 .. table_phi_K with no gaps "
                        f"(given: {[f'table_phi_{k + 1}' for k, u in enumerate(used) if u]})")
        pts = phis[:n_used]
        for k in range(1, n_used):
            if pts[k] <= pts[k - 1]:
                msgs.append(f"[restoring] table_phi_{k + 1} ({pts[k]:.6g} rad) must exceed table_phi_{k} "
                            f"({pts[k - 1]:.6g} rad): angles must increase")
        if float(P["GZ_phi3"]) != 0 or float(P["GZ_phi5"]) != 0:
            msgs.append("[restoring] give either the GZ table (table_phi_k, table_GZ_k) or the polynomial "
                        "(GZ_phi3, GZ_phi5), not both")
    for k in range(n_used + 1, N_TABLE + 1):
        if float(P[f"table_GZ_{k}"]) != 0:
            msgs.append(f"[restoring] table_GZ_{k} is given without table_phi_{k}")
    return msgs


def validate_state(P: Mapping[str, ArrayLike], s: State) -> list[Any]:
    problems = []
    if float(jnp.hypot(s.u, s.v)) <= 0.0:
        problems.append("u, v: speed U = sqrt(u^2 + v^2) must be > 0; the Blanke & Jensen model is "
                        "non-dimensional in U (prime system) and is singular at U = 0")
    return problems
