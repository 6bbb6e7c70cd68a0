"""Bad input to a fit gets a clear error before the first iteration, naming
the file, field or parameter (issues 10 and 15): sidecars, KVLCC2 .dat files,
checkpoints, settings, non-finite starts; and report-file rules."""

import json
import math

import numpy as np
import pytest

import identification as idf
from identification import workflow
from identification.fit import CheckpointError, _Checkpoint, fit_key
from identification.trials import TrialLog, read_kvlcc2_dat, read_trial, write_trial
from jaxship.cli import main
from jaxship.errors import JaxshipError, ParameterError, TrialLogError

HEADER = "t [s],delta_c [deg],n_c [rpm],psi [rad],r [rad/s]\n"


def _csv(tmp_path, rows=5, name="log", extra=""):
    p = tmp_path / f"{name}.csv"
    body = "".join(f"{k * 1.0},0,80,{0.001 * k},0.001\n" for k in range(rows))
    p.write_text(HEADER + body + extra)
    return p


@pytest.mark.parametrize("sidecar, needle", [
    ("null", "must be a JSON object"),
    ("[1, 2]", "must be a JSON object"),
    ('"text"', "must be a JSON object"),
    ('{"sigmas": [1, 2]}', "field 'sigmas' must be an object"),
    ('{"sigmas": {"psi": "0.1"}}', r"sigmas\['psi'\]: \"0.1\" is not a finite number"),
    ('{"sigmas": {"psi": -1}}', r"sigmas\['psi'\]: -1 must be > 0"),
    ('{"initial_state": {"u": null}}', r"initial_state\['u'\]: null is not a finite number"),
    ('{"initial_state": {"speed": 3}}', r"initial_state\['speed'\]: not a state field"),
    ('{"sample_rate": "fast"}', "sample_rate"),
    ('{"rudder_input": "both"}', "rudder_input"),
    ('{"constant_inputs": {"n_c": "80"}}', r"constant_inputs\['n_c'\]"),
    ('{"name": 5}', "field name"),
])
def test_bad_sidecars_name_file_and_field(tmp_path, sidecar, needle):
    p = _csv(tmp_path)
    (tmp_path / "log.json").write_text(sidecar)
    with pytest.raises(TrialLogError, match=needle) as err:
        read_trial(p)
    assert "log.json" in str(err.value)


def test_missing_sidecar_says_the_json_was_not_found(tmp_path):
    log = read_trial(_csv(tmp_path))
    with pytest.raises(TrialLogError, match=r"sidecar .*log\.json was not found"):
        log.sigma("psi")


def test_bom_trailing_blank_lines_and_constant_inputs(tmp_path):
    p = tmp_path / "log.csv"
    p.write_bytes(b"\xef\xbb\xbf" + "t [s],delta_c [deg],psi [rad]\n0,0,0\n1,0,0.001\n\n\n".encode())
    (tmp_path / "log.json").write_text(json.dumps({"sigmas": {"psi": 0.001}, "constant_inputs": {"n_c": 1.5},
                                                   "units": {"n_c": "rps"}}))
    log = read_trial(p)
    np.testing.assert_array_equal(log.columns["n_c"], [90.0, 90.0])     # 1.5 rps declared constant
    assert log.shaft_input == "n_c" and len(log.t) == 2
    (tmp_path / "log.csv").write_text("t [s],delta_c [deg],psi [rad]\n0,0,0\n\n1,0,0.001\n")
    with pytest.raises(TrialLogError, match="row 2 is blank"):
        read_trial(p)


def test_write_trial_round_trips_exactly_at_epoch_times(tmp_path):
    t = 1.5e9 + np.array([0.0, 0.01, 0.02, 0.03])
    log = TrialLog(t, {"delta_c": np.array([0.1, 0.2, 0.3, 1 / 3]), "n_c": np.full(4, 80.0),
                       "psi": np.array([1e-3, 2e-3, np.pi / 7, 3e-3])}, {"sigmas": {"psi": 1e-3}})
    back = read_trial(write_trial(log, tmp_path / "x.csv"))
    assert np.array_equal(back.t, t)
    for k in log.columns:
        assert np.array_equal(back.columns[k], log.columns[k]), k


@pytest.mark.parametrize("content, needle", [
    (b"", "empty file"),
    (b"title\nline two\n" + b" 0.0" * 11 + b"\n", "1 data row"),
    (b"\x00\x01\x02PK\x03\x04", "binary file"),
])
def test_kvlcc2_dat_errors(tmp_path, content, needle):
    p = tmp_path / "zz.dat"
    p.write_bytes(content)
    with pytest.raises(TrialLogError, match=needle):
        read_kvlcc2_dat(p)


@pytest.mark.parametrize("args, needle", [
    (["--dt", "0"], r"dt \(--dt\) must be > 0 s .*got 0.0"),    # the one time-step check (jaxship.checks)
    (["--dt", "-0.5"], r"dt \(--dt\) must be > 0 s .*got -0.5"),
    (["--duration", "-5"], r"duration \(--duration\) = -5.0"),
    (["--max-iter", "-1"], "max_iter"),
    (["--start-offset", "1.5"], "start_offset"),
])
def test_cli_settings_are_clear_errors_before_anything_runs(capsys, args, needle):
    assert main(["fit", "sr108", "--default", "--no-progress", *args]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and __import__("re").search(needle, err), err


def test_report_paths_never_overwrite_each_other():
    assert workflow.report_paths("r.txt") == (workflow.Path("r.json"), workflow.Path("r.txt"))
    assert workflow.report_paths("r.json") == (workflow.Path("r.json"), workflow.Path("r.txt"))
    j, t = workflow.report_paths("out/r.rep")
    assert j != t and str(t) == "out/r.rep.txt"


@pytest.fixture(scope="module")
def small(sr108):
    from pathlib import Path
    data = Path(__file__).resolve().parents[1] / "datasets" / "sr108"
    log = read_trial(data / "zigzag_10_10.csv").subset(t_max=60.0)
    return sr108, log


def test_checkpoint_key_covers_dt_start_ship_and_logs(small, tmp_path):
    ship, log = small
    a = idf.OutputError(ship, [log], free=["N_r"], dt=0.5)
    key = fit_key(a, "lm", a.z0())
    assert key == fit_key(idf.OutputError(ship, [log], free=["N_r"], dt=0.5), "lm", a.z0())
    assert key != fit_key(idf.OutputError(ship, [log], free=["N_r"], dt=0.25), "lm", a.z0())    # --dt
    assert key != fit_key(a, "lm", a.z0() + 0.1)                                                  # --start-offset
    assert key != fit_key(a, "gn", a.z0())                                                        # method
    assert key != fit_key(idf.OutputError(ship.replace(N_v=ship.params["N_v"] * 1.01), [log], free=["N_r"],
                                          dt=0.5), "lm", a.z0())                                  # ship file
    other = TrialLog(log.t, {**log.columns, "psi": log.columns["psi"] + 1e-9}, dict(log.meta), log.path)
    assert key != fit_key(idf.OutputError(ship, [other], free=["N_r"], dt=0.5), "lm", a.z0())   # log content
    ck = _Checkpoint(tmp_path / "ck.npz", a, "lm")
    ck.save(z=np.zeros(1), lam=1e-3, nu=2.0, iteration=1, history=[], z_start=np.zeros(1))
    assert ck.load()["iteration"] == 1
    with pytest.raises(CheckpointError, match="belongs to another fit"):
        _Checkpoint(tmp_path / "ck.npz", idf.OutputError(ship, [log], free=["N_r"], dt=0.25), "lm").load()
    # the method's settings are part of the fit: another lam0 or learning rate is another fit
    from identification.fit import LevenbergMarquardt, Optax
    assert _Checkpoint(tmp_path / "ck.npz", a, LevenbergMarquardt(1e-3)).load()["iteration"] == 1
    for other in (LevenbergMarquardt(0.1), Optax.adam(1e-2)):
        with pytest.raises(CheckpointError, match=r"differs in: .*method"):
            _Checkpoint(tmp_path / "ck.npz", a, other).load()
    assert _Checkpoint(None, a, Optax.adam(1e-2)).key["method"] != _Checkpoint(None, a, Optax.adam(1e-3)).key["method"]
    data = (tmp_path / "ck.npz").read_bytes()
    for cut in (0, 10, len(data) // 2, len(data) - 5):
        (tmp_path / "ck.npz").write_bytes(data[:cut])
        with pytest.raises(CheckpointError, match="unreadable"):
            ck.load()


def test_invalid_dt_and_non_finite_starts_before_the_first_iteration(small):
    ship, log = small
    for dt in (0.0, -0.5, float("nan")):
        with pytest.raises(ParameterError, match="dt"):
            idf.OutputError(ship, [log], free=["N_r"], dt=dt)
    bad = ship.replace(N_r=np.float64(np.nan))
    with pytest.raises(ParameterError, match="N_r.*not finite"):
        idf.fit(idf.OutputError(bad, [log], free=["N_r"], dt=0.5), progress=False)


@pytest.mark.slow
def test_diverging_start_is_an_error_not_converged_at_iteration_0(small):
    ship, log = small
    wild = ship.replace(N_r=np.float64(1e8), Y_v=np.float64(1e8))
    problem = idf.OutputError(wild, [log], free=["N_r", "Y_v"], dt=0.5)
    with pytest.raises(JaxshipError, match="residuals at the start are not finite"):
        idf.fit(problem, progress=False)
