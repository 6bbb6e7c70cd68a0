"""`jaxship fit --validate` (identification.workflow) reports what
identification.validation.validate reports: for a turning log the advance,
transfer, tactical and steady diameters and the speed loss, measured and
predicted, in the text and JSON reports, and the measured-vs-predicted plot."""

import json
import math

import jax.numpy as jnp
import pytest

import jaxship
from identification import workflow
from identification.trials import from_trajectory
from jaxship.manoeuvres.metrics import turning_metrics
from jaxship.state import Control

DEG_TO_RAD = math.pi / 180.0


def turn(ship, seconds, rudder_deg, dt=0.5):
    u = 7.0
    n = float(ship.params.get("n_max", 100.0)) * 0.8 if "n_max" in ship.params else 100.0
    steps = int(round(seconds / dt))
    ctrl = Control(jnp.full(steps, rudder_deg * DEG_TO_RAD), jnp.full(steps, n))
    x0 = ship.initial_state(u=u, n=n)
    return jaxship.simulate(ship, x0, ctrl, dt=dt, steps=steps)


@pytest.mark.slow
def test_validate_reports_turning_figures_and_plots(tmp_path, sr108):
    sig = {"psi": 0.1 * DEG_TO_RAD, "r": 0.01 * DEG_TO_RAD, "u": 0.02, "x": 1.0, "y": 1.0}
    # (both 200 s: one compiled simulation)
    train = from_trajectory(turn(sr108, 200.0, 20.0), ("psi", "r", "u"), every=4, sigmas=sig,
                            meta={"name": "stbd"})
    held_out = turn(sr108, 200.0, -30.0)
    check = from_trajectory(held_out, tuple(sig), every=2, sigmas=sig, meta={"name": "port"})
    report = tmp_path / "fit.json"
    res = workflow.run(sr108, [train], [check], free="N_r", dt=0.5, max_iter=1, progress=False,
                       report=str(report))
    (row,) = res.validation_report["logs"]
    assert row["log"] == "port" and row["kind"] == "turning"
    # the measured figures against jaxship.metrics on the simulated history itself (an independent call)
    ref = turning_metrics(held_out, execute_time=0.0, L=float(sr108.params["L"]))
    for key in ("advance_m", "transfer_m", "tactical_diameter_m", "steady_diameter_m", "speed_loss_frac"):
        assert row["turning"][key]["measured"] == pytest.approx(float(ref[key]), rel=0.05, abs=1.0), key   # 1 s samples vs 0.5 s
        # fitted from the true ship and noise-free logs, predicted on the same 0.5 s grid: the true figures
        assert row["turning"][key]["predicted"] == pytest.approx(float(ref[key]), rel=1e-3, abs=0.05), key
    data = json.loads(report.read_text())
    assert data["validation"]["logs"][0]["turning"]["tactical_diameter_m"]["measured"] > 0
    assert data["validation"]["summary"]["n_logs"] == 1
    text = report.with_suffix(".txt").read_text()
    assert "validation (not fitted)" in text and "tactical_diameter_m" in text and "advance_m" in text
    # the figure --plot PATH adds beside PATH (drawn here without the fit's own figures)
    validation_png = tmp_path / "fit_validation.png"
    assert workflow._validation_plot(res, tmp_path / "fit.png") == [str(validation_png)]
    assert validation_png.exists() and validation_png.stat().st_size > 1000
    # the older prediction rows stay (datasets/fit_kvlcc2.py reads them)
    assert res.validation[0]["log"] == "port" and res.simulations["validation"][0][0] is not None


@pytest.mark.slow
def test_validate_rudder_zigzag_predicts_the_manoeuvre_closed_loop(tmp_path, sr108):
    """validate_rudder="zigzag" (`jaxship fit --validate-rudder zigzag`): a held-out zigzag log is
    predicted as the manoeuvre, reversing on the fitted ship's own heading, so its overshoots are that
    ship's zigzag (runners.zigzag), not the log's reversal instants replayed."""
    import numpy as np

    from jaxship.errors import ParameterError
    from identification import validation
    from identification.trials.log import TrialLog
    from jaxship.manoeuvres import runners
    from jaxship.manoeuvres.metrics import zigzag_metrics

    dt = 1.0
    x0 = sr108.initial_state(u=7.0, n=100.0)
    kw = dict(rudder_deg=10.0, switch_deg=10.0, n=100.0, dt=dt, duration=150.0, first_side=1, execute_time=5.0, x0=x0)
    made = runners.zigzag(sr108, **kw)
    cols = {f: np.asarray(getattr(made.state, f)) for f in ("u", "v", "r", "x", "y", "psi", "p", "phi", "delta", "n")}
    log = TrialLog(t=np.asarray(made.t), columns=cols,
                   meta={"initial_state": {f: float(cols[f][0]) for f in cols}, "manoeuvre": "zigzag 10/10",
                         "sigmas": {f: 1.0 for f in cols}}, path="held_out_zigzag.csv")
    other = sr108.replace(N_r=sr108.params["N_r"] * 0.8)       # the "fitted" ship: max_iter 0 keeps the start
    report = tmp_path / "fit.json"
    common = dict(free="N_r", dt=dt, max_iter=0, progress=False)
    closed = workflow.run(other, [log], [log], validate_rudder="zigzag", report=str(report), **common)
    (row,) = closed.validation_report["logs"]
    (row_logged,) = validation.validate(closed.ship, [log], dt=dt)["logs"]      # the default, rudder="logged"
    assert row["rudder"] == "zigzag" and row_logged["rudder"] == "logged"
    own = zigzag_metrics(runners.zigzag(other, **kw), switch_deg=10.0, first_side=1, execute_time=5.0)
    for k in ("overshoot_1_deg", "time_to_first_reversal_s"):
        assert row[k]["predicted"] == pytest.approx(float(own[k]), abs=1e-6), k
    assert abs(row["time_to_first_reversal_s"]["error"]) >= dt          # its own reversal, not the log's
    # the logged-rudder prediction reverses at the log's instants instead: another first overshoot
    assert abs(row_logged["overshoot_1_deg"]["predicted"] - row["overshoot_1_deg"]["predicted"]) > 0.05
    assert "zigzags closed loop" in report.with_suffix(".txt").read_text()
    assert json.loads(report.read_text())["validation"]["logs"][0]["rudder"] == "zigzag"
    with pytest.raises(ParameterError, match="--validate-rudder"):
        workflow.check_options(workflow.Options(validate_rudder="helm"))


def test_cli_passes_validate_rudder_to_the_workflow(monkeypatch, tmp_path):
    """`jaxship fit --validate-rudder zigzag` reaches workflow.Options (the pipeline itself is tested
    above); a value outside logged|zigzag is refused by the parser."""
    from types import SimpleNamespace

    from identification.trials import from_trajectory, write_trial
    from jaxship import cli

    seen = {}

    def fake_run(ship, logs, validation, opts):
        seen["opts"], seen["n_validation"] = opts, len(validation)
        return SimpleNamespace(report={}, status="converged")

    monkeypatch.setattr(workflow, "run", fake_run)
    log = from_trajectory(turn(jaxship.load_ship("sr108"), 10.0, 10.0), ("psi", "r"), every=2,
                          sigmas={"psi": 0.01, "r": 0.001})
    path = tmp_path / "log.csv"
    write_trial(log, path)
    assert cli.main(["fit", "sr108", str(path), "--validate", str(path), "--validate-rudder", "zigzag",
                     "--no-progress"]) == 0
    assert seen["opts"].validate_rudder == "zigzag" and seen["n_validation"] == 1
    assert cli.main(["fit", "sr108", str(path), "--no-progress"]) == 0
    assert seen["opts"].validate_rudder == "logged"
    with pytest.raises(SystemExit):
        cli.main(["fit", "sr108", str(path), "--validate-rudder", "helm"])
