"""The one fit-and-validate pipeline: fit a ship's coefficients to some trial
logs, report the fit and its identifiability, write the results, and predict
other logs that the fit did not see.

    from identification import workflow
    res = workflow.run(ship, train_logs, validation_logs, workflow.Options(free="hull", out="fitted.toml"))
    print(res.text); res.validation   # prediction errors per validation log

`jaxship fit` (jaxship/cli/fit.py) and the dataset scripts (datasets/fit_*.py)
are configurations of this pipeline; they hold no method of their own.

Steps of run():
  1. the free set: the spec (default jaxship.models.default_free), less
     --fix, less the terms the model declares redundant (exact products);
  2. the start: the ship's values, optionally perturbed by a seeded factor
     in [1-a, 1+a] (synthetic logs made by the ship itself: the file is then
     the truth);
  3. priors: none, a relative sd on every free coefficient, or the fewest
     that make every other identified at the start (minimal_priors);
  4. the loss (output error or multiple shooting), optionally started from an
     equation-error regression; the fit;
  5. the output-error view of the result (FitResult.as_output_error), its
     identifiability (uncertainty.analyse) and report (report.build_report);
  6. files when asked: fitted ship (loaded back), report JSON + txt, plots;
  7. predictions with the fitted ship (as written, when written) of the
     validation logs (and the training logs when asked): RMS errors per channel and, for a
     zigzag, overshoots measured against simulated (jaxship.manoeuvres.metrics).
"""

from __future__ import annotations

import math
import numbers
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

import jaxship
from identification.fit import MAX_ITER, bound_warnings, fit as fit_problem, fit_key
from identification import filter_error, losses, noise, report as report_mod, uncertainty, validation as validation_mod
from jaxship import atomic, checks, runs
from identification.trials.inputs import CHOICES as RUDDER_CHOICES, choose_rudder
from identification.trials.log import TrialLog
from identification.trials.switches import LEVEL_SCALE, SWITCH_SCALE, level_mask, rudder_numpy
from jaxship.errors import ParameterError
from jaxship import ships
# Names that moved out of the pipeline, re-exported under their old names here (so that no module
# below the pipeline imports it back): the log-description helpers and the plausibility check
# (identification.trials.describe), the predictions of logs (identification.validation), the
# report's file names and switch lines (identification.report).
from identification.report import report_paths, switch_text  # noqa: F401
from identification.trials.describe import (  # noqa: F401
    describe_zigzag, execute_time, first_side, is_zigzag, log_trajectory, plausibility, reading_warnings, rudder,
    rudder_deg, switch_deg,
)
from identification.validation import (  # noqa: F401
    PREDICTED, RUDDER_INPUTS as VALIDATE_RUDDER, ZIGZAG_METRICS, predict, prediction_text, simulate_log,
)

from typing import TYPE_CHECKING

if TYPE_CHECKING:   # annotations only
    from collections.abc import Sequence
    from identification.loss_base import Loss
    from identification.uncertainty import Identifiability
    from jax.typing import ArrayLike
    from jaxship.ship import Ship
    from os import PathLike

DEG_TO_RAD = math.pi / 180.0
PRIORS = ("none", "relative", "minimal")
LOSSES = ("output-error", "multiple-shooting", "filter-error")
INITIAL_STATES = ("auto", "estimate", "given")


@dataclass
class Options:
    """What to fit and how (every field has the `jaxship fit` option's meaning)."""

    free: object = None               # spec: groups and/or names; None = the model's default free set
    fix: tuple = ()                   # names removed from the free set
    keep_redundant: bool = False      # also free the terms the model declares exact products
    start_offset: float = 0.0         # start = values x U(1-a, 1+a), seeded
    seed: int = 0
    priors: str = "none"              # "none" | "relative" (every free term) | "minimal" (minimal_priors)
    prior_sd: float = 0.3             # relative sd of those priors
    initial_guess: bool = False       # start from an equation-error regression
    loss: str = "output-error"        # or "multiple-shooting"
    segments: int = 4
    method: str = "lm"
    max_iter: int = MAX_ITER         # a safety net (identification.fit.MAX_ITER); the tolerances stop a fit
    tol: float = 1e-10
    dt: float = 0.5
    duration: float | None = None     # use only the first DURATION s of each training log
    threshold: float = 0.1            # relative se above which a coefficient is poorly identified
    truth: object = None              # Ship or ship file with the true values (synthetic logs)
    checkpoint: str | None = None
    resume: bool = False
    progress: bool = True
    out: str | None = None            # fitted ship file
    out_comments: object = None       # list of header lines, or callable(WorkflowResult) -> list
    out_keep: tuple | None = None     # compact file: required + non-zero params + these (None: every param)
    meta: dict | None = None          # fitted ship metadata to set (name, description, source)
    report: str | None = None         # JSON report (a .txt beside it)
    plot: str | None = None           # PNG of the fit (and STEM_validation.png with validation logs)
    command: str | None = None        # the command line, recorded in the report and the ship file
    predict_fitted: bool = False      # also simulate the training logs (prediction rows, plots)
    predict_start: bool = False       # also predict the validation logs with the starting ship
    echo: object = None               # print-like callable for progress lines; None = quiet
    initial_state: str = "auto"       # "auto" (estimate where the sidecar gives none) | "estimate" | "given"
    rudder_input: str = "auto"        # "auto" | "command" | "measured" | "retimed" | "estimated" (trials.inputs)
    validate_rudder: str = "logged"   # validation logs: "logged" rudder prescribed, or "zigzag" (zigzag logs
                                      # closed loop, identification.validation.zigzag_replay)
    sigmas: str = "auto"              # noise sigmas: "auto" | "log" | "estimate" (identification.noise)
    process_noise: object = "u,v,r,p"  # filter-error: the state fields with a fitted process-noise intensity
    disturbance: object = ""          # filter-error: velocity fields with a disturbance state (random walk)
    waves: object = ""                # filter-error: velocity fields with a wave state (shaping filter)
    wave_period: float = 6.0          # filter-error: the wave states' starting encounter period, s (fitted)
    wave_period_starts: object = ""   # filter-error: a multi-start over the wave period (s), best likelihood kept
    linearisation: str = "step"       # filter-error: "step" (jacfwd of the discrete step) or "continuous"


@dataclass
class WorkflowResult:
    """Everything the pipeline produced."""

    start: object                     # the starting Ship (after any start offset)
    truth: object                     # the true Ship or None
    free: list
    notes: list
    priors: dict
    raw: object                       # FitResult of the loss that was optimised
    result: object                    # the same in the output-error view
    ident: object                     # uncertainty.Identifiability
    report: dict
    text: str
    ship: object                      # fitted Ship (as written and loaded back, when written)
    rms_start: float                  # weighted residual RMS (sqrt(2 cost / n_data)) at the start
    rms_end: float
    fitted: list = field(default_factory=list)          # prediction rows of the training logs
    validation: list = field(default_factory=list)      # prediction rows of the validation logs
    start_validation: list = field(default_factory=list)
    simulations: dict = field(default_factory=dict)     # {"fitted"|"validation": [(log, Trajectory)]}
    validation_report: dict | None = None               # identification.validation.validate of the validation logs
    files: list = field(default_factory=list)

    @property
    def problem(self) -> Loss:
        return self.result.problem

    @property
    def status(self) -> str:
        return self.result.status


def _say(opts, *args, **kw):
    if opts.echo is not None:
        opts.echo(*args, **kw)


def free_set(ship: Ship, opts: Options) -> tuple[list[str], dict[Any, Any]]:
    """(free names, {redundant name: reason}) after --fix and the redundant terms."""
    free = losses.free_names(ship, opts.free)
    fix = [s.strip() for s in (opts.fix.split(",") if isinstance(opts.fix, str) else opts.fix) if s.strip()]
    for n in fix:
        if n not in ship.params:
            raise KeyError(f"--fix {n!r} is not a parameter of {ship.name}")
    free = [n for n in free if n not in fix]
    redundant = {} if opts.keep_redundant else losses.redundant_terms(ship, free)
    return [n for n in free if n not in redundant], redundant


def perturbed_start(ship: Ship, names: Sequence[str], offset: float, seed: int) -> Ship:
    """The ship with `names` multiplied by seeded factors U(1 - offset, 1 + offset)."""
    rng = np.random.default_rng(seed)
    factors = rng.uniform(1 - offset, 1 + offset, len(names))
    return ship.replace(**{n: np.float64(float(ship.params[n]) * f) for n, f in zip(names, factors)})


def truth_column_note(truth_name: str, logs: Sequence[TrialLog]) -> str:
    """What the report's 'true' column is: the logs' truth only where their sidecars say they were
    generated by that ship's values (true_ship, as the shipped synthetic logs do)."""
    if logs and all(str(lg.meta.get("true_ship", "")).split(" ")[0] == truth_name for lg in logs):
        return (f"the logs were generated by the {truth_name} file's values (their sidecars' true_ship), "
                "so those are the 'true' column")
    return (f"the 'true' column is the {truth_name} file's values, the truth only if the logs were "
            "generated by them")


def run(ship: jaxship.Ship | str | Path, logs: Iterable, validation: Iterable = (), options: Options | None = None,
        **overrides: Any) -> WorkflowResult:
    """Fit `ship` to `logs`, report, write what `options` asks for, and predict
    `validation` (logs not used in the fit). options: Options; keyword
    overrides replace its fields."""
    opts = options or Options()
    if overrides:
        opts = Options(**{**opts.__dict__, **overrides})
    check_options(opts)
    if opts.priors not in PRIORS:
        raise ValueError(f"priors {opts.priors!r}: choose one of {PRIORS}")
    if opts.loss not in LOSSES:
        raise ValueError(f"loss {opts.loss!r}: choose one of {LOSSES}")
    if isinstance(ship, (str, Path)):
        ship = jaxship.load_ship(ship)
    for target in (opts.out, opts.report, opts.plot, opts.checkpoint):
        if target:
            Path(target).parent.mkdir(parents=True, exist_ok=True)
    logs = list(logs)
    if not logs:
        raise ParameterError("no trial logs to fit")
    if opts.duration:
        logs = [lg.subset(t_max=lg.t[0] + opts.duration) for lg in logs]
        short = [lg.name for lg in logs if len(lg.t) < 2]
        if short:
            raise ParameterError(f"--duration {opts.duration:g} s leaves fewer than two samples in {', '.join(short)}")
    free, redundant = free_set(ship, opts)
    notes = []
    warnings = []
    logs, rudder_notes = _choose_inputs(logs, opts, ship, notes, warnings)
    # validation logs are predicted, not fitted: their switch instants stay retimed
    validation = [choose_rudder(lg, "retimed" if opts.rudder_input == "estimated" else opts.rudder_input, ship,
                                auto_switched="retimed")[0] for lg in validation]
    for lg in logs:
        warnings.extend(plausibility(lg, ship))
    for lg in [*logs, *validation]:
        warnings.extend(reading_warnings(lg))   # a zigzag's manoeuvre field against its data
    sigma_plan = noise.channels_to_estimate(logs, opts.sigmas)
    logs = noise.with_starting_sigmas(logs, sigma_plan)
    if any(sigma_plan) and opts.resume:
        raise ParameterError("--resume with estimated noise sigmas (--sigmas): the relaxation restarts from its "
                             "first round; run without --resume")
    if opts.loss == "filter-error" and filter_error.wave_starts_of(opts) and opts.resume:
        raise ParameterError("--resume with --wave-period-starts: the multi-start restarts from its first period; "
                             "run without --resume")
    if redundant:
        notes.append("fixed at the ship file's values, because the trials cannot separate them from the free "
                     "terms (exact products; --keep-redundant frees them): "
                     + "; ".join(f"{n}: {why}" for n, why in redundant.items()))
    truth = opts.truth
    if isinstance(truth, (str, Path)):
        truth = jaxship.load_ship(truth)
    if opts.start_offset:
        truth = truth or ship
        ship = perturbed_start(ship, free, opts.start_offset, opts.seed)
        notes.append(f"starting coefficients = {truth.name} file values x U(1-{opts.start_offset:g}, "
                     f"1+{opts.start_offset:g}) (seed {opts.seed}); " + truth_column_note(truth.name, logs))

    estimate = {"auto": "auto", "estimate": "all", "given": None}[opts.initial_state]
    oe = losses.OutputError(ship, logs, free=free, dt=opts.dt, estimate_initial=estimate)
    init_note = oe.initial_state_report()
    if any(v["choice"] == "first_samples" for v in init_note["logs"].values()):
        warnings.append("initial state: " + init_note["text"])
    if oe.n_init:
        notes.append(f"initial states estimated as nuisance parameters ({oe.n_init} in all): " + "; ".join(
            f"{k}: {', '.join(v['estimated_fields'])}" for k, v in init_note["logs"].items() if v["estimated_fields"]))
    priors = {}
    if opts.priors == "relative":
        priors = losses.relative_prior(oe.params, free, opts.prior_sd)
    elif opts.priors == "minimal":
        weak = uncertainty.minimal_priors(oe, oe.z0(), opts.prior_sd, opts.threshold)
        priors = losses.relative_prior(oe.params, weak, opts.prior_sd)
        if weak:
            notes.append(f"priors (relative sd {opts.prior_sd:g}, centred on the start) on the "
                         f"{len(weak)} coefficients that need one for every other to be identified at the start "
                         f"(identification.minimal_priors): {', '.join(weak)}")
    if priors:
        oe = oe.with_priors(priors)
    z0 = oe.z0()
    if opts.initial_guess:
        ee = losses.EquationError(ship, logs, free=free, priors=priors)
        guess = fit_problem(ee, method="lm", max_iter=10, progress=False)
        z0 = np.concatenate([guess.z, np.zeros(oe.size - oe.params.size)])
        notes.append(f"initial guess from equation-error regression ({guess.iterations} iterations)")
    if opts.loss == "multiple-shooting":
        problem = losses.MultipleShooting(ship, logs, free=free, segments=opts.segments, dt=opts.dt, priors=priors)
        z0 = problem.z0(z0[: problem.params.size])
    elif opts.loss == "filter-error":
        problem = filter_error.from_options(oe, opts)
        z0 = np.concatenate([z0, np.zeros(problem.size - len(z0))])   # intensities, wave frequency at the start
    else:
        problem = oe
    _say(opts, f"jaxship fit: {ship.name}, {len(free)} free coefficients, {len(logs)} log(s), {problem.n_data} "
               f"samples, {opts.loss} with {opts.method}", file=sys.stderr)
    for w in warnings:
        _say(opts, f"jaxship fit: WARNING: {w}", file=sys.stderr)
    view = problem.output_error_view()
    rms_start = math.sqrt(2 * float(view.cost(np.asarray(z0)[: view.size])) / view.n_data)
    starts = filter_error.wave_starts_of(opts) if opts.loss == "filter-error" else ()
    if starts:
        _say(opts, f"jaxship fit: wave-period multi-start: {', '.join(f'{p:g}' for p in starts)} s", file=sys.stderr)
    if any(sigma_plan):
        first = [True]

        def fit_round(pr, z, budget):
            if starts and first[0]:     # the multi-start in the first round; later rounds go on from its best
                first[0] = False
                return filter_error.fit_wave_starts(pr, starts, z0=z, method=opts.method, max_iter=budget,
                                                    tol=opts.tol, progress=opts.progress)
            return fit_problem(pr, method=opts.method, z0=z, max_iter=budget, tol=opts.tol,
                               checkpoint=opts.checkpoint, progress=opts.progress)
        raw = noise.relax(problem, fit_round, z0, sigma_plan, max_iter=opts.max_iter,
                          echo=lambda m: _say(opts, m, file=sys.stderr))
    elif starts:
        raw = filter_error.fit_wave_starts(problem, starts, z0=z0, method=opts.method, max_iter=opts.max_iter,
                                           tol=opts.tol, checkpoint=opts.checkpoint, progress=opts.progress)
        notes.append(raw.message.split("; ")[-1])
    else:
        raw = fit_problem(problem, method=opts.method, z0=z0, max_iter=opts.max_iter, tol=opts.tol,
                          checkpoint=opts.checkpoint, resume=opts.resume, progress=opts.progress)
    result = raw.as_output_error()
    ident = uncertainty.analyse(result.problem, result.z, threshold=opts.threshold)
    init_report = (result.problem.initial_state_report(result.z)
                   if hasattr(result.problem, "initial_state_report") else None)
    if opts.loss == "multiple-shooting" and init_report is not None:
        init_report["text"] = "multiple shooting: segment starts free, first segment from the log; " + init_report["text"]
    rep = report_mod.build_report(result, ident, truth=truth, notes=notes + [f"WARNING: {w}" for w in warnings],
                                  command=opts.command, initial_state=init_report)
    rep["rudder_input"] = rudder_notes
    rep["switch_times"] = switch_report(result.problem, result.z, ident)
    rep["command_levels"] = level_report(result.problem, result.z, ident)
    rep["bounds_hit"] = result.bounds_hit()
    bound_lines = bound_warnings(rep["bounds_hit"])
    warnings.extend(bound_lines)
    rep["warnings"] = warnings
    # every output of this run names it (jaxship.runs), so a reader sees a file left from another run
    rep[runs.KEY] = runs.new_run_id(fit_key(problem, opts.method, z0))
    start_run = (ship.meta.get("info") or {}).get(runs.SHIP_KEY)
    if start_run:
        rep["start_run_id"] = start_run
    text = report_mod.report_text(rep)
    if bound_lines:
        text += "\n" + "\n".join("  WARNING: " + w for w in bound_lines)
    if opts.loss == "filter-error":
        # the smoothed states go into the output set below (staged, with the run id), not straight to their file
        text = "\n".join([text, *filter_error.add_to_report(result, ident, rep, None)])
        if opts.report:
            rep["smoothed_states"] = str(filter_error.smoothed_path(opts.report))
            text += f"\n  RTS-smoothed states with their sd: {rep['smoothed_states']}"
    _say(opts, text)
    if rep.get("verdict") == "inadequate":
        _say(opts, "jaxship fit: WARNING: " + rep["adequacy"]["message"], file=sys.stderr)
    fitted = result.ship()
    logs = _with_fitted_switches(logs, result)
    if opts.meta:
        fitted.meta.update(opts.meta)
    out = WorkflowResult(ship, truth, free, notes, priors, raw, result, ident, rep, text, fitted, rms_start,
                         math.sqrt(2 * result.cost / view.n_data))
    if opts.sigmas != "log":   # logs predicted, not fitted, need no sigmas: the fit's estimates fill in
        validation = noise.fill_missing(validation, result.problem)
    _write_outputs(out, result, rep, fitted, logs, validation, ship, opts)
    if result.status != "converged":
        _say(opts, f"jaxship fit: NOT converged ({result.status}: {result.message})", file=sys.stderr)
    return out


def _write_outputs(out, result, rep, fitted, logs, validation, ship, opts):
    """Predict the logs with the fitted ship as written, then move the ship file, the reports and the
    plots into place together."""
    # The outputs (ship file, reports, plots) are one set: each is staged beside its target and all are
    # moved into place only when every one is whole (atomic.FileSet), so a full disk or an error leaves
    # the previous run's files, never a mix of two runs.
    # Each file names the run (rep["run_id"]; jaxship.runs): should a kill between two renames still mix two
    # runs' files, a reader of the report beside its ship sees it (montecarlo --from-fit warns).
    files = atomic.FileSet()
    plot_dir = None
    run_id = rep.setdefault(runs.KEY, runs.new_run_id())
    try:
        if opts.out:
            comments = opts.out_comments
            comments = comments(out) if callable(comments) else comments
            if comments is None:
                comments = default_comments(out, logs, opts.command)
            staged = files.stage(opts.out)
            stamped = jaxship.Ship(fitted.model, fitted.params, fitted.groups,   # the run id in its [info]
                                   {**fitted.meta, "info": {**(fitted.meta.get("info") or {}), runs.SHIP_KEY: run_id}})
            write_ship(stamped, staged, comments, keep=opts.out_keep)
            out.ship = _load_staged(staged, fitted)   # it must load back; predictions use the ship as written
        _predict_all(out, logs, validation, ship, opts, rep)
        if opts.report:
            if opts.plot and out.validation_report is not None:
                pp = Path(opts.plot)
                out.validation_report["plots"] = [str(pp.with_name(pp.stem + "_validation" + pp.suffix))]
            json_path, text_path = report_paths(opts.report)
            if rep.get("smoothed_states"):
                smoothed = filter_error.smoothed_csv(result.problem, result.z, files.stage(rep["smoothed_states"]))
                runs.stamp(smoothed, run_id)
            rep["outputs"] = _run_outputs(json_path, text_path, opts, rep)
            report_mod.write_report(rep, files.stage(json_path))
            files.write_text(text_path, out.text + f"\n{runs.TEXT_PREFIX}{run_id}\n")
        if opts.plot:
            plot_dir, plotted = _staged_plots(result, rep, out, opts.plot, opts.validate_rudder)
            for dest, tmp in plotted:
                if Path(tmp).suffix.lower() == ".png":
                    runs.stamp(tmp, run_id)
                files.adopt(dest, tmp)
        written = files.commit()
    except BaseException:
        files.discard()
        raise
    finally:
        if plot_dir is not None:
            import shutil

            shutil.rmtree(plot_dir, ignore_errors=True)
    out.files += [str(p) for p in written]
    for p in written:
        _say(opts, f"wrote {p}")


def _run_outputs(json_path, text_path, opts, rep):
    """The report's "outputs": the run's other files that carry its id, relative to the report's folder."""
    folder = Path(os.path.abspath(Path(json_path).parent))

    def rel(p):
        return os.path.relpath(os.path.abspath(p), folder)

    outputs = {"report_text": rel(text_path)}
    if opts.out:
        outputs["ship"] = rel(opts.out)
    if rep.get("smoothed_states"):
        outputs["smoothed_states"] = rel(rep["smoothed_states"])
    return outputs


def _load_staged(staged, fitted):
    """The fitted ship read back from its staged file (named as the fitted ship, not the temporary file)."""
    loaded = jaxship.load_ship(staged)
    if loaded.name != fitted.name:
        loaded.meta["name"] = fitted.name
    return loaded


def _predict_all(out, logs, validation, ship, opts, rep):
    """The fitted and validation logs predicted by the fitted ship (out.ship), into out and rep."""
    for key, group in (("fitted", logs if opts.predict_fitted else []), ("validation", list(validation))):
        pairs = []
        for lg in group:
            row, sim = predict(out.ship, lg, opts.dt)
            getattr(out, key).append(row)
            pairs.append((lg, sim))
        out.simulations[key] = pairs
    if opts.predict_start:
        out.start_validation = [predict(ship, lg, opts.dt)[0] for lg in validation]
    rep["prediction"] = {"fitted": out.fitted, "validation": out.validation,
                         "start_validation": out.start_validation}
    lines = []
    if validation:
        # what identification.validation.validate reports (RMS, zigzag overshoots, turning figures)
        out.validation_report = validation_mod.validate(out.ship, validation, dt=opts.dt,
                                                        rudder=opts.validate_rudder, warn=False)  # warned above
        rep["validation"] = out.validation_report
        heading = "validation (not fitted" + (", zigzags closed loop)" if opts.validate_rudder == "zigzag" else ")")
        lines = validation_mod.text(out.validation_report, heading).splitlines()
    for line in lines:
        _say(opts, line)
    out.text = "\n".join([out.text, *lines])


def _staged_plots(result, rep, out, plot_path, validate_rudder="logged"):
    """Draw the plots into a temporary folder beside PLOT: (that folder, [(target, drawn file)]),
    for the caller's FileSet to move into place with the other outputs (and to remove the folder)."""
    import tempfile

    from identification import plots

    target = Path(plot_path)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmpdir = Path(tempfile.mkdtemp(dir=target.parent, prefix=".plots."))
    tmp_path = tmpdir / target.name
    try:
        written = list(plots.all_plots(result.problem, result, rep, tmp_path))
        if out.validation:
            written += _validation_plot(out, tmp_path, opts_dt=result.problem.dt if hasattr(result.problem, "dt")
                                        else 0.5, rudder=validate_rudder)
    except BaseException:
        import shutil

        shutil.rmtree(tmpdir, ignore_errors=True)
        raise
    return tmpdir, [(target.parent / Path(w).name, Path(w)) for w in written]


def check_options(opts: Options) -> None:
    """Clear errors, naming the option, before anything is compiled or fitted."""
    def positive(name, v, allow_none=False):
        if not (v is None and allow_none):
            losses.check_positive(v, name)

    checks.valid_dt(opts.dt, "dt (--dt)")   # the one time-step check (jaxship.checks)
    positive("duration (--duration)", opts.duration, allow_none=True)
    positive("threshold (--threshold)", opts.threshold)
    positive("prior_sd (--prior-rel / --prior-unidentified)", opts.prior_sd)
    if not (isinstance(opts.max_iter, numbers.Integral) and opts.max_iter >= 0):
        raise ParameterError(f"max_iter (--max-iter) = {opts.max_iter!r}: must be an integer >= 0")
    if not (isinstance(opts.segments, numbers.Integral) and opts.segments >= 1):
        raise ParameterError(f"segments (--segments) = {opts.segments!r}: must be an integer >= 1")
    if not (math.isfinite(opts.start_offset) and 0 <= opts.start_offset < 1):
        raise ParameterError(f"start_offset (--start-offset) = {opts.start_offset!r}: must be in [0, 1)")
    if opts.initial_state not in INITIAL_STATES:
        raise ParameterError(f"initial_state (--initial-state) = {opts.initial_state!r}: one of {INITIAL_STATES}")
    if opts.rudder_input not in RUDDER_CHOICES:
        raise ParameterError(f"rudder_input (--rudder-input) = {opts.rudder_input!r}: one of {RUDDER_CHOICES}")
    if opts.sigmas not in noise.CHOICES:
        raise ParameterError(f"sigmas (--sigmas) = {opts.sigmas!r}: one of {noise.CHOICES}")
    if opts.validate_rudder not in VALIDATE_RUDDER:
        raise ParameterError(f"validate_rudder (--validate-rudder) = {opts.validate_rudder!r}: "
                             f"one of {VALIDATE_RUDDER}")


def switch_report(problem: Loss, z: ArrayLike, ident: Identifiability) -> dict[Any, Any] | None:
    """Per log whose switch instants were fitted: each instant (s) with its
    standard error (from the full covariance, identification.uncertainty),
    its sample interval, the retimed instant, the start (the instant that fits
    the measured rudder alone) and whether it ended on a bound.
    None when no instant was fitted."""
    if not getattr(problem, "n_switch", 0):
        return None
    sd = getattr(ident, "nuisance_sd_z", None)
    out = {}
    for lg, pl, k, ts in zip(problem.logs, problem.switch_plans, problem.switch_offsets(), problem.switch_times(z)):
        if pl is None:
            continue
        rows = []
        for j, t_s in enumerate(ts):
            se = None if sd is None else float(sd[k + j - problem.params.size] * SWITCH_SCALE)
            lo, hi = float(pl["lo"][j]), float(pl["hi"][j])
            retimed = pl.get("start_retimed", pl["start"])
            rows.append({"sample": int(pl["index"][j]), "interval_s": [lo, hi], "retimed_s": float(retimed[j]),
                         "rudder_only_s": float(pl["start"][j]), "estimate_s": float(t_s), "se_s": se,
                         "at_bound": bool(min(t_s - lo, hi - t_s) < 1e-6)})
        out[lg.name] = rows
    return out


def level_report(problem: Loss, z: ArrayLike, ident: Identifiability) -> dict[str, list[dict[str, Any]]] | None:
    """Per log whose command levels were fitted (rudder input "rebuilt"): each
    fitted level (deg; those at the rudder limit are not fitted) with its
    standard error, the plateau median and the rudder-only fit. None when no
    level was fitted."""
    if not getattr(problem, "n_level", 0):
        return None
    sd = getattr(ident, "nuisance_sd_z", None)
    out = {}
    for lg, pl, k, lv in zip(problem.logs, problem.switch_plans, problem.level_offsets(), problem.command_levels(z)):
        if k is None:
            continue
        first = pl.get("levels_inferred", pl["levels"])
        free = np.flatnonzero(level_mask(pl))
        out[lg.name] = [{"level": int(j), "estimate_deg": math.degrees(float(lv[j])),
                         "inferred_deg": math.degrees(float(first[j])),
                         "rudder_only_deg": math.degrees(float(pl["levels"][j])),
                         "se_deg": None if sd is None else math.degrees(float(sd[k + e - problem.params.size])
                                                                         * LEVEL_SCALE)}
                        for e, j in enumerate(free)]
    return out


def _with_fitted_switches(logs, result):
    """The logs whose switch instants were fitted, with their rebuilt rudder at
    the fitted instants as the prescribed input (for predictions of them)."""
    problem = result.problem
    if not getattr(problem, "n_switch", 0):
        return logs
    step = 0.05
    out = []
    for lg, pl in zip(logs, problem.fitted_plans(result.z)):
        if pl is not None:
            steps = max(1, int(math.ceil((lg.t[-1] - lg.t[0]) / step - 1e-9)))
            fine = rudder_numpy(pl, float(lg.t[0]), step, steps, pl["start"], result.ship())
            lg = TrialLog(lg.t, lg.columns, lg.meta, lg.path, {**lg.fine_inputs, "delta": fine})
        out.append(lg)
    return out


def _choose_inputs(logs, opts, ship, notes, warnings):
    out, rows = [], []
    # multiple shooting has no switch-time parameters: a switched log is retimed there
    auto_switched = "retimed" if opts.loss == "multiple-shooting" else "estimated"
    choice = opts.rudder_input
    if choice == "estimated" and opts.loss == "multiple-shooting":
        notes.append("--rudder-input estimated with multiple shooting: switch instants retimed, not fitted")
        choice = "retimed"
    for lg in logs:
        new, note = choose_rudder(lg, choice, ship, auto_switched=auto_switched)
        out.append(new)
        rows.append(note)
        if note.get("warning"):
            warnings.append(note["warning"])
        elif note["why"] not in ("default",):
            notes.append(f"{lg.name}: rudder input {note['rudder_input']} ({note['why']})")
    return out, rows


def default_comments(res: WorkflowResult, logs: Sequence[TrialLog], command: str | None) -> list[str]:
    """The ship-file header `jaxship fit` writes."""
    return [f"Identified by `jaxship fit` ({res.report['estimate_kind']}) from: " + ", ".join(lg.name for lg in logs),
            f"free: {', '.join(res.free)}",
            f"command: {command}" if command else "command: (API)",
            f"status {res.result.status}, {res.result.iterations} iterations; poorly identified: "
            + (", ".join(res.ident.poorly) or "none")]


def write_ship(ship: Ship, path: str | PathLike[str], comments: Sequence[str] | None = None, keep: Sequence[str] | None = None) -> str:
    """Write a fitted ship file. keep=None: every parameter (Ship.to_toml).
    Otherwise a compact file in the model's parameter order: the required
    sections, the non-zero optional terms and the names in `keep` (the
    structure's terms, zero or not)."""
    if keep is None:
        return ship.to_toml(path, comments=comments)
    model = ship.model
    wanted = {n for n in ship.params if ship.groups[n] in model.PARAMETERS}
    wanted |= {n for n in ship.params if float(ship.params[n]) != 0.0} | set(keep)
    # the model's own order (the loader's dict order is not stable between runs)
    order = [n for names in (*model.PARAMETERS.values(), *getattr(model, "OPTIONAL", {}).values()) for n in names]
    params = {n: ship.params[n] for n in order if n in wanted}
    text = ships.dump(model, params, ship.groups, ship.meta, comments)
    atomic.write_text(path, text)
    return text


def _validation_plot(out, plot_path, opts_dt=0.5, rudder="logged"):
    """STEM_validation.png: identification.validation.validate's measured vs
    predicted figure of the validation logs (rudder: validate's)."""
    path = Path(plot_path)
    logs = [lg for lg, _ in out.simulations["validation"]]
    target = path.with_name(path.stem + "_validation" + path.suffix)
    rep = validation_mod.validate(out.ship, logs, plot=target, dt=opts_dt, rudder=rudder, warn=False)
    if out.validation_report is not None:
        out.validation_report["plots"] = [str(target.parent.parent / Path(p).name) for p in rep["plots"]]
    return rep["plots"]
