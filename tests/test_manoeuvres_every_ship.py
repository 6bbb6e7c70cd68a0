"""Every built-in ship, and a linear ship, through the trials and the trim and
linearisation tools: every registered manoeuvre (the registry's matrix), the IMO report, the turning circle (direction and
mirror symmetry where the ship is symmetric), the refused crash stop with the
model's own reason, analytic against jacobian A, B, and the one trim solver.

Approach: Fn 0.2 by the trim solver; kvlcc2-bj at its approach rpm
n_norm = 91.6 (which the trim solver must turn into its U_norm); the linear
ship at the operating point it was linearised about (it has no surge
dynamics, so no rpm fixes its speed).
"""

import functools
import math
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import linear, models
from jaxship.manoeuvres import imo
from jaxship.manoeuvres import registry
from jaxship import manoeuvres as M
from jaxship.errors import StateError
from jaxship.state import Control

LINEAR = "sr108-linear"
SHIPS = list(jaxship.builtin_ships()) + [LINEAR]
# Mirror-symmetric ships (lateral forces odd in v, r, p, phi, delta): sr108-mss
# (constant gamma) and the linear ship (no offsets). sr108 has two-sided gamma,
# sr108-bj was identified from sr108 and carries its even terms, kvlcc2-bj has
# constant offsets (Y_0, K_0, N_0).
SYMMETRIC = {"sr108-mss", LINEAR}
APPROACH_RPM = {"kvlcc2-bj": 91.6}
DT, TURN_T = 1.0, 300.0


@functools.lru_cache(maxsize=None)
def ship_of(name):
    if name == LINEAR:
        base = jaxship.load_ship("sr108")
        return linear.linear_ship(jaxship.linearize(base), base)
    return jaxship.load_ship(name)


@functools.lru_cache(maxsize=None)
def approach(name):
    """The approach OperatingPoint of each ship (see the module docstring)."""
    ship = ship_of(name)
    if name == LINEAR:
        base = jaxship.load_ship("sr108")
        return linear.straight_running(base, froude=0.2)
    if name in APPROACH_RPM:
        return linear.straight_running(ship, n=APPROACH_RPM[name])
    return linear.straight_running(ship, froude=0.2)


def test_the_list_covers_every_builtin_ship():
    assert set(jaxship.builtin_ships()) >= {"sr108", "sr108-mss", "sr108-bj", "kvlcc2-bj"}


@jax.jit
def _udot(ship, state, control):
    return ship.derivatives(state, control).u


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPS)
def test_one_trim_solver_gives_straight_running(name):
    ship, op = ship_of(name), approach(name)
    n = float(op.state.n)
    u = linear.speed_at_rpm(ship, n)
    assert abs(float(_udot(ship, linear.straight_state(u, n), Control(0.0, n)))) < 1e-10
    # the manoeuvres' approach state comes from the same solver
    assert float(M.steady_speed(ship, n)) == float(u)
    assert float(M.approach_state(ship, n).u) == float(linear.straight_running(ship, n=n).state.u)
    if name == LINEAR:
        return  # no surge dynamics: any u is straight running; the solver keeps its guess
    assert abs(float(_udot(ship, op.state, op.control))) < 1e-10
    assert float(u) == pytest.approx(float(op.state.u), rel=1e-10)
    if name == "kvlcc2-bj":  # approach rpm n_norm gives the normalising speed U_norm
        assert ship.froude(float(u)) == pytest.approx(ship.froude(float(ship.params["U_norm"])), rel=1e-9)
    else:
        assert ship.froude(float(u)) == pytest.approx(0.2, rel=1e-10)


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPS)
def test_analytic_linearisation_agrees_with_the_jacobian(name):
    ship, op = ship_of(name), approach(name)
    if models.linear_prime(ship.model) is None:
        with pytest.raises(ValueError, match=f"model {ship.model.NAME!r}"):
            linear.linearize(ship, op, method="analytic")
        return
    jac = linear.linearize(ship, op, method="jacobian")
    ana = jaxship.linearize(ship, op, method="analytic")
    scale = np.abs(np.asarray(jac.A)).max(axis=0)  # per column: the columns have different units
    scale = np.where(scale > 0, scale, 1.0)
    assert np.max(np.abs(np.asarray(jac.A - ana.A)) / scale) < 1e-9
    assert np.max(np.abs(np.asarray(jac.B - ana.B))) < 1e-9 * np.abs(np.asarray(jac.B)).max()


@functools.lru_cache(maxsize=None)
def turns(name):
    """20 deg turning circles to starboard and to port, batched."""
    ship, op = ship_of(name), approach(name)
    tr = M.turning(ship, 20.0, side=jnp.array([1.0, -1.0]), x0=op.state, n=float(op.state.n), dt=DT,
                   duration=TURN_T)
    return jax.tree.map(lambda a: np.asarray(a[0]), tr), jax.tree.map(lambda a: np.asarray(a[1]), tr)


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPS)
def test_turning_circle_turns_the_right_way_and_mirrors_where_symmetric(name):
    stbd, port = turns(name)
    # positive rudder -> positive yaw rate (starboard), heading increasing
    assert stbd.delta[-1] > 0 and stbd.r[-1] > 0 and stbd.psi[-1] > math.radians(90.0)
    assert port.delta[-1] < 0 and port.r[-1] < 0 and port.psi[-1] < -math.radians(90.0)
    odd = ("v", "r", "y", "psi", "p", "phi", "delta")
    rel = {f: np.max(np.abs(getattr(stbd, f) + getattr(port, f))) / np.max(np.abs(getattr(stbd, f)))
           for f in odd}
    rel.update({f: np.max(np.abs(getattr(stbd, f) - getattr(port, f))) / np.max(np.abs(getattr(stbd, f)))
                for f in ("u", "x")})
    if name in SYMMETRIC:
        assert max(rel.values()) < 1e-6, rel
    else:
        assert rel["r"] > 1e-3, rel  # the asymmetry is real, not rounding


@pytest.mark.parametrize("name", SHIPS)
def test_stopping_is_refused_with_the_models_own_reason(name):
    ship = ship_of(name)
    assert not models.has_astern_thrust(ship.model)  # none of the built-in models has astern thrust
    reason = models.astern_reason(ship.model)
    assert ship.model.NAME in reason and M.astern_reason(ship) == reason
    with pytest.raises(M.ManoeuvreNotSupported, match=re.escape(reason)):
        M.stopping(ship, x0=approach(name).state)


@pytest.mark.parametrize("name", SHIPS)
def test_a_singular_start_is_named_by_the_model(name):
    ship = ship_of(name)
    if name == LINEAR:
        # the linear model has no singular state: only non-finite values are refused
        with pytest.raises(StateError, match="u0 must be finite"):
            M.turning(ship, 10.0, u0=float("nan"), dt=DT, duration=TURN_T)
        return
    with pytest.raises(StateError, match=r"u0 = 0 m/s.*U = 0") as err:
        M.turning(ship, 10.0, u0=0.0, n=80.0, dt=DT, duration=TURN_T)
    assert ship.name in str(err.value)
    if ship.model.NAME == "son_nomoto":  # a propeller model: J is singular at n = 0
        with pytest.raises(StateError, match="n: shaft speed must be > 0"):
            M.zigzag(ship, 10.0, 10.0, u0=8.0, n=jnp.array([80.0, 0.0]), dt=DT, duration=TURN_T)


@functools.lru_cache(maxsize=None)
def report_of(name):
    op = approach(name)
    return imo.report(ship_of(name), x0=op.state, n=float(op.state.n), dt=DT)


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPS)
def test_imo_report_runs_and_every_evaluated_criterion_is_finite(name):
    rep = report_of(name)
    rows = rep["criteria"]
    assert len(rows) == 13
    for r in rows:
        if r["trial"] == "crash stop":
            assert r["status"] == "not evaluated" and ship_of(name).model.NAME in r["note"]
        else:  # 1200 s reach every measuring point, for every ship
            assert r["status"] in ("pass", "fail"), r
            assert np.isfinite(r["measured"]) and np.isfinite(r["limit"])
    assert rep["approach"]["speed_m_s"] == pytest.approx(float(approach(name).state.u), rel=1e-12)
    assert rep["passed"] + rep["failed"] == 12


CLI_OPTIONS = {"kvlcc2-bj": ["--rpm", "91.6"]}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(jaxship.builtin_ships()))
def test_cli_imo_runs_for_every_builtin_ship(name, capsys, tmp_path):
    from jaxship.cli import main

    out_json = tmp_path / "imo.json"
    assert main(["manoeuvre", name, "imo", "--dt", str(DT), "--json", str(out_json)]
                + CLI_OPTIONS.get(name, [])) == 0
    text = capsys.readouterr().out
    assert "MSC.137(76)" in text and name in text
    import json
    data = json.loads(out_json.read_text())
    assert data["ship"] == name and data["passed"] + data["failed"] == 12


# --- the matrix: every registered manoeuvre on every ship -------------------------------------
# Short and cheap: explicit Euler (a third of rk4's compile time) at dt 0.2 s (within every
# ship's Euler stability limit), 30 s, spiral holds of 2 s, execute at 1 s: one compilation per
# ship and manoeuvre (ships of one model share it), through the path the CLI and Monte-Carlo take
# (registry settings, run, metrics, IMO judge).
MATRIX_OPTIONS = dict(dt=0.2, duration=30.0, hold=2.0, execute_time=1.0, method="euler")


@pytest.mark.slow
@pytest.mark.parametrize("kind", registry.names())
@pytest.mark.parametrize("name", SHIPS)
def test_every_registered_manoeuvre_runs_on_every_ship(name, kind):
    ship, op = ship_of(name), approach(name)
    man = registry.get(kind)
    reason = man.reason_unsupported(ship)
    if reason is not None:   # refused with the model's own reason (stopping without astern thrust)
        assert ship.model.NAME in reason
        return
    n = float(op.state.n)
    s = registry.settings(kind, ship, u0=float(op.state.u), **MATRIX_OPTIONS)
    traj = man.run(ship, op.state, n, s)
    steps = int(round(s["duration"] / s["dt"]))
    assert np.shape(traj.t) == (steps + 1,)
    for field in ("u", "v", "r", "psi", "x", "y", "delta"):
        assert np.all(np.isfinite(np.asarray(getattr(traj, field)))), (kind, field)
    # the trial's controller acted: the rudder or the shaft was ordered away from the approach
    assert np.ptp(np.asarray(traj.delta_c)) > 0 or np.ptp(np.asarray(traj.n_c)) > 0
    m = man.metrics(traj, ship, s)
    assert m and all(np.shape(v) == () or np.ndim(v) == 1 for v in m.values())
    L, V = float(ship.params["L"]), float(np.hypot(op.state.u, op.state.v))
    judged = man.judge(m, L, V, s)
    assert list(judged) == [c.name for c in (man.criteria(s) if man.criteria else ())]
