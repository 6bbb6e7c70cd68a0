"""The one XLA option jaxship asks for: a single ship's time loop compiled as one CPU kernel.

Why: XLA's CPU runtime (jaxlib >= 0.7) runs a while loop as a sequence of small kernels, one
dispatch per fused kernel per step (62-106 per RK4 step for the built-in models), so one ship's
600 s trial costs 3.7 us a step in dispatch alone. A loop whose cost analysis says it moves fewer
than `xla_cpu_small_while_loop_byte_threshold` bytes is instead compiled whole, as one function
(XLA's SmallWhileLoopHoistingPass). XLA's default threshold (1024 bytes) is below one ship's
loop (about 20-26 kB here). jaxship raises it to LOOP_BYTES, which takes in a single ship and
small batches (a fit's jacobian, a few ships at once) but leaves large batches (Monte-Carlo,
B = 10^4: hundreds of MB) on XLA's default path, where their kernels use every core.
Measured (`python -m benchmarks.single_trial`; docs/benchmarks.md): sr108-mss, 6000 RK4 steps,
final state 22.2 -> 3.5 ms, trajectory 29.5 -> 3.9 ms; compile time about the same (0.9-1.1 s).
A loop with a custom call (a LAPACK solve: the readable backend's mass matrices) is never hoisted.

When: XLA reads XLA_FLAGS once, when JAX creates its CPU backend (the first array). So this runs
at `import jaxship`, and only if
  * the backend has not started yet (import jaxship before computing with JAX),
  * XLA_FLAGS does not already set `--xla_backend_extra_options` (the user's choice wins),
  * JAXSHIP_XLA_LOOPS is not "0" (the way to opt out),
  * this jaxlib is one known to read the option (0.7 to 0.11; an unknown XLA flag aborts the
    process, so on other versions nothing is added).
It changes os.environ["XLA_FLAGS"], so subprocesses inherit it. `status()` says what happened.
Results are unchanged beyond the last bits (the same HLO, compiled by XLA's other emitter):
tests/test_xla_options.py holds a hoisted and an unhoisted rollout to each other.
"""

from __future__ import annotations

import os

OPTION = "xla_cpu_small_while_loop_byte_threshold"
# bytes a loop may move per run of its body and still be one kernel: one ship is ~2e4, B = 100 ~1e6,
# B = 10^4 on one device ~1e8 (measured with compiled.cost_analysis()["bytes accessed"])
LOOP_BYTES = 4 << 20
KNOWN_JAXLIB = ((0, 7), (0, 12))     # [first, end) versions whose XLA reads OPTION (tested on 0.10.2)
OPT_OUT = "JAXSHIP_XLA_LOOPS"

_STATUS: dict = {"applied": False, "reason": "not run"}


def _jaxlib_version() -> tuple[int, ...] | None:
    try:
        import jaxlib

        parts = []
        for piece in jaxlib.__version__.split(".")[:2]:
            digits = "".join(ch for ch in piece if ch.isdigit())
            parts.append(int(digits))
        return tuple(parts)
    except Exception:   # no jaxlib or an unreadable version: add nothing
        return None


def _backend_started() -> bool:
    try:
        from jax._src import xla_bridge

        return bool(xla_bridge.backends_are_initialized())
    except Exception:   # a JAX without this private helper: assume started, add nothing
        return True


def flag(loop_bytes: int = LOOP_BYTES) -> str:
    """The XLA_FLAGS entry that sets the loop threshold (for a user who starts JAX elsewhere)."""
    return f"--xla_backend_extra_options={OPTION}={int(loop_bytes)}"


def without(flags: str) -> str:
    """XLA_FLAGS with this module's flag taken out (e.g. for a child process that must run without it)."""
    return " ".join(f for f in flags.split() if not f.startswith(f"--xla_backend_extra_options={OPTION}="))


def apply(environ: os._Environ | dict | None = None) -> dict:
    """Add flag() to XLA_FLAGS (os.environ's, or `environ`) where it can take effect (see the module
    docstring); returns {'applied', 'reason', 'xla_flags'}, which status() keeps for os.environ's."""
    env = os.environ if environ is None else environ
    flags = env.get("XLA_FLAGS", "")
    version = _jaxlib_version()
    if env.get(OPT_OUT, "").strip().lower() in ("0", "off", "false", "no"):
        applied = OPTION in flags
        reason = (f"{OPT_OUT}={env.get(OPT_OUT)}: nothing added"
                  + (" (but XLA_FLAGS, inherited, already has the option)" if applied else
                     "; XLA's default loop threshold kept"))
    elif "xla_backend_extra_options" in flags:
        applied = OPTION in flags
        reason = "XLA_FLAGS already sets xla_backend_extra_options; left as it is"
    elif version is None or not (KNOWN_JAXLIB[0] <= version < KNOWN_JAXLIB[1]):
        reason, applied = (f"jaxlib {version} is outside {KNOWN_JAXLIB[0]}-{KNOWN_JAXLIB[1]} (exclusive), "
                           f"whose XLA is known to read {OPTION}; nothing added"), False
    elif _backend_started():
        reason, applied = ("JAX's CPU backend had already started when jaxship was imported, so XLA_FLAGS "
                           f"can no longer change; import jaxship first, or set XLA_FLAGS='{flag()}'"), False
    else:
        env["XLA_FLAGS"] = (flags + " " + flag()).strip()
        reason, applied = f"added {flag()} to XLA_FLAGS", True
    result = {"applied": applied, "reason": reason, "xla_flags": env.get("XLA_FLAGS", "")}
    if environ is None:   # the process's own: what status() reports
        _STATUS.clear()
        _STATUS.update(result)
    return result


def status() -> dict:
    """Whether one ship's loop compiles as one kernel in this process: {'applied', 'reason', 'xla_flags'}."""
    return dict(_STATUS)
