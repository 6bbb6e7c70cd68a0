"""What `pip install .` carries: every package, the ship files, the shipped
logs, the LICENSE, and one version (jaxship/_version.py)."""

import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _pyproject():
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _setuptools():
    return _pyproject()["tool"]["setuptools"]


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


def test_one_version_and_a_license():
    import jaxship
    from jaxship import _version

    project = _pyproject()["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert _setuptools()["dynamic"]["version"] == {"attr": "jaxship._version.__version__"}
    assert jaxship.__version__ == _version.__version__   # the installed metadata agrees with the source
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "WITHOUT WARRANTY OF ANY KIND" in text


def _source_copy(dest: Path) -> Path:
    """The files a build reads, copied out, so the build leaves nothing in the working tree."""
    src = dest / "src"
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        (src / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, src / name)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for folder in ("jaxship", "identification", *_setuptools()["package-dir"].values()):   # + data-only packages
        shutil.copytree(ROOT / folder, src / folder, ignore=ignore)
    return src


@pytest.mark.slow
def test_wheel_carries_packages_ships_logs_and_license(tmp_path):
    src = _source_copy(tmp_path)
    res = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                          str(src), "-w", str(tmp_path / "dist")], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "license" not in res.stderr.lower(), res.stderr   # no licence-table deprecation warning
    (wheel,) = (tmp_path / "dist").glob("jaxship-*.whl")
    from jaxship import _version

    assert wheel.name.startswith(f"jaxship-{_version.__version__}-")
    names = set(zipfile.ZipFile(wheel).namelist())
    for package in _setuptools()["packages"]:
        folder = package.replace(".", "/") + "/"
        assert any(n.startswith(folder) for n in names), package
        if package not in _setuptools()["package-dir"]:   # data only (the shipped logs, the logger sample)
            assert folder + "__init__.py" in names, package
    ships = {p.name for p in (ROOT / "jaxship" / "ships").glob("*.toml")}
    assert ships and {f"jaxship/ships/{s}" for s in ships} <= names
    logs = {p.name for p in (ROOT / "datasets" / "sr108").glob("*.[cj]s*")}
    assert len(logs) == 8 and {f"jaxship/shipped_logs/{n}" for n in logs} <= names
    sample = {p.name for p in (ROOT / "datasets" / "logger_sample").iterdir() if p.suffix in (".csv", ".toml")}
    assert len(sample) == 3 and {f"jaxship/sample_logger/{n}" for n in sample} <= names   # the raw export + map
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert not any(n.startswith(("tests/", "datasets/", "benchmarks/")) for n in names)
    meta = next(zipfile.ZipFile(wheel).read(n) for n in names if n.endswith(".dist-info/METADATA")).decode()
    assert "License-Expression: MIT" in meta
