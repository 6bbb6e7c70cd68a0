"""kvlcc2-mmg-fit on the MARIN zigzags it was not fitted to (zz_-10), closed loop and with the
logged rudder: the figures docs/kvlcc2.md reports (datasets/fit_kvlcc2_mmg.py). Needs the data
(skips without it)."""

import math

import pytest

import jaxship


@pytest.mark.slow
def test_held_out_zigzag_closed_loop_against_logged_rudder(kvlcc2_dir):
    """zz_-10 held out: closed loop (the zigzag manoeuvre from the log's approach and set-up) the
    heading RMS is 4.7 deg and the first overshoot within 1.5 deg of the measured 8.12 deg; with the
    logged rudder prescribed the prediction parts from the run after the first reversal (RMS 13.6
    deg, second overshoot 6.1 against 22.0 deg). The measured overshoots are the log's own."""
    from datasets import fit_kvlcc2_mmg as script
    from identification import validation

    ship = jaxship.load_ship("kvlcc2-mmg-fit")
    log = script.read_logs(kvlcc2_dir, ["zz_-10"])
    closed = validation.validate(ship, log, rudder="zigzag")["logs"][0]
    logged = validation.validate(ship, log)["logs"][0]
    assert closed["overshoot_1_deg"]["measured"] == pytest.approx(8.12, abs=0.01)
    assert closed["overshoot_2_deg"]["measured"] == pytest.approx(22.00, abs=0.01)
    assert closed["rms_psi_deg"] == pytest.approx(4.71, abs=0.05)
    assert abs(closed["overshoot_1_deg"]["error"]) < 1.5
    assert closed["overshoot_2_deg"]["predicted"] == pytest.approx(16.01, abs=0.05)
    assert logged["rms_psi_deg"] == pytest.approx(13.58, abs=0.05)
    assert logged["overshoot_2_deg"]["predicted"] == pytest.approx(6.08, abs=0.05)
    su = closed["set_up"]
    assert su["first_side"] == 1.0 and su["switch_rad"] == pytest.approx(10 * 3.141592653589793 / 180)


def test_fit_script_single_screw_priors_and_captive_check():
    """datasets/fit_kvlcc2_mmg.py's machinery, without the data: --single-screw both frees the model's
    single-screw terms (and --fix removes names from the free set), absolute_priors gives them their
    physical sds only while the fit runs (the relative prior of a zero start would be 0.01), and
    captive_check puts a fitted value in prior sds from the captive set. Catches the terms not being
    freed, a prior override that leaks out of the fit, or a z-score on the wrong scale."""
    from datasets import fit_kvlcc2_mmg as script
    from identification import losses

    ship = jaxship.load_ship("kvlcc2-mmg").replace(rotation=1.0)
    saved = script.EXTRA_FREE
    try:
        script.EXTRA_FREE = script.SINGLE_SCREW["both"]
        free = script.free_names(ship, script.FIXED + ("l_R",))
    finally:
        script.EXTRA_FREE = saved
    assert {"swirl_delta", "kappa_side"} <= set(free) and "l_R" not in free and "gamma_neg" in free
    params = losses.ParameterSet(ship, free)
    plain = losses.relative_prior(params, free, 0.1)
    assert plain["kappa_side"][1] == pytest.approx(0.01)           # 0.1 x (0.1 x rotation)
    with script.absolute_priors(script.SINGLE_SCREW_PRIOR_SD):
        held = losses.relative_prior(params, free, 0.1)
    assert held["kappa_side"] == (0.0, 0.1) and held["swirl_delta"][1] == pytest.approx(math.radians(1.0))
    assert held["Y_v"] == plain["Y_v"] and losses.relative_prior(params, free, 0.1) == plain   # restored
    check = script.captive_check(ship.replace(gamma_pos=0.64 * 1.3))
    assert check["gamma_pos"]["z"] == pytest.approx(3.0) and check["gamma_pos"]["outside_2sd"]
    assert check["epsilon"]["z"] == 0.0 and not check["epsilon"]["outside_2sd"]


def test_rudder_zeroed_reads_the_rudder_from_the_approach_angle():
    """--rudder-zero approach: each log's rudder columns (and a given initial rudder) shifted by its own
    approach angle, nothing else changed, the log itself untouched. Catches a shift of the wrong sign,
    one shared between logs, or one that leaks into the other channels."""
    import numpy as np

    from datasets import fit_kvlcc2_mmg as script
    from identification.trials.log import TrialLog

    t = np.arange(0.0, 20.0, 0.5)
    logs = []
    for trim in (0.8, -0.15):
        d = np.where(t < 5.0, trim, 10.0) * math.pi / 180
        logs.append(TrialLog(t, {"delta": d, "n": np.full_like(t, 90.0), "psi": 0.01 * t},
                             {"name": f"trim {trim}", "initial_state": {"delta": d[0], "u": 8.0}}))
    out = script.rudder_zeroed(logs)
    for lg, new, trim in zip(logs, out, (0.8, -0.15)):
        zero = math.radians(trim)
        np.testing.assert_allclose(new.columns["delta"], lg.columns["delta"] - zero, atol=1e-15)
        assert new.columns["psi"] is lg.columns["psi"] and new.meta["initial_state"]["u"] == 8.0
        assert new.meta["initial_state"]["delta"] == pytest.approx(0.0, abs=1e-15)
        assert new.meta["rudder_zero_rad"] == pytest.approx(zero)
        assert lg.columns["delta"][0] == pytest.approx(zero) and "rudder_zero_rad" not in lg.meta


def test_data_check_replay_is_the_validated_closed_loop_and_reads_the_run(kvlcc2_dir):
    """datasets.kvlcc2_mmg_data_check.replay with nothing changed gives validation.validate's
    closed-loop overshoots (the same rule, start and set-up); as run it reverses where the run did
    (zz_10: at 10.14 and 10.56 deg, its first port plateau 9.86 deg, not the side median 10.7).
    Catches a replay that is not the validated one, or an as-run reading of the wrong plateau."""
    from datasets import kvlcc2_mmg_data_check as check
    from datasets.kvlcc2_data import read_logs
    from identification import validation

    ship = jaxship.load_ship("kvlcc2-mmg-fit")
    log = read_logs(kvlcc2_dir, ["zz_10"])[0]
    row = validation.validate(ship, [log], rudder="zigzag", warn=False)["logs"][0]
    o1, o2 = check.replay(ship, log)
    assert o1 == pytest.approx(row["overshoot_1_deg"]["predicted"], abs=1e-9)
    assert o2 == pytest.approx(row["overshoot_2_deg"]["predicted"], abs=1e-9)
    switches = check.as_run_switches(log)
    assert [round(math.degrees(v), 2) for v in switches[:2]] == [10.14, 10.56]
    s = check.set_up_as_run(log)
    assert [round(v, 2) for v in s["plateaus_deg"]] == [-9.86, 9.94, -10.7]
    assert s["side_medians_deg"][1] == pytest.approx(-10.70, abs=0.006)
    a1, a2 = check.replay(ship, log, as_run=True)
    assert abs(a1 - o1) > 0.1          # the first port plateau is 0.84 deg smaller than the median


def test_fit_script_side_thrust_is_freed_with_its_physical_prior():
    """--single-screw thrust frees side_thrust (and the start gets rotation +1), with the absolute prior sd
    0.03 about 0 in the output-error fit and in the closed-loop stage's priors."""
    from datasets import fit_kvlcc2_mmg as script
    from identification import losses

    ship = jaxship.load_ship("kvlcc2-mmg").replace(rotation=1.0)
    saved = script.EXTRA_FREE
    try:
        script.EXTRA_FREE = script.SINGLE_SCREW["thrust"]
        free = script.free_names(ship)
    finally:
        script.EXTRA_FREE = saved
    assert "side_thrust" in free and "kappa_side" not in free
    params = losses.ParameterSet(ship, free)
    with script.absolute_priors(script.SINGLE_SCREW_PRIOR_SD):
        held = losses.relative_prior(params, free, 0.1)
    assert held["side_thrust"] == (0.0, 0.03)


def test_fit_script_unfix_frees_held_terms_with_their_captive_prior():
    """--unfix N_vvr,N_rrr --unfix-sd 0.3: the two leave FIXED (and enter the free set), each with the absolute
    prior sd 0.3 x |captive value| while the fit runs; a name FIXED does not hold is refused (ValueError, and
    main's usage error before any data is read). Catches a term left held, a prior on the wrong scale or
    centre, or a silently ignored name."""
    from datasets import fit_kvlcc2_mmg as script
    from identification import losses

    fixed, priors = script.unfix(script.FIXED, ["N_vvr", "N_rrr"], 0.3)
    assert "N_vvr" not in fixed and "N_rrr" not in fixed and "N_vrr" in fixed
    assert len(fixed) == len(script.FIXED) - 2
    assert priors == {"N_vvr": pytest.approx(0.3 * 0.294), "N_rrr": pytest.approx(0.3 * 0.013)}
    assert script.unfix(script.FIXED, ["N_vvr"])[1] == {}
    ship = jaxship.load_ship("kvlcc2-mmg")
    free = script.free_names(ship, fixed)
    assert {"N_vvr", "N_rrr"} <= set(free) and "N_vrr" not in free
    params = losses.ParameterSet(ship, free)
    with script.absolute_priors(priors):
        held = losses.relative_prior(params, free, 0.1)
    assert held["N_vvr"] == (pytest.approx(-0.294), pytest.approx(0.0882))
    assert held["Y_v"][1] == pytest.approx(0.1 * 0.315)
    with pytest.raises(ValueError, match="Y_v"):
        script.unfix(script.FIXED, ["Y_v"])
    saved = script.FIXED
    try:
        with pytest.raises(SystemExit):
            script.main(["--unfix", "Y_v", "--data", "/nonexistent"])
    finally:
        script.FIXED = saved


def test_overshoot_sensitivity_split_and_solve():
    """datasets.kvlcc2_mmg_overshoot_sensitivity: antisym takes (port swing - starboard swing) / 2 with the
    runs' first sides (zz_10, zz_20 to port first); solve is least squares with scaled columns. Catches a
    swapped side or overshoot, or a solve that does not reproduce an exact linear response."""
    import numpy as np

    from datasets import kvlcc2_mmg_overshoot_sensitivity as sens

    measured = [9.35, 15.18, 15.67, 12.75, 8.12, 22.00, 12.59, 16.03]   # NAMES' order: zz_10, zz_20, zz_-10, zz_-20
    a = sens.antisym(measured)
    assert a["10/10 first"] == pytest.approx(0.615) and a["10/10 second"] == pytest.approx(3.41)
    assert a["20/20 first"] == pytest.approx(1.54) and a["20/20 second"] == pytest.approx(1.64)
    rng = np.random.default_rng(0)
    S = rng.normal(size=(8, 3)) * np.array([1.0, 1e3, 1e-3])
    x = np.array([0.5, -2e-3, 40.0])
    np.testing.assert_allclose(sens.solve(S, S @ x, ridge=0.0), x, rtol=1e-9)
