"""kvlcc2-bj.toml (identified from MARIN zz_10 and zz_20 by datasets/fit_kvlcc2.py)
predicts the unseen zz_-10 zigzag. Bounds are the measured prediction errors
(docs/kvlcc2.md: heading RMS 3.97 deg, first overshoot 7.23 vs 8.12 deg) with margin."""

import math

import numpy as np
import pytest

import jaxship
from identification.trials import PreparedLog, read_kvlcc2_dat
from jaxship.manoeuvres.metrics import zigzag_metrics
from jaxship.state import Control, State, Trajectory

DEG_TO_RAD = math.pi / 180.0
HEADING_RMS_BOUND_DEG = 5.0       # measured 3.97
OVERSHOOT_1_TOL_DEG = 1.5         # measured -0.89 (7.23 simulated, 8.12 measured)


@pytest.fixture(scope="module")
def unseen(kvlcc2_dir):
    log = read_kvlcc2_dat(kvlcc2_dir / "MARIN_FREE_KVLCC2_zz_-10_m.dat")
    t = log.t
    # the gyro's yaw-rate offset against d(psi)/dt, and the approach as the first second's mean
    log.columns["r"] = log.columns["r"] - np.mean(log.columns["r"] - np.gradient(log.columns["psi"], t))
    first = t <= t[0] + 1.0
    log.meta["initial_state"] = {f: float(np.mean(log.columns[f][first])) for f in ("u", "v", "r", "p", "phi")}
    log.meta["initial_state"]["psi"] = float(log.columns["psi"][0])
    ship = jaxship.load_ship("kvlcc2-bj")
    prep = PreparedLog(log, 0.5)   # logged rudder angle and rpm prescribed
    traj = prep.simulate(ship)
    sim = Trajectory(prep.grid, traj.state, Control(traj.state.delta, traj.state.n))
    c = log.columns
    meas = Trajectory(t, State(u=c["u"], v=c["v"], r=c["r"], x=0 * t, y=0 * t, psi=c["psi"], p=c["p"],
                               phi=c["phi"], delta=c["delta"], n=c["n"]), Control(c["delta"], c["n"]))
    d = c["delta"]
    k = int(np.argmax(np.abs(d - np.mean(d[:5])) > 0.5 * DEG_TO_RAD))
    return log, sim, meas, float(t[k - 1])


def test_ship_file_loads_and_is_the_identified_set():
    ship = jaxship.load_ship("kvlcc2-bj")
    assert ship.model.NAME == "blanke_jensen"
    assert ship.params["L"] == pytest.approx(7.0 * 45.7)
    # jaxship's rudder sign (the reader negates the files' SNAME sign): positive rudder turns to starboard
    assert float(ship.params["Y_delta"]) < 0 and float(ship.params["N_delta"]) > 0


@pytest.mark.slow
def test_unseen_zigzag_heading_rms(unseen):
    log, sim, _, _ = unseen
    psi = np.interp(np.asarray(sim.t), log.t, log.columns["psi"])
    rms = float(np.sqrt(np.mean((np.asarray(sim.psi) - psi) ** 2))) / DEG_TO_RAD
    assert rms < HEADING_RMS_BOUND_DEG, f"heading RMS {rms:.2f} deg on zz_-10"
    assert rms > 0.05  # a real prediction, not a replay of the log


def test_unseen_zigzag_first_overshoot(unseen):
    _, sim, meas, t_exec = unseen
    kw = dict(switch_deg=10.0, first_side=1.0, execute_time=t_exec)  # the file's -10 deg first is +10 deg (starboard) here
    ms, mm = zigzag_metrics(sim, **kw), zigzag_metrics(meas, **kw)
    o_sim, o_meas = float(ms["overshoot_1_deg"]), float(mm["overshoot_1_deg"])
    assert 6.0 < o_meas < 10.0, o_meas  # the MARIN log's own first overshoot (8.1 deg)
    assert abs(o_sim - o_meas) < OVERSHOOT_1_TOL_DEG, f"first overshoot {o_sim:.2f} vs measured {o_meas:.2f} deg"


# --- the MMG ships (jaxship/models/mmg.py): kvlcc2-mmg (published captive-test set) and
# kvlcc2-mmg-fit (datasets/fit_kvlcc2_mmg.py from zz_10 and zz_20) ---------------------------------

def _approach(kvlcc2_dir):
    from identification import starting_values as sv
    from identification.trials import prepare_log

    logs = [prepare_log(read_kvlcc2_dat(kvlcc2_dir / f), average_initial_s=1.0)
            for f in ("MARIN_FREE_KVLCC2_zz_10_m.dat", "MARIN_FREE_KVLCC2_zz_20_m.dat")]
    return sv.approach(logs)


def _straight_speed(ship, n):
    """Bisection on the surge acceleration of straight running (v = r = 0, rudder 0) at n rpm."""
    import jax

    x0 = ship.initial_state(u=8.0, n=n)
    surge = jax.jit(lambda P, u: ship.model.body_accelerations(P, x0._replace(u=u))[0])
    lo, hi = 3.0, 12.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if float(surge(ship.params, mid)) > 0 else (lo, mid)
    return lo


@pytest.mark.slow
def test_mmg_published_set_is_slow_and_the_fit_calibrates_the_approach(kvlcc2_dir):
    """The published captive-test set runs ~13% slow at the logs' approach rpm (docs/kvlcc2.md:
    6.94 vs 8.04 m/s); kvlcc2-mmg-fit's self-propulsion point is within 1% of the logged approach."""
    U0, n0 = _approach(kvlcc2_dir)
    assert n0 == pytest.approx(91.6, abs=0.5) and U0 == pytest.approx(8.04, abs=0.05)
    pub = _straight_speed(jaxship.load_ship("kvlcc2-mmg"), n0)
    assert 0.84 < pub / U0 < 0.89, pub / U0
    fit = _straight_speed(jaxship.load_ship("kvlcc2-mmg-fit"), n0)
    assert abs(fit / U0 - 1.0) < 0.01, fit / U0
