"""jaxship.xla_options: the XLA option that compiles one ship's time loop as one CPU kernel.

What is held: when the option is added and when it is left alone (each with its reason); that in
this process (conftest imports jaxship first) a single ship's loop is one kernel and a large batch's
is not; and that the option does not change results beyond the last bits: a rollout in a child
process with the option off agrees with this process's within 1e-12 relative."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxship
from jaxship import xla_options

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def known_jaxlib(monkeypatch):
    monkeypatch.setattr(xla_options, "_jaxlib_version", lambda: (0, 10))
    monkeypatch.setattr(xla_options, "_backend_started", lambda: False)


def test_added_to_existing_flags(known_jaxlib):
    env = {"XLA_FLAGS": "--xla_backend_optimization_level=0"}
    st = xla_options.apply(env)
    assert st["applied"] is True
    assert env["XLA_FLAGS"] == "--xla_backend_optimization_level=0 " + xla_options.flag()
    assert f"{xla_options.OPTION}={xla_options.LOOP_BYTES}" in env["XLA_FLAGS"]


@pytest.mark.parametrize("env, needle", [
    ({"JAXSHIP_XLA_LOOPS": "0"}, "JAXSHIP_XLA_LOOPS"),
    ({"XLA_FLAGS": "--xla_backend_extra_options=foo=1"}, "already sets xla_backend_extra_options"),
])
def test_left_alone(known_jaxlib, env, needle):
    before = dict(env)
    st = xla_options.apply(env)
    assert st["applied"] is False and needle in st["reason"]
    assert env == before


def test_without_removes_only_the_option():
    flags = "--xla_backend_optimization_level=0 " + xla_options.flag()
    assert xla_options.without(flags) == "--xla_backend_optimization_level=0"
    assert xla_options.without("--xla_backend_extra_options=foo=1") == "--xla_backend_extra_options=foo=1"


def test_unknown_jaxlib_adds_nothing(monkeypatch):
    monkeypatch.setattr(xla_options, "_backend_started", lambda: False)
    for version in [(0, 6), (0, 12), None]:
        monkeypatch.setattr(xla_options, "_jaxlib_version", lambda v=version: v)
        env = {}
        st = xla_options.apply(env)
        assert st["applied"] is False and "nothing added" in st["reason"] and "XLA_FLAGS" not in env


def test_started_backend_is_reported(monkeypatch):
    monkeypatch.setattr(xla_options, "_jaxlib_version", lambda: (0, 10))
    monkeypatch.setattr(xla_options, "_backend_started", lambda: True)
    env = {}
    st = xla_options.apply(env)
    assert st["applied"] is False and "already started" in st["reason"] and xla_options.flag() in st["reason"]
    assert "XLA_FLAGS" not in env


def _rollout_text(B=None):
    ship = jaxship.load_ship("sr108-mss")
    x0 = ship.initial_state(u=8.0, n=80.0)
    c = jaxship.Control(jnp.asarray(math.radians(10.0)), jnp.asarray(80.0))
    if B is not None:
        x0 = jaxship.State(*(jnp.full((B,), f) for f in x0))
    f = jax.jit(lambda s, x, c: jaxship.simulate(s, x, c, 0.1, 50, check=False, save="final"))
    return f.lower(ship, x0, c).compile().as_text()


in_range = xla_options.KNOWN_JAXLIB[0] <= (xla_options._jaxlib_version() or (0, 0)) < xla_options.KNOWN_JAXLIB[1]


@pytest.mark.skipif(not in_range, reason="this jaxlib is not one whose XLA reads the loop option")
def test_single_ship_loop_is_one_kernel_large_batch_is_not():
    st = xla_options.status()
    if not st["applied"]:
        pytest.skip(f"the option is not in effect in this process: {st['reason']}")
    assert "xla_cpu_small_call" in _rollout_text()
    assert "xla_cpu_small_call" not in _rollout_text(B=10_000)   # ~1e8 bytes a loop: left to XLA's threads


CHILD = """
import json, math, jaxship, jax, jax.numpy as jnp
jax.config.update("jax_enable_x64", True)
out = {}
for name in ("sr108-mss", "kvlcc2-bj", "kvlcc2-mmg"):
    s = jaxship.load_ship(name)
    end = jaxship.simulate(s, s.initial_state(u=7.5, n=85.0),
                           jaxship.Control(jnp.asarray(math.radians(20.0)), jnp.asarray(85.0)), 0.1, 3000,
                           save="final")
    out[name] = [float(v) for v in end]
print("JSON" + json.dumps({"status": jaxship.xla_options.status(), "ends": out}))
"""


def _child(loops):
    env = dict(os.environ, JAXSHIP_XLA_LOOPS=loops)
    if loops == "0":   # this process's option reaches a child through XLA_FLAGS: take it out
        env["XLA_FLAGS"] = xla_options.without(env.get("XLA_FLAGS", ""))
    run = subprocess.run([sys.executable, "-c", CHILD], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(next(ln for ln in run.stdout.splitlines() if ln.startswith("JSON"))[4:])


@pytest.mark.skipif(not in_range, reason="this jaxlib is not one whose XLA reads the loop option")
def test_option_does_not_change_results():
    off = _child("0")
    assert off["status"]["applied"] is False
    on = _child("1")
    if not on["status"]["applied"]:
        pytest.skip(f"the option could not be applied in the child: {on['status']['reason']}")
    for name, end in on["ends"].items():
        a, b = np.asarray(end), np.asarray(off["ends"][name])
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=name)   # 300 s turn, 20 deg rudder
