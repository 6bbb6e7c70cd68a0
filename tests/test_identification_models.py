"""Identification answers to the same tests for every built-in ship (any model):
the default free set, sensitivities with default names, the redundant terms,
a fit with the default free set, the manoeuvre advice; and the fit-and-validate
workflow end to end on tiny synthetic logs."""

import json
import math

import jax.numpy as jnp
import numpy as np
import pytest

import identification as idf
import jaxship
from identification import sensitivity, workflow
from identification.trials import from_trajectory
from identification.uncertainty import suggest_manoeuvre
from jaxship import models
from jaxship.state import Control

DEG_TO_RAD = math.pi / 180.0
SHIPS = jaxship.builtin_ships()
# the costly fits and elasticities: once per model (tests/helpers.py says why)
ONE_SHIP_PER_MODEL = tuple(n for i, n in enumerate(SHIPS)
                           if jaxship.load_ship(n).model.NAME not in {jaxship.load_ship(m).model.NAME for m in SHIPS[:i]})
NOT_HYDRODYNAMIC = {"particulars", "mass", "added_mass", "steering", "shaft", "restoring", "operating_point"}
SN_REDUNDANT = {"aspect_ratio", "a_H", "x_H", "epsilon"}


def approach(ship):
    """Speed (m/s) and rpm near straight running: the B&J normalisation point, else SR108's."""
    P = ship.params
    return (float(P["U_norm"]), float(P["n_norm"])) if "U_norm" in P else (8.0, 80.0)


def turn(ship, seconds, dt, rudder_deg=15.0):
    u, n = approach(ship)
    steps = int(round(seconds / dt))
    ctrl = Control(jnp.full(steps, rudder_deg * DEG_TO_RAD), jnp.full(steps, n))
    return jaxship.simulate(ship, ship.initial_state(u=u, n=n), ctrl, dt=dt, steps=steps)


def test_builtin_ships_listed():
    assert {"sr108", "sr108-mss", "sr108-bj", "kvlcc2-bj"} <= set(SHIPS)


@pytest.mark.parametrize("name", SHIPS)
def test_default_free_is_hydrodynamic(name):
    ship = jaxship.load_ship(name)
    free = models.default_free(ship)
    hints = models.identification_hints(ship.model)
    assert free, name
    assert len(set(free)) == len(free)
    assert {ship.groups[n] for n in free} <= set(hints.free_sections)
    assert not {ship.groups[n] for n in free} & NOT_HYDRODYNAMIC
    assert idf.free_names(ship) == free      # the losses' default is the model's


@pytest.mark.parametrize("name", SHIPS)
def test_redundant_terms(name):
    ship = jaxship.load_ship(name)
    red = models.redundant_terms(ship, models.default_free(ship))
    assert idf.redundant_terms(ship, list(ship.params)) == models.redundant_terms(ship, list(ship.params))
    if ship.model.NAME == "son_nomoto":
        assert set(red) == SN_REDUNDANT and all(red.values())
    else:
        assert red == {}


@pytest.mark.slow
@pytest.mark.parametrize("name", ONE_SHIP_PER_MODEL)
def test_elasticities_with_default_names(name):
    ship = jaxship.load_ship(name)
    el = sensitivity.elasticities(lambda s: turn(s, 60.0, 0.5).state.psi[-1], ship)
    assert list(el) == models.default_free(ship)
    vals = np.array([float(v) for v in el.values()])
    assert np.all(np.isfinite(vals)) and np.any(vals != 0.0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ONE_SHIP_PER_MODEL)
def test_output_error_fit_with_default_free_set(name):
    """100 s turn made by the ship itself, three channels; start 2% off: one or two LM steps."""
    ship = jaxship.load_ship(name)
    traj = turn(ship, 100.0, 1.0)
    sig = {"psi": 0.1 * DEG_TO_RAD, "r": 0.01 * DEG_TO_RAD, "u": 0.02}
    log = from_trajectory(traj, ("psi", "r", "u"), every=2, sigmas=sig, meta={"name": "turn"})
    free = models.default_free(ship)
    start = ship.replace(**{n: ship.params[n] * 1.02 for n in free})
    problem = idf.OutputError(start, [log], dt=1.0)
    assert problem.params.names == free
    res = idf.fit(problem, method="lm", max_iter=2, progress=False)
    assert 1 <= res.iterations <= 2 and res.status in ("converged", "max_iterations")
    assert np.isfinite(res.cost) and res.cost <= res.history[0]["cost"]


@pytest.mark.parametrize("name", ["sr108", "sr108-bj"])
def test_suggest_manoeuvre_any_model(name):
    model = jaxship.load_ship(name).model
    assert "heel" in suggest_manoeuvre(["K_phi"], model)
    assert "heel" in suggest_manoeuvre(["Y_vphiphi"], model)
    assert "pseudo-random" in suggest_manoeuvre(["Y_v", "N_r"], model)
    assert "cubic" in suggest_manoeuvre(["N_rrr"], model) and "cubic" in suggest_manoeuvre(["Y_vabsr"], model)
    assert "speed changes" in suggest_manoeuvre(["X_uu"], model)
    products = "products" in suggest_manoeuvre(["a_H"], model)
    assert products == (model.NAME == "son_nomoto")


@pytest.mark.slow
def test_workflow_fits_validates_and_writes(tmp_path, sr108):
    """Two coefficients from one 80 s turn; a second turn the other way is validated, not fitted."""
    sig = {"psi": 0.1 * DEG_TO_RAD, "r": 0.01 * DEG_TO_RAD, "phi": 0.02 * DEG_TO_RAD, "u": 0.02}   # u: the approach speed
    train = from_trajectory(turn(sr108, 80.0, 0.5, 20.0), tuple(sig), every=2, sigmas=sig, meta={"name": "stbd"})
    check = from_trajectory(turn(sr108, 80.0, 0.5, -15.0), tuple(sig), every=2, sigmas=sig, meta={"name": "port"})
    out, rep = tmp_path / "fitted.toml", tmp_path / "report.json"
    res = workflow.run(sr108, [train], [check], free="Y_v,N_r", start_offset=0.2, dt=0.5, progress=False,
                       out=str(out), report=str(rep))
    assert res.status == "converged"
    np.testing.assert_allclose([res.result.values[n] for n in ("Y_v", "N_r")],
                               [float(sr108.params["Y_v"]), float(sr108.params["N_r"])], rtol=1e-4)
    (row,) = res.validation
    assert row["log"] == "port" and math.isfinite(row["rms_psi_deg"]) and row["rms_psi_deg"] < 0.1
    fitted = jaxship.load_ship(out)
    assert float(fitted.params["Y_v"]) == pytest.approx(res.result.values["Y_v"], rel=1e-12)
    data = json.loads(rep.read_text())
    assert data["prediction"]["validation"][0]["log"] == "port"
    assert data["coefficients"]["N_r"]["true"] == float(sr108.params["N_r"])
    assert rep.with_suffix(".txt").read_text().startswith("Fit of sr108")
