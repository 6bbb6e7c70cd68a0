"""Losses for identification, as residual vectors r(z) over a flat vector z of
scaled free parameters (the cost is 0.5 |r|^2).

Parameter scaling (ParameterSet): coefficients span five orders of
magnitude, so the optimiser sees z with

    theta_i = theta_ref_i + scale_i * z_i,   scale_i = |theta_ref_i|

i.e. z is the relative change from the reference (the start), and the
multiplier s_i = theta_i / theta_ref_i = 1 + sign * z_i. A reference of 0
gets a scale from its group's typical magnitude.

Losses (any Ship, any model module; several logs fit jointly):

  OutputError       simulate every trial from its logged inputs and its
                    approach state; compare every measured channel at the
                    log's sample times (the simulation is interpolated
                    linearly), weighted by 1/sigma. Heading residuals are
                    wrapped to (-pi, pi].
  MultipleShooting  the same, with each trial cut into segments whose
                    initial states are free; continuity defects
                    (x_end(segment i) - x0(segment i+1)) / state_scale * w
                    are residuals too. Better behaved for long or unstable
                    trials.
  EquationError     regression of the model's accelerations on numerically
                    differentiated, smoothed measured states; needs u v r p
                    phi (and the rudder, rpm) measured. Fast, biased by the
                    smoothing: an initial guess.

Priors (optional): Gaussian on theta, appended as residuals
(theta - mean)/sd; a fit with priors is a MAP estimate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

import jaxship
from identification.trials.prepare import PreparedLog, PrescribedInputs  # noqa: F401  (old import path)
from jaxship import models
from jaxship.simulate import simulate
from jaxship.state import STATE_FIELDS, Control, State

# Natural sizes of the state fields, for continuity defects and smoothing.
STATE_SCALES = {"u": 0.1, "v": 0.1, "r": 1e-3, "x": 1.0, "y": 1.0, "psi": 1e-2, "p": 1e-3, "phi": 1e-3,
                "delta": 1e-2, "n": 1.0}


def redundant_terms(ship, names) -> dict:
    """{name: reason} for the names the trials cannot separate from the rest of
    `names` (the model's IDENTIFICATION hints); fix them at their file values."""
    return models.redundant_terms(ship, names)


def free_names(ship, free=None) -> list[str]:
    """Resolve a free-parameter spec: None (the model's default free set,
    jaxship.models.default_free), a comma string or list mixing group names
    and parameter names."""
    groups = set(ship.groups.values())
    if free is None:
        free = models.default_free(ship)
    if isinstance(free, str):
        free = [s.strip() for s in free.split(",") if s.strip()]
    out = []
    for item in free:
        if item in groups:
            out.extend(n for n in ship.names(item) if n not in out)
        elif item in ship.params:
            if item not in out:
                out.append(item)
        else:
            raise KeyError(f"{item!r} is neither a parameter nor a group of {ship.name}; "
                           f"groups: {sorted(groups)}")
    if not out:
        raise ValueError("no free parameters")
    return out


# an open physical bound (C_1 > 0) is kept this fraction of the coefficient's scale inside
OPEN_INSET = 1e-6


@dataclass
class ParameterSet:
    """Which parameters are free, their scaling, bounds and priors."""

    ship: object
    names: list
    bounds: dict = field(default_factory=dict)   # name -> (lo, hi) in theta units (None = open)
    priors: dict = field(default_factory=dict)   # name -> (mean, sd) in theta units

    def __post_init__(self):
        self.names = list(self.names)
        ref = np.array([float(self.ship.params[n]) for n in self.names])
        scale = np.abs(ref)
        for i, n in enumerate(self.names):
            if scale[i] == 0.0:
                same = [abs(float(v)) for k, v in self.ship.params.items()
                        if self.ship.groups.get(k) == self.ship.groups.get(n) and float(v) != 0.0]
                scale[i] = 0.1 * float(np.median(same)) if same else 1.0
        self.ref = ref
        self.scale = scale
        for n in list(self.bounds) + list(self.priors):
            if n not in self.names:
                raise KeyError(f"bound/prior for {n!r}, which is not a free parameter")

    @property
    def size(self):
        return len(self.names)

    def theta(self, z):
        return jnp.asarray(self.ref) + jnp.asarray(self.scale) * z

    def z_of(self, theta_values):
        return (np.asarray(theta_values, dtype=float) - self.ref) / self.scale

    def ship_at(self, z):
        th = self.theta(z)
        params = dict(self.ship.params)
        for i, n in enumerate(self.names):
            params[n] = th[i]
        return self.ship.replace(params=params)

    def values(self, z) -> dict:
        th = np.asarray(self.theta(jnp.asarray(z)))
        return {n: float(v) for n, v in zip(self.names, th)}

    def physical_bounds(self) -> dict:
        """{name: jaxship.models.Bound} of the free coefficients whose model declares
        a physical range (the model's BOUNDS: C_1 > 0, w_P0 in [0, 1), ...)."""
        table = models.parameter_bounds(self.ship.model)
        return {n: table[n] for n in self.names if n in table}

    def z_bounds(self):
        """(lo, hi) of z: the bounds given, intersected with the physical ranges
        (an open end, C_1 > 0, is kept OPEN_INSET x scale inside, so that a
        coefficient on it still makes a valid ship)."""
        lo = np.full(self.size, -np.inf)
        hi = np.full(self.size, np.inf)
        for n, (a, b) in self.bounds.items():
            i = self.names.index(n)
            za = -np.inf if a is None else (a - self.ref[i]) / self.scale[i]
            zb = np.inf if b is None else (b - self.ref[i]) / self.scale[i]
            lo[i], hi[i] = min(za, zb), max(za, zb)
        for n, b in self.physical_bounds().items():
            i = self.names.index(n)
            if b.lo is not None:
                inset = 0.0 if b.lo_closed else OPEN_INSET * self.scale[i]
                lo[i] = max(lo[i], (b.lo + inset - self.ref[i]) / self.scale[i])
            if b.hi is not None:
                inset = 0.0 if b.hi_closed else OPEN_INSET * self.scale[i]
                hi[i] = min(hi[i], (b.hi - inset - self.ref[i]) / self.scale[i])
        return lo, hi

    def prior_residuals(self, z):
        if not self.priors:
            return jnp.zeros((0,))
        th = self.theta(z)
        idx = np.array([self.names.index(n) for n in self.priors])
        mean = np.array([m for m, _ in self.priors.values()])
        sd = np.array([s for _, s in self.priors.values()])
        return (th[idx] - mean) / sd


def check_positive(value, name, what="must be a finite number > 0"):
    """value as a float, or a ParameterError naming it when it is not a finite number > 0."""
    from jaxship.errors import ParameterError

    try:
        ok = np.isfinite(float(value)) and float(value) > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ParameterError(f"{name} = {value!r}: {what}")
    return float(value)


def check_dt(dt, name="dt"):
    """A simulation step must be a finite number > 0 (ParameterError naming it)."""
    return check_positive(dt, name, "the simulation step must be a finite number of seconds > 0")


# Initial-state fields that may be estimated (nuisance parameters of output error).
ESTIMABLE_INITIAL = ("u", "v", "r", "p", "phi", "psi", "x", "y")


def initial_fields(logs, prepared, spec):
    """Per log, the initial-state fields estimated as nuisance parameters.

    spec None or "none": none (the log's initial_state, else its first samples);
    "auto": for each log whose sidecar gives no initial_state, its measured
    fields among ESTIMABLE_INITIAL (plus v, which starts at 0 on a straight
    approach, is left alone when not measured); "all" / "measured": those
    fields for every log; a list of field names: those for every log where
    measured; a list of lists: per log, as given."""
    if spec is None or spec == "none":
        return [[] for _ in logs]
    if isinstance(spec, str):
        if spec not in ("auto", "all", "measured"):
            raise ValueError(f"estimate_initial {spec!r}: use 'none', 'auto', 'all' or a list of state fields")
        out = []
        for lg, p in zip(logs, prepared):
            chans = [c["name"] for c in p.channels]
            fields = [f for f in ESTIMABLE_INITIAL if f in chans]
            if spec == "auto" and lg.meta.get("initial_state"):
                fields = []
            out.append(fields)
        return out
    spec = list(spec)
    if spec and all(isinstance(s, (list, tuple)) for s in spec):
        if len(spec) != len(logs):
            raise ValueError(f"estimate_initial: {len(spec)} lists for {len(logs)} logs")
        lists = [list(s) for s in spec]
    else:
        lists = []
        for p in prepared:
            chans = [c["name"] for c in p.channels]
            lists.append([f for f in spec if f in chans])
    for fields in lists:
        for f in fields:
            if f not in ESTIMABLE_INITIAL:
                raise ValueError(f"estimate_initial: {f!r} is not one of {ESTIMABLE_INITIAL}")
    return lists


def relative_prior(params: ParameterSet, names, rel_sd):
    """Gaussian priors centred on the reference values with sd = rel_sd*|ref|."""
    out = {}
    for n in names:
        i = params.names.index(n)
        out[n] = (float(params.ref[i]), float(rel_sd * params.scale[i]))
    return out


class _Loss:
    """Shared parts: residual function over z, data/prior row split."""

    method = "rk4"
    data = None

    def data_residuals(self, z, data=None):
        raise NotImplementedError

    def residuals(self, z, data=None):
        """Data residuals followed by prior residuals (theta - mean)/sd."""
        return jnp.concatenate([self.data_residuals(z, data), self.params.prior_residuals(z[: self.params.size])])

    def compiled(self):
        """(residuals(z), jacobian(z) -> (J, r)) of the full residual vector
        (data and priors), jitted.

        The data residuals and their jacobian (jax.jacfwd) are compiled once
        per problem and cached on it; the copies that with_data / with_priors /
        with_bounds make share them, because the measurements enter as an
        argument, not as constants. The prior rows are linear in z and are
        appended outside the compiled part."""
        family = self.__dict__.get("_family")
        if family is None:
            res = jax.jit(lambda z, d: self.data_residuals(z, d))
            jac = jax.jit(self._data_jacobian)
            family = self._family = (res, jac, self.sigma_rows())
        res, jac, traced_sigmas = family
        data, Jp, params = self.data, self.prior_jacobian(), self.params
        # sigmas set by with_sigmas after the family was traced: rescale the channel rows
        rows = self.sigma_rows()
        w = None if rows is None or np.array_equal(rows, traced_sigmas) else jnp.asarray(traced_sigmas / rows)

        def weighted(r, J=None):
            if w is None:
                return r if J is None else (J, r)
            n = len(w)
            r = jnp.concatenate([r[:n] * w, r[n:]])
            return r if J is None else (jnp.concatenate([J[:n] * w[:, None], J[n:]]), r)

        def residuals(z):
            r = weighted(res(z, data))
            if not len(Jp):
                return r
            return jnp.concatenate([r, params.prior_residuals(jnp.asarray(z)[: params.size])])

        def jacobian(z):
            J, r = jac(z, data)
            J, r = weighted(r, J)
            if not len(Jp):
                return J, r
            return (jnp.concatenate([J, jnp.asarray(Jp)]),
                    jnp.concatenate([r, params.prior_residuals(jnp.asarray(z)[: params.size])]))

        return residuals, jacobian

    def sigma_rows(self):
        """The noise sigma of every channel row of the data residuals (the
        first rows, in their order), or None for a loss without channels."""
        try:
            view = self.output_error_view() if self.kind != "output-error" else self
        except NotImplementedError:
            return None
        prepared = getattr(view, "prepared", None)
        if prepared is None:
            return None
        return np.concatenate([np.full(len(c["y"]), float(c["sigma"])) for p in prepared for c in p.channels])

    def with_sigmas(self, sigmas):
        """A copy whose channels are weighted by other noise sigmas (SI): one
        {channel: sigma} for every log, or a list of them, one per log;
        channels not named keep theirs. The logs' metadata "sigmas" carry the
        new values too (so with_params, fit_key and reports see them). The
        copy shares the compiled functions: its channel rows are rescaled by
        (traced sigma / new sigma), exact for a loss whose data residuals are
        (predicted - measured) / sigma (output error, multiple shooting). A
        loss in which the sigmas enter otherwise (filter error: R in the
        Kalman gain) overrides this method."""
        import copy

        from identification.trials import TrialLog
        self.compiled()   # trace first, so that the copy shares the family and its traced sigmas
        per_log = list(sigmas) if isinstance(sigmas, (list, tuple)) else [sigmas] * len(self.logs)
        if len(per_log) != len(self.logs):
            raise ValueError(f"with_sigmas: {len(per_log)} sigma sets for {len(self.logs)} logs")
        view = self.output_error_view() if self.kind != "output-error" else self
        logs, prepared = [], []
        for lg, p, sig in zip(self.logs, view.prepared, per_log):
            names = {c["name"] for c in p.channels}
            for name, v in sig.items():
                if name not in names:
                    raise KeyError(f"with_sigmas: {lg.name} has no fitted channel {name!r} (has {sorted(names)})")
                check_positive(v, f"sigma of {lg.name}:{name}", "a noise sigma must be a finite number > 0")
            meta = dict(lg.meta)
            meta["sigmas"] = {**meta.get("sigmas", {}), **{k: float(v) for k, v in sig.items()}}
            new_log = TrialLog(lg.t, lg.columns, meta, lg.path, dict(lg.fine_inputs))
            q = copy.copy(p)
            q.log = new_log
            q.channels = [dict(c, sigma=float(sig.get(c["name"], c["sigma"]))) for c in p.channels]
            logs.append(new_log)
            prepared.append(q)
        new = copy.copy(self)
        new.logs = logs
        if view is self:
            new.prepared = prepared
        else:
            base = copy.copy(view)
            base.logs, base.prepared = logs, prepared
            new.base = base
        return new

    def _data_jacobian(self, z, data):
        """(d data_residuals / dz, data_residuals) at z (forward mode)."""
        return jax.jacfwd(lambda z, d: (self.data_residuals(z, d),) * 2, has_aux=True)(z, data)

    def cost(self, z):
        """0.5 |residuals(z)|^2 (data and priors), through the compiled residuals."""
        r = np.asarray(self.compiled()[0](jnp.asarray(z)))
        return 0.5 * float(r @ r)

    def output_error_view(self):
        """The output-error loss over the same logs and free parameters, the
        view a fit is reported and validated in (see FitResult.as_output_error)."""
        raise NotImplementedError(f"a {self.kind} loss has no output-error view")

    def prior_jacobian(self):
        """d(prior residuals)/dz: constant (the priors are linear in z)."""
        P = self.params
        rows = np.zeros((len(P.priors), self.size))
        for k, (n, (_, sd)) in enumerate(P.priors.items()):
            i = P.names.index(n)
            rows[k, i] = P.scale[i] / sd
        return rows

    def with_data(self, logs):
        """A copy whose measurements come from other logs of the same layout
        (same times, channels, inputs: e.g. other noise seeds). It shares
        the compiled residual and jacobian, so no recompilation."""
        import copy

        self.compiled()  # compile first so that the copy shares it
        new = copy.copy(self)
        new.logs = list(logs)
        new.data = [PreparedLog(log, p.dt, [c["name"] for c in p.channels]).data()
                    for log, p in zip(logs, self.prepared)]
        for d, p in zip(new.data, self.prepared):
            if [x.shape for x in d] != [c["y"].shape for c in p.channels]:
                raise ValueError("with_data needs logs with the same sample layout")
        return new

    @property
    def n_params(self):
        return self.params.size

    def ship_at(self, z):
        return self.params.ship_at(jnp.asarray(z)[: self.params.size])

    def with_priors(self, priors):
        """A copy with other priors (shares the compiled functions)."""
        import copy
        new = copy.copy(self)
        new.params = copy.copy(self.params)
        new.params.priors = dict(priors)
        return new

    def with_bounds(self, bounds):
        """A copy with other bounds (shares the compiled functions)."""
        import copy
        new = copy.copy(self)
        new.params = copy.copy(self.params)
        new.params.bounds = dict(bounds)
        return new


class OutputError(_Loss):
    """Output-error (simulation-error) loss over one or more trial logs.

    ship: the starting Ship (any model); logs: TrialLogs; free: parameter
    names or groups (default hull, rudder, propeller, roll); dt: simulation
    step (s); channels: restrict the compared channels; priors/bounds: see
    ParameterSet; checkpoint: jax.checkpoint the scan body (for reverse mode).
    estimate_initial: initial-state fields estimated per log as nuisance
    parameters (see initial_fields: None, "auto", "all", or field names); z is
    then [coefficients, per log its fields / STATE_SCALES], and the
    covariance of the coefficients is their marginal one.
    estimate_switches: "auto" (default) = the rudder-command switch instants
    of every log whose rudder input is "estimated" (meta["switch_plan"], see
    identification.trials.switches) are nuisance parameters too, after the
    initial states: (t_s - retimed start) / SWITCH_SCALE, bounded to the
    sample interval of each switch (z_bounds); False = none (such a log's
    rudder is then its retimed replay).
    """

    kind = "output-error"

    def __init__(self, ship, logs, free=None, dt=0.1, method="rk4", channels=None, priors=None, bounds=None,
                 checkpoint=None, estimate_initial=None, estimate_switches="auto"):
        if not isinstance(logs, (list, tuple)):
            logs = [logs]
        self.logs = list(logs)
        check_dt(dt)
        self.params = ParameterSet(ship, free_names(ship, free), dict(bounds or {}), dict(priors or {}))
        self.method = method
        self.dt = float(dt)
        self.checkpoint = checkpoint
        self.prepared = [PreparedLog(log, dt, channels) for log in self.logs]
        self.n_data = sum(p.size for p in self.prepared)
        self.data = [p.data() for p in self.prepared]
        self._spec = estimate_initial
        self.init_fields = initial_fields(self.logs, self.prepared, estimate_initial)
        self._switch_spec = estimate_switches
        self.switch_plans = [lg.meta.get("switch_plan") if (estimate_switches and p.prescribe_delta) else None
                             for lg, p in zip(self.logs, self.prepared)]
        self._batches = self._groups()
        if self.n_data == 0:
            raise ValueError("the logs have no measured samples to fit")

    @property
    def size(self):
        return self.params.size + self.n_init + self.n_switch

    @property
    def n_init(self):
        """Number of nuisance parameters: estimated initial-state fields, all logs."""
        return sum(len(f) for f in self.init_fields)

    @property
    def n_switch(self):
        """Number of nuisance parameters: estimated rudder-command switch instants, all logs."""
        return sum(len(pl["index"]) for pl in self.switch_plans if pl is not None)

    def switch_offsets(self):
        """Per log, the z index of its first switch instant (None without)."""
        k, out = self.params.size + self.n_init, []
        for pl in self.switch_plans:
            out.append(None if pl is None else k)
            k += 0 if pl is None else len(pl["index"])
        return out

    def switch_times(self, z):
        """Per log, its switch instants (s) at z (None for a log without)."""
        from identification.trials.switches import SWITCH_SCALE
        z = np.asarray(z, dtype=float)
        out = []
        for pl, k in zip(self.switch_plans, self.switch_offsets()):
            if pl is None:
                out.append(None)
                continue
            n = len(pl["index"])
            dz = z[k: k + n] if len(z) >= k + n else np.zeros(n)
            out.append(pl["start"] + SWITCH_SCALE * dz)
        return out

    def z_bounds(self):
        """(lo, hi) of the full z: the coefficients' bounds, open initial
        states, each switch instant within its sample interval."""
        from identification.trials.switches import SWITCH_SCALE
        lo0, hi0 = self.params.z_bounds()
        lo, hi = np.full(self.size, -np.inf), np.full(self.size, np.inf)
        lo[: self.params.size], hi[: self.params.size] = lo0, hi0
        for pl, k in zip(self.switch_plans, self.switch_offsets()):
            if pl is not None:
                n = len(pl["index"])
                lo[k: k + n] = (pl["lo"] - pl["start"]) / SWITCH_SCALE
                hi[k: k + n] = (pl["hi"] - pl["start"]) / SWITCH_SCALE
        return lo, hi

    def z0(self):
        return np.zeros(self.size)

    def initial_states(self, z):
        """Per log, the initial state {field: value} the simulation starts from at z
        (the log's approach state plus the estimated offsets)."""
        z = np.asarray(z, dtype=float)
        out, k = [], self.params.size
        for p, fields in zip(self.prepared, self.init_fields):
            x0 = dict(p.x0)
            for f in fields:
                x0[f] = float(x0[f] + z[k] * STATE_SCALES[f]) if k < len(z) else float(x0[f])
                k += 1
            out.append(x0)
        return out

    def output_error_view(self):
        return self

    def _groups(self):
        """Logs with the same input kinds run as one vmapped scan (padded to the
        longest), so the whole problem compiles one scan body, not one per log."""
        groups = {}
        for i, p in enumerate(self.prepared):
            groups.setdefault((p.prescribe_delta, p.prescribe_n), []).append(i)
        out = []
        for (pd, pn), idx in groups.items():
            steps = max(self.prepared[i].steps for i in idx)
            ctrl = []
            for i in idx:
                c = np.stack([self.prepared[i].controls.delta_c, self.prepared[i].controls.n_c], axis=-1)
                pad = np.repeat(c[-1:], steps - len(c), axis=0)
                if pd:   # a prescribed signal's padding holds it (rate 0)
                    pad[:, 0] = 0.0
                if pn:
                    pad[:, 1] = 0.0
                ctrl.append(np.concatenate([c, pad]))
            x0 = np.stack([[self.prepared[i].x0[f] for f in STATE_FIELDS] for i in idx])
            # nuisance initial states: z index, batch row, field index, scale
            offsets = np.cumsum([self.params.size] + [len(f) for f in self.init_fields])
            scatter = [(offsets[i] + j, b, STATE_FIELDS.index(f), STATE_SCALES[f])
                       for b, i in enumerate(idx) for j, f in enumerate(self.init_fields[i])]
            switched = [(b, i) for b, i in enumerate(idx) if self.switch_plans[i] is not None]
            out.append((idx, pd, pn, steps, np.stack(ctrl), x0, scatter, switched))
        return out

    def _controls(self, ctrl, switched, ship, z):
        """The batch's controls, with the rudder rate of every log whose switch
        instants are estimated rebuilt from z (switches.step_rates)."""
        if not switched or z is None:
            return jnp.asarray(ctrl)
        from identification.trials.switches import SWITCH_SCALE, step_rates
        ctrl = jnp.asarray(ctrl)
        offsets = self.switch_offsets()
        steering = {k: ship.params[k] for k in ("delta_max", "delta_dot_max", "T_rudder")}
        for b, i in switched:
            pl, p, k = self.switch_plans[i], self.prepared[i], offsets[i]
            n = len(pl["index"])
            ts = jnp.asarray(pl["start"]) + SWITCH_SCALE * z[k: k + n]
            layouts = self.__dict__.setdefault("_switch_layouts", {})
            if i not in layouts:
                from identification.trials.switches import step_layout
                layouts[i] = step_layout(pl, p.t0, p.dt, p.steps)
            rates = step_rates(pl, p.t0, p.dt, p.steps, ts, steering, layouts[i])
            ctrl = ctrl.at[b, : p.steps, 0].set(rates)
        return ctrl

    def _x0(self, x0, scatter, z):
        if not scatter or z is None:
            return jnp.asarray(x0)
        zi, rows, cols, scale = (np.array(v) for v in zip(*scatter))
        return jnp.asarray(x0).at[rows, cols].add(z[zi] * scale)

    def simulate_batched(self, ship, z=None):
        """Trajectories (state vectors on each log's grid, padded) per log index.
        z: the full parameter vector (for the estimated initial states)."""
        trajs = {}
        for idx, pd, pn, steps, ctrl, x0, scatter, switched in self._batches:
            model = PrescribedInputs(ship, pd, pn) if (pd or pn) else ship
            x0 = self._x0(x0, scatter, z)
            ctrl = self._controls(ctrl, switched, ship, z)

            def run(x0v, c):
                return simulate(model, State.from_vector(x0v), Control.from_vector(c), dt=self.dt, steps=steps,
                                method=self.method, checkpoint=self.checkpoint, check=False).state

            states = jax.vmap(run)(x0, ctrl)
            for b, i in enumerate(idx):
                trajs[i] = jax.tree.map(lambda a: a[b], states)
        return trajs

    def local_nuisance(self):
        """Per log, the z indices of its own nuisance parameters (initial
        states, then switch instants): no other log depends on them."""
        k0 = np.cumsum([self.params.size] + [len(f) for f in self.init_fields])
        sw = self.switch_offsets()
        out = []
        for i, pl in enumerate(self.switch_plans):
            idx = list(range(k0[i], k0[i] + len(self.init_fields[i])))
            if pl is not None:
                idx += list(range(sw[i], sw[i] + len(pl["index"])))
            out.append(np.asarray(idx, dtype=int))
        return out

    def _data_jacobian(self, z, data):
        """The jacobian by blocks: each log's simulation is differentiated
        (forward mode, vmapped over the logs of a batch) only with respect to
        the coefficients and its own nuisance parameters, which are then
        scattered into their columns. The same matrix as jacfwd over all of z,
        at a fraction of the cost when many nuisance parameters are free."""
        npar = self.params.size
        local = self.local_nuisance()
        if sum(len(ix) for ix in local) == 0:
            return super()._data_jacobian(z, data)
        zc = z[:npar]
        tangents = {}
        for batch in self._batches:
            idx = batch[0]
            arrays, width = self._block_arrays(batch, local)
            zl = jnp.stack([jnp.concatenate([z[local[i]], jnp.zeros(width - len(local[i]))]) for i in idx])
            per_log = self._block_simulation(batch)
            jac = jax.jacfwd(lambda a, l, *arr: (per_log(a, l, *arr),) * 2, argnums=(0, 1), has_aux=True)
            (Jc, Jl), x = jax.vmap(jac, in_axes=(None, 0) + (0,) * len(arrays))(zc, zl, *arrays)
            for b, i in enumerate(idx):
                tangents[i] = (Jc[b], Jl[b], x[b])
        rows_J, rows_r = [], []
        data = self.data if data is None else data
        for i, (p, ys) in enumerate(zip(self.prepared, data)):
            Jc, Jl, x = tangents[i]
            r = p.residuals(jaxship.Trajectory(None, State.from_vector(x), None), ys)
            blocks = []
            for c in p.channels:
                def at(a):
                    a0, a1 = a[c["idx"], c["field"]], a[c["idx"] + 1, c["field"]]
                    return (a0 + c["w"][:, None] * (a1 - a0)) / c["sigma"]
                Ji = jnp.zeros((len(c["y"]), self.size)).at[:, :npar].set(at(Jc))
                if len(local[i]):
                    Ji = Ji.at[:, local[i]].set(at(Jl)[:, : len(local[i])])
                blocks.append(Ji)
            rows_J.append(jnp.concatenate(blocks))
            rows_r.append(r)
        return jnp.concatenate(rows_J), jnp.concatenate(rows_r)

    def _block_arrays(self, batch, local):
        """Per-log arrays (stacked over the batch) for _block_simulation: the
        approach state and controls, which state field each local nuisance
        entry offsets (and by what scale; 0 = a switch instant), and the
        switch layout (switches.step_layout, padded to the batch)."""
        from identification.trials.switches import SWITCH_SCALE, step_layout
        idx, pd, pn, steps, ctrl, x0, scatter, switched = batch
        width = max(1, max(len(local[i]) for i in idx))
        n_sw = max([1] + [len(self.switch_plans[i]["index"]) for i in idx if self.switch_plans[i] is not None])
        lays = {i: step_layout(self.switch_plans[i], self.prepared[i].t0, self.dt, steps)
                for i in idx if self.switch_plans[i] is not None}
        slots = max([1] + [lay[1].shape[1] for lay in lays.values()])
        fields, scales, sw_pos, starts, layout_idx, layout_lev, grid, d0, has_sw, live = ([] for _ in range(10))
        for b, i in enumerate(idx):
            f = np.zeros(width, dtype=int)
            sc = np.zeros(width)
            for j, name in enumerate(self.init_fields[i]):
                f[j], sc[j] = STATE_FIELDS.index(name), STATE_SCALES[name]
            fields.append(f)
            scales.append(sc)
            pl, n_i = self.switch_plans[i], len(self.init_fields[i])
            pos, st = np.zeros(n_sw, dtype=int), np.full(n_sw, np.inf)
            li, lv = np.full((steps, slots), n_sw, dtype=int), np.zeros((steps, slots + 1))
            s0 = self.prepared[i].t0 + self.dt * np.arange(steps)
            if pl is not None:
                m = len(pl["index"])
                pos[:m] = n_i + np.arange(m)
                st[:m] = pl["start"]
                _, lay_i, lay_v = lays[i]
                li[:, : lay_i.shape[1]] = np.where(lay_i < 0, n_sw, lay_i)
                lv[:, : lay_v.shape[1]] = lay_v
                lv[:, lay_v.shape[1]:] = lay_v[:, -1:]
            has_sw.append(pl is not None)
            sw_pos.append(pos)
            starts.append(st)
            layout_idx.append(li)
            layout_lev.append(lv)
            grid.append(s0)
            d0.append(0.0 if pl is None else pl["d0"])
            live.append(np.arange(steps) < self.prepared[i].steps)
        arrays = (x0, ctrl, np.stack(fields), np.stack(scales), np.stack(sw_pos), np.stack(starts),
                  np.stack(layout_idx), np.stack(layout_lev), np.stack(grid), np.asarray(d0), np.asarray(has_sw),
                  np.stack(live))
        self._switch_scale = SWITCH_SCALE
        return tuple(jnp.asarray(a) for a in arrays), width

    def _block_simulation(self, batch):
        """One log's state vectors (steps + 1, fields) as a function of the
        coefficients, its local nuisance entries and its _block_arrays row
        (vmapped over the batch by _data_jacobian)."""
        from identification.trials.switches import SWITCH_SCALE, replay_rates
        idx, pd, pn, steps, *_ = batch
        npar = self.params.size

        def per_log(zc, zl, x0, ctrl, fields, scales, sw_pos, starts, lay_idx, lay_lev, grid, d0, has_sw, live):
            ship = self.params.ship_at(zc)
            model = PrescribedInputs(ship, pd, pn) if (pd or pn) else ship
            x = x0.at[fields].add(zl * scales)
            if pd:
                ts = jnp.concatenate([starts + SWITCH_SCALE * zl[sw_pos], jnp.array([jnp.inf])])
                steering = {k: ship.params[k] for k in ("delta_max", "delta_dot_max", "T_rudder")}
                rates = replay_rates(grid, lay_idx, lay_lev, ts, d0, self.dt, steering)
                ctrl = ctrl.at[:, 0].set(jnp.where(has_sw, jnp.where(live, rates, 0.0), ctrl[:, 0]))
            return simulate(model, State.from_vector(x), Control.from_vector(ctrl), dt=self.dt, steps=steps,
                            method=self.method, checkpoint=self.checkpoint, check=False).state.to_vector()

        del npar
        return per_log

    def data_residuals(self, z, data=None):
        ship = self.params.ship_at(z[: self.params.size])
        data = self.data if data is None else data
        states = self.simulate_batched(ship, z)
        parts = [p.residuals(jaxship.Trajectory(None, states[i], None), ys)
                 for i, (p, ys) in enumerate(zip(self.prepared, data))]
        return jnp.concatenate(parts)

    def predict(self, z):
        """Simulated values at every measured sample: per log, {channel: array}."""
        if getattr(self, "_predict", None) is None:
            def pred(z):
                states = self.simulate_batched(self.params.ship_at(z[: self.params.size]), z)
                return [p.predicted(jaxship.Trajectory(None, states[i], None))
                        for i, p in enumerate(self.prepared)]
            self._predict = jax.jit(pred)
        out = self._predict(jnp.asarray(z))
        return [{c["name"]: np.asarray(v) for c, v in zip(p.channels, vals)} for p, vals in zip(self.prepared, out)]

    def synthetic_logs(self, z, rng=None):
        """Logs with this problem's layout whose measurements are the model's
        predictions at z (plus Gaussian noise of the logs' sigmas with rng)."""
        from identification.trials import TrialLog
        logs = []
        for p, pred in zip(self.prepared, self.predict(z)):
            cols = dict(p.log.columns)
            for c in p.channels:
                y = np.full(len(p.log.t), np.nan)
                ok = np.isfinite(np.asarray(p.log.columns[c["name"]], dtype=float))
                y[ok] = pred[c["name"]] + (rng.normal(0.0, c["sigma"], ok.sum()) if rng is not None else 0.0)
                cols[c["name"]] = y
            logs.append(TrialLog(p.log.t, cols, dict(p.log.meta), p.log.path, dict(p.log.fine_inputs)))
        return logs

    def simulate_all(self, z):
        z = np.asarray(z, dtype=float)
        ship = self.params.ship_at(jnp.asarray(z[: self.params.size]))
        x0s = self.initial_states(z)
        out = []
        for i, (p, x0) in enumerate(zip(self.prepared, x0s)):
            x0 = State(**{k: jnp.asarray(x0[k], dtype=float) for k in STATE_FIELDS})
            if self.switch_plans[i] is None:
                out.append(p.simulate(ship, x0=x0, method=self.method))
                continue
            ctrl = np.stack([np.asarray(p.controls.delta_c), np.asarray(p.controls.n_c)], axis=-1)[None]
            ctrl = self._controls(ctrl, [(0, i)], ship, jnp.asarray(z))[0]
            out.append(simulate(p.model(ship), x0, Control.from_vector(ctrl), dt=p.dt, steps=p.steps,
                                method=self.method, check=False))
        return out

    def with_params(self, ship=None, free=None, logs=None, priors=None):
        """A copy with another ship / free set / logs (same dt, method, initial-state choice)."""
        return OutputError(ship or self.params.ship, logs or self.logs,
                           free if free is not None else self.params.names, self.dt, self.method,
                           priors=self.params.priors if priors is None else priors,
                           bounds=self.params.bounds,
                           estimate_initial=self.init_fields if logs is None else self._estimate_spec,
                           estimate_switches=getattr(self, "_switch_spec", "auto"))

    @property
    def _estimate_spec(self):
        return getattr(self, "_spec", None)

    def initial_state_report(self, z=None):
        """Which initial state each log's simulation starts from (report key initial_state)."""
        z = self.z0() if z is None else np.asarray(z)
        states = self.initial_states(z)
        logs = {}
        for lg, fields, x0 in zip(self.logs, self.init_fields, states):
            given = set((lg.meta.get("initial_state") or {}))
            if fields:
                choice = "estimated"
            elif given:
                choice = "given"
            else:
                choice = "first_samples"
            logs[lg.name] = {"choice": choice, "estimated_fields": list(fields),
                             "state": {f: float(x0[f]) for f in STATE_FIELDS}}
        kinds = sorted({v["choice"] for v in logs.values()})
        text = "; ".join(f"{k}: " + ", ".join(n for n, v in logs.items() if v["choice"] == k) for k in kinds)
        if "first_samples" in kinds:
            text += " (WARNING: started from the first, noisy samples; give initial_state or --initial-state estimate)"
        return {"logs": logs, "text": text}


class MultipleShooting(_Loss):
    """Multiple shooting: each log cut into `segments` equal pieces; the initial
    state of every piece after the first is free (the first uses the log's
    approach state). z = [parameters, segment states / STATE_SCALES].
    Continuity defects are weighted by `continuity_weight`."""

    kind = "multiple-shooting"

    def __init__(self, ship, logs, free=None, segments=4, dt=0.1, method="rk4", continuity_weight=100.0,
                 priors=None, bounds=None, channels=None):
        # no switch-time parameters here: a log with rudder input "estimated" keeps its retimed rudder
        self.base = OutputError(ship, logs, free, dt, method, channels, priors, bounds, estimate_switches=False)
        self.params = self.base.params
        self.logs = self.base.logs
        self.method = method
        self.dt = float(dt)
        self.weight = float(continuity_weight)
        self.scales = np.array([STATE_SCALES[f] for f in STATE_FIELDS])
        self.pieces = []   # per log: (starts, length)
        for p in self.base.prepared:
            seg = max(1, min(int(segments), p.steps))
            length = p.steps // seg
            starts = np.arange(seg) * length
            self.pieces.append((starts, length))
        self.n_states = sum(len(s) - 1 for s, _ in self.pieces) * len(STATE_FIELDS)
        self.n_data = self.base.n_data

    @property
    def size(self):
        return self.params.size + self.n_states

    def output_error_view(self):
        """The output-error loss of the same logs, free set and priors (the
        segment states are only a device of the optimiser)."""
        return self.base

    def z0(self, z_params=None):
        """Segment states initialised from an output-error simulation at z_params."""
        zp = np.zeros(self.params.size) if z_params is None else np.asarray(z_params)
        trajs = self.base.simulate_all(zp)
        states = []
        for (starts, _), traj in zip(self.pieces, trajs):
            vec = np.asarray(traj.state.to_vector())
            for s in starts[1:]:
                states.append(vec[s] / self.scales)
        return np.concatenate([zp] + states) if states else zp

    def data_residuals(self, z, data=None):
        zp = z[: self.params.size]
        ship = self.params.ship_at(zp)
        offset = self.params.size
        parts, defects = [], []
        nf = len(STATE_FIELDS)
        for p, (starts, length) in zip(self.base.prepared, self.pieces):
            nseg = len(starts)
            x_first = p.x0_state().to_vector()
            free = z[offset: offset + (nseg - 1) * nf].reshape(nseg - 1, nf) * self.scales
            offset += (nseg - 1) * nf
            x0s = jnp.concatenate([x_first[None], free], axis=0)
            model = p.model(ship)
            ctrl = np.stack([np.asarray(p.controls.delta_c), np.asarray(p.controls.n_c)], axis=-1)
            tail = p.steps - starts[-1]   # the last piece runs to the end (tail >= length)
            # every piece runs `tail` steps in one vmapped scan (one compiled scan
            # body); a piece before the last keeps its first `length` steps
            seg_ctrl = np.stack([ctrl[s: s + tail] for s in starts])

            def run(x0, c):
                return simulate(model, State.from_vector(x0), Control.from_vector(c), dt=p.dt, steps=tail,
                                method=self.method, check=False).state.to_vector()

            xs = jax.vmap(run)(x0s, jnp.asarray(seg_ctrl))
            pieces = []
            if nseg > 1:
                defects.append(((xs[:-1, length] - x0s[1:]) / self.scales).ravel() * self.weight)
                pieces.append(xs[:-1, :length].reshape(-1, nf))
            pieces.append(xs[-1])
            whole = jnp.concatenate(pieces, axis=0)   # (steps + 1, nf) on the grid
            traj_state = State.from_vector(whole)
            parts.append(p.residuals(jaxship.Trajectory(jnp.asarray(p.grid), traj_state, p.controls)))
        parts.extend(defects)
        return jnp.concatenate(parts)


def smooth_derivative(t, y, window=9, order=2):
    """Local polynomial (Savitzky-Golay style) smoothing: value and derivative at each sample."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    half = window // 2
    val = np.empty_like(y)
    der = np.empty_like(y)
    for i in range(len(y)):
        lo, hi = max(0, i - half), min(len(y), i + half + 1)
        tt = t[lo:hi] - t[i]
        coef = np.polyfit(tt, y[lo:hi], min(order, hi - lo - 1))
        val[i] = coef[-1]
        der[i] = coef[-2] if len(coef) > 1 else 0.0
    return val, der


class EquationError(_Loss):
    """Equation-error regression: residuals (model accel - measured accel)/scale
    for u, v, r, p at every sample where u v r p phi are measured; the
    accelerations come from smoothed numerical derivatives. Needs those
    channels (and the rudder angle delta, logged or reconstructed by replaying
    delta_c through the steering machine). Linear in most hull coefficients,
    so one or two Gauss-Newton steps solve it: a fast initial guess."""

    kind = "equation-error"
    NEED = ("u", "v", "r", "p", "phi")

    def __init__(self, ship, logs, free=None, window=9, priors=None, bounds=None):
        if not isinstance(logs, (list, tuple)):
            logs = [logs]
        self.logs = list(logs)
        self.params = ParameterSet(ship, free_names(ship, free), dict(bounds or {}), dict(priors or {}))
        states, rates = [], []
        for log in self.logs:
            missing = [c for c in self.NEED if c not in log.columns]
            if missing:
                raise ValueError(f"{log.path or log.name}: equation-error needs measured {list(self.NEED)}; "
                                 f"missing {missing} (use output-error instead)")
            t = log.t
            sm = {c: smooth_derivative(t, _fill(t, log.columns[c]), window) for c in self.NEED}
            delta = _rudder_angle(log, ship)
            n = log.columns["n"] if "n" in log.columns else log.columns["n_c"]
            zeros = np.zeros_like(t)
            st = np.stack([sm["u"][0], sm["v"][0], sm["r"][0], zeros, zeros, zeros, sm["p"][0], sm["phi"][0],
                           delta, n], axis=-1)
            states.append(st)
            rates.append(np.stack([sm["u"][1], sm["v"][1], sm["r"][1], sm["p"][1]], axis=-1))
        self.states = np.concatenate(states)
        self.rates = np.concatenate(rates)
        self.scale = np.maximum(np.std(self.rates, axis=0), 1e-12)
        self.n_data = self.rates.size

    @property
    def size(self):
        return self.params.size

    def z0(self):
        return np.zeros(self.params.size)

    def data_residuals(self, z, data=None):
        ship = self.params.ship_at(z)
        s = State.from_vector(jnp.asarray(self.states))
        c = Control(s.delta, s.n)
        xd = ship.derivatives(s, c)
        pred = jnp.stack([xd.u, xd.v, xd.r, xd.p], axis=-1)
        return ((pred - self.rates) / self.scale).ravel()


def _fill(t, y):
    ok = np.isfinite(y)
    return np.interp(t, t[ok], y[ok])


def _rudder_angle(log, ship):
    if "delta" in log.columns and np.isfinite(log.columns["delta"]).all():
        return np.asarray(log.columns["delta"], dtype=float)
    # replay the commanded rudder through the steering machine (Euler, sub-stepped)
    P = {k: float(ship.params[k]) for k in ("delta_max", "delta_dot_max", "T_rudder")}
    dc = np.clip(np.asarray(log.columns["delta_c"], dtype=float), -P["delta_max"], P["delta_max"])
    out = np.zeros_like(dc)
    d = 0.0
    for i in range(len(dc)):
        out[i] = d
        if i + 1 < len(dc):
            h = (log.t[i + 1] - log.t[i]) / 20
            for _ in range(20):
                d += h * min(max((dc[i] - d) / P["T_rudder"], -P["delta_dot_max"]), P["delta_dot_max"])
    return out


def __getattr__(name):
    # FilterError lives in identification/filter_error.py (it builds on OutputError); lazily, so
    # either module may be imported first
    if name == "FilterError":
        from identification.filter_error import FilterError
        return FilterError
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
