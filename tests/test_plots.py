"""jaxship.plots and identification.plots: no global matplotlib state at import,
every figure writes a PNG of its stated size, labels carry the display units of
jaxship.state, and the fit figure stays legible at many logs and channels."""

import math
import os
import subprocess
import sys
from types import SimpleNamespace

import jax.numpy as jnp
import matplotlib.image
import matplotlib.text
import numpy as np
import pytest

import jaxship
from jaxship import state
from jaxship.plots import histories, style

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODULES = ["jaxship.plots", "jaxship.plots.style", "jaxship.plots.histories", "jaxship.plots.trajectory",
           "jaxship.plots.linear", "jaxship.plots.manoeuvres", "jaxship.plot", "jaxship.linear_plots",
           "jaxship.manoeuvre_plots", "identification.plots"]


def _run(code):
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    env.pop("MPLBACKEND", None)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env,
                          cwd=ROOT)


@pytest.mark.slow
def test_importing_plots_changes_no_backend():
    imports = "; ".join(f"import {m}" for m in MODULES)
    code = ("import sys, matplotlib; matplotlib.use('svg'); " + imports + "; "
            "assert matplotlib.rcParams['backend'] == 'svg', matplotlib.rcParams['backend']; "
            "assert matplotlib.get_backend() == 'svg'; "
            "assert 'matplotlib.pyplot' not in sys.modules; print('OK')")
    res = _run(code)
    assert res.returncode == 0 and "OK" in res.stdout, res.stderr[-2000:]
    # and with no backend chosen yet, it stays unchosen (matplotlib would pick one later)
    code = ("import sys, matplotlib; " + imports + "; "
            "assert matplotlib.rcParams._get_backend_or_none() is None; print('OK')")
    res = _run(code)
    assert res.returncode == 0 and "OK" in res.stdout, res.stderr[-2000:]


@pytest.mark.slow
def test_saving_a_figure_leaves_backend_and_pyplot_alone(tmp_path):
    code = ("import sys, matplotlib; matplotlib.use('svg'); import jaxship; from jaxship.plots import trajectory; "
            "s = jaxship.load_ship('sr108-mss'); "
            "tr = jaxship.simulate(s, s.initial_state(u=8.0, n=80.0), jaxship.Control(0.1, 80.0), dt=1.0, steps=20); "
            f"trajectory.overview(tr, path={str(tmp_path / 'o.png')!r}); "
            "assert matplotlib.get_backend() == 'svg'; assert 'matplotlib.pyplot' not in sys.modules; print('OK')")
    res = _run(code)
    assert res.returncode == 0 and "OK" in res.stdout, res.stderr[-2000:]
    assert (tmp_path / "o.png").stat().st_size > 10_000


def _png(path, figsize, dpi):
    img = matplotlib.image.imread(str(path))
    want = (figsize[1] * dpi, figsize[0] * dpi)
    assert all(abs(got - w) <= 1 for got, w in zip(img.shape[:2], want)), (img.shape, figsize, dpi)
    return img


@pytest.fixture(scope="module")
def ship():
    return jaxship.load_ship("sr108-mss")


@pytest.fixture(scope="module")
def turn(ship):
    steps = 400
    x0 = ship.initial_state(u=8.0, n=80.0)
    return jaxship.simulate(ship, x0, jaxship.Control(jnp.full(steps, math.radians(35.0)), jnp.full(steps, 80.0)),
                            dt=1.0, steps=steps)


def _labels(fig):
    return [a.get_ylabel() for a in fig.axes] + [a.get_xlabel() for a in fig.axes]


def test_overview_png_and_units(tmp_path, turn, monkeypatch):
    from jaxship.plots import trajectory

    p = tmp_path / "sub" / "overview.png"
    fig = trajectory.overview(turn, title="t", path=p)
    _png(p, style.SIZES["overview"], style.DPI)
    labels = _labels(fig)
    for name, text in (("r", "yaw rate r"), ("phi", "roll phi"), ("psi", "heading psi"), ("t", "t")):
        assert f"{text} [{state.DISPLAY_UNITS[name]}]" in labels
    r_line = next(a for a in fig.axes if a.get_ylabel().startswith("yaw rate")).lines[0]
    np.testing.assert_allclose(r_line.get_ydata(), np.degrees(np.asarray(turn.r)), rtol=1e-6)
    # the units are looked up in jaxship.state when drawing: change them there and the figure follows
    monkeypatch.setitem(state.DISPLAY_UNITS, "r", "rad/s")
    fig = trajectory.overview(turn)
    ax = next(a for a in fig.axes if a.get_ylabel().startswith("yaw rate"))
    assert ax.get_ylabel() == "yaw rate r [rad/s]"
    np.testing.assert_allclose(ax.lines[0].get_ydata(), np.asarray(turn.r), rtol=1e-6)


@pytest.mark.slow
def test_manoeuvre_figures(tmp_path, ship, turn):
    from jaxship import manoeuvres as M
    from jaxship.plots import manoeuvres as mp

    p = tmp_path / "turning.png"
    fig = mp.turning_plot(turn, ship=ship, path=p, title="turn")
    _png(p, style.SIZES["turning"], style.DPI)
    assert "[m]" in fig.axes[0].get_xlabel()
    p = tmp_path / "hist.png"
    fig = mp.histories_plot(turn, path=p)
    _png(p, style.SIZES["histories"], style.DPI)
    assert f"roll phi [{state.DISPLAY_UNITS['phi']}]" in _labels(fig)
    zz = M.zigzag(ship, 10.0, 10.0, x0=M.straight_state(8.0, 80.0), n=80.0, dt=0.5, duration=150.0)
    p = tmp_path / "zigzag.png"
    fig = mp.zigzag_plot(zz, 10.0, path=p)
    _png(p, style.SIZES["zigzag"], style.DPI)
    assert fig.axes[0].get_ylabel() == f"angle [{state.DISPLAY_UNITS['psi']}]"
    spiral = {"rudder_deg": [10.0, 5.0, 0.0, -5.0, -10.0, -5.0, 0.0, 5.0, 10.0],
              "rate_deg_s": [0.5, 0.3, 0.1, -0.3, -0.5, -0.3, -0.1, 0.3, 0.5], "loop_width_deg": 0.4}
    reverse = {"rudder_deg": [8.0, 0.0, -8.0], "rate_deg_s": [0.4, 0.0, -0.4]}
    p = tmp_path / "spiral.png"
    fig = mp.spiral_plot(spiral, reverse, path=p)
    _png(p, style.SIZES["spiral"], style.DPI)
    assert fig.axes[0].get_ylabel() == f"steady yaw rate r [{state.DISPLAY_UNITS['r']}]"


@pytest.mark.slow
def test_linear_figures(tmp_path, ship):
    from jaxship import linear
    from jaxship.plots import linear as lp

    lin = linear.linearize(ship, linear.straight_running(ship, froude=0.2))
    p = tmp_path / "bode.png"
    lp.bode(lin, p)
    _png(p, style.SIZES["bode"], style.DPI)
    p = tmp_path / "lvn.png"
    fig, res = lp.linear_vs_nonlinear(ship, p, sweep_deg=[5.0, 10.0], step_deg=(5.0,), zigzag_deg=(10.0,),
                                      step_duration=40.0, zigzag_duration=40.0, dt=1.0)
    _png(p, style.SIZES["linear_vs_nonlinear"], 100)
    assert f"heading psi [{state.DISPLAY_UNITS['psi']}]" in _labels(fig)
    assert res["step_error"].shape == (2,)


def _log(name, t, cols):
    return SimpleNamespace(t=t, columns=cols, meta={"manoeuvre": "zigzag"}, path=f"/x/{name}.csv", name=name)


def test_measured_vs_simulated_pages(tmp_path, turn):
    from jaxship.plots import trajectory

    t = np.asarray(turn.t)
    pairs = [(_log(f"log{k}", t, {"psi": np.asarray(turn.psi), "r": np.asarray(turn.r)}), turn) for k in range(5)]
    paths = trajectory.measured_vs_simulated(pairs, tmp_path / "mvs.png", title="m vs s")
    assert [os.path.basename(p) for p in paths] == ["mvs.png", "mvs_2.png"]   # 5 logs: 4 + 1 columns
    figs = trajectory.measured_vs_simulated(pairs)
    assert f"r [{state.DISPLAY_UNITS['r']}]" in _labels(figs[0])
    for fig, p in zip(figs, paths):
        w, h = fig.get_size_inches()
        _png(p, (w, h), 90)


def _fake_problem(n_logs, channels, n=300):
    t = np.linspace(0.0, 300.0, n)
    prepared, preds = [], []
    for k in range(n_logs):
        chans = [dict(name=c, t=t, y=np.sin(t / (30 + k + i)) * 0.1, sigma=0.01) for i, c in enumerate(channels)]
        prepared.append(SimpleNamespace(log=SimpleNamespace(name=f"trial_{k}"), channels=chans))
        preds.append({c["name"]: c["y"] * 1.01 for c in chans})
    return SimpleNamespace(prepared=prepared, predict=lambda z: preds)


@pytest.mark.slow
def test_fit_figure_is_legible_at_many_logs_and_channels(tmp_path):
    from identification import plots as ip

    channels = ["u", "v", "r", "psi", "p", "phi"]
    problem = _fake_problem(8, channels)
    figs = ip.fit_figures(problem, z=None, z_start=None, path=tmp_path / "x.png")
    assert len(figs) == 2                               # 8 logs: two pages of four columns
    for fig in figs:
        w, h = fig.get_size_inches()
        assert w <= 4 * histories.COLUMN_IN + 1.5
        assert 1.6 * len(channels) <= h <= 3.0 * len(channels) + 1.5   # height bounded per channel row
        fig.canvas.draw()
        texts = [t for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text()]
        assert texts
        small = [(t.get_text(), t.get_fontsize()) for t in texts if t.get_fontsize() < style.MIN_FONT]
        assert not small, small
        assert min(t.get_fontsize() for t in texts) >= 7
        ylabels = [a.get_ylabel() for a in fig.axes if a.get_ylabel()]
        assert f"psi [{state.DISPLAY_UNITS['psi']}]" in ylabels and f"r [{state.DISPLAY_UNITS['r']}]" in ylabels
    paths = ip.time_histories(problem, None, tmp_path / "fit.png")
    assert [os.path.basename(p) for p in paths] == ["fit.png", "fit_2.png"]
    for fig, p in zip(figs, paths):
        w, h = fig.get_size_inches()
        _png(p, (w, h), 90)
    # many channels: they go on further pages too, each row still >= 1.6 in
    figs = ip.fit_figures(_fake_problem(2, list(jaxship.STATE_FIELDS)), None)
    assert len(figs) == 2
    for fig in figs:
        assert fig.get_size_inches()[1] <= 3.0 * histories.MAX_CHANNELS + 1.5


def test_fit_coefficients_and_convergence(tmp_path):
    from identification import plots as ip

    report = {"truth": None, "coefficients": {
        n: {"start": 1.0, "estimate": 1.1, "ci95": [0.9, 1.3], "identified": i % 2 == 0, "true": None}
        for i, n in enumerate(["Y_v", "Y_r", "N_v", "N_r"])}}
    p = ip.coefficients(report, tmp_path / "c.png")
    _png(p, (8, 0.28 * 4 + 1.5), 90)
    hist = [{"iteration": i, "cost": 10.0 / (i + 1), "step": 0.1 / (i + 1) if i else None} for i in range(5)]
    p = ip.convergence(hist, tmp_path / "v.png")
    _png(p, style.SIZES["convergence"], 90)


def test_figures_for_files_bypass_pyplot(monkeypatch):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    monkeypatch.setattr(style, "display_available", lambda: True)
    fig = style.figure((2, 2), path="x.png")            # only for a file: a bare Agg figure
    assert isinstance(fig.canvas, FigureCanvasAgg) and not hasattr(fig, "number")
    monkeypatch.setattr(style, "display_available", lambda: False)
    fig = style.figure((2, 2))                          # no display: the same
    assert isinstance(fig.canvas, FigureCanvasAgg) and not hasattr(fig, "number")
    monkeypatch.setattr(style, "display_available", lambda: True)
    fig = style.figure((2, 2))                          # a notebook or GUI: pyplot's, so that it shows
    plt = style.pyplot()
    assert fig.number in plt.get_fignums()
    plt.close(fig)


@pytest.mark.parametrize("backend, shows", [("svg", False), ("agg", False), ("Agg", False),
                                            ("module://matplotlib_inline.backend_inline", True),
                                            ("qtagg", True)])
def test_display_available_follows_the_chosen_backend(monkeypatch, backend, shows):
    monkeypatch.setattr(style, "_chosen_backend", lambda: backend)
    assert style.display_available() is shows


def test_no_backend_chosen_and_no_display(monkeypatch):
    monkeypatch.setattr(style, "_chosen_backend", lambda: None)
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert style.display_available() is False
    monkeypatch.setenv("DISPLAY", ":0")
    assert style.display_available() is True
