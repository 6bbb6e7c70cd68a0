"""The `jaxship` command package and the one CSV dialect (jaxship.csvio): every
CSV the command writes has `name [unit]` headers and reads back to the numbers
the API gives; help texts name the built-in ships from the registry."""

import math
import os
import re

import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import csvio
from jaxship.cli import build_parser, main
from jaxship.state import CONTROL_UNITS, STATE_UNITS

UNITS = {"t": "s", **STATE_UNITS, **CONTROL_UNITS}


# --- csvio ------------------------------------------------------------------------------------

def test_columns_round_trip_atomically(tmp_path):
    path = tmp_path / "deep" / "er" / "a.csv"
    cols = {"t": np.arange(4) * 0.1, "psi": np.array([0.0, 1e-12, -3.25, np.nan]), "n": np.full(4, 80.0)}
    csvio.write_columns(path, cols, {"t": "s", "psi": "rad", "n": "rpm"})
    assert path.read_text().splitlines()[0] == "t [s],psi [rad],n [rpm]"
    back, units = csvio.read_columns(path)
    assert units == {"t": "s", "psi": "rad", "n": "rpm"} and list(back) == ["t", "psi", "n"]
    for k in cols:
        np.testing.assert_allclose(back[k], cols[k], rtol=1e-10, equal_nan=True)
    csvio.write_columns(path, {"t": [1.0]}, {"t": "s"})     # replaces, leaves no temporary file
    assert os.listdir(path.parent) == ["a.csv"]
    assert csvio.read_columns(path)[0]["t"].tolist() == [1.0]
    assert (path.stat().st_mode & 0o777) == 0o666 & ~_umask()


def _umask():
    m = os.umask(0o022)
    os.umask(m)
    return m


def test_write_columns_refuses_bad_input(tmp_path):
    path = tmp_path / "b.csv"
    with pytest.raises(ValueError, match="'psi' has no unit"):
        csvio.write_columns(path, {"t": [0.0], "psi": [0.0]}, {"t": "s"})
    with pytest.raises(ValueError, match="'psi' has 2 rows"):
        csvio.write_columns(path, {"t": [0.0], "psi": [0.0, 1.0]}, {"t": "s", "psi": "rad"})
    assert not path.exists() and os.listdir(tmp_path) == []


@pytest.mark.parametrize("text, match", [
    ("t,psi [rad]\n0,1\n", r"header column 1 't' is not 'name \[unit\]'"),
    ("t [s],t [s]\n0,1\n", "'t' appears twice"),
    ("t [s],psi [rad]\n0,1\n1\n", "row 2 has 1 cells"),
    ("t [s],psi [rad]\n0,1\n1,abc\n", "column 'psi', row 2: 'abc' is not a number"),
])
def test_read_columns_errors_name_file_column_and_row(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=match) as e:
        csvio.read_columns(path)
    assert "bad.csv" in str(e.value)


# --- the command's CSV files -----------------------------------------------------------------

def _header(path):
    return path.read_text().splitlines()[0].split(",")


def test_simulate_csv_matches_the_api(tmp_path, capsys):
    out = tmp_path / "out" / "run.csv"
    assert main(["simulate", "sr108-mss", "--duration", "30", "--dt", "0.5", "--rudder", "10",
                 "--execute", "2", "--out", str(out)]) == 0
    names = list(csvio.TRAJECTORY_COLUMNS)
    assert _header(out) == [f"{k} [{UNITS[k]}]" for k in names]
    cols, units = csvio.read_columns(out)
    assert list(cols) == names and units == {k: UNITS[k] for k in names}
    ship = jaxship.load_ship("sr108-mss")
    steps = 60
    t = jnp.arange(steps) * 0.5
    controls = jaxship.Control(jnp.where(t >= 2.0, math.radians(10.0), 0.0), jnp.full_like(t, 80.0))
    traj = jaxship.simulate(ship, ship.initial_state(u=8.0, n=80.0), controls, dt=0.5, steps=steps)
    api = traj.columns()
    for k in names:
        np.testing.assert_allclose(cols[k], api[k], rtol=1e-9, atol=1e-300, err_msg=k)


def test_simulate_writes_only_a_named_file_and_streams_with_dash(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "simulation.csv").write_text("the user's own file\n")   # the old default name
    args = ["simulate", "sr108-mss", "--duration", "5", "--dt", "0.5", "--rudder", "10"]
    assert main(args) == 0
    assert "no CSV written" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["simulation.csv"]
    assert (tmp_path / "simulation.csv").read_text() == "the user's own file\n"
    assert main(args + ["--out", "-"]) == 0
    got = capsys.readouterr()
    assert "final speed" in got.err and "final speed" not in got.out      # the summary stays off the CSV stream
    (tmp_path / "piped.csv").write_text(got.out)
    assert main(args + ["--out", str(tmp_path / "file.csv")]) == 0
    assert (tmp_path / "piped.csv").read_text() == (tmp_path / "file.csv").read_text()   # the same CSV both ways


@pytest.mark.slow
def test_manoeuvre_csv_matches_the_api(tmp_path, capsys):
    from jaxship import manoeuvres as M

    out = tmp_path / "turn.csv"
    assert main(["manoeuvre", "sr108-mss", "turning", "--rudder", "20", "--dt", "0.5", "--duration", "60",
                 "--csv", str(out)]) == 0
    assert _header(out)[:4] == ["t [s]", "u [m/s]", "v [m/s]", "r [rad/s]"]
    cols, units = csvio.read_columns(out)
    traj = M.turning(jaxship.load_ship("sr108-mss"), 20.0, duration=60.0, side=1.0, x0=M.straight_state(8.0, 80.0),
                     n=80.0, dt=0.5, execute_time=0.0, method="rk4")
    api = traj.columns()
    for k in csvio.TRAJECTORY_COLUMNS:
        assert units[k] == UNITS[k]
        np.testing.assert_allclose(cols[k], api[k], rtol=1e-9, atol=1e-300, err_msg=k)


@pytest.mark.slow
def test_montecarlo_csv_matches_the_api(tmp_path, capsys):
    from jaxship import montecarlo as mc

    out = tmp_path / "mc.csv"
    assert main(["montecarlo", "sr108", "--n", "6", "--perturb", "N_r=gauss:0.1", "--u0-sd", "0.2",
                 "--duration", "2", "--dt", "0.5", "--chunk", "6", "--seed", "3", "--out", str(out)]) == 0
    cols, units = csvio.read_columns(out)
    assert units["param:N_r"] == "-" and units["state:u"] == "m/s"
    assert all(units[f"final_{k}"] == STATE_UNITS[k] for k in jaxship.STATE_FIELDS)
    ship = jaxship.load_ship("sr108")
    sampler = mc.Sampler(ship, ship.initial_state(u=8.0, n=80.0), params={"N_r": mc.Gaussian(0.1)},
                         state={"u": mc.Gaussian(0.2, relative=False)}, seed=3)
    fn = mc.final_state_metric(jaxship.Control(math.radians(10.0), 80.0), dt=0.5, steps=4)
    res = mc.run(fn, sampler, n=6, chunk_size=6)
    for k, v in res.samples.items():
        np.testing.assert_allclose(cols[k], np.asarray(v), rtol=1e-9, err_msg=k)
    for k, v in zip(jaxship.STATE_FIELDS, res.outputs):
        np.testing.assert_allclose(cols[f"final_{k}"], np.asarray(v), rtol=1e-9, atol=1e-300, err_msg=k)


# --- help ------------------------------------------------------------------------------------

def _help(name):
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return re.sub(r"\s+", " ", sub.choices[name].format_help())


@pytest.mark.parametrize("command", ["manoeuvre", "simulate", "linearize", "montecarlo", "ships"])
def test_help_lists_every_builtin_ship(command):
    text = _help(command)
    ships = jaxship.builtin_ships()
    assert ships, "no built-in ships"
    listed = f"({', '.join(ships)})"
    # argparse may wrap a line anywhere, even after a hyphen: compare without whitespace
    assert listed.replace(" ", "") in text.replace(" ", ""), f"`jaxship {command} --help` does not list {listed}"


def test_every_subcommand_is_there():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(sub.choices) == {"simulate", "ships", "linearize", "manoeuvre", "montecarlo", "fit", "log"}


# --- jaxship fit: --initial-guess and --prior-unidentified ------------------------------------

@pytest.mark.slow
def test_fit_initial_guess_and_prior_unidentified(tmp_path, capsys):
    """README / docs/identification.md: --initial-guess starts the output-error fit from an
    equation-error regression, --prior-unidentified SD puts priors only on the coefficients
    that need one (identification.minimal_priors). Checked against the same steps through the
    API: the start column equals an EquationError fit from the perturbed start, the priors
    sit exactly on the coefficients the trial cannot identify (relative se > 10% at the
    optimum), with the sd asked for, centred on the start, and the estimate is a MAP one."""
    import json

    import identification as idf
    from identification import losses, workflow
    from identification.trials import read_trial
    from pathlib import Path

    log_path = Path(__file__).resolve().parents[1] / "datasets" / "sr108" / "zigzag_10_10.csv"
    free = ["Y_v", "Y_r", "N_v", "N_r", "Y_rphiphi", "K_phi"]
    report = tmp_path / "r.json"
    assert main(["fit", "sr108", str(log_path), "--free", ",".join(free), "--initial-guess",
                 "--prior-unidentified", "0.3", "--start-offset", "0.2", "--seed", "0", "--duration", "100",
                 "--dt", "1.0", "--max-iter", "20", "--report", str(report), "--no-progress"]) == 0
    capsys.readouterr()
    rep = json.loads(report.read_text())
    coeffs = rep["coefficients"]
    assert rep["converged"] and rep["map"] is True

    start = workflow.perturbed_start(jaxship.load_ship("sr108"), free, 0.2, 0)
    priors = rep["priors"]
    unidentified = sorted(n for n in free if coeffs[n]["rel_se"] > 0.1)
    assert unidentified and sorted(priors) == unidentified, (priors, {n: coeffs[n]["rel_se"] for n in free})
    for n, (mean, sd) in priors.items():
        assert mean == pytest.approx(float(start.params[n]), rel=1e-12)      # centred on the start
        assert sd == pytest.approx(0.3 * abs(float(start.params[n])), rel=1e-12)

    log = read_trial(log_path)
    log = log.subset(t_max=log.t[0] + 100.0)
    oe = losses.OutputError(start, [log], free=free, dt=1.0)
    ee = losses.EquationError(start, [log], free=free, priors=losses.relative_prior(oe.params, list(priors), 0.3))
    guess = idf.fit(ee, method="lm", max_iter=10, progress=False)
    for n in free:
        assert coeffs[n]["start"] == pytest.approx(guess.values[n], rel=1e-8), n
    assert any(abs(guess.values[n] / float(start.params[n]) - 1) > 1e-3 for n in free)   # the guess moved
