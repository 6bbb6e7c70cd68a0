"""The API reference (Sphinx autodoc, docs/api/) builds from the docstrings
with warnings as errors, and documents the public entry points."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow   # sphinx imports every documented module
def test_api_reference_builds_without_warnings(tmp_path):
    pytest.importorskip("sphinx", reason="the API docs need sphinx (pip install -e '.[test]' or '.[docs]')")
    out = tmp_path / "html"
    res = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                          "-d", str(tmp_path / "doctrees"), str(ROOT / "docs" / "api"), str(out)],
                         capture_output=True, text=True, cwd=tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    core = (out / "core.html").read_text()
    for name in ("jaxship.simulate.simulate", "jaxship.ship.load_ship", "jaxship.checks.check_step",
                 "jaxship.errors.JaxshipError", "jaxship.csvio.format_number"):
        assert f'id="{name}"' in core, name
    assert 'id="identification.workflow.run"' in (out / "identification.html").read_text()
