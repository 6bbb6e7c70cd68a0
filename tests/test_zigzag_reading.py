"""Every zigzag read as it was run (issue 24, item 1; identification.trials.describe).

The must-show: 20/10, 10/5, 35/5 and 5/1 zigzags made by jaxship.manoeuvres.zigzag, written and
read back through the trial format (write_trial / read_trial) and through the MARIN reader (a
file in MARIN's .dat layout), report the overshoots of jaxship.manoeuvres.metrics.zigzag_metrics
for the same ship to 0.01 deg (validation.validate's measured and predicted columns: the fit
report's validation section is that function). Before issue 24 the switching angle was the
largest rudder rounded to 10 deg: 20, 10, 40 and 0 deg for these four.

The ship is a linear 5-state ship (jaxship.models.linear, a Nomoto-like yaw with sway and roll)
with sr108-mss's steering machine and a 35 deg rudder limit: the reading does not depend on the
model, and the linear model compiles in a fraction of a nonlinear one's time (CI budget).
benchmarks/zigzag_reading.py runs the same four cases on sr108 and through the fit workflow.
"""

import json
import math
import warnings

import jax
import numpy as np
import pytest

import jaxship
from identification import report as report_mod, validation, workflow
from identification.trials import (describe, from_trajectory, read_kvlcc2_dat, read_trial, write_kvlcc2_dat,
                                   write_trial)
from jaxship.manoeuvres import runners
from jaxship.manoeuvres.metrics import zigzag_metrics

CASES = ((20.0, 10.0, 1.0), (10.0, 5.0, -1.0), (35.0, 5.0, 1.0), (5.0, 1.0, -1.0))   # rudder, switch, first side
OLD_RULE = (20.0, 10.0, 40.0, 0.0)      # the largest rudder rounded to 10 deg (Python rounds 0.5 to 0): read before
DT, DURATION, EXECUTE, U0, RPM = 0.5, 300.0, 5.0, 7.0, 80.0
CHANNELS = ("u", "v", "r", "x", "y", "psi", "p", "phi", "delta")
SIDE = {1.0: "starboard", -1.0: "port"}


def linear_ship():
    """A stable linear ship (Nomoto T = 20 s, K = 0.06 1/s in yaw; sway and a damped roll), with
    sr108-mss's steering machine and shaft and a 35 deg rudder limit."""
    from jaxship.models import linear as model
    from jaxship.ship import Ship

    base = jaxship.load_ship("sr108-mss")
    params = {k: 0.0 for names in model.PARAMETERS.values() for k in names}
    params.update(A_v_v=-0.05, A_v_r=-1.0, B_v=-0.02, A_r_v=-0.002, A_r_r=-0.05, B_r=0.003,
                  A_p_p=-0.3, A_p_phi=-0.25, A_p_r=0.05)
    for k in model.PARAMETERS["steering"] + model.PARAMETERS["shaft"] + ("L", "g"):
        params[k] = float(base.params[k])
    params["delta_max"] = math.radians(35.0)
    groups = {k: section for section, names in model.PARAMETERS.items() for k in names}
    return Ship(model, {k: np.float64(v) for k, v in params.items()}, groups, {"name": "linear-test"})


@pytest.fixture(scope="module")
def made():
    """(ship, [(rudder, switch, side, Trajectory, zigzag_metrics)]): the four zigzags, one batched run."""
    ship = linear_ship()
    rudders, switches, sides = (np.array(c) for c in zip(*CASES))
    runs = runners.zigzag(ship, rudders, switches, u0=U0, n=RPM, dt=DT, duration=DURATION, first_side=sides,
                          execute_time=EXECUTE)
    out = []
    for i, (r, s, side) in enumerate(CASES):
        traj = jax.tree.map(lambda a: np.asarray(a[i]), runs)
        # unbatched, with the arguments workflow.predict passes: its compilations serve predict's calls too
        out.append((r, s, side, traj, zigzag_metrics(traj, s, side, EXECUTE)))
    return ship, out


def trial_log(traj, r, s, side, manoeuvre=None, every=1, actual=False):
    """The run as a trial log: commanded inputs (delta_c, n_c), or with actual=True the actual
    rudder and shaft speed (as MARIN logs them)."""
    text = f"zigzag {r:g}/{s:g}, first to {SIDE[side]}" if manoeuvre is None else manoeuvre
    inputs = ("delta", "n") if actual else ("delta_c", "n_c")
    return from_trajectory(traj, CHANNELS, every=every, sigmas={k: 0.01 for k in CHANNELS}, inputs=inputs,
                           meta={"name": f"zz_{r:g}_{s:g}", "manoeuvre": text})


def marin_title(r, s, side):
    """MARIN's title: the first rudder in the file's SNAME sign (+ = port turn) / the heading change, signed."""
    return f"Zig-zag manoeuvring for KVLCC2 : {-side * r:g} / {side * s:g}"


def test_parse_zigzag_reads_the_forms_in_use():
    """The manoeuvre texts jaxship writes (datasets/generate.py, the importer), MARIN's signed form and
    its title, and hand-written variants. Catches a form read as another zigzag or another side."""
    p = describe.parse_zigzag
    assert p("zigzag 20/10") == {"text": "zigzag 20/10", "rudder_deg": 20.0, "switch_deg": 10.0, "first_side": None}
    assert p("zigzag 10/10, first to starboard")["first_side"] == 1.0
    assert p("zigzag 20/20, first to port")["first_side"] == -1.0
    assert (p("zigzag 10/-10")["first_side"], p("zigzag -10/10")["first_side"]) == (-1.0, 1.0)   # MARIN signs
    got = p("Zig-zag manoeuvring for KVLCC2 : 35 / -5")
    assert (got["rudder_deg"], got["switch_deg"], got["first_side"]) == (35.0, 5.0, -1.0)
    got = p("zig-zag 20°/10° port first")
    assert (got["rudder_deg"], got["switch_deg"], got["first_side"]) == (20.0, 10.0, -1.0)
    assert p("zigzag 15/15 (logger)")["switch_deg"] == 15.0 and p("zigzag 2.5/1")["rudder_deg"] == 2.5
    assert p("zigzag") == {} and p(None) == {}
    assert "conflict" in p("zigzag 10/-10, first to starboard")
    assert describe.is_zigzag(trial_log(*_straight(), manoeuvre="Zig zag 10/5"))
    assert not describe.is_zigzag(trial_log(*_straight(), manoeuvre="turning circle 35 deg, then a zigzag"))


def _straight():
    """A dummy straight-running trajectory (for field-only checks)."""
    from jaxship.state import Control, State, Trajectory

    t = np.arange(0.0, 10.0, 0.5)
    z = np.zeros_like(t)
    st = State(u=z + 7.0, v=z, r=z, x=7.0 * t, y=z, psi=z, p=z, phi=z, delta=z, n=z + RPM)
    return Trajectory(t, st, Control(z, z + RPM)), 10.0, 10.0, 1.0


def test_four_zigzags_read_back_report_the_runners_overshoots(made, tmp_path):
    """The must-show. Each log, written and read back through the trial format, is read as its
    zigzag (the declared angles, the data agreeing: no warning), and validation.validate (closed
    loop) reports, as measured and as predicted, the first and second overshoots zigzag_metrics
    gives for the runner's trajectory, to 0.01 deg. Catches the old switching angle (the largest
    rudder rounded to 10 deg: 20/10 read as 20/20, 35/5 as 35/40), a wrong first side or execute time."""
    ship, runs = made
    logs = []
    for r, s, side, traj, _ in runs:
        logs.append(read_trial(write_trial(trial_log(traj, r, s, side), tmp_path / f"zz_{r:g}_{s:g}.csv")))
    with warnings.catch_warnings():
        warnings.simplefilter("error", describe.ZigzagReadingWarning)    # the data agree with the field
        # closed loop (`--validate-rudder zigzag`): the whole set-up is read from the log (switching angle,
        # rudder per side, first side, execute time, approach rudder), and the same ship reverses where
        # the runner did; the logged-rudder replay (the default) only adds the log's rudder prescribed
        rep = validation.validate(ship, logs, dt=DT, rudder="zigzag")
    for (r, s, side, _, m), row, old in zip(runs, rep["logs"], OLD_RULE):
        zz = row["zigzag"]
        assert (zz["rudder_deg"], zz["switch_deg"], zz["first_side"], zz["execute_time_s"]) == (r, s, side, EXECUTE)
        assert abs(zz["measured"]["switch_deg"] - s) < 0.5 * abs(s - old) and zz["warnings"] == []
        # catches the execute sample (a commanded log's, which holds the order) counted as approach: that
        # moved 35/5's first overshoot by 0.34 deg on sr108
        assert row["set_up"]["approach_rudder_rad"] == 0.0
        for k in ("overshoot_1_deg", "overshoot_2_deg"):
            assert np.isfinite(float(m[k])), (r, s, k)
            assert row[k]["measured"] == pytest.approx(float(m[k]), abs=0.01), (r, s, k)
            assert row[k]["predicted"] == pytest.approx(float(m[k]), abs=0.01), (r, s, k)
    text = validation.text(rep)
    assert "read as zigzag 20/10, first to starboard" in text and "read as zigzag 5/1, first to port" in text


def test_four_zigzags_through_the_marin_reader(made, tmp_path):
    """The same four zigzags in MARIN's .dat layout (actual rudder, SNAME sign, signed title) are read
    with their angles and first side, and workflow.predict (the rows of both reports) gives the runner's
    overshoots to 0.01 deg as measured. The trajectory predicted is the runner's own (sim=), so what
    is checked is the reading. Catches a sign or title form the reader or describe get wrong."""
    _, runs = made
    for r, s, side, traj, m in runs:
        path = tmp_path / f"MARIN_FREE_KVLCC2_zz_{r:g}_{s:g}_m.dat"
        # MARIN's layout (identification.trials.marin.write_kvlcc2_dat) with six significant digits
        # where MARIN prints three, so that what is compared is the reading, not the print
        log = read_kvlcc2_dat(write_kvlcc2_dat(path, trial_log(traj, r, s, side, every=1, actual=True),
                                               marin_title(r, s, side)))
        assert log.rudder_input == "delta"
        zz = describe.describe_zigzag(log)
        assert (zz.rudder_deg, zz.switch_deg, zz.first_side) == (r, s, side) and zz.warnings == []
        row, _ = workflow.predict(None, log, DT, sim=traj)
        for k in ("overshoot_1_deg", "overshoot_2_deg"):
            assert row[k]["measured"] == pytest.approx(float(m[k]), abs=0.01), (r, s, k)


def test_field_and_data_disagree_warn_naming_both(made):
    """A manoeuvre field that is not the zigzag in the data: warned of, naming the log and both
    values; the declared switching angle is used, the side the rudder took. A field without angles:
    they come from the data (heading change at the reversals, rudder plateaus), not a rounding.
    Catches a silent disagreement or a warning that does not say which values."""
    ship, runs = made
    r, s, side, traj, m = runs[0]                                         # the 20/10, starboard first
    wrong = trial_log(traj, r, s, side, "zigzag 20/20, first to starboard")
    with pytest.warns(describe.ZigzagReadingWarning, match=r"zz_20_10.*switching angle 20 deg.* 10\.\d\d deg"):
        zz = describe.describe_zigzag(wrong)
    assert zz.switch_deg == 20.0 and len(zz.warnings) == 1
    with pytest.warns(describe.ZigzagReadingWarning, match="zz_20_10"):   # and the validation report says so
        rep = validation.validate(ship, [wrong], dt=DT, rudder="zigzag")
    assert rep["summary"]["warnings"] == zz.warnings and f"WARNING: {zz.warnings[0]}" in validation.text(rep)
    with pytest.warns(describe.ZigzagReadingWarning, match=r"declares rudder 10 deg.*hold 20\.00 deg"):
        describe.describe_zigzag(trial_log(traj, r, s, side, "zigzag 10/10"))
    with pytest.warns(describe.ZigzagReadingWarning, match="says first to port, but the rudder .* went first to "
                                                           "starboard"):
        zz = describe.describe_zigzag(trial_log(traj, r, s, side, "zigzag 20/10, first to port"))
    assert zz.first_side == 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for r, s, side, traj, m in runs:                                   # no angles in the field
            zz = describe.describe_zigzag(trial_log(traj, r, s, side, "zigzag"))
            assert (zz.rudder_deg, zz.switch_deg, zz.first_side) == (r, s, side)
            assert zz.source == {"rudder_deg": "data", "switch_deg": "data", "first_side": "data"}
    # the fit report says how each zigzag was read
    log = trial_log(traj, r, s, side)
    assert "read as zigzag 5/1, first to port" in report_mod.report_text(_report_with(log))


def _report_with(log):
    """The smallest report dict report_text prints, with the log's entry as build_report writes it."""
    entry = {"name": log.name, "duration_s": log.duration, **report_mod._zigzag_reading(log)}
    json.dumps(entry)                                                       # the JSON report holds it
    return {"ship": "s", "model": "m", "loss": "output-error", "method": "lm", "estimate_kind": "ML",
            "adequacy": None, "notes": [], "status": "converged", "iterations": 0, "message": "",
            "cost_start": 1.0, "cost": 1.0, "elapsed_s": 0.0, "n_data": 1, "logs": [entry], "truth": None,
            "coefficients": {}, "identifiability": {"condition_number": 1.0, "poorly_identified": [],
                                                    "threshold_rel_se": 0.1, "weak_combinations": []},
            "residuals": {}}


def test_shipped_and_marin_logs_read_as_declared(kvlcc2_dir):
    """The shipped sr108 zigzags and the four MARIN runs read as their fields say, with no warning
    (the field and the heading at their reversals agree). Catches a tolerance that flags real data."""
    from pathlib import Path

    shipped = Path(__file__).resolve().parents[1] / "datasets" / "sr108"
    want = {"zigzag_10_10": (10, 10, 1), "zigzag_20_20": (20, 20, -1), "zz_10": (10, 10, -1),
            "zz_-10": (10, 10, 1), "zz_20": (20, 20, -1), "zz_-20": (20, 20, 1)}
    logs = [read_trial(shipped / f"{n}.csv") for n in ("zigzag_10_10", "zigzag_20_20")]
    logs += [read_kvlcc2_dat(kvlcc2_dir / f"MARIN_FREE_KVLCC2_{n}_m.dat")
             for n in ("zz_10", "zz_-10", "zz_20", "zz_-20")]
    with warnings.catch_warnings():
        warnings.simplefilter("error", describe.ZigzagReadingWarning)
        for log in logs:
            zz = describe.describe_zigzag(log)
            key = log.name.replace("MARIN_FREE_KVLCC2_", "").replace("_m", "")
            assert (zz.rudder_deg, zz.switch_deg, zz.first_side) == want[key], key
