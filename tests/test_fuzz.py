"""Property tests (hypothesis) and a bounded, seeded fuzz of every reader.

Properties: numbers round-trip exactly through the CSV dialect and through a
ship file; physical validation accepts a value exactly when it is in range;
any ship name either resolves or raises ShipFileError; simulate's dt check
accepts exactly the finite positive steps. The fuzz (tests/fuzz_readers.py)
mutates ship files, trial logs with sidecars and KVLCC2 .dat files: a reader
must read the file or raise a project error (JaxshipError), nothing else. The
big fuzz (>= 10,000 of each) runs outside CI: python -m tests.fuzz_readers.
No test here compiles a rollout.
"""

import importlib
import math
import os
import tempfile
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from hypothesis.configuration import set_hypothesis_home_dir

import jaxship
from jaxship import checks, csvio, ships
from jaxship.errors import JaxshipError, ParameterError, ShipFileError
from tests import fuzz_readers

simulate_module = importlib.import_module("jaxship.simulate")
set_hypothesis_home_dir(tempfile.mkdtemp(prefix="jaxship-hypothesis-"))   # no .hypothesis folder in the tree
SETTINGS = settings(max_examples=150, deadline=None, database=None,   # no .hypothesis folder in the tree
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
floats64 = st.floats(allow_nan=False, allow_infinity=True, width=64)


@pytest.fixture(scope="module")
def sr108():
    return jaxship.load_ship("sr108")


@pytest.fixture(scope="module")
def folder():
    with tempfile.TemporaryDirectory() as d:
        yield Path(d)


# --- CSV numbers -----------------------------------------------------------------------------------

@SETTINGS
@given(floats64)
def test_format_number_round_trips_exactly(v):
    text = csvio.format_number(v)
    assert float(text) == v and math.copysign(1, float(text)) == math.copysign(1, v)


@SETTINGS
@given(st.lists(st.floats(allow_nan=True, allow_infinity=False, width=64), min_size=1, max_size=20),
       st.floats(min_value=0, max_value=2e9))
def test_columns_round_trip_bit_for_bit(folder, values, t0):
    t = t0 + np.arange(len(values)) * 1e-3   # times far from 0 stay distinct to the last digit
    path = folder / "c.csv"
    csvio.write_columns(path, {"t": t, "v": values}, {"t": "s", "v": "-"})
    back, _ = csvio.read_columns(path)
    np.testing.assert_array_equal(back["t"], t)
    np.testing.assert_array_equal(back["v"], np.asarray(values, dtype=float))   # NaN == NaN here


# --- ship files ------------------------------------------------------------------------------------

@SETTINGS
@given(hull=st.floats(allow_nan=False, allow_infinity=False, width=64),
       delta_max=st.floats(min_value=1e-9, max_value=math.pi / 2),
       delta_dot_max=st.floats(min_value=1e-9, max_value=math.pi))
def test_ship_dump_load_is_exact(sr108, hull, delta_max, delta_dot_max):
    ship = sr108.replace(N_r=hull, delta_max=delta_max, delta_dot_max=delta_dot_max)
    _, params, _, _ = ships.parse(tomllib.loads(ship.to_toml()), "dumped")
    for k in ("N_r", "delta_max", "delta_dot_max", "A_R"):
        assert float(params[k]) == float(ship.params[k]), k


PHYSICAL_IN_SR108 = sorted(k for k in ships.PHYSICAL if k in jaxship.load_ship("sr108").params)


@SETTINGS
@given(key=st.sampled_from(PHYSICAL_IN_SR108), value=st.floats(allow_nan=False, allow_infinity=False, width=64))
def test_physical_validation_accepts_exactly_the_range(sr108, key, value):
    lo, hi, inclusive, _, _ = ships.PHYSICAL[key]
    data = tomllib.loads(sr108.to_toml())
    section = sr108.groups[key]
    table = {k: v for k, v in data[section].items() if k not in (key, key + "_deg")}
    data[section] = {**table, key: value}
    ok = (value >= lo if inclusive else value > lo) and value <= hi
    try:
        ships.parse(data, "prop.toml")
        accepted = True
    except ShipFileError as exc:
        accepted = False
        assert f"[{section}] {key}" in str(exc) and "prop.toml" in str(exc)
    assert accepted == ok, (key, value)


def test_ship_path_with_unknown_home_raises_ship_file_error():
    # found by the fuzz below: pathlib's expanduser raises RuntimeError for "~user" with no such user
    with pytest.raises(ShipFileError, match="no home directory"):
        jaxship.load_ship("~0")
    with pytest.raises(ShipFileError, match="no home directory"):
        jaxship.load_ship("~no_such_user_jaxship/ship.toml")


@settings(max_examples=60, deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(max_size=30))
def test_any_ship_name_resolves_or_raises_ship_file_error(folder, name):
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        jaxship.load_ship(name)
    except ShipFileError:
        pass
    finally:
        os.chdir(cwd)


@SETTINGS
@given(st.one_of(floats64, st.just(float("nan")), st.integers(-5, 5)))
def test_dt_check_accepts_exactly_finite_positive_steps(dt):
    ok = math.isfinite(float(dt)) and float(dt) > 0
    try:
        checks.valid_dt(dt)
        accepted = True
    except ParameterError as exc:
        accepted = False
        assert str(exc).startswith("dt must be")
    assert accepted == ok


@SETTINGS
@given(st.one_of(st.integers(-10, 10**6), st.floats(allow_nan=True, width=64)))
def test_steps_check_accepts_exactly_whole_positive_counts(steps):
    ok = math.isfinite(float(steps)) and float(steps) == int(float(steps)) and float(steps) >= 1
    try:
        assert simulate_module._check_steps(steps) == int(steps)
        accepted = True
    except ParameterError as exc:
        accepted = False
        assert "steps" in str(exc)
    assert accepted == ok


# --- the bounded fuzz of every reader ---------------------------------------------------------------

def test_fuzz_bases_are_readable(folder):
    """The unmutated inputs of the fuzz read: the fuzz explores around valid files."""
    from identification.trials import read_kvlcc2_dat, read_trial
    import json

    for name, text in fuzz_readers.ship_bases().items():
        (folder / name).write_text(text)
        jaxship.load_ship(folder / name)
    csv_text, meta = fuzz_readers.short_log()
    (folder / "log.csv").write_text(csv_text)
    (folder / "log.json").write_text(json.dumps(meta))
    assert len(read_trial(folder / "log.csv").t) == 60
    (folder / "run.dat").write_text(fuzz_readers.synthetic_dat())
    assert len(read_kvlcc2_dat(folder / "run.dat").t) == 80


@pytest.mark.parametrize("reader, n", [("ships", 300), ("logs", 300), ("dats", 150), ("csvs", 150)])
def test_bounded_fuzz_raises_only_project_errors(reader, n):
    counts, findings = fuzz_readers.run(**{reader: n}, seed=20261215)
    c = counts[reader]
    assert not findings, "\n".join(f"{f['type']}: {f['error']} <- {f['mutation']} ({f['where']})" for f in findings[:10])
    assert c["read"] + c["rejected"] == n and c["rejected"] > 0
    assert issubclass(ShipFileError, JaxshipError)
