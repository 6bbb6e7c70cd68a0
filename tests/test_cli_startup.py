"""CLI start-up: the command line keeps JAX's persistent compilation cache in
a per-user folder (switched off by --no-cache or JAXSHIP_NO_CACHE=1), the
library never does, and a command started from a test never writes to the
user's cache. Every subprocess here points HOME and the cache at tmp_path."""

import os
import subprocess
import sys

import jax
import pytest

from jaxship import cli

COMMAND = [sys.executable, "-m", "jaxship.cli", "simulate", "sr108", "--duration", "5", "--dt", "0.5"]


def _env(tmp_path, **extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAXSHIP_") and k != "XDG_CACHE_HOME"}
    env.update(HOME=str(tmp_path / "home"), **extra)
    return env


def _entries(folder):
    return sorted(os.listdir(folder)) if os.path.isdir(folder) else []


def test_cache_dir_rules(monkeypatch, tmp_path):
    for k in ("JAXSHIP_NO_CACHE", "JAXSHIP_CACHE_DIR", "XDG_CACHE_HOME", "PYTEST_CURRENT_TEST"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert cli.cache_dir() == os.path.join(str(tmp_path), ".cache", "jaxship", "jax")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cli.cache_dir() == os.path.join(str(tmp_path / "xdg"), "jaxship", "jax")
    monkeypatch.setenv("JAXSHIP_CACHE_DIR", str(tmp_path / "mine"))
    assert cli.cache_dir() == str(tmp_path / "mine")
    monkeypatch.setenv("JAXSHIP_NO_CACHE", "1")
    assert cli.cache_dir() is None
    monkeypatch.delenv("JAXSHIP_NO_CACHE")
    monkeypatch.delenv("JAXSHIP_CACHE_DIR")
    monkeypatch.setenv("PYTEST_CURRENT_TEST", "x")    # a command a test starts: no cache unless named
    assert cli.cache_dir() is None


def test_library_and_main_from_python_leave_the_cache_alone(capsys):
    import jaxship  # noqa: F401  (importing the library sets nothing)

    before = jax.config.jax_compilation_cache_dir
    assert cli.main(["ships"]) == 0
    capsys.readouterr()
    assert jax.config.jax_compilation_cache_dir == before


@pytest.mark.slow
def test_second_command_reuses_the_cache(tmp_path):
    cache = tmp_path / "cache"
    first = subprocess.run(COMMAND + ["--out", str(tmp_path / "a.csv")], capture_output=True, text=True,
                           env=_env(tmp_path, JAXSHIP_CACHE_DIR=str(cache)), cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    written = _entries(cache)
    assert written, "the first command should fill the compilation cache"
    second = subprocess.run(COMMAND + ["--out", str(tmp_path / "b.csv")], capture_output=True, text=True,
                            env=_env(tmp_path, JAXSHIP_CACHE_DIR=str(cache)), cwd=tmp_path)
    assert second.returncode == 0, second.stderr
    assert _entries(cache) == written      # every compilation was found in the cache: nothing new
    assert "compilation cache" not in first.stderr + second.stderr, second.stderr   # no failed cache reads
    assert (tmp_path / "a.csv").read_text() == (tmp_path / "b.csv").read_text()
    assert not (tmp_path / "home").exists()     # nothing under the (fake) user's home


@pytest.mark.parametrize("argv, env", [
    (["jaxship", "--no-cache", "ships"], {}),
    (["jaxship", "ships", "--no-cache"], {}),
    (["jaxship", "ships"], {"JAXSHIP_NO_CACHE": "1"}),
])
def test_no_cache_switches_it_off_on_the_command_line(monkeypatch, tmp_path, capsys, argv, env):
    monkeypatch.setenv("JAXSHIP_CACHE_DIR", str(tmp_path / "off"))
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    monkeypatch.setattr(sys, "argv", argv)
    before = jax.config.jax_compilation_cache_dir
    assert cli.main() == 0      # argv=None: the command-line path
    capsys.readouterr()
    assert not (tmp_path / "off").exists() and jax.config.jax_compilation_cache_dir == before
