"""The manoeuvre registry (jaxship.manoeuvres.registry): every manoeuvre is one
Manoeuvre object registered by its own module in jaxship/manoeuvres/library/,
and the CLI choices and options, the Monte-Carlo kinds and summary, the plot
dispatch and the runners all read it. A manoeuvre registered here, in the test
alone, shows up in all of them: adding a manoeuvre is one module."""

import json
import pkgutil

import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import batching
from jaxship import montecarlo as mc
from jaxship.cli import build_parser, main
from jaxship.manoeuvres import library, registry, runners
from jaxship.state import Control

TODAY = ("turning", "zigzag", "pullout", "spiral", "reverse-spiral", "initial", "stopping")


def _choices(command, dest):
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return tuple(next(a for a in sub.choices[command]._actions if a.dest == dest).choices)


def test_every_library_module_registers_and_the_kinds_of_today_keep_their_order():
    names = registry.names()
    assert names[:len(TODAY)] == TODAY
    modules = [m.name for m in pkgutil.iter_modules(library.__path__) if not m.name.startswith("_")]
    assert len(modules) == len(names)   # one module, one manoeuvre
    for name in names:
        man = registry.get(name)
        assert callable(man.controller) and callable(man.run) and callable(man.metrics)
        s = registry.settings(name, jaxship.load_ship("sr108"))
        assert s["duration"] > 0 and s["dt"] > 0
    assert registry.get("pull_out") is registry.get("pullout")          # the runner's names still answer
    assert registry.get("reverse_spiral") is registry.get("reverse-spiral")
    with pytest.raises(ValueError, match="choose one of"):
        registry.get("circle")
    with pytest.raises(ValueError, match="'turning' has no option deviation"):   # not dropped silently
        registry.settings("turning", jaxship.load_ship("sr108"), deviation=50.0)


def test_cli_and_montecarlo_choices_come_from_the_registry():
    names = registry.names()
    assert _choices("manoeuvre", "kind") == names + ("imo", "course-keeping")
    assert _choices("montecarlo", "manoeuvre") == names + ("imo",)
    assert mc.KINDS == names + ("imo",)


def test_manoeuvre_options_show_their_unit_as_metavar():
    # a rename of the DEG constant once turned --deviation's metavar into RAD_TO_DEG
    for name in registry.names():
        for flag, spec in registry.get(name).cli_options:
            metavar = spec.get("metavar")
            assert metavar is None or metavar.isupper() and "_TO_" not in metavar, (name, flag, metavar)
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for command in ("manoeuvre", "montecarlo"):
        usage = sub.choices[command].format_usage()
        assert "--deviation DEG" in usage and "--short-of DEG" in usage, usage


def test_a_name_is_registered_once(monkeypatch):
    registry.names()
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    monkeypatch.setattr(registry, "_ALIASES", dict(registry._ALIASES))
    man = registry.get("turning")
    with pytest.raises(ValueError, match="already taken by 'turning'"):
        registry.register(registry.Manoeuvre(**{**man.__dict__, "name": "other", "aliases": ("turning",)}))


# --- a manoeuvre added in this test alone ------------------------------------------------------

def _steady_controller(rudder, n_c, execute_time):
    def controller(t, x, cs):
        return Control(jnp.where(t >= execute_time, rudder, 0.0) + 0.0 * x.u, jnp.asarray(n_c) + 0.0 * x.u), cs
    return controller, ()


def _toy_run(ship, x0, n, s, env=None):
    xp = batching.array_module(n)
    args = (xp.asarray(np.radians(s["rudder"]) * s["side"]), xp.asarray(n, dtype=float),
            xp.asarray(s["execute_time"], dtype=float))
    return runners.run_manoeuvre("toy-turn", ship, x0, args, s["dt"], s["duration"], s["method"], env=env)


def _toy_metrics(traj, ship, s):
    return {"final_rate_deg_s": jnp.degrees(traj.r[..., -1]), "final_heading_deg": jnp.degrees(traj.psi[..., -1])}


def _toy_plot(traj, m, ship, path, title, s):
    from jaxship.plots import manoeuvres as plots

    _toy_plot.calls.append(path)
    return plots.histories_plot(traj, path, title=title)


_toy_plot.calls = []


@pytest.fixture
def toy(monkeypatch):
    registry.names()    # discovery first: the toy joins the registry as a library module would
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    monkeypatch.setattr(registry, "_ALIASES", dict(registry._ALIASES))
    registry.register(registry.Manoeuvre(
        name="toy-turn", description="a constant rudder", controller=_steady_controller, runner=None,
        settings=lambda ship, o: {"rudder": float(o.get("toy_rudder") or 5.0), "duration": float(o["duration"] or 6.0),
                                  "dt": float(o["dt"] or 1.0)},
        run=_toy_run, metrics=_toy_metrics, plot=_toy_plot, title=lambda s, side: f" {s['rudder']:g} deg",
        summary_metrics=("final_rate_deg_s",), histogram_metrics=("final_rate_deg_s", "final_heading_deg"),
        cli_options=(("--toy-rudder", {"type": float, "help": "the toy's rudder, deg"}),)))
    yield "toy-turn"


def test_a_manoeuvre_registered_alone_reaches_the_cli_montecarlo_and_the_plots(toy, tmp_path, capsys):
    assert toy in _choices("manoeuvre", "kind") and toy in _choices("montecarlo", "manoeuvre")
    out = tmp_path / "toy"
    assert main(["manoeuvre", "sr108", toy, "--toy-rudder", "7", "--json", f"{out}.json", "--csv", f"{out}.csv",
                 "--plot", f"{out}.png"]) == 0
    text = capsys.readouterr().out
    assert "sr108: toy-turn 7 deg" in text and "final_rate_deg_s" in text
    doc = json.loads((tmp_path / "toy.json").read_text())
    assert doc["manoeuvre"] == toy and doc["metrics"]["final_rate_deg_s"] > 0   # starboard rudder, + rate
    assert (tmp_path / "toy.csv").exists() and (tmp_path / "toy.png").exists()
    assert _toy_plot.calls[-1] == f"{out}.png"          # the plot came from the manoeuvre's own entry
    # Monte-Carlo: its settings, metrics and summary, from the command line and from Python
    assert main(["montecarlo", "sr108", "--manoeuvre", toy, "--toy-rudder", "7", "--n", "4", "--chunk", "4",
                 "--perturb", "N_r=gauss:0.05", "--plot", str(tmp_path / "mc"), "--json",
                 str(tmp_path / "mc.json")]) == 0
    text = capsys.readouterr().out
    assert "final_rate_deg_s" in text and (tmp_path / "mc_metrics.png").exists()
    bands = json.loads((tmp_path / "mc.json").read_text())["metrics"]
    assert bands["final_rate_deg_s"]["n_finite"] == 4
    fn = mc.manoeuvre_metric(toy, jaxship.load_ship("sr108"), toy_rudder=7.0)
    assert fn.mc_spec["kind"] == toy and fn.criteria == []
