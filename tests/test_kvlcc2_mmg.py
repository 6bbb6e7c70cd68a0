"""kvlcc2-mmg-fit on the MARIN zigzags it was not fitted to (zz_-10), closed loop and with the
logged rudder: the figures docs/kvlcc2.md reports (datasets/fit_kvlcc2_mmg.py). Needs the data
(skips without it)."""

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
