"""IMO MSC.137(76) Standards for Ship Manoeuvrability: the criteria, and a
report that runs the standard trials and judges them.

Criteria (L: length, m; V: approach speed, m/s; L/V in s):
  * turning ability (turning circle at maximum rudder, 35 deg): advance <= 4.5 L,
    tactical diameter <= 5 L;
  * initial turning: with 10 deg rudder, the track reach when the heading has
    changed by 10 deg <= 2.5 L;
  * yaw checking / course keeping, 10/10 zigzag: first overshoot <= 10 deg if
    L/V < 10 s, <= 20 deg if L/V >= 30 s, 5 + 0.5 (L/V) deg in between; second
    overshoot <= 25 deg if L/V < 10 s, <= 40 deg if L/V >= 30 s, 17.5 + 0.75 (L/V)
    deg in between;
  * 20/20 zigzag first overshoot <= 25 deg;
  * stopping (full astern crash stop): track reach <= 15 L (the Administration
    may relax it for large ships). Not evaluable for a model without astern
    thrust (jaxship.models.has_astern_thrust; none of the built-in models has
    it): reported as "not evaluated" with the model's own reason.

Each trial is run to both sides (starboard first and port first), because a
ship with asymmetric rudder inflow (sr108's two-sided gamma) turns differently.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from jaxship.manoeuvres import metrics, runners

ADVANCE_LIMIT_L = 4.5
TACTICAL_LIMIT_L = 5.0
INITIAL_TURNING_LIMIT_L = 2.5
STOPPING_LIMIT_L = 15.0
ZIGZAG20_FIRST_LIMIT_DEG = 25.0

SIDE_NAMES = {1: "starboard", -1: "port"}

__all__ = ["ADVANCE_LIMIT_L", "TACTICAL_LIMIT_L", "INITIAL_TURNING_LIMIT_L", "STOPPING_LIMIT_L",
           "ZIGZAG20_FIRST_LIMIT_DEG", "SIDE_NAMES", "first_overshoot_limit_10", "second_overshoot_limit_10",
           "report", "as_json", "format_text"]


def _xp(*values):
    """jnp if a value is traced (the limits stay differentiable), NumPy for concrete ones (no eager compiles)."""
    return jnp if any(isinstance(v, jax.core.Tracer) for v in values) else np


def first_overshoot_limit_10(L_over_V):
    """10/10 zigzag first-overshoot limit, deg, as a function of L/V (s)."""
    xp = _xp(L_over_V)
    lv = xp.asarray(L_over_V, dtype=float)
    return xp.where(lv < 10.0, 10.0, xp.where(lv >= 30.0, 20.0, 5.0 + 0.5 * lv))


def second_overshoot_limit_10(L_over_V):
    """10/10 zigzag second-overshoot limit, deg, as a function of L/V (s)."""
    xp = _xp(L_over_V)
    lv = xp.asarray(L_over_V, dtype=float)
    return xp.where(lv < 10.0, 25.0, xp.where(lv >= 30.0, 40.0, 17.5 + 0.75 * lv))


def _row(criterion, trial, measured, limit, unit, note=""):
    if measured is None or not np.isfinite(measured):
        status = "not evaluated"
        note = note or "the trial did not reach the point where this is measured"
        measured = None
    else:
        status = "pass" if measured <= limit + 1e-12 else "fail"
    return {"criterion": criterion, "trial": trial, "measured": measured, "limit": float(limit),
            "unit": unit, "status": status, "note": note}


def report(ship, x0=None, n=None, u0=None, dt=runners.DEFAULT_DT, method="rk4",
           turning_rudder_deg=35.0, duration=1200.0):
    """Run the IMO trial set (eight trials, `duration` s each, in one batched
    scan) and judge it. Returns a dict; as_json() drops the trajectories.

    Approach state: x0 if given; else straight running at u0 m/s and n rpm if
    u0 is given; else the straight-running steady state at n rpm (default: the
    rpm for Fn 0.2 if the ship file lists rpm_Fn, else 80)."""
    if x0 is None:
        if n is None:
            rpm_fn = ship.meta.get("info", {}).get("rpm_Fn") if isinstance(ship.meta.get("info"), dict) else None
            n = float(rpm_fn[0]) if rpm_fn else 80.0
        x0 = runners.straight_state(u0, n) if u0 is not None else runners.approach_state(ship, n)
    n_c = float(np.asarray(x0.n)) if n is None else float(n)
    L = float(ship.params["L"])
    V = float(np.hypot(np.asarray(x0.u), np.asarray(x0.v)))
    LV = L / V
    dmax = math.degrees(float(ship.params["delta_max"]))

    # All eight trials in one batched, compiled scan: a turning circle is a zigzag
    # whose switch heading is never reached. Order: turning stbd/port, zigzag
    # 10/10 stbd/port, 20/20 stbd/port, initial turning (10 deg) stbd/port.
    big = 1e6
    xp = _xp(turning_rudder_deg)
    rudders = xp.array([turning_rudder_deg] * 2 + [10.0, 10.0, 20.0, 20.0, 10.0, 10.0])
    switches = np.array([big, big, 10.0, 10.0, 20.0, 20.0, big, big])
    firsts = np.array([1.0, -1.0] * 4)
    runs = runners.zigzag(ship, rudders, switches, x0=_tile(x0, 8), n=n_c, dt=dt, duration=duration,
                             first_side=firsts, method=method)
    # Every metric in one compiled call, traced while the runs still compute, then on the host:
    # NumPy slices and indices compile nothing, where each eager jnp one is a compilation (or a
    # cache read) of its own (~25 of them in this report).
    tm, z, im = _host(_judge(runs, ship))
    z10, z20 = (_take(z, part) for part in (slice(0, 2), slice(2, 4)))
    runs = _host(runs)
    turn, zz, it = (_take(runs, part) for part in (TURNING, ZIGZAGS, INITIAL))

    rows = []
    capped = turning_rudder_deg > dmax + 1e-9
    cap_note = (f"rudder capped: {turning_rudder_deg:g} deg commanded, the ship's limit is {dmax:g} deg"
                if capped else "")
    for i, s in enumerate((1, -1)):
        name = SIDE_NAMES[s]
        trial = f"turning circle {turning_rudder_deg:g} deg {name}"
        rows.append(_row("advance <= 4.5 L", trial, _f(tm["advance_L"][i]), ADVANCE_LIMIT_L, "L", cap_note))
        rows.append(_row("tactical diameter <= 5 L", trial, _f(tm["tactical_diameter_L"][i]), TACTICAL_LIMIT_L,
                         "L", cap_note))
    for i, s in enumerate((1, -1)):
        rows.append(_row("track reach at 10 deg heading change <= 2.5 L",
                         f"initial turning 10 deg {SIDE_NAMES[s]}", _f(im["track_reach_L"][i]),
                         INITIAL_TURNING_LIMIT_L, "L"))
    lim1, lim2 = float(first_overshoot_limit_10(LV)), float(second_overshoot_limit_10(LV))
    for i, s in enumerate((1, -1)):
        trial = f"zigzag 10/10 {SIDE_NAMES[s]} first"
        rows.append(_row(f"10/10 first overshoot <= {lim1:.2f} deg (L/V = {LV:.2f} s)", trial,
                         _f(z10["overshoot_1_deg"][i]), lim1, "deg"))
        rows.append(_row(f"10/10 second overshoot <= {lim2:.2f} deg (L/V = {LV:.2f} s)", trial,
                         _f(z10["overshoot_2_deg"][i]), lim2, "deg"))
    for i, s in enumerate((1, -1)):
        rows.append(_row("20/20 first overshoot <= 25 deg", f"zigzag 20/20 {SIDE_NAMES[s]} first",
                         _f(z20["overshoot_1_deg"][i]), ZIGZAG20_FIRST_LIMIT_DEG, "deg",
                         f"rudder capped: 20 deg commanded, the ship's limit is {dmax:g} deg" if dmax < 20 else ""))
    stop_note = ""
    if runners.supports_astern(ship):
        stop = runners.stopping(ship, x0=x0, n=n_c, dt=dt, method=method)
        sm = metrics.stopping_metrics(stop, ship=ship)
        rows.append(_row("stopping: track reach <= 15 L", "crash stop", _f(sm["track_reach_L"]),
                         STOPPING_LIMIT_L, "L"))
    else:
        stop_note = runners.astern_reason(ship)
        rows.append({"criterion": "stopping: track reach <= 15 L", "trial": "crash stop", "measured": None,
                     "limit": STOPPING_LIMIT_L, "unit": "L", "status": "not evaluated", "note": stop_note})

    evaluated = [r for r in rows if r["status"] != "not evaluated"]
    return {
        "standard": "IMO MSC.137(76)",
        "ship": ship.name, "model": ship.model.NAME,
        "approach": {"speed_m_s": V, "froude": ship.froude(V), "rpm": n_c, "L_m": L, "L_over_V_s": LV},
        "integration": {"method": method, "dt_s": float(dt), "duration_s": float(duration)},
        "rudder_limit_deg": dmax,
        "criteria": rows,
        "passed": sum(r["status"] == "pass" for r in rows),
        "failed": sum(r["status"] == "fail" for r in rows),
        "not_evaluated": sum(r["status"] == "not evaluated" for r in rows),
        "all_evaluated_pass": bool(evaluated) and all(r["status"] == "pass" for r in evaluated),
        "trials": {
            "turning": _per_side(metrics.to_python_batched(tm), (1, -1)),
            "initial_turning": _per_side(metrics.to_python_batched(im), (1, -1)),
            "zigzag_10_10": _per_side(metrics.to_python_batched(z10), (1, -1)),
            "zigzag_20_20": _per_side(metrics.to_python_batched(z20), (1, -1)),
        },
        "_trajectories": {"turning": turn, "zigzag": zz, "initial_turning": it},
    }


def _f(v):
    v = float(np.asarray(v))
    return v if np.isfinite(v) else None


def _tile(x0, k):
    xp = _xp(*x0)
    return type(x0)(*(xp.broadcast_to(xp.asarray(f), (k,)) for f in x0))


TURNING, ZIGZAGS, INITIAL = slice(0, 2), slice(2, 6), slice(6, 8)   # of the eight runs, in report's order


@jax.jit
def _judge(runs, ship):
    """(turning, zigzag 10/10 + 20/20, initial turning) metrics of report's eight runs."""
    return (metrics.turning_metrics(_take(runs, TURNING), ship),
            metrics.zigzag_metrics(_take(runs, ZIGZAGS), np.array([10.0, 10.0, 20.0, 20.0]), ship=ship),
            metrics.initial_turning_metrics(_take(runs, INITIAL), 10.0, ship=ship))


def _take(traj, sl):
    return jax.tree.map(lambda a: a[sl], traj)


def _host(tree):
    return jax.tree.map(np.asarray, tree)


def _per_side(items, sides):
    return {SIDE_NAMES[s]: item for s, item in zip(sides, items)}


def as_json(rep):
    """The report without the trajectories (JSON-serialisable)."""
    return {k: v for k, v in rep.items() if not k.startswith("_")}


def format_text(rep):
    """A readable table of the report."""
    a = rep["approach"]
    lines = [
        f"{rep['standard']} manoeuvrability criteria: {rep['ship']} ({rep['model']})",
        f"approach: V = {a['speed_m_s']:.3f} m/s (Fn {a['froude']:.3f}) at {a['rpm']:g} rpm; "
        f"L = {a['L_m']:g} m; L/V = {a['L_over_V_s']:.2f} s; "
        f"{rep['integration']['method']} dt = {rep['integration']['dt_s']:g} s; rudder limit {rep['rudder_limit_deg']:g} deg",
        "",
        f"{'trial':34s} {'criterion':58s} {'measured':>9s} {'limit':>7s}  status",
    ]
    for r in rep["criteria"]:
        meas = "-" if r["measured"] is None else f"{r['measured']:.3f}"
        lines.append(f"{r['trial']:34s} {r['criterion']:58s} {meas:>9s} {r['limit']:>7.2f}  "
                     f"{r['status'].upper() if r['status'] != 'not evaluated' else 'not evaluated'}")
        if r["note"]:
            lines.append(f"{'':34s}   note: {r['note']}")
    lines.append("")
    lines.append(f"passed {rep['passed']}, failed {rep['failed']}, not evaluated {rep['not_evaluated']}")
    return "\n".join(lines)
