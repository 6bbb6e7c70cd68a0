"""Bad arguments to the API and the command line give clear errors naming the
parameter, never a silent wrong result or a raw traceback: dt, steps, huge
runs, NaN or impossible controls, and the CLI's own options."""

import importlib
import os
import math
import re
import sys

import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
import jaxship.errors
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
        jaxship.simulate(ship, x0, nan_rudder, dt=0.5, steps=4)
    assert "Reduce dt" not in str(err.value)
    with pytest.raises(NonFiniteRolloutError, match=r"parameter\(s\) \['N_r'\] are not finite") as err:
        jaxship.simulate(ship.replace(N_r=float("nan")), x0, jaxship.Control(0.1, 80.0), dt=0.1, steps=2)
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


# --- time-step stability and the envelope ----------------------------------------------------------

def test_stability_limits_of_the_methods():
    from jaxship import checks

    # the textbook limits: RK4 2.7853 on the negative real axis and 2*sqrt(2) on the imaginary axis; Euler 2
    assert checks.stable_dt(-1.0, "rk4") == pytest.approx(2.785293563, abs=1e-8)
    assert checks.stable_dt(-4.0, "rk4") == pytest.approx(2.785293563 / 4, abs=1e-8)
    assert checks.stable_dt(-1e-9 + 1j, "rk4") == pytest.approx(2 * math.sqrt(2), rel=1e-6)
    assert checks.stable_dt(-1.0, "euler") == pytest.approx(2.0, abs=1e-9)
    assert checks.stable_dt(-0.5 + 0.5j, "euler") == pytest.approx(2.0, abs=1e-9)   # |1 + z| = 1 at dt = -2Re/|l|^2
    assert checks.stable_dt(0.1, "rk4") == math.inf       # a growing mode: nothing for the step to keep


@pytest.mark.slow   # the jacobian's compilation
def test_fastest_modes_are_the_steering_and_shaft_lags(start):
    from jaxship import checks

    ship, x0 = start
    lams = checks.eigenvalues(ship, x0)
    T_m = float(ship.params["T_m_coeff"]) / (80.0 / 60.0)          # shaft lag at 80 rpm (actuators.py)
    for expected in (-1.0 / float(ship.params["T_rudder"]), -1.0 / T_m):
        assert np.min(np.abs(lams - expected)) < 1e-9, (expected, lams)
    st = checks.stability(ship, x0, 1.0, "rk4")
    assert st.fastest == pytest.approx(-1.0) and st.dt_max == pytest.approx(2.785293563, abs=1e-8)


@pytest.mark.slow   # the jacobian's compilation (shared with the test above) and a 2-step rollout
def test_simulate_warns_above_the_stability_limit_only(start):
    import warnings

    ship, x0 = start
    with pytest.warns(jaxship.errors.StabilityWarning, match=r"dt = 5 s is above the rk4 stability limit.*dt <= 2.79 s"):
        jaxship.simulate(ship, x0, jaxship.Control(0.1, 80.0), dt=5.0, steps=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", jaxship.errors.StabilityWarning)
        jaxship.simulate(ship, x0, jaxship.Control(0.1, 80.0), dt=2.7, steps=2)   # checked, and below 2.785


@pytest.mark.slow   # the jacobian's compilation and a short closed-loop run
def test_manoeuvre_warns_above_the_stability_limit(sr108):
    from jaxship import manoeuvres

    with pytest.warns(jaxship.errors.StabilityWarning, match=r"dt = 5 s is above the rk4 stability limit"):
        manoeuvres.zigzag(sr108, 10.0, 10.0, dt=5.0, duration=10.0)


@pytest.mark.slow   # the jacobian's compilation and a 2-sample, 2-step batch
def test_montecarlo_warns_above_the_stability_limit_on_the_nominal_ship(sr108):
    import warnings

    from jaxship import montecarlo as mc

    sampler = mc.Sampler(sr108, sr108.initial_state(u=8.0, n=80.0), params={"N_r": mc.Gaussian(0.1)}, seed=1)
    with pytest.warns(jaxship.errors.StabilityWarning, match=r"dt = 5 s is above the rk4 stability limit"):
        mc.run(mc.final_state_metric(jaxship.Control(0.1, 80.0), dt=5.0, steps=2), sampler, n=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", jaxship.errors.StabilityWarning)
        mc.run(mc.final_state_metric(jaxship.Control(0.1, 80.0), dt=2.7, steps=2), sampler, n=2)


def test_envelope_warnings_name_the_limit(sr108):
    from jaxship import checks

    with pytest.warns(jaxship.errors.EnvelopeWarning, match=r"791.4 rpm is above sr108's n_max = 160 rpm"):
        assert not checks.check_rpm(sr108, 791.4, "the straight-running shaft speed")
    with pytest.warns(jaxship.errors.EnvelopeWarning, match=r"40 deg is beyond sr108's delta_max = 35 deg"):
        assert not checks.check_rudder(sr108, math.radians(40.0))
    assert checks.check_rpm(sr108, 160.0) and checks.check_rudder(sr108, math.radians(-35.0))


def test_failed_simulate_leaves_the_previous_output_intact(tmp_path, capsys):
    out = tmp_path / "run.csv"
    out.write_text("t [s]\n0.0\n")
    assert main(["simulate", "sr108", "--rpm", "0", "--out", str(out)]) == 2     # n = 0: singular for Son & Nomoto
    assert "n: shaft speed must be > 0 rpm" in capsys.readouterr().err
    assert out.read_text() == "t [s]\n0.0\n" and sorted(os.listdir(tmp_path)) == ["run.csv"]
