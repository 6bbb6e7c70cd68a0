"""Model adequacy (identification.adequacy) and the acceptance case
in small: logs at 2 Hz whose rudder commands switch between samples, no
initial state in the sidecar, coefficients changed from the ship file. With
the tool's own options the fit recovers them within 3 reported SE (linear
ones within 2%) and says the model is adequate; a sample-and-hold replay of
the commands, or data from another model, is flagged inadequate."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import identification as idf
from identification import adequacy, synthetic, workflow
from identification import report as report_mod
from identification.trials.inputs import choose_rudder, early_switches

DEG_TO_RAD = math.pi / 180.0
FREE = ["Y_v", "Y_r", "N_v", "N_r"]
FACTORS = [1.15, 0.88, 1.2, 0.85]


# --- the statistics against independent references ---------------------------

def test_ljung_box_matches_a_hand_loop_and_separates_white_from_ar1():
    rng = np.random.default_rng(0)
    e = rng.normal(size=400)
    q, p, m, rho1 = adequacy.ljung_box(e)
    x = e - e.mean()
    rho = [np.sum(x[k:] * x[: len(x) - k]) / np.sum(x * x) for k in range(1, m + 1)]
    q_hand = len(x) * (len(x) + 2) * sum(r**2 / (len(x) - k) for k, r in enumerate(rho, start=1))
    assert q == pytest.approx(q_hand, rel=1e-12) and rho1 == pytest.approx(rho[0], rel=1e-12)
    assert m == 20 and p > 0.01
    ar = np.empty(400)
    ar[0] = 0.0
    for k in range(1, 400):
        ar[k] = 0.5 * ar[k - 1] + e[k]
    assert adequacy.ljung_box(ar)[1] < 1e-10
    # p is uniform for white noise: about 5% below 0.05 over many series
    ps = [adequacy.ljung_box(rng.normal(size=300))[1] for _ in range(300)]
    assert 0.01 < np.mean(np.array(ps) < 0.05) < 0.10


def test_newey_west_matches_monte_carlo_spread_under_correlated_errors():
    """Straight-line fit y = a t + e with AR(1) errors (rho 0.8): the plain
    covariance is far too small, the sandwich close to the Monte-Carlo sd."""
    rng = np.random.default_rng(1)
    n = 400
    x = np.sin(np.linspace(0, 6 * np.pi, n))       # a slowly varying regressor
    J = x[:, None]
    A_inv = np.linalg.inv(J.T @ J)
    est, nw = [], []
    for _ in range(300):
        e = np.empty(n)
        e[0] = rng.normal()
        for k in range(1, n):
            e[k] = 0.8 * e[k - 1] + rng.normal() * math.sqrt(1 - 0.64)
        a = float((A_inv @ J.T @ e)[0])
        est.append(a)
        nw.append(math.sqrt(adequacy.sandwich_covariance(J, [("l", "c", 0, e - a * x)], A_inv)[0, 0]))
    mc = float(np.std(est))
    assert math.sqrt(A_inv[0, 0]) < 0.5 * mc             # the white-noise formula: overconfident
    assert 0.7 < np.median(nw) / mc < 1.3


def test_moved_orders_flags_factor_ten_and_sign_changes():
    start = {"a": 1.0, "b": 1.0, "c": 1.0, "d": -2.0}
    est = {"a": 11.0, "b": 0.09, "c": 3.0, "d": 0.5}
    assert adequacy.moved_orders(start, est) == ["a", "b", "d"]


# --- the acceptance case in small ---------------------------------------------

@pytest.fixture(scope="module")
def case(sr108):
    from jaxship.manoeuvres.runners import approach_state
    truth = sr108.replace(**{n: np.float64(float(sr108.params[n]) * f) for n, f in zip(FREE, FACTORS)})
    x0 = approach_state(truth, 80.0)
    sched = synthetic.zigzag_schedule(15, 40, 5.3, 160)
    log = synthetic.logger_log(truth, sched, x0, seed=1, name="zz", fine_dt=0.02)
    return sr108, truth, log, sched, x0


@pytest.mark.slow
def test_between_sample_switches_are_detected(case):
    ship, truth, log, sched, _ = case
    check = early_switches(log, ship)
    assert check["detected"] and check["early"] == check["switches"] == len(sched["switches"]) - 1
    true_t = np.array([s[0] for s in sched["switches"][1:]])
    est_t = np.array([log.t[k] - lead for k, lead in zip(check["index"], check["lead_all_s"])])
    np.testing.assert_allclose(est_t, true_t, atol=0.05)        # switch instants to 0.05 s at 2 Hz
    assert choose_rudder(log, "auto", ship)[1]["rudder_input"] == "estimated"
    assert choose_rudder(log, "auto", ship, auto_switched="retimed")[1]["rudder_input"] == "retimed"
    note = choose_rudder(log, "command", ship)[1]
    assert "--rudder-input" in note["warning"]                  # a forced replay is warned about


@pytest.mark.slow
def test_fit_with_the_tools_options_recovers_truth_and_wrong_model_is_flagged(case):
    ship, truth, log, sched, x0 = case
    res = workflow.run(ship, [log], options=workflow.Options(free=FREE, dt=0.5, progress=False, truth=truth))
    rep = res.report
    assert rep["initial_state"]["logs"]["zz"]["choice"] == "estimated"
    assert rep["rudder_input"][0]["rudder_input"] == "estimated"
    assert rep["verdict"] == "adequate", rep["adequacy"]["message"]
    # the switch instants, fitted as nuisance parameters, recover the true ones
    # (the generator holds the command over each 0.02 s step: a switch acts at the next step)
    true_t = np.ceil(np.array([s[0] for s in sched["switches"][1:]]) / 0.02 - 1e-9) * 0.02
    rows = rep["switch_times"]["zz"]
    est_t, se_t = np.array([r["estimate_s"] for r in rows]), np.array([r["se_s"] for r in rows])
    assert np.all(np.abs(est_t - true_t) < np.maximum(4 * se_t, 0.005)), (est_t - true_t, se_t)
    assert np.all(se_t < 0.02) and np.all(np.abs(est_t - true_t) < 0.02)
    assert all(r["interval_s"][0] <= r["estimate_s"] <= r["interval_s"][1] for r in rows)
    assert "switch instants fitted" in res.text
    # without them (each switch at the sample that first logs it: a sample-and-hold timing) the same
    # fit is inadequate: the measured rudder, now compared, disagrees
    problem = res.result.problem
    res_fn, jac_fn = problem.compiled()
    z = np.array(res.result.z)
    J = np.asarray(jac_fn(jnp.asarray(z))[0])
    lo, hi = problem.z_bounds()
    z_hold = z.copy()
    k = problem.switch_offsets()[0]
    z_hold[k:] = hi[k:]
    assert adequacy.assess(problem, z_hold, J=J)["verdict"] == "inadequate"   # (the verdict needs J for its dof)
    # the block jacobian (each log differentiated only in its own nuisance parameters) against central
    # differences of the plain residuals: the coefficients, two initial-state fields, three switch instants
    cols = [0, 1, 2, 3, 4, 9, k, k + 3, problem.size - 1]
    h = 1e-6
    J_fd = np.stack([(np.asarray(res_fn(jnp.asarray(z + h * e))) - np.asarray(res_fn(jnp.asarray(z - h * e))))
                     / (2 * h) for e in np.eye(problem.size)[cols]], axis=1)[: problem.n_data]
    np.testing.assert_allclose(J[: problem.n_data, cols], J_fd, rtol=0, atol=1e-6 * np.max(np.abs(J_fd)))
    for n in FREE:
        c = rep["coefficients"][n]
        assert abs(c["estimate"] - c["true"]) < 3 * c["se"], (n, c)
        assert abs(c["error_rel"]) < 0.02, (n, c)
        assert c["identified"] and not c["moved_orders_of_magnitude"]
    assert rep["rel_se_definition"] == "se / |estimate|"
    assert np.array(rep["covariance"]).shape == (4, 4)
    # a deliberately wrong model: data from a ship whose cubic yaw terms differ
    # (fixed in the fit); same layout, so the compiled problem is reused
    wrong_truth = truth.replace(N_rrr=truth.params["N_rrr"] * 4.0, Y_vvv=truth.params["Y_vvv"] * 4.0)
    wrong_log = synthetic.logger_log(wrong_truth, sched, x0, seed=2, name="zz", fine_dt=0.02)
    problem = res.result.problem.with_data([choose_rudder(wrong_log, "auto", ship)[0]])
    wrong = idf.fit(problem, z0=res.result.z, progress=False, max_iter=30)
    ad = adequacy.assess(problem, wrong.z)
    assert ad["verdict"] == "inadequate" and not ad["reliable_covariance"]
    text = report_mod.report_text(report_mod.build_report(wrong, idf.analyse(problem, wrong.z), adequacy=ad))
    assert "MODEL AND DATA DISAGREE" in text and "every free coefficient identified" not in text


@pytest.mark.slow
def test_estimated_choices(case):
    ship, _, log, _, _ = case
    # the sidecar may declare it; multiple shooting, which has no switch parameters, retimes instead
    declared = type(log)(log.t, log.columns, {**log.meta, "rudder_input": "estimated"}, None)
    est, note = choose_rudder(declared, "auto", ship)
    assert note["rudder_input"] == "estimated" and "delta" in est.channels   # compared when estimated
    notes, warnings = [], []
    opts = workflow.Options(rudder_input="estimated", loss="multiple-shooting")
    (ms_log,), (ms_note,) = workflow._choose_inputs([log], opts, ship, notes, warnings)
    assert ms_note["rudder_input"] == "retimed" and any("retimed, not fitted" in n for n in notes)
    assert "delta" not in ms_log.channels
    with pytest.raises(ValueError, match="rudder_input"):
        choose_rudder(type(log)(log.t, log.columns, {**log.meta, "rudder_input": "guessed"}, "x.csv"), "auto", ship)


@pytest.mark.slow
def test_rebuilt_infers_commands_from_the_measured_rudder_only(case):
    ship, _, log, sched, _ = case
    rudder_only = type(log)(log.t, {k: v for k, v in log.columns.items() if k != "delta_c"}, dict(log.meta), None)
    rebuilt, note = choose_rudder(rudder_only, "rebuilt", ship)
    plan = rebuilt.meta["switch_plan"]
    levels = np.array([s[1] for s in sched["switches"]])
    np.testing.assert_allclose(plan["levels"], levels, atol=0.1 * DEG_TO_RAD)    # plateau medians (0.1 deg sensor)
    true_t = np.ceil(np.array([s[0] for s in sched["switches"][1:]]) / 0.02 - 1e-9) * 0.02
    assert np.all(np.abs(plan["start"] - true_t) < 0.03)                 # the rudder-only prefit
    assert np.all((plan["lo"] < true_t) & (true_t <= plan["hi"]))
    assert note["rudder_input"] == "rebuilt" and "delta" in rebuilt.channels and "delta_c" not in rebuilt.columns
    assert choose_rudder(rudder_only, "auto", ship)[1]["rudder_input"] == "rebuilt"
    # a rudder moved smoothly (an autopilot, a helmsman) is no steering machine's response to steps: kept
    cols = dict(rudder_only.columns)
    cols["delta"] = 10 * DEG_TO_RAD * np.sin(2 * np.pi * log.t / 30.0) + np.random.default_rng(0).normal(0, 0.1 * DEG_TO_RAD,
                                                                                                   len(log.t))
    smooth = type(log)(log.t, cols, dict(log.meta), None)
    kept = choose_rudder(smooth, "auto", ship)[1]
    assert kept["rudder_input"] == "measured" and "misses the measured one" in kept["why"]
