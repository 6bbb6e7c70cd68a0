"""Trial-log format: round trip, units, validation errors, the KVLCC2 reader."""

import json
import math

import numpy as np
import pytest

from identification.trials import TrialLog, read_kvlcc2_dat, read_trial, validate, write_trial
from jaxship import TrialLogError


def _log(n=50, rate=2.0):
    t = np.arange(n) / rate
    cols = {"delta_c": np.where(t > 5, math.radians(10), 0.0), "n_c": np.full(n, 80.0),
            "psi": 0.01 * t, "r": np.full(n, 0.01), "x": 8.0 * t, "phi": 0.001 * np.sin(t)}
    return TrialLog(t, cols, {"name": "demo", "sample_rate": rate,
                              "sigmas": {"psi": 0.002, "r": 1e-4, "x": 1.0, "phi": 1e-4}})


def _write_csv(path, header, rows, meta=None):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    if meta is not None:
        path.with_suffix(".json").write_text(json.dumps(meta))
    return path


def test_round_trip_si_and_degrees(tmp_path):
    log = _log()
    p = write_trial(log, tmp_path / "a.csv")
    back = read_trial(p)
    assert back.channels == ["r", "x", "psi", "phi"]
    for k, v in log.columns.items():
        np.testing.assert_allclose(back.columns[k], v, rtol=1e-8, atol=1e-12)
    assert back.sigma("psi") == pytest.approx(0.002)
    # written in degrees, read back in radians (sigmas converted too)
    p2 = write_trial(log, tmp_path / "b.csv", units={"psi": "deg", "r": "deg/s", "delta_c": "deg"})
    assert "psi [deg]" in p2.read_text().splitlines()[0]
    back2 = read_trial(p2)
    np.testing.assert_allclose(back2.columns["psi"], log.columns["psi"], rtol=1e-8)
    assert back2.sigma("psi") == pytest.approx(0.002)


def test_missing_samples_are_allowed_and_skipped(tmp_path):
    rows = [[0, 0, 80, 0.0], [1, 0, 80, ""], [2, 0, 80, 0.02]]
    p = _write_csv(tmp_path / "m.csv", ["t [s]", "delta_c [rad]", "n_c [rpm]", "psi [rad]"], rows,
                   {"sigmas": {"psi": 0.01}})
    log = read_trial(p)
    assert np.isnan(log.columns["psi"][1]) and log.columns["psi"][2] == pytest.approx(0.02)


@pytest.mark.parametrize("header,rows,meta,needle", [
    (["time", "delta_c", "n_c", "psi"], [[0, 0, 80, 0], [1, 0, 80, 0]], None, "'t'"),
    (["t", "n_c", "psi"], [[0, 80, 0], [1, 80, 0]], None, "rudder input"),
    (["t", "delta_c", "n_c", "psi"], [[0, 0, 80, 0], [1, 0, 80, "nan"]], None, "column 'psi', row 2"),
    (["t", "delta_c", "n_c", "psi"], [[0, 0, 80, 0], [1, 0, 80, "inf"]], None, "column 'psi', row 2"),
    (["t", "delta_c", "n_c", "psi"], [[0, 0, 80, 0], [1, 0, 80, 0], [0.5, 0, 80, 0]], None,
     "column 't', row 3"),
    (["t", "delta_c", "n_c", "phi [rad]"], [[0, 0, 80, 0], [1, 0, 80, 5.0]], None,
     "column 'phi', row 2: 5 rad is implausible"),
    (["t", "delta_c [rad]", "n_c", "psi"], [[0, 10.0, 80, 0], [1, 10.0, 80, 0]], None, "column 'delta_c', row 1"),
    (["t", "delta_c", "n_c", "psi"], [[0, 0, 80, 0], [1, 0, 80, 3.0], [2, 0, 80, 6.0]], None, "look like degrees"),
    (["t", "delta_c", "n_c", "psi"], [[0, 0, 80, 0], [1, 0, 80, 0], [2, 0, 80, 0]], {"sample_rate": 10.0},
     "declared sample_rate 10 Hz"),
    (["t", "delta_c", "n_c", "psi [furlong]"], [[0, 0, 80, 0], [1, 0, 80, 0]], None, "unit 'furlong'"),
    (["t", "delta_c", "n_c", "psi"], [[0, 0, 80, 0], [1, 0, 80]], None, "row 2 has 3 fields"),
    (["t", "delta_c", "n_c", "psi"], [[0, 0, 80, 0], [1, 0, 80, "abc"]], None, "'abc' is not a number"),
])
def test_validation_names_file_column_row(tmp_path, header, rows, meta, needle):
    p = _write_csv(tmp_path / "bad.csv", header, rows, meta)
    with pytest.raises(TrialLogError) as exc:
        read_trial(p)
    msg = str(exc.value)
    assert "bad." in msg and needle in msg, msg


def test_sample_rate_consistent_passes_and_irregular_allowed():
    log = _log(rate=2.0)
    validate(log)
    log.t = np.cumsum(np.r_[0, np.random.default_rng(0).uniform(0.4, 0.6, 49)])
    log.meta["sample_rate"] = None
    validate(log)


def test_kvlcc2_reader(kvlcc2_dir):
    log = read_kvlcc2_dat(kvlcc2_dir / "MARIN_FREE_KVLCC2_zz_10_m.dat")
    dt = np.diff(log.t)
    assert np.allclose(dt, dt[0]) and 0.13 < dt[0] < 0.14          # rebuilt uniform time axis
    assert log.rudder_input == "delta" and log.shaft_input == "n"  # actual signals prescribed
    assert set(log.channels) == {"u", "v", "r", "x", "y", "psi", "p", "phi"}
    assert 7.5 < log.columns["u"][0] < 8.5                          # body surge ~ 8 m/s
    assert np.max(np.abs(log.columns["delta"])) < math.radians(12)  # radians now
    # the file's first rudder is +10 deg (SNAME sign) and the ship turns to port: in jaxship's
    # convention (positive rudder = starboard turn) the reader gives -10 deg and the heading falls
    first = int(np.argmax(np.abs(log.columns["delta"] - log.columns["delta"][0]) > math.radians(5)))
    assert log.columns["delta"][first] < 0
    assert log.columns["psi"][first + 300] < log.columns["psi"][first] - math.radians(2)
    # the README's claims, checked against the data: d(psi)/dt matches r (slope 1 within 1%,
    # both in rad and rad/s; the data show a yaw-rate offset of about 0.005 deg/s)
    t, r, psi = log.t, log.columns["r"], log.columns["psi"]
    dpsi = np.convolve(np.gradient(psi, t), np.ones(15) / 15, "same")[20:-20]
    slope, offset = np.polyfit(r[20:-20], dpsi, 1)
    assert abs(slope - 1) < 0.01 and abs(offset) < math.radians(0.02)
    assert np.corrcoef(dpsi, r[20:-20])[0, 1] > 0.99
    # ... and body u, v rotated back by psi give the earth velocity d(y)/dt (the file's v is earth-fixed)
    u, v = log.columns["u"], log.columns["v"]
    dy = np.convolve(np.gradient(log.columns["y"], t), np.ones(9) / 9, "same")[200:700]
    dy_body = (u * np.sin(psi) + v * np.cos(psi))[200:700]
    assert np.std(dy - dy_body) < 0.05 and np.std(dy) > 10 * np.std(dy - dy_body)
    assert all(np.isfinite(c).all() for c in log.columns.values())  # trailing empty rows dropped
