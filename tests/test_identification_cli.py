"""`jaxship fit` end to end on a short shipped log, and the other losses."""

import json
from pathlib import Path

import numpy as np
import pytest

import identification as idf
import jaxship
from jaxship.cli import main
from identification.trials import read_trial

DATA = Path(__file__).resolve().parents[1] / "datasets" / "sr108"


@pytest.mark.slow
def test_fit_command_writes_ship_report_plots(tmp_path, capsys):
    out, rep, png = tmp_path / "fitted.toml", tmp_path / "report.json", tmp_path / "fit.png"
    rc = main(["fit", "sr108", str(DATA / "zigzag_20_20.csv"), "--duration", "120", "--dt", "0.5",
               "--free", "Y_v,N_r,Y_rphiphi", "--start-offset", "0.3", "--method", "lm", "--no-progress",
               "--out", str(out), "--report", str(rep), "--plot", str(png)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "maximum likelihood" in text and "true" in text and "poorly identified" in text
    fitted = jaxship.load_ship(out)
    r = json.loads(rep.read_text())
    assert r["coefficients"]["Y_v"]["true"] == -0.0116 and "start_error_rel" in r["coefficients"]["Y_v"]
    assert float(fitted.params["Y_v"]) == r["coefficients"]["Y_v"]["estimate"]
    assert r["coefficients"]["Y_rphiphi"]["identified"] is False
    assert abs(r["coefficients"]["Y_v"]["error_rel"]) < 3 * r["coefficients"]["Y_v"]["rel_se"] + 1e-3
    for p in (png, tmp_path / "fit_coefficients.png", tmp_path / "fit_convergence.png"):
        assert p.stat().st_size > 1000


def test_fit_command_bad_free_name_is_a_clear_error(capsys):
    rc = main(["fit", "sr108", str(DATA / "zigzag_20_20.csv"), "--free", "Y_nope", "--no-progress"])
    assert rc == 2 and "Y_nope" in capsys.readouterr().err


@pytest.fixture(scope="module")
def small(sr108):
    """Two free coefficients, 100 s of zigzag at dt 0.5, noise-free data."""
    log = read_trial(DATA / "zigzag_20_20.csv").subset(t_max=100.0)
    free = ["Y_v", "N_r"]
    start = sr108.replace(Y_v=sr108.params["Y_v"] * 1.3, N_r=sr108.params["N_r"] * 0.75)
    oe = idf.OutputError(start, [log], free=free, dt=0.5)
    truth = oe.params.z_of([float(sr108.params[n]) for n in free])
    clean = oe.synthetic_logs(truth)
    return start, free, oe.with_data(clean), clean, truth, np.array([float(sr108.params[n]) for n in free])


@pytest.mark.slow
def test_multiple_shooting_recovers_truth(small):
    start, free, _, clean, _, true = small
    ms = idf.MultipleShooting(start, clean, free=free, segments=3, dt=0.5)
    res = idf.fit(ms, method="lm", z0=ms.z0(), progress=False, max_iter=40, tol=1e-14)
    assert res.status == "converged"
    np.testing.assert_allclose([res.values[n] for n in free], true, rtol=1e-6)


def test_equation_error_is_a_close_first_guess(small):
    """On the clean 1 Hz samples: biased by the smoothing but close, in a few iterations."""
    start, free, _, clean, _, true = small
    ee = idf.EquationError(start, clean, free=free, window=7)
    g = idf.fit(ee, method="lm", progress=False, max_iter=10)
    for n, t in zip(free, true):
        assert abs(g.values[n] / t - 1) < 0.1, (n, g.values[n])


@pytest.mark.slow
def test_adam_decreases_the_loss_towards_the_optimum(small):
    """The optax path (first order, reverse mode through the scan). L-BFGS
    shares this path but its zoom line search compiles for over a minute
    here, so only adam runs in the tests."""
    _, free, problem, _, truth, _ = small
    res = idf.fit(problem, method="adam", learning_rate=0.05, max_iter=60, progress=False)
    costs = [h["cost"] for h in res.history]
    assert res.status == "max_iterations" and res.iterations == 60
    assert res.cost < 1e-2 * costs[0]
    assert np.all(np.abs(res.z - truth) < 0.05 * np.abs(truth))   # z is the relative change: within 5%
    assert abs(res.cost - float(problem.cost(res.z))) < 1e-9 * max(res.cost, 1.0)
