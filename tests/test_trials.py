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
    (["t", "delta_c", "n_c", "psi"], [[0, 0, 80, 0], [1, 0, 80]], None, "row 2 has 3 cells"),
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


# --- one CSV dialect (jaxship.csvio): each settled case through both readers ---------------------------
# read_trial is built on csvio.read_columns(bare_names=True, finite=True); the command line's files are
# read with the defaults. Each case below was once handled differently by the two.

from jaxship import CSVFormatError, csvio  # noqa: E402

TRIAL_HEADER = "t [s],delta_c [rad],n_c [rpm],psi [rad]"


def _text(tmp_path, text, name="d.csv"):
    path = tmp_path / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    return path


def test_dialect_bare_t_header_is_a_trial_log_rule(tmp_path):
    p = _text(tmp_path, "t,delta_c [rad],n_c [rpm],psi [rad]\n0,0,80,0\n1,0,80,0.001\n")
    log = read_trial(p)                                   # a bare t: seconds, the unit table's unit
    assert log.meta["units"]["t"] == "s" and log.t.tolist() == [0.0, 1.0]
    cols, units = csvio.read_columns(p, bare_names=True)
    assert units["t"] is None and units["psi"] == "rad" and cols["t"].tolist() == [0.0, 1.0]
    with pytest.raises(CSVFormatError, match=r"d\.csv: header column 1 't' is not 'name \[unit\]'"):
        csvio.read_columns(p)                             # the command line's files always name the unit
    # the sidecar's "units" gives a bare column's unit
    p.with_suffix(".json").write_text(json.dumps({"units": {"psi": "deg"}}))
    _text(tmp_path, "t,delta_c [rad],n_c [rpm],psi\n0,0,80,0\n1,0,80,1.0\n")
    assert read_trial(p).columns["psi"][1] == pytest.approx(math.radians(1.0))


@pytest.mark.parametrize("cell", ["psi (deg)", "2psi", "psi deg"])
def test_dialect_bare_name_must_be_an_identifier(tmp_path, cell):
    p = _text(tmp_path, f"t [s],delta_c [rad],n_c [rpm],{cell}\n0,0,80,0\n1,0,80,0\n")
    needle = f"d.csv: header column 4 '{cell}' is not 'name' or 'name [unit]'"
    with pytest.raises(TrialLogError) as a:
        read_trial(p)
    with pytest.raises(CSVFormatError) as b:
        csvio.read_columns(p, bare_names=True)
    assert needle in str(a.value) and needle in str(b.value)


@pytest.mark.parametrize("cell", ["nan", "NaN", "-nan"])
def test_dialect_literal_nan_is_refused_by_both(tmp_path, cell):
    p = _text(tmp_path, f"{TRIAL_HEADER}\n0,0,80,0\n1,0,80,{cell}\n")
    needle = f"d.csv: column 'psi', row 2: '{cell}' is not a number (leave the cell empty for a missing sample)"
    for read, error in ((read_trial, TrialLogError), (csvio.read_columns, CSVFormatError)):
        with pytest.raises(error) as exc:
            read(p)
        assert needle in str(exc.value), (read, str(exc.value))
    # the missing sample as the dialect writes it, an empty cell, reads as NaN in both
    _text(tmp_path, f"{TRIAL_HEADER}\n0,0,80,0\n1,0,80,\n2,0,80,0.002\n")
    assert np.isnan(read_trial(p).columns["psi"][1]) and np.isnan(csvio.read_columns(p)[0]["psi"][1])


def test_dialect_inf_round_trips_in_the_cli_files_and_is_refused_in_a_trial_log(tmp_path):
    p = tmp_path / "c.csv"
    csvio.write_columns(p, {"t": [0.0, 1.0], "v": [math.inf, -math.inf]}, {"t": "s", "v": "-"})
    assert csvio.read_columns(p)[0]["v"].tolist() == [math.inf, -math.inf]      # format_number round-trips
    with pytest.raises(CSVFormatError, match=r"c\.csv: column 'v', row 1: value 'inf' is not finite"):
        csvio.read_columns(p, finite=True)
    q = _text(tmp_path, f"{TRIAL_HEADER}\n0,0,80,0\n1,0,80,-inf\n")
    with pytest.raises(TrialLogError, match=r"d\.csv: column 'psi', row 2: value '-inf' is not finite"):
        read_trial(q)
    log = _log()
    log.columns["psi"][3] = math.inf
    with pytest.raises(TrialLogError, match=r"e\.csv: column 'psi', row 4: inf is not finite"):
        write_trial(log, tmp_path / "e.csv")              # never a log that cannot be read back
    assert not (tmp_path / "e.csv").exists()


def test_dialect_bom_trailing_blank_rows_and_inner_blank_rows(tmp_path):
    body = f"{TRIAL_HEADER}\n0,0,80,0\n1,0,80,0.001\n"
    p = _text(tmp_path, b"\xef\xbb\xbf" + (body + "\n,,,\n\n").encode())      # a BOM; a spreadsheet's empty rows
    assert len(read_trial(p).t) == 2
    cols, units = csvio.read_columns(p)
    assert list(units) == ["t", "delta_c", "n_c", "psi"] and cols["t"].tolist() == [0.0, 1.0]
    _text(tmp_path, f"{TRIAL_HEADER}\n0,0,80,0\n,,,\n1,0,80,0.001\n")
    for read, error in ((read_trial, TrialLogError), (csvio.read_columns, CSVFormatError)):
        with pytest.raises(error, match=r"d\.csv: row 2 is blank"):
            read(p)
    # so the writer refuses a row with every value missing, which would read back as blank
    with pytest.raises(CSVFormatError, match=r"f\.csv: row 2: every value is missing"):
        csvio.write_columns(tmp_path / "f.csv", {"a": [1.0, np.nan], "b": [2.0, np.nan]}, {"a": "-", "b": "-"})


def test_dialect_row_lengths_and_numbers_name_file_column_and_row(tmp_path):
    for text, needle in ((f"{TRIAL_HEADER}\n0,0,80,0\n1,0,80\n", "d.csv: row 2 has 3 cells, the header has 4"),
                         (f"{TRIAL_HEADER}\n0,0,80,0\n1,0,x,0\n", "d.csv: column 'n_c', row 2: 'x' is not a number")):
        p = _text(tmp_path, text)
        for read, error in ((read_trial, TrialLogError), (csvio.read_columns, CSVFormatError)):
            with pytest.raises(error) as exc:
                read(p)
            assert needle in str(exc.value), (read, str(exc.value))


def test_write_trial_is_write_columns_and_keeps_an_extra_columns_unit(tmp_path):
    log = _log(n=6)
    log.columns["water_temp"] = np.linspace(10.0, 11.0, 6)
    log.meta["units"] = {"water_temp": "degC"}
    p = write_trial(log, tmp_path / "w.csv")
    names = ["t", "r", "x", "psi", "phi", "delta_c", "n_c", "water_temp"]
    units = {"t": "s", "r": "rad/s", "x": "m", "psi": "rad", "phi": "rad", "delta_c": "rad", "n_c": "rpm",
             "water_temp": "degC"}
    cols = {k: log.t if k == "t" else log.columns[k] for k in names}
    assert p.read_text() == csvio.columns_text(cols, units)           # the same bytes as the dialect's writer
    back = read_trial(p)
    assert back.meta["units"]["water_temp"] == "degC"
    np.testing.assert_array_equal(back.columns["water_temp"], log.columns["water_temp"])
    del log.meta["units"]                                             # no unit known: a bare name
    assert write_trial(log, p).read_text().splitlines()[0].endswith(",n_c [rpm],water_temp")
