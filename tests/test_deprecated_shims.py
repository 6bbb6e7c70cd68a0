"""The retired module names still work, warn that they are deprecated, and change no global state."""

import importlib
import subprocess
import sys

import pytest

SHIMS = {
    "jaxship.metrics": ("jaxship.manoeuvres.metrics", "zigzag_metrics"),
    "jaxship.imo": ("jaxship.manoeuvres.imo", "report"),
    "jaxship.plot": ("jaxship.plots.trajectory", "overview"),
    "jaxship.manoeuvre_plots": ("jaxship.plots.manoeuvres", "zigzag_plot"),
    "jaxship.linear_plots": ("jaxship.plots.linear", "bode"),
    "identification.cli": ("jaxship.cli.fit", "run"),
}


@pytest.mark.parametrize("old", sorted(SHIMS))
def test_shim_warns_and_forwards(old):
    new, name = SHIMS[old]
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} is deprecated: import {new} instead"):
        mod = importlib.import_module(old)
    assert getattr(mod, name) is getattr(importlib.import_module(new), name)


def test_trials_shim_warns_forwards_and_leaves_float64_alone():
    """In a fresh process (nothing imported yet): the names come through, a DeprecationWarning is
    given, and JAX's float64 setting is what it was before."""
    code = (
        "import warnings, jax\n"
        "warnings.simplefilter('error', DeprecationWarning)\n"
        "import jaxship.trials as t\n"
        "before = jax.config.jax_enable_x64\n"
        "try:\n"
        "    t.read_trial\n"
        "    raise SystemExit('no warning')\n"
        "except DeprecationWarning as w:\n"
        "    assert 'identification.trials' in str(w)\n"
        "warnings.simplefilter('ignore', DeprecationWarning)\n"
        "read = t.read_trial\n"
        "assert jax.config.jax_enable_x64 == before == False, jax.config.jax_enable_x64\n"
        "import identification.trials\n"
        "assert read is identification.trials.read_trial\n"
        "from identification.fit import _warn_unless_float64\n"
        "warnings.simplefilter('error', UserWarning)\n"
        "try:\n"
        "    _warn_unless_float64()\n"
        "    raise SystemExit('a float32 fit would go unnoticed')\n"
        "except UserWarning as w:\n"
        "    assert 'float32' in str(w)\n"
        "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


def test_the_library_imports_no_shim():
    """Importing the whole library (every module of jaxship and identification, shims excepted)
    gives no DeprecationWarning from a shim: the library uses the real modules."""
    code = (
        "import warnings, pkgutil, importlib\n"
        "warnings.filterwarnings('error', message='.* is deprecated: import', category=DeprecationWarning)\n"
        "shims = " + repr(sorted(SHIMS) + ["jaxship.trials"]) + "\n"
        "import jaxship, identification\n"
        "for pkg in (jaxship, identification):\n"
        "    for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):\n"
        "        if m.name not in shims and not m.name.endswith('__main__'):\n"
        "            importlib.import_module(m.name)\n"
        "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-3000:]


@pytest.mark.slow
def test_readme_quick_tour_runs_on_the_real_modules(tmp_path):
    """The README's quick tour (the public API a user meets first) runs as written, with every
    DeprecationWarning an error: it uses no retired name."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    start = text.index("```python", text.index("## Quick tour")) + len("```python")
    code = text[start:text.index("```", start)]
    out = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", code], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
