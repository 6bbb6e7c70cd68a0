"""The Williamson turn (jaxship/manoeuvres/library/williamson.py): its metrics
against a hand calculation on ideal circular arcs, its controller's three
phases on sr108, the mirror symmetry of a symmetric ship, and the command line
and Monte-Carlo, which reach it through the registry alone."""

import json
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import manoeuvres as M
from jaxship.cli import main
from jaxship.manoeuvres import registry

williamson_module = registry.get("williamson")


class Track(NamedTuple):   # what the metrics read: time, position and heading
    t: jnp.ndarray
    x: jnp.ndarray
    y: jnp.ndarray
    psi: jnp.ndarray


def ideal_williamson(side, U=5.0, rate_deg_s=1.0, deviation_deg=60.0, psi0_deg=30.0, origin=(100.0, -50.0),
                     t_execute=10.0, dt=0.5, duration=400.0):
    """A ship that runs straight, then turns at a constant rate r0 (radius R = U/r0) to `side`
    until the heading has changed by the deviation, then at -r0 for ever: arcs in closed form.
    In the execute frame (X along the original course, Y across it towards `side`):
      first arc,  theta = r0 (t - t_e):     X = R sin theta,               Y = R (1 - cos theta);
      second arc, theta = dev - r0 (t - t1): X = 2 R sin dev - R sin theta, Y = R (1 - 2 cos dev) + R cos theta."""
    r0, dev, psi0 = math.radians(rate_deg_s), math.radians(deviation_deg), math.radians(psi0_deg)
    R = U / r0
    t = np.arange(0.0, duration + dt / 2, dt)
    t1 = t_execute + dev / r0
    theta = np.where(t < t_execute, 0.0, np.where(t < t1, r0 * (t - t_execute), dev - r0 * (t - t1)))
    X = np.where(t < t_execute, U * (t - t_execute),
                 np.where(t < t1, R * np.sin(theta), 2 * R * np.sin(dev) - R * np.sin(theta)))
    Y = np.where(t < t_execute, 0.0,
                 np.where(t < t1, R * (1 - np.cos(theta)), R * (1 - 2 * np.cos(dev)) + R * np.cos(theta)))
    x = origin[0] + X * np.cos(psi0) - side * Y * np.sin(psi0)
    y = origin[1] + X * np.sin(psi0) + side * Y * np.cos(psi0)
    return Track(jnp.asarray(t), jnp.asarray(x), jnp.asarray(y), jnp.asarray(psi0 + side * theta)), R


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_metrics_match_the_hand_calculation_on_circular_arcs(side):
    from jaxship.manoeuvres.library.williamson import williamson_metrics

    track, R = ideal_williamson(side)
    tol_deg = 1.0
    m = williamson_metrics(track, side, execute_time=10.0, tolerance_deg=tol_deg, L=100.0)
    # heading change 0 -> +60 (60 s at 1 deg/s) -> -(180 - 1) (239 s more): 299 s after execute
    assert bool(m["reciprocal_found"])
    assert float(m["time_to_reciprocal_s"]) == pytest.approx(60.0 + 60.0 + 180.0 - tol_deg, rel=1e-9)
    # then Y = R (1 - 2 cos 60) + R cos(179 deg) = -R cos(1 deg): one radius beyond the track
    offset = R * (1 - 2 * math.cos(math.radians(60.0))) + R * math.cos(math.radians(180.0 - tol_deg))
    assert float(m["lateral_offset_m"]) == pytest.approx(offset, abs=1e-2)      # linear interpolation, dt 0.5 s
    assert float(m["lateral_offset_L"]) == pytest.approx(offset / 100.0, abs=1e-4)
    # the largest excursion to the first side: Y = R where the second arc crosses the original heading
    assert float(m["max_excursion_m"]) == pytest.approx(R, abs=1e-2)
    assert float(m["max_heading_change_deg"]) == pytest.approx(60.0, abs=1e-9)


def test_metrics_say_not_reached_when_the_turn_is_cut_short():
    from jaxship.manoeuvres.library.williamson import williamson_metrics

    track, _ = ideal_williamson(1.0, duration=200.0)
    m = williamson_metrics(track, 1.0, execute_time=10.0)
    assert not bool(m["reciprocal_found"]) and np.isnan(float(m["time_to_reciprocal_s"]))
    assert np.isnan(float(m["lateral_offset_m"]))


@pytest.fixture(scope="module")
def runs():
    """sr108-mss (mirror-symmetric) to starboard and to port, batched: one compilation."""
    ship = jaxship.load_ship("sr108-mss")
    traj = M.williamson(ship, 35.0, side=jnp.array([1.0, -1.0]), u0=8.0, n=80.0, dt=0.5, duration=800.0,
                        execute_time=5.0)
    return ship, traj


def test_controller_phases_and_the_reciprocal_course(runs):
    ship, traj = runs
    for i, side in enumerate((1.0, -1.0)):
        tr = jax.tree.map(lambda a: np.asarray(a[i]), traj)
        ke = int(np.argmax(tr.t >= 5.0 - 1e-6))
        h = np.degrees(side * (tr.psi - tr.psi[ke]))
        dc = np.degrees(tr.delta_c)
        assert np.all(dc[:ke] == 0.0) and dc[ke] == pytest.approx(side * 35.0)
        k60 = ke + int(np.argmax(h[ke:] >= 60.0))            # the first sample 60 deg off the course
        assert dc[k60 - 1] == pytest.approx(side * 35.0) and dc[k60] == pytest.approx(-side * 35.0)
        k160 = k60 + int(np.argmax(h[k60:] <= -160.0))       # 20 deg short of the reciprocal course
        assert dc[k160 - 1] == pytest.approx(-side * 35.0) and abs(dc[k160]) < 35.0
        assert h[-1] == pytest.approx(-180.0, abs=0.5)       # held on the reciprocal course
    from jaxship.manoeuvres.library.williamson import williamson_metrics

    m = williamson_metrics(traj, jnp.array([1.0, -1.0]), execute_time=5.0, ship=ship)
    assert np.all(np.asarray(m["reciprocal_found"]))
    # mirror symmetry: the same turn to either side
    for k in ("time_to_reciprocal_s", "lateral_offset_m", "max_excursion_m", "max_heading_change_deg"):
        a = np.asarray(m[k])
        assert a[0] == pytest.approx(a[1], rel=1e-6, abs=1e-6), k


@pytest.mark.slow
def test_cli_and_montecarlo_run_the_williamson_turn(tmp_path, capsys):
    base = ["--dt", "0.5", "--duration", "700"]
    assert main(["manoeuvre", "sr108", "williamson", "--deviation", "50", *base, "--json", str(tmp_path / "w.json"),
                 "--csv", str(tmp_path / "w.csv"), "--plot", str(tmp_path / "w.png")]) == 0
    text = capsys.readouterr().out
    assert "sr108: williamson 35 deg, first to starboard, counter rudder at 50 deg" in text
    doc = json.loads((tmp_path / "w.json").read_text())
    assert (tmp_path / "w.csv").exists() and (tmp_path / "w.png").exists()
    ship = jaxship.load_ship("sr108")
    traj = M.williamson(ship, 35.0, deviation_deg=50.0, x0=M.straight_state(8.0, 80.0), n=80.0, dt=0.5,
                        duration=700.0)
    from jaxship.manoeuvres.library.williamson import williamson_metrics

    api = williamson_metrics(traj, 1.0, ship=ship)
    assert doc["metrics"]["time_to_reciprocal_s"] == pytest.approx(float(api["time_to_reciprocal_s"]), rel=1e-12)
    assert doc["metrics"]["lateral_offset_L"] == pytest.approx(float(api["lateral_offset_L"]), rel=1e-12)
    assert main(["montecarlo", "sr108", "--manoeuvre", "williamson", "--n", "4", "--chunk", "4", "--perturb",
                 "N_r=gauss:0.05", *base, "--json", str(tmp_path / "mc.json"), "--plot", str(tmp_path / "mc")]) == 0
    text = capsys.readouterr().out
    assert "time_to_reciprocal_s" in text and "lateral_offset_L" in text
    bands = json.loads((tmp_path / "mc.json").read_text())["metrics"]
    assert bands["time_to_reciprocal_s"]["n_finite"] == 4
    assert (tmp_path / "mc_fan.png").exists() and (tmp_path / "mc_metrics.png").exists()
