"""`jaxship fit` end to end on a short shipped log, and the other losses."""

import json
from pathlib import Path

import numpy as np

import identification as idf
import jaxship
from jaxship.cli import main
from jaxship.trials import read_trial

DATA = Path(__file__).resolve().parents[1] / "datasets" / "sr108"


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


def test_multiple_shooting_and_equation_error_recover_truth(sr108):
    log = read_trial(DATA / "zigzag_20_20.csv").subset(t_max=100.0)
    free = ["Y_v", "N_r"]
    start = sr108.replace(Y_v=sr108.params["Y_v"] * 1.3, N_r=sr108.params["N_r"] * 0.75)
    oe = idf.OutputError(start, [log], free=free, dt=0.5)
    truth = oe.params.z_of([float(sr108.params[n]) for n in free])
    clean = oe.synthetic_logs(truth)
    ms = idf.MultipleShooting(start, clean, free=free, segments=3, dt=0.5)
    res = idf.fit(ms, method="lm", z0=ms.z0(), progress=False, max_iter=40, tol=1e-14)
    est = np.array([res.values[n] for n in free])
    np.testing.assert_allclose(est, [float(sr108.params[n]) for n in free], rtol=1e-6)
    # equation error on the clean 1 Hz samples: a biased but close first guess, in a few iterations
    ee = idf.EquationError(start, clean, free=free, window=7)
    g = idf.fit(ee, method="lm", progress=False, max_iter=10)
    for n in free:
        assert abs(g.values[n] / float(sr108.params[n]) - 1) < 0.1, (n, g.values[n])
