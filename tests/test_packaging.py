"""What `pip install .` carries: every package, the ship files and the shipped logs."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _setuptools():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def test_every_package_is_listed():
    listed = set(_setuptools()["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for top in ("jaxship", "identification") for p in (ROOT / top).rglob("__init__.py")}
    assert found <= listed, f"packages missing from pyproject.toml [tool.setuptools] packages: {sorted(found - listed)}"
    assert "datasets" not in listed   # the scripts stay in the source tree; only the logs install


def test_shipped_logs_are_package_data_and_found():
    from jaxship.cli.fit import default_logs

    folder = ROOT / _setuptools()["package-dir"]["jaxship.shipped_logs"]
    logs = sorted(p.name for p in folder.glob("*.csv"))
    assert len(logs) == 4
    assert sorted(Path(p).name for p in default_logs()) == logs
    for csv in folder.glob("*.csv"):
        assert csv.with_suffix(".json").is_file(), csv   # every log has its sidecar
