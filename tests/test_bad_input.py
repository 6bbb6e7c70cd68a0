"""Bad arguments to the API and the command line give clear errors naming the
parameter, never a silent wrong result or a raw traceback: dt, steps, huge
runs, NaN or impossible controls, and the CLI's own options."""

import importlib
import re
import sys

import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship.cli import main
from jaxship.errors import JaxshipError, NonFiniteRolloutError, ParameterError

simulate_module = importlib.import_module("jaxship.simulate")   # the name jaxship.simulate is the function


@pytest.fixture(scope="module")
def start(sr108):
    return sr108, sr108.initial_state(u=8.0, n=80.0)


@pytest.mark.parametrize("dt, match", [
    (0.0, "dt must be > 0 s .* constant trajectory"),
    (-0.1, "dt must be > 0 s .* backwards"),
    (float("nan"), "dt must be finite"),
    (float("inf"), "dt must be finite"),
    ("abc", "dt must be a time step"),
])
def test_simulate_rejects_bad_dt(start, dt, match):
    ship, x0 = start
    with pytest.raises(ParameterError, match=match):
        jaxship.simulate(ship, x0, jaxship.Control(0.1, 80.0), dt=dt, steps=5)


@pytest.mark.parametrize("steps, match", [
    (-1, r"steps must be >= 1 .* got -1"),
    (0, r"steps must be >= 1 .* got 0"),
    (2.5, "whole number"),
    (True, "concrete integer"),
    ("ten", "steps must be an integer"),
])
def test_simulate_rejects_bad_steps(start, steps, match):
    ship, x0 = start
    with pytest.raises(ParameterError, match=match):
        jaxship.simulate(ship, x0, jaxship.Control(0.1, 80.0), dt=0.1, steps=steps)


def test_simulate_refuses_a_trajectory_larger_than_memory(start):
    ship, x0 = start
    steps = 10**10   # --duration 1e9 at dt 0.1: 10^10 steps, ~1 TB in float64
    need = simulate_module.trajectory_bytes(steps, (), jnp.float64)
    assert need == (steps + 1) * 13 * 8
    with pytest.raises(ParameterError, match=r"steps = 10000000000 with save='trajectory' .* needs 1.04e\+03 GB"):
        jaxship.simulate(ship, x0, jaxship.Control(0.1, 80.0), dt=0.1, steps=steps)


def test_nan_and_astern_controls_name_the_control(start):
    ship, x0 = start
    with pytest.raises(ParameterError, match=r"control delta_c is not finite \(nan\) at index \(3,\)"):
        jaxship.simulate(ship, x0, jaxship.Control(jnp.array([0.1, 0.1, 0.1, jnp.nan, 0.1]), 80.0), dt=0.1, steps=5)
    with pytest.raises(ParameterError, match=r"n_c = -80 rpm .* no astern thrust"):
        jaxship.simulate(ship, x0, jaxship.Control(0.1, -80.0), dt=0.1, steps=5)


@pytest.mark.slow   # two compilations (a closed loop and a given-controls run)
def test_non_finite_rollout_names_the_input_not_dt(start):
    ship, x0 = start

    def nan_rudder(t, state, cs):      # a controller that emits NaN after 1 s
        return jaxship.Control(jnp.where(t > 1.0, jnp.nan, 0.1), 80.0), cs

    with pytest.raises(NonFiniteRolloutError, match="the control delta_c is not finite") as err:
        jaxship.simulate(ship, x0, nan_rudder, dt=0.1, steps=20)
    assert "Reduce dt" not in str(err.value)
    with pytest.raises(NonFiniteRolloutError, match=r"parameter\(s\) \['N_r'\] are not finite") as err:
        jaxship.simulate(ship.replace(N_r=float("nan")), x0, jaxship.Control(0.1, 80.0), dt=0.1, steps=5)
    assert "Reduce dt" not in str(err.value)


def test_errors_are_project_errors_and_value_errors():
    for cls in (ParameterError, jaxship.ShipFileError, jaxship.StateError, jaxship.TrialLogError):
        assert issubclass(cls, JaxshipError) and issubclass(cls, ValueError)
    assert issubclass(NonFiniteRolloutError, JaxshipError)


# --- the command line ----------------------------------------------------------------------------

@pytest.mark.parametrize("argv, match", [
    (["simulate", "sr108", "--dt", "0"], "argument --dt: must be > 0"),
    (["simulate", "sr108", "--dt", "-0.1"], "argument --dt: must be > 0"),
    (["simulate", "sr108", "--dt", "nan"], "argument --dt: must be a finite number"),
    (["simulate", "sr108", "--duration", "-5"], "argument --duration: must be > 0"),
    (["simulate", "sr108", "--u0", "abc"], "argument --u0: 'abc' is not a number"),
    (["manoeuvre", "sr108", "turning", "--dt", "0"], "argument --dt: must be > 0"),
    (["manoeuvre", "sr108", "zigzag", "10/10", "--duration", "0"], "argument --duration: must be > 0"),
    (["linearize", "sr108", "--froude", "-1"], "argument --froude: must be > 0"),
    (["linearize", "sr108", "--speed", "0"], "argument --speed: must be > 0"),
])
def test_cli_rejects_bad_numbers_in_argparse(capsys, argv, match):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    assert re.search(match, capsys.readouterr().err)


@pytest.mark.parametrize("argv, match", [
    (["simulate", "sr108", "--duration", "1e9"], r"10,000,000,000 steps \(about 3.12e\+03 GB"),
    (["simulate", "sr108", "--duration", "0.01", "--dt", "0.1"], r"--duration \(0.01 s\) must be at least one --dt"),
    (["manoeuvre", "sr108", "zigzag", "10/0"], "switch_deg must be finite and > 0 deg, got 0.0"),
    (["manoeuvre", "sr108", "zigzag", "0/10"], "rudder_deg must be finite and > 0 deg"),
    (["simulate", "no-such-ship"], "unknown ship 'no-such-ship'"),
])
def test_cli_errors_are_one_line_naming_the_option(capsys, argv, match):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert re.search(match, err) and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_cli_version(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"jaxship {jaxship.__version__}"
    assert re.fullmatch(r"\d+\.\d+\.\d+\S*", jaxship.__version__)


class _ClosedPipe:
    """stdout whose reader has gone (`jaxship ships | head`)."""

    def write(self, text):
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self):
        pass

    def fileno(self):
        raise ValueError("no file descriptor")


def test_cli_broken_pipe_exits_quietly(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdout", _ClosedPipe())
    assert main(["ships"]) == 141
    assert capsys.readouterr().err == ""
