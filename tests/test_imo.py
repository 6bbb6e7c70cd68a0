"""IMO MSC.137(76) criteria, the report, and the `jaxship manoeuvre` command."""

import json

import numpy as np
import pytest

from jaxship.manoeuvres import imo

QUICK = dict(dt=0.5, duration=400.0)


def test_the_old_import_path_is_the_same_module_content():
    import jaxship.imo

    assert jaxship.imo.report is imo.report and jaxship.imo.format_text is imo.format_text


@pytest.mark.parametrize("lv, first, second", [
    (5.0, 10.0, 25.0), (9.999, 10.0, 25.0), (10.0, 10.0, 25.0), (20.0, 15.0, 32.5),
    (29.999, 19.9995, 39.99925), (30.0, 20.0, 40.0), (45.0, 20.0, 40.0)])
def test_zigzag_limits_depend_on_L_over_V(lv, first, second):
    # MSC.137(76) 5.4.1: 10 deg if L/V < 10 s, 20 deg if L/V >= 30 s, 5 + 0.5 L/V between;
    # second overshoot 25 / 40 deg, 17.5 + 0.75 L/V between. Both are continuous at 10 and 30 s.
    assert float(imo.first_overshoot_limit_10(lv)) == pytest.approx(first, abs=1e-9)
    assert float(imo.second_overshoot_limit_10(lv)) == pytest.approx(second, abs=1e-9)


@pytest.fixture(scope="module")
def mss_report(sr108_mss):
    return imo.report(sr108_mss, u0=8.0, n=80.0, **QUICK)


@pytest.mark.slow
def test_report_rows_and_limits(mss_report):
    rep = mss_report
    assert rep["approach"]["L_over_V_s"] == pytest.approx(175.0 / 8.0)
    rows = rep["criteria"]
    assert len(rows) == 13
    lim = {r["criterion"].split(" <=")[0]: r["limit"] for r in rows}
    assert lim["advance"] == 4.5 and lim["tactical diameter"] == 5.0
    assert lim["20/20 first overshoot"] == 25.0 and lim["stopping: track reach"] == 15.0
    lv = 175.0 / 8.0
    z = [r for r in rows if r["trial"].startswith("zigzag 10/10")]
    assert z[0]["limit"] == pytest.approx(5 + 0.5 * lv) and z[1]["limit"] == pytest.approx(17.5 + 0.75 * lv)
    for r in rows:
        if r["status"] != "not evaluated":
            assert r["status"] == ("pass" if r["measured"] <= r["limit"] else "fail")
    assert rep["passed"] + rep["failed"] + rep["not_evaluated"] == len(rows)


@pytest.mark.slow
def test_capped_rudder_is_flagged_and_stopping_not_evaluated(mss_report):
    rows = mss_report["criteria"]
    turning = [r for r in rows if r["trial"].startswith("turning circle")]
    assert all("rudder capped" in r["note"] and "10 deg" in r["note"] for r in turning)
    assert mss_report["trials"]["turning"]["starboard"]["rudder_capped"] is True
    stop = [r for r in rows if r["trial"] == "crash stop"][0]
    assert stop["status"] == "not evaluated" and "no astern thrust" in stop["note"]
    # At the 10 deg limit the advance exceeds 4.5 L: an honest fail, not a pass.
    assert turning[0]["status"] == "fail"


@pytest.mark.slow
def test_report_trials_equal_the_runners(mss_report, sr108_mss):
    import jax
    from jaxship.manoeuvres import runners
    runs = mss_report["_trajectories"]
    one = runners.turning(sr108_mss, 35.0, side=-1, dt=0.5, duration=400.0)
    np.testing.assert_allclose(np.asarray(runs["turning"].psi[1]), np.asarray(one.psi), rtol=1e-12, atol=1e-12)
    z = runners.zigzag(sr108_mss, 10.0, 10.0, dt=0.5, duration=400.0, first_side=-1)
    np.testing.assert_allclose(np.asarray(jax.tree.map(lambda a: a[1], runs["zigzag"]).psi), np.asarray(z.psi),
                               rtol=1e-12, atol=1e-12)


def test_report_json_and_text(mss_report):
    text = imo.format_text(mss_report)
    assert "MSC.137(76)" in text and "not evaluated" in text and "FAIL" in text
    data = json.loads(json.dumps(imo.as_json(mss_report)))
    assert data["ship"] == "sr108-mss" and "_trajectories" not in data
    # The measured value in a row is the one in the trial metrics.
    adv = data["trials"]["turning"]["port"]["advance_L"]
    assert any(r["measured"] == adv for r in data["criteria"] if r["trial"].endswith("port")
               and r["criterion"].startswith("advance"))
    # issue 24: the worse side of each two-sided criterion; sr108-mss's port runs mirror the
    # starboard ones, so neither side is worse (catches a side named worse on a symmetric ship)
    assert len(data["worse_side"]) == 6 and {w["worse"] for w in data["worse_side"] if w["starboard"]} == {"neither"}
    assert "worse side of each criterion" in text


@pytest.mark.slow
def test_cli_turning_zigzag_stopping(tmp_path, capsys):
    from jaxship.cli import main

    js, csv, png = tmp_path / "t.json", tmp_path / "t.csv", tmp_path / "t.png"
    assert main(["manoeuvre", "sr108-mss", "turning", "--rudder", "35", "--dt", "0.5", "--duration", "400",
                 "--json", str(js), "--csv", str(csv), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "rudder capped" in out and "tactical_diameter_m" in out
    m = json.loads(js.read_text())["metrics"]
    assert m["rudder_capped"] is True and m["rudder_actual_max_deg"] == pytest.approx(10.0, abs=1e-6)
    assert csv.read_text().splitlines()[0].startswith("t [s],u [m/s],v [m/s],r [rad/s]")
    assert png.stat().st_size > 10000
    assert main(["manoeuvre", "sr108-mss", "zigzag", "10/5", "--dt", "0.5", "--duration", "150",
                 "--side", "port", "--json", str(js)]) == 0
    z = json.loads(js.read_text())
    assert z["metrics"]["first_side"] == -1.0 and z["metrics"]["overshoot_1_deg"] > 0
    assert main(["manoeuvre", "sr108", "stopping"]) == 3
    assert "no astern thrust" in capsys.readouterr().out
    assert main(["manoeuvre", "sr108", "zigzag", "ten"]) == 2
