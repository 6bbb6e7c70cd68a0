"""identification.losses split by idea (issue 21, item 8): every old name
still imports from identification.losses; output error's one simulation
path (residuals, block jacobian, predict, simulate_all agree on one
problem with estimated initial states and switch instants); named batch
structures; fit methods as objects with one interface."""

import importlib
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import identification as idf
from identification import losses
from identification.trials import read_trial

fit_mod = importlib.import_module("identification.fit")   # the module (identification.fit is also the function)

DATA = Path(__file__).resolve().parents[1] / "datasets" / "sr108"
FREE = ["Y_v", "N_r"]

# every name identification.losses exported before the split (and the modules that now own them)
OLD_NAMES = {"STATE_SCALES": "parameters", "redundant_terms": "parameters", "free_names": "parameters",
             "OPEN_INSET": "parameters", "ParameterSet": "parameters", "relative_prior": "parameters",
             "check_positive": "checks", "check_dt": "checks", "ESTIMABLE_INITIAL": "initial_state",
             "initial_fields": "initial_state", "_Loss": "loss_base", "OutputError": "output_error",
             "MultipleShooting": "multiple_shooting", "smooth_derivative": "equation_error",
             "EquationError": "equation_error",
             "FilterError": "filter_error", "PreparedLog": "trials.prepare", "PrescribedInputs": "trials.prepare"}


def test_every_old_name_imports_from_losses_and_is_the_owning_modules():
    for name, owner in OLD_NAMES.items():
        module = importlib.import_module(f"identification.{owner}")
        assert getattr(losses, name) is getattr(module, name), name


@pytest.fixture(scope="module")
def switched(sr108):
    """Two logs in two batches: a zigzag whose rudder commands switch between
    samples (rudder input "estimated": switch instants are nuisance
    parameters) and a shipped PRBS log; initial states estimated."""
    from identification import synthetic
    from identification.trials.inputs import choose_rudder
    from jaxship.manoeuvres.runners import approach_state
    sched = synthetic.zigzag_schedule(15, 40, 5.3, 60)
    log = synthetic.logger_log(sr108, sched, approach_state(sr108, 80.0), seed=1, name="zz", fine_dt=0.05)
    log = choose_rudder(log, "auto", sr108)[0]
    prbs = read_trial(DATA / "prbs_15.csv").subset(t_max=40.0)
    problem = idf.OutputError(sr108, [log, prbs], free=FREE, dt=1.0, estimate_initial="all")
    assert problem.n_switch > 0 and problem.n_init > 0
    lo, hi = problem.z_bounds()
    z = np.clip(np.linspace(-0.05, 0.05, problem.size), lo, hi)
    return problem, z


@pytest.mark.slow
def test_output_error_simulates_a_log_by_one_path(switched):
    # catches: the residuals, the block jacobian's residuals, predict and simulate_all drifting apart
    problem, z = switched
    res_fn, jac_fn = problem.compiled()
    r = np.asarray(res_fn(jnp.asarray(z)))
    J, r_jac = (np.asarray(a) for a in jac_fn(jnp.asarray(z)))
    # the same function, compiled twice (alone and under jacfwd): equal to rounding
    np.testing.assert_allclose(r, r_jac, rtol=1e-12, atol=1e-12)
    preds = problem.predict(z)
    trajs = problem.simulate_all(z)
    off = 0
    for p, pred, traj in zip(problem.prepared, preds, trajs):
        assert traj.state.u.shape == (p.steps + 1,)              # on the log's own grid, not the batch's
        for c in p.channels:
            n = len(c["y"])
            series = np.asarray(getattr(traj.state, c["name"]))
            at_samples = series[c["idx"]] + c["w"] * (series[c["idx"] + 1] - series[c["idx"]])
            np.testing.assert_allclose(pred[c["name"]], at_samples, rtol=0, atol=1e-12)
            d = pred[c["name"]] - c["y"]
            if c["name"] == "psi":
                d = np.arctan2(np.sin(d), np.cos(d))
            np.testing.assert_allclose(r[off: off + n], d / c["sigma"], rtol=0, atol=1e-9)
            off += n
    # the block jacobian against central differences of the residuals: a coefficient, an
    # initial state, a switch instant (its step kept inside the instant's interval)
    k_sw = problem.switch_offsets()[0]
    for col in (0, problem.params.size, k_sw):
        h = 1e-6
        e = np.zeros(problem.size)
        e[col] = h
        fd = (np.asarray(res_fn(jnp.asarray(z + e))) - np.asarray(res_fn(jnp.asarray(z - e)))) / (2 * h)
        np.testing.assert_allclose(J[:, col], fd, rtol=1e-4, atol=1e-6 * np.max(np.abs(fd)))


def test_batches_are_named(sr108):
    logs = [read_trial(DATA / f"{n}.csv").subset(t_max=20.0) for n in ("zigzag_20_20", "prbs_15")]
    problem = idf.OutputError(sr108, logs, free=FREE, dt=1.0, estimate_initial=[["u"], ["u", "r"]])
    batch = problem._batches[0]
    assert batch.log_index == [0, 1] and batch.width == 2 and not batch.switched
    assert batch.inputs.x0.shape == (2, 10) and batch.inputs.controls.shape == (2, batch.steps, 2)
    # the initial-state entries: u (field 0) for the first log, u and r (field 2) for the second
    np.testing.assert_array_equal(batch.inputs.init_field, [[0, 0], [0, 2]])
    np.testing.assert_array_equal(batch.inputs.init_scale, [[0.1, 0.0], [0.1, 1e-3]])
    assert batch.inputs.live[0].sum() == problem.prepared[0].steps


class _Quadratic(losses.Loss):
    """r = A z - b: a linear least-squares problem with a known solution."""

    kind = "test"

    def __init__(self, ship):
        self.params = losses.ParameterSet(ship, FREE)
        self.size, self.n_data, self.logs = 2, 3, []
        self.A = jnp.array([[2.0, 0.0], [1.0, 1.0], [0.0, 3.0]])
        self.b = jnp.array([1.0, 2.0, -1.0])

    def data_residuals(self, z, data=None):
        return self.A @ z - self.b

    def z0(self):
        return np.zeros(2)


def test_names_map_to_method_objects_and_an_object_fits_as_its_name(sr108):
    assert isinstance(fit_mod.method_of("lm", lam0=0.5), fit_mod.LevenbergMarquardt)
    assert fit_mod.method_of("lm", lam0=0.5).lam0 == 0.5
    assert isinstance(fit_mod.method_of("gn"), fit_mod.GaussNewton)
    assert isinstance(fit_mod.method_of("optimistix-lm"), fit_mod.Optimistix)
    assert fit_mod.method_of("adam").name == "adam" and fit_mod.method_of("lbfgs").line_search
    with pytest.raises(ValueError, match="unknown method 'nope'"):
        idf.fit(_Quadratic(sr108), method="nope", progress=False)
    problem = _Quadratic(sr108)
    exact = np.linalg.lstsq(np.asarray(problem.A), np.asarray(problem.b), rcond=None)[0]
    for name in ("lm", "gn"):
        by_name = idf.fit(problem, method=name, progress=False)
        by_object = idf.fit(problem, method=fit_mod.method_of(name), progress=False)
        assert by_name.method == by_object.method == name
        assert by_name.iterations == by_object.iterations and by_name.history == by_object.history
        np.testing.assert_allclose(by_object.z, exact, atol=1e-10)


def test_a_new_method_needs_only_the_interface(sr108):
    # a method object that is not one of ours: fit() calls run() and nothing else
    class OneNewtonStep(fit_mod.FitMethod):
        name = "one-newton-step"

        def run(self, problem, z0, settings, checkpoint, saved):
            J, r = (np.asarray(a) for a in problem.compiled()[1](jnp.asarray(z0)))
            z = z0 - np.linalg.solve(J.T @ J, J.T @ r)
            return fit_mod.FitResult(problem, z, problem.cost(z), 1, "converged", self.name)

    problem = _Quadratic(sr108)
    res = idf.fit(problem, method=OneNewtonStep(), progress=False)
    assert res.method == "one-newton-step" and res.status == "converged"
    exact = np.linalg.lstsq(np.asarray(problem.A), np.asarray(problem.b), rcond=None)[0]
    np.testing.assert_allclose(res.z, exact, atol=1e-12)
