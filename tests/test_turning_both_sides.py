"""Turning prediction on both sides (issue 24, item 4): `jaxship manoeuvre SHIP turning --both-sides`
and the IMO report's worse side.

The ship is a linear 5-state ship (jaxship.models.linear) with a rudder offset delta0 = 1 deg (the
rudder force is that of delta - delta0), so that it turns tighter to port than to starboard, as a
single-screw ship with a propeller-induced inflow offset does; it compiles in a fraction of a
nonlinear model's time (CI budget).
"""

import json
import math

import numpy as np
import pytest

from jaxship.cli import main
from jaxship.manoeuvres import imo

KEYS = ("advance_m", "transfer_m", "tactical_diameter_m", "steady_diameter_m", "speed_loss_frac")


@pytest.fixture(scope="module")
def ship_file(tmp_path_factory):
    """The asymmetric linear ship, as a ship file (the CLI takes a file)."""
    import jaxship
    from jaxship.models import linear as model
    from jaxship.ship import Ship

    base = jaxship.load_ship("sr108-mss")
    params = {k: 0.0 for names in model.PARAMETERS.values() for k in names}
    params.update(A_v_v=-0.05, A_v_r=-1.0, B_v=-0.02, A_r_v=-0.002, A_r_r=-0.05, B_r=0.003,
                  A_p_p=-0.3, A_p_phi=-0.25, A_p_r=0.05, delta0=math.radians(1.0))
    for k in model.PARAMETERS["steering"] + model.PARAMETERS["shaft"] + ("L", "g"):
        params[k] = float(base.params[k])
    params["delta_max"] = math.radians(35.0)
    groups = {k: section for section, names in model.PARAMETERS.items() for k in names}
    ship = Ship(model, {k: np.float64(v) for k, v in params.items()}, groups,
                {"name": "linear-offset", "description": "linear test ship, rudder offset 1 deg"})
    path = tmp_path_factory.mktemp("ship") / "linear_offset.toml"
    ship.to_toml(path)
    return path


RUN = ["--u0", "7", "--rpm", "80", "--dt", "0.5", "--duration", "400"]


def test_both_sides_report_matches_the_single_side_runs(ship_file, tmp_path, capsys):
    """--both-sides reports advance, transfer, tactical and steady diameters and speed loss on both
    sides, each equal to the one-side run (--rudder 35 and --rudder -35, which keep working), and
    their difference port - starboard. Catches sides swapped, a side run at the wrong sign, or a
    difference of the wrong sign."""
    both, stbd, port = (tmp_path / f"{n}.json" for n in ("both", "stbd", "port"))
    assert main(["manoeuvre", str(ship_file), "turning", "--rudder", "35", "--both-sides", *RUN,
                 "--json", str(both), "--csv", str(tmp_path / "turn.csv")]) == 0
    text = capsys.readouterr().out
    assert main(["manoeuvre", str(ship_file), "turning", "--rudder", "35", *RUN, "--json", str(stbd)]) == 0
    assert main(["manoeuvre", str(ship_file), "turning", "--rudder", "-35", *RUN, "--json", str(port)]) == 0
    assert "turning 35 deg port" in capsys.readouterr().out           # a negative rudder turns to port
    rep = json.loads(both.read_text())
    one = {"starboard": json.loads(stbd.read_text())["metrics"], "port": json.loads(port.read_text())["metrics"]}
    for k in KEYS:
        row = rep["comparison"][k]
        for side in ("starboard", "port"):
            assert row[side] == pytest.approx(one[side][k], rel=1e-9, abs=1e-12), (k, side)
        assert row["difference"] == pytest.approx(row["port"] - row["starboard"], abs=1e-12)
        assert k in text
    # the rudder offset turns the ship tighter to port: the sides differ, and the right way round
    assert rep["comparison"]["tactical_diameter_m"]["difference"] < -1.0
    assert rep["comparison"]["steady_diameter_m"]["relative"] < -0.01
    assert (tmp_path / "turn_starboard.csv").is_file() and (tmp_path / "turn_port.csv").is_file()
    assert main(["manoeuvre", str(ship_file), "zigzag", "10/10", "--both-sides", *RUN]) == 2
    assert "--both-sides applies to turning" in capsys.readouterr().err


def test_imo_report_names_the_worse_side():
    """The IMO report names, for every criterion run to both sides, the side with the larger value
    (all IMO limits are upper limits) and the difference, and prints it. Catches the smaller value
    named worse, a criterion left out, or equal sides given a worse side. (The report's own run is
    checked in tests/test_imo.py, on its sr108-mss report: mirror images, so "neither" throughout.)"""
    rows = [imo._row("advance <= 4.5 L", "turning circle 35 deg starboard", 3.0, 4.5, "L"),
            imo._row("advance <= 4.5 L", "turning circle 35 deg port", 3.2, 4.5, "L"),
            imo._row("20/20 first overshoot <= 25 deg", "zigzag 20/20 starboard first", 12.0, 25.0, "deg"),
            imo._row("20/20 first overshoot <= 25 deg", "zigzag 20/20 port first", 12.0, 25.0, "deg"),
            imo._row("track reach at 10 deg heading change <= 2.5 L", "initial turning 10 deg starboard", 2.6, 2.5,
                     "L"),
            imo._row("track reach at 10 deg heading change <= 2.5 L", "initial turning 10 deg port", None, 2.5, "L"),
            imo._row("stopping: track reach <= 15 L", "crash stop", 10.0, 15.0, "L")]
    got = {w["trial"]: w for w in imo.worse_sides(rows)}
    assert set(got) == {"turning circle 35 deg", "zigzag 20/20 first", "initial turning 10 deg"}
    assert got["turning circle 35 deg"]["worse"] == "port"
    assert got["turning circle 35 deg"]["difference"] == pytest.approx(0.2)
    assert got["turning circle 35 deg"]["margin"] == pytest.approx(1.3)
    assert got["zigzag 20/20 first"]["worse"] == "neither" and got["initial turning 10 deg"]["worse"] is None

    rep = {"standard": "IMO", "ship": "s", "model": "m", "rudder_limit_deg": 35.0, "criteria": rows,
           "approach": {"speed_m_s": 7.0, "froude": 0.17, "rpm": 80.0, "L_m": 175.0, "L_over_V_s": 25.0},
           "integration": {"method": "rk4", "dt_s": 0.1, "duration_s": 1200.0}, "passed": 0, "failed": 0,
           "not_evaluated": 0, "worse_side": imo.worse_sides(rows)}
    text = imo.format_text(rep)
    table = text.split("worse side of each criterion")[1].splitlines()
    assert any(line.startswith("turning circle 35 deg ") and " port " in line for line in table)
