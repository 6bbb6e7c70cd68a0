"""Baselines in plain NumPy: the Son & Nomoto model of jaxship.models.son_nomoto
written as a NumPy user would, vectorised over a batch (every state component
an array of shape (B,)), stepped with RK4 in a Python loop; and a scipy
solve_ivp trial on the same derivative. Same equations, same params dict as
jaxship (so the benchmark compares like with like), no JAX arithmetic: the
NumPy code below is an independent implementation of the equations. The list
of polynomial hull terms (which coefficients Y_*, K_*, N_* exist) is not
repeated here: it is read from the model module (son_nomoto._LATERAL_TERMS),
and the monomials are formed below from each term's name.
"""

from __future__ import annotations

import math

import numpy as np

from jaxship.models.son_nomoto import _LATERAL_TERMS

# suffixes of the lateral hull terms, in the model's order (the source of the term list)
LATERAL_NAMES = tuple(name for name, _ in _LATERAL_TERMS)
_VARIABLES = ("phi", "v", "r", "p")   # how a term's name spells its monomial: e.g. "vvphi" = v^2 phi


def _powers(name):
    """{variable: power} of a hull term's monomial from its name ("vrr" -> {v: 1, r: 2})."""
    powers, rest = {}, name
    while rest:
        var = next((x for x in _VARIABLES if rest.startswith(x)), None)
        if var is None:
            raise ValueError(f"cannot read the monomial of hull term {name!r}")
        powers[var] = powers.get(var, 0) + 1
        rest = rest[len(var):]
    return powers


_LAT_POWERS = tuple(_powers(n) for n in LATERAL_NAMES)


def _monomials(var):
    """The lateral monomials (in LATERAL_NAMES order) from {v, r, p, phi} arrays: as many multiplies as
    writing them out by hand (v**3, v**2 * r, ...)."""
    out = []
    for pw in _LAT_POWERS:
        term = None
        for k, e in pw.items():
            f = var[k] if e == 1 else var[k] ** e
            term = f if term is None else term * f
        out.append(term)
    return out


class NumpyShip:
    def __init__(self, params):
        self.P = P = {k: float(v) for k, v in params.items()}
        m, m_y = P["m"], P["m_y"]
        a, b = m_y * P["alpha_y"], -m_y * P["l_y"]
        M = np.array([[m + P["m_x"], 0, 0, 0], [0, m + m_y, b, a], [0, b, P["I_x"] + P["J_x"], 0],
                      [0, a, 0, P["I_z"] + P["J_z"]]])
        self.Minv = np.linalg.inv(M)  # once, as a NumPy user would
        self.C = {s: np.array([P[f"{s}_{n}"] for n in LATERAL_NAMES]) for s in "YKN"}

    def derivatives(self, x, c):
        """x: (10, B) [u v r x y psi p phi delta n]; c: (2, B) [delta_c, n_c] -> (10, B)."""
        P = self.P
        L = P["L"]
        uu, vv, rr, _, _, psi, pp, phi, delta, n = x
        U = np.sqrt(uu**2 + vv**2)
        u, v, r, p = uu / U, vv / U, rr * L / U, pp * L / U
        n_rps = n / 60.0
        gamma = np.where(v > 0, P["gamma_pos"], P["gamma_neg"])
        v_R = gamma * v + P["c_Rr"] * r + P["c_Rrrr"] * r**3 + P["c_Rrrv"] * r**2 * v
        u_P = u * ((1 - P["w_p"]) + P["tau"] * ((v + P["x_p"] * r) ** 2 + P["c_pv"] * v + P["c_pr"] * r))
        J = u_P * U / (n_rps * P["D"])
        K_T = P["K_T0"] + P["K_T1"] * J
        u_R = u_P * P["epsilon"] * np.sqrt(1 + 8 * P["k"] * K_T / (math.pi * J**2))
        alpha_R = delta + np.arctan(v_R / u_R)
        lam = P["aspect_ratio"]
        F_N = -(6.13 * lam / (lam + 2.25)) * (P["A_R"] / L**2) * (u_R**2 + v_R**2) * np.sin(alpha_R)
        T = 2 * P["D"] ** 4 / (U**2 * L**2) * K_T * n_rps * np.abs(n_rps)
        cd, sd = np.cos(delta), np.sin(delta)
        mono = np.stack(_monomials({"v": v, "r": r, "p": p, "phi": phi}))
        X = (P["X_uu"] * u**2 + (1 - P["t"]) * T + P["X_vr"] * v * r + P["X_vv"] * v**2 + P["X_rr"] * r**2
             + P["X_phiphi"] * phi**2 + P["c_RX"] * F_N * sd)
        Y = self.C["Y"] @ mono + (1 + P["a_H"]) * F_N * cd
        K = self.C["K"] @ mono - (1 + P["a_H"]) * P["z_R"] * F_N * cd
        N = self.C["N"] @ mono + (P["x_R"] + P["a_H"] * P["x_H"]) * F_N * cd
        W = 2 * P["g"] * P["nabla"] / (L**2 * U**2)
        m = P["m"]
        tau = np.stack([X + (m + P["m_y"]) * v * r, Y - (m + P["m_x"]) * u * r,
                        K + P["m_x"] * P["l_x"] * u * r - W * (P["GM"] / L) * phi, N - Y * P["x_G"]])
        acc = self.Minv @ tau
        lin, ang = U**2 / L, U**2 / L**2
        cphi, cpsi, spsi = np.cos(phi), np.cos(psi), np.sin(psi)
        cmd = np.clip(c[0], -P["delta_max"], P["delta_max"])
        delta_dot = np.clip((cmd - delta) / P["T_rudder"], -P["delta_dot_max"], P["delta_dot_max"])
        n_cmd = np.clip(c[1], -P["n_max"], P["n_max"])
        fast = n_rps > P["n_low"]
        Tm = np.where(fast, P["T_m_coeff"] / np.where(fast, n_rps, 1.0), P["T_m_low"])
        return np.stack([acc[0] * lin, acc[1] * lin, acc[3] * ang,
                         uu * cpsi - vv * spsi * cphi, uu * spsi + vv * cpsi * cphi, rr * cphi,
                         acc[2] * ang, pp, delta_dot, (n_cmd - n) / Tm])

    def rk4(self, x, c, dt):
        k1 = self.derivatives(x, c)
        k2 = self.derivatives(x + dt / 2 * k1, c)
        k3 = self.derivatives(x + dt / 2 * k2, c)
        k4 = self.derivatives(x + dt * k3, c)
        return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    def final_state(self, x0, c, dt, steps):
        x = np.array(x0, dtype=float)
        for _ in range(steps):
            x = self.rk4(x, c, dt)
        return x


def per_step_final(container, x0, ui, dt, steps):
    """A per-step NumPy loop over one ship with a container(x, ui) -> xdot function."""
    x = np.array(x0, dtype=float)
    ui = np.asarray(ui, dtype=float)
    for _ in range(steps):
        k1 = container(x, ui)
        k2 = container(x + dt / 2 * k1, ui)
        k3 = container(x + dt / 2 * k2, ui)
        k4 = container(x + dt * k3, ui)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def solve_ivp_trial(ship: NumpyShip, x0, c, duration, rtol=1e-6):
    """scipy RK45 (rtol 1e-6, atol 1e-9) on one ship; returns (final state, number of RHS evaluations)."""
    from scipy.integrate import solve_ivp

    c2 = np.asarray(c, dtype=float).reshape(2, 1)
    sol = solve_ivp(lambda t, x: ship.derivatives(x.reshape(10, 1), c2)[:, 0], (0.0, duration),
                    np.asarray(x0, dtype=float), method="RK45", rtol=rtol, atol=1e-9)
    return sol.y[:, -1], sol.nfev
