"""`jaxship log import/check`: a logger-style export (degrees, knots, deg/min,
lat/lon, ISO timestamps, BOM, semicolons with decimal commas, a trailing blank
line, a declared constant rpm) imports with a map file (and fits: the notebook
docs/fit_your_own_ship.ipynb, run by tests/test_notebook.py); unit
mistakes are caught by physical plausibility; genuine high-rate logs pass."""

import json
import math

import numpy as np
import pytest

import identification  # noqa: F401  (float64)
import jaxship
from identification import synthetic
from identification.trials import TrialLog, read_trial, validate, write_trial
from identification.trials.importer import check, estimate_sigma, import_log
from jaxship.cli import main
from jaxship.errors import TrialLogError

DEG_TO_RAD = math.pi / 180.0
KNOT = 1852.0 / 3600.0
R_EARTH = 6371008.8
LAT0, LON0 = 53.5, 9.9


@pytest.fixture(scope="module")
def truth_log(sr108):
    from jaxship.manoeuvres.runners import approach_state
    x0 = approach_state(sr108, 80.0)
    return synthetic.logger_log(sr108, synthetic.zigzag_schedule(15, 40, 5.3, 120), x0, seed=3, name="logger", fine_dt=0.05,
                                channels=("u", "r", "x", "y", "psi", "phi", "delta", "n"))


def write_logger(path, log, sep=";", dec=",", bom=True):
    return synthetic.write_logger_export(path, log, sep=sep, dec=dec, bom=bom, lat0=LAT0, lon0=LON0)


@pytest.mark.slow
def test_logger_export_imports_with_a_map(tmp_path, truth_log):
    raw = write_logger(tmp_path / "export.csv", truth_log)
    (tmp_path / "map.toml").write_text(synthetic.LOGGER_MAP)
    log, rep = import_log(raw, tmp_path / "map.toml")
    assert rep["delimiter"] == ";" and rep["decimal"] == ","
    np.testing.assert_allclose(log.t, truth_log.t - truth_log.t[0], atol=1e-6)   # ISO stamps -> seconds
    np.testing.assert_allclose(log.columns["psi"], truth_log.columns["psi"], atol=1e-9)  # deg + unwrapped
    np.testing.assert_allclose(log.columns["r"], truth_log.columns["r"], rtol=1e-9)     # deg/min
    np.testing.assert_allclose(log.columns["u"], truth_log.columns["u"], rtol=1e-9)     # knots
    # lat/lon -> x north, y east of the first fix (equirectangular: within 1 mm over this track)
    np.testing.assert_allclose(log.columns["x"] - log.columns["x"][0],
                               truth_log.columns["x"] - truth_log.columns["x"][0], atol=1e-3)
    np.testing.assert_allclose(log.columns["n_c"], 80.0)                                 # declared constant
    # unknown columns are reported, never silently dropped
    kept = {u["column"]: u["kept_as"] for u in rep["unmapped"]}
    assert kept["time_s"] == "time_s" and kept["operator"] is None
    # estimated sigmas (high-pass) close to the true noise
    for ch in ("psi", "phi", "x", "u", "delta"):     # delta too: compared when the rudder is rebuilt
        assert 0.7 < rep["sigmas"][ch] / synthetic.SIGMAS[ch] < 1.4, ch
    # the CLI writes NAME.csv + NAME.json that read back; check reports what a fit uses
    assert main(["log", "import", str(raw), "--map", str(tmp_path / "map.toml"), "--out",
                 str(tmp_path / "trial")]) == 0
    back = read_trial(tmp_path / "trial.csv")
    side = json.loads((tmp_path / "trial.json").read_text())
    assert set(side["sigmas_estimated"]) == set(side["sigmas"]) and "time_s" in back.columns
    assert back.rudder_input == "delta" and back.shaft_input == "n_c"
    assert main(["log", "import", str(raw), "--map", str(tmp_path / "map.toml"), "--out",
                 str(tmp_path / "trial")]) == 2      # never overwrites without --force
    rep = check(back, jaxship.load_ship("sr108"))
    # a measured rudder that is the steering machine's response to steps is rebuilt (inputs.rebuild_check)
    assert rep["rudder_input"]["rudder_input"] == "rebuilt"
    assert any("estimated" in w for w in rep["warnings"])


def _raw_log(t, psi, r=None, psi_unit="rad"):
    cols = {"delta_c": np.zeros_like(t), "n_c": np.full_like(t, 80.0), "psi": psi}
    if r is not None:
        cols["r"] = r
    return TrialLog(t, cols, {"sigmas": {"psi": 1e-3, "r": 1e-4}}, "log.csv")


def test_heading_in_degrees_declared_rad_is_caught_by_the_yaw_rate():
    t = np.arange(0.0, 300.0, 1.0)
    r = 0.3 * DEG_TO_RAD * np.sin(2 * np.pi * t / 60.0)
    psi = np.cumsum(r)                            # rad, consistent with r
    validate(_raw_log(t, psi, r))
    with pytest.raises(TrialLogError, match="psi.*57.3|degrees"):
        validate(_raw_log(t, psi / DEG_TO_RAD, r))       # degrees in a rad column: slow enough for a rate limit


def test_genuine_100hz_log_with_compass_noise_passes():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 120.0, 0.01)
    r = 0.5 * DEG_TO_RAD * np.sin(2 * np.pi * t / 40.0)
    psi = np.cumsum(r) * 0.01 + rng.normal(0, 0.1 * DEG_TO_RAD, len(t))
    for _ in range(3):
        validate(_raw_log(t, psi + rng.normal(0, 0.1 * DEG_TO_RAD, len(t)), r + rng.normal(0, 0.01 * DEG_TO_RAD, len(t))))


def test_million_row_log_validates_and_writer_round_trips_exactly(tmp_path):
    n = 1_000_000
    rng = np.random.default_rng(1)
    t = 1.5e9 + 0.01 * np.arange(n)               # epoch seconds at 100 Hz
    psi = rng.normal(0, 0.1 * DEG_TO_RAD, n)
    validate(_raw_log(t, psi))                    # the heading-rate check judges >= 2 s windows
    small = TrialLog(t[:2000], {"delta_c": np.zeros(2000), "n_c": np.full(2000, 80.0), "psi": psi[:2000]},
                     {"sigmas": {"psi": 1e-3}})
    write_trial(small, tmp_path / "big.csv")
    back = read_trial(tmp_path / "big.csv")       # times 0.01 s apart at 1.5e9 s stay distinct
    assert np.array_equal(back.t, small.t) and np.array_equal(back.columns["psi"], small.columns["psi"])


def test_estimate_sigma_of_white_noise_on_a_smooth_signal():
    rng = np.random.default_rng(2)
    t = np.linspace(0, 100, 2001)
    y = 3.0 * np.sin(t / 10.0) + rng.normal(0, 0.05, t.size)
    assert abs(estimate_sigma(y) / 0.05 - 1) < 0.1


@pytest.mark.parametrize("text, needle", [
    ("time = \"timestamp\"\n[columns]\npsi = \"heading_deg [furlongs]\"\n", "unknown unit 'furlongs'"),
    ("time = \"timestamp\"\n[columns]\npsi = \"heading_deg [kn]\"\n", "speed unit"),
    ("time = \"timestamp\"\n[columns]\nbogus = \"heading_deg [deg]\"\n", "'bogus' is not a jaxship channel"),
    ("time = \"timestamp\"\n[columns]\npsi = \"nope [deg]\"\n", "column 'nope' not in the header"),
    ("time = \"timestamp\"\n[columns]\npsi = \"heading_deg [deg]\"\n", "no rudder"),
])
def test_map_errors_name_the_field(tmp_path, truth_log, text, needle):
    raw = write_logger(tmp_path / "export.csv", truth_log.subset(t_max=10.0))
    (tmp_path / "map.toml").write_text(text)
    with pytest.raises(TrialLogError, match=needle):
        import_log(raw, tmp_path / "map.toml")
