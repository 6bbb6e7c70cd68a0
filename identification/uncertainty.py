"""Uncertainty and identifiability at an optimum.

The residuals are normalised by the noise sigmas, so with J = dr/dz (z the
relative parameter changes of losses.ParameterSet) the Fisher information is
F = J^T J and, for a correct model with Gaussian noise of the declared
sigmas, cov(z) = F^-1 (with priors among the rows, the posterior covariance
of the MAP estimate). Standard errors of theta are scale * sqrt(diag cov).

Cramer-Rao lower bound: the same F^-1 evaluated at the true parameters for
the chosen trials and noise (crlb()); no unbiased estimator does better.

Identifiability: the SVD J = U S V^T. In z units, the parameter combination
V[:, i] is determined to +-1/S_i (relative). Combinations with 1/S_i above
`threshold` are ones the trials cannot separate; they are named with their
dominant parameters, and a heuristic says which extra manoeuvre excites them.
A coefficient is poorly identified if its relative standard error exceeds
`threshold` (default 10%).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import jax.numpy as jnp
import numpy as np

from jaxship import models

from typing import TYPE_CHECKING

if TYPE_CHECKING:   # annotations only
    from collections.abc import Sequence
    from identification.loss_base import Loss
    from jax.typing import ArrayLike
    from types import ModuleType
    from typing import Any

Z95 = 1.959963984540054


@dataclass
class Identifiability:
    names: list
    values: np.ndarray
    se: np.ndarray                # absolute standard errors, theta units
    rel_se: np.ndarray            # se / |theta|
    corr: np.ndarray
    singular_values: np.ndarray
    weak: list = field(default_factory=list)        # [{"sd": 1/S, "combination": [(name, weight)], "suggest": str}]
    poorly: list = field(default_factory=list)      # names with rel_se > threshold
    threshold: float = 0.1
    condition: float = float("nan")
    n_data: int = 0
    noise_scale: float = 1.0
    nuisance_sd_z: object = None  # sd of the nuisance entries of z (initial states, switch instants), z units

    def interval(self, level_z: float = Z95) -> tuple[np.ndarray, np.ndarray]:
        return self.values - level_z * self.se, self.values + level_z * self.se

    def to_dict(self) -> dict[str, Any]:
        lo, hi = self.interval()
        return {
            "threshold_rel_se": self.threshold,
            "condition_number": self.condition,
            "noise_scale": self.noise_scale,
            "coefficients": {
                n: {"value": float(v), "se": float(s), "rel_se": float(rs), "ci95": [float(a), float(b)],
                    "identified": n not in self.poorly}
                for n, v, s, rs, a, b in zip(self.names, self.values, self.se, self.rel_se, lo, hi)},
            "poorly_identified": list(self.poorly),
            "weak_combinations": self.weak,
            "correlation": {"names": list(self.names), "matrix": np.round(self.corr, 6).tolist()},
            "singular_values": [float(s) for s in self.singular_values],
        }


# Variables a force/moment coefficient's name multiplies, after its first "_"
# (Y_vvr = Y'_{vvr} v v r; Y_vabsr = Y'_{v|r|} v |r|; N_deltau = N'_{delta u} delta u).
_FACTORS = re.compile(r"abs|phi|delta|dot|[0uvrpn]")
_MOTION = ("u", "v", "r", "p", "phi", "delta", "n")
_TIPS = {
    "heel": "a trial with large heel: a high-speed turning circle or 20/20 zigzag at higher rpm",
    "large": "larger amplitudes (35 deg turning circles both ways) for the cubic and |.| terms",
    "speed": "speed changes: rpm steps or an acceleration/deceleration trial",
    "prbs": "a pseudo-random rudder sequence (broad-band excitation of sway and yaw)",
    "products": "these terms enter mostly as products; fix all but one of each product",
}


def monomial(name: str) -> tuple[str, list[Any]] | None:
    """(force, [factors]) of a coefficient name like 'Y_vvr' -> ('Y', ['v', 'v', 'r']);
    None when the part after the first '_' is not a product of motion variables."""
    force, sep, suffix = name.partition("_")
    if not sep or force not in ("X", "Y", "K", "N") or not suffix:
        return None
    factors = _FACTORS.findall(suffix)
    if "".join(factors) != suffix:
        return None
    return force, factors


def suggest_manoeuvre(names: Sequence[str], model: ModuleType | None = None) -> str:
    """Which extra trial would excite these parameters: a heuristic from what
    each term multiplies (its monomial, see monomial()), for any model. A model
    adds advice for its other terms (its MANOEUVRE_HINTS hook, jaxship.models); terms
    its IDENTIFICATION hints list as exact products get the product advice."""
    kinds, extra = [], []
    hints = models.identification_hints(model) if model is not None else None
    products = set()
    if hints is not None:
        for n, r in hints.redundant.items():
            products |= {n, *r.partners}
    own = models.manoeuvre_hints(model) if model is not None else {}

    def add(kind):
        if kind not in kinds:
            kinds.append(kind)

    for n in names:
        mono = monomial(n)
        if mono is not None:
            force, factors = mono
            motion = [f for f in factors if f in _MOTION]
            if "phi" in factors or force == "K":
                add("heel")
            if "abs" in factors or len(motion) >= 3:
                add("large")
            if force == "X" or "u" in factors or "n" in factors:
                add("speed")
            if force in ("Y", "N", "K") and len(motion) == 1 and motion[0] in ("v", "r", "p"):
                add("prbs")
        if n in own and own[n] not in extra:
            extra.append(own[n])
        if n in products:
            add("products")
    order = ("heel", "large", "speed", "prbs", "products")
    tips = [_TIPS[k] for k in order if k in kinds] + extra
    return "; ".join(tips) or "a manoeuvre that excites these terms differently from the logged ones"


def analyse(problem: Loss, z: ArrayLike, J: ArrayLike | None = None, threshold: float = 0.1, scale_by_residual: bool = False, data_only: bool = False) -> Identifiability:
    """Covariance, standard errors, correlation and SVD at z.

    scale_by_residual: multiply the covariance by the reduced chi-square
    (when the declared sigmas are not trusted). data_only: ignore prior rows
    (the data's own Fisher information).
    """
    z = np.asarray(z, dtype=float)
    res_fn, jac = problem.compiled()
    if J is None:
        J, r = jac(jnp.asarray(z))
        J, r = np.asarray(J), np.asarray(r)
    else:
        r = np.asarray(res_fn(jnp.asarray(z)))
    npar = problem.params.size
    n_data = getattr(problem, "n_data", J.shape[0])
    rows = J[:n_data] if data_only else J
    # (multiple shooting: the [:npar] block below is the parameters' marginal
    # covariance with the free segment states integrated out)
    U, S, Vt = np.linalg.svd(rows, full_matrices=False)
    tiny = S.max() * 1e-14 if S.size else 0.0
    inv = np.where(S > tiny, 1.0 / np.maximum(S, 1e-300), np.inf)
    cov_full = (Vt.T * np.where(np.isfinite(inv), inv**2, 1e30)) @ Vt
    cov = cov_full[:npar, :npar]
    noise = 1.0
    if scale_by_residual:
        dof = max(n_data - J.shape[1], 1)
        noise = float(np.sum(r[:n_data] ** 2) / dof)
        cov = cov * noise
    params = problem.params
    values = np.asarray(params.theta(jnp.asarray(z[:npar])))
    sd_z = np.sqrt(np.maximum(np.diag(cov), 0.0))
    se = sd_z * params.scale
    rel = se / np.maximum(np.abs(values), 1e-300)
    d = np.where(sd_z > 0, sd_z, 1.0)
    corr = cov / np.outer(d, d)
    weak = []
    Sp, Vp = S, Vt[:, :npar] if Vt.shape[1] > npar else Vt
    for s, v in zip(Sp[::-1], Vp[::-1]):
        sd = 1.0 / s if s > 0 else float("inf")
        if sd <= threshold:
            break
        order = np.argsort(-np.abs(v))
        comb = [(params.names[i], round(float(v[i]), 4)) for i in order[:4] if abs(v[i]) > 0.15]
        if not comb:   # a direction of the nuisance parameters (initial states, switch instants) only
            continue
        weak.append({"sd_relative": float(sd), "combination": comb,
                     "suggest": suggest_manoeuvre([c for c, _ in comb], params.ship.model)})
    poorly = [n for n, rs in zip(params.names, rel) if not rs <= threshold]
    cond = float(S.max() / S.min()) if S.size and S.min() > 0 else float("inf")
    nuisance = np.sqrt(np.maximum(np.diag(cov_full)[npar:] * noise, 0.0))
    return Identifiability(list(params.names), values, se, rel, corr, S, weak, poorly, threshold, cond,
                           int(n_data), noise, nuisance)


def minimal_priors(problem: Loss, z: ArrayLike, rel_sd: float = 0.3, threshold: float = 0.1, J: ArrayLike | None = None) -> list:
    """The fewest coefficients (greedy) that need a prior so that every other
    free coefficient is identified (posterior relative sd <= threshold).

    With the data's Fisher information F at z, a prior of relative sd rel_sd
    on coefficient i adds 1/rel_sd^2 to F_ii (z units). Greedy: while some
    coefficient without a prior has a posterior sd (relative to its scale)
    above threshold, put a prior on the worst. A coefficient whose marginal
    variance is large only because it trades off against an unidentified
    partner thereby keeps no prior. Returns names, worst first."""
    if J is None:
        J, _ = jacobian(problem, z)
    rows = np.asarray(J)[: problem.n_data, : problem.params.size]
    F = rows.T @ rows
    names = problem.params.names
    chosen = []
    extra = np.zeros(len(names))
    while len(chosen) < len(names):
        cov = np.linalg.pinv(F + np.diag(extra), rcond=1e-15, hermitian=True)
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        sd[np.diag(F + np.diag(extra)) <= 0] = np.inf
        sd[[names.index(c) for c in chosen]] = -1.0
        worst = int(np.argmax(sd))
        if sd[worst] <= threshold:
            break
        chosen.append(names[worst])
        extra[worst] = 1.0 / rel_sd**2
    return chosen


def crlb(problem: Loss, z_true: ArrayLike | None = None) -> np.ndarray:
    """Relative Cramer-Rao lower bound (sd / |theta|) per free parameter, for
    the problem's trials and noise sigmas, at z_true (default: the problem's
    reference, i.e. build the problem around the true ship). Data only."""
    z = problem.z0() if z_true is None else np.asarray(z_true)
    return analyse(problem, z, data_only=True).rel_se


def jacobian(problem: Loss, z: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    _, jac = problem.compiled()
    J, r = jac(jnp.asarray(z))
    return np.asarray(J), np.asarray(r)


def fisher(problem: Loss, z: ArrayLike, data_only: bool = True) -> np.ndarray:
    J, _ = jacobian(problem, z)
    rows = J[: problem.n_data] if data_only else J
    return rows.T @ rows


def newey_west_lags(n: int) -> int:
    """The Newey-West (1994) automatic bandwidth floor(4 (n / 100)^(2/9)) for n scores."""
    return int(math.floor(4.0 * (max(n, 1) / 100.0) ** (2.0 / 9.0)))


def sandwich_se(problem: Loss, z: ArrayLike, J: ArrayLike | None = None, lags: int | None = 0,
                ) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors of the free coefficients (theta units) from the sandwich
    (quasi-maximum-likelihood, White 1982) covariance A B A, with A the
    Gauss-Newton inverse that `analyse` reports (the model-based CRLB, every
    parameter of z in it: coefficients, nuisance parameters, noise
    intensities) and B the outer product of the per-node scores g_k = J_k^T r_k
    of the data rows (plus J^T J of the prior and anchor rows, which are part
    of the model, not of the data). Under a correct noise model E[B] = A^-1
    and the two covariances agree; when the noise model is wrong (gusts or
    waves whose spectrum the filter's states do not have), the CRLB may be
    too narrow while the sandwich stays consistent (asymptotically; it does
    not see an error common to a whole log). adequacy.assess's se_robust is
    another sandwich: per channel, over the data rows alone.

    The rows are grouped by the problem's score_groups() (FilterError: one
    group per filter node of each log: the innovations of one update), else
    one group per data row: score_groups() -> (log id, node id) per data row,
    the data rows being the first len(log id) rows. lags: Bartlett-weighted autocovariances of the
    scores within a log up to this lag (Newey-West); 0: none (the scores of a
    correct filter are martingale differences); None: newey_west_lags(nodes
    per log). Returns (se, covariance of all of z)."""
    z = np.asarray(z, dtype=float)
    _, jac = problem.compiled()
    if J is None:
        J, r = jac(jnp.asarray(z))
    else:
        r = problem.compiled()[0](jnp.asarray(z))
    J, r = np.asarray(J), np.asarray(r)
    groups = problem.score_groups() if hasattr(problem, "score_groups") else None
    if groups is None:
        n_rows = int(getattr(problem, "n_data", J.shape[0]))
        logs, nodes = np.zeros(n_rows, dtype=int), np.arange(n_rows)
    else:
        logs, nodes = (np.asarray(a, dtype=int) for a in groups)
        n_rows = len(logs)
    scores = J[:n_rows] * r[:n_rows, None]
    B = J[n_rows:].T @ J[n_rows:]
    for lg in np.unique(logs):
        sel = logs == lg
        nd = nodes[sel]
        G = np.zeros((int(nd.max()) + 1, J.shape[1]))
        np.add.at(G, nd, scores[sel])
        B += G.T @ G
        L = newey_west_lags(len(np.unique(nd))) if lags is None else int(lags)
        for l in range(1, min(L, G.shape[0] - 1) + 1):
            C = G[l:].T @ G[:-l]
            B += (1.0 - l / (L + 1.0)) * (C + C.T)
    U, S, Vt = np.linalg.svd(J, full_matrices=False)
    tiny = S.max() * 1e-14 if S.size else 0.0
    inv2 = np.where(S > tiny, 1.0 / np.maximum(S, 1e-300) ** 2, 0.0)
    A = (Vt.T * inv2) @ Vt
    cov = A @ B @ A
    npar = problem.params.size
    se = np.sqrt(np.maximum(np.diag(cov)[:npar], 0.0)) * problem.params.scale
    return se, cov
