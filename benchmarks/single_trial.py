"""One ship, one 600 s trial (6000 RK4 steps, dt 0.1 s, float64): the latency every fit iteration and
interactive run pays (issue 23).

    python -m benchmarks.single_trial [--reps N] [--no-child] [--out PATH]

For sr108-mss, kvlcc2-bj and kvlcc2-mmg: jaxship.simulate with the ship as a jit argument (what a
call of simulate compiles), final state (save="final") and whole trajectory; numba (benchmarks/
numba_peer.py, the MSS container.m transcription of tests/mss_container.py under numba.njit) on
sr108-mss, when numba is installed. All cases alternate in one process, in shuffled order each
repetition; each figure is the minimum and the median over the repetitions, of wall time and of
this process's CPU time. The ratios are of wall minima (take them on a quiet machine), and of CPU
medians (less moved by other processes' load). Then the same jaxship cases in a
child process with JAXSHIP_XLA_LOOPS=0 (XLA's default loop threshold: the loop runs kernel by
kernel), unless --no-child. Also recorded: the fused kernels per step in the compiled loop body,
and whether the loop was compiled as one kernel (jaxship.xla_options).
Writes benchmarks/results/single_trial.json (rendered into docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import jaxship  # noqa: F401  (first: its XLA option must reach XLA before JAX starts)
import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

from benchmarks import numba_peer  # noqa: E402
from benchmarks.suite import count_loop_kernels, environment  # noqa: E402
from jaxship import xla_options  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "single_trial.json"
DT, STEPS = 0.1, 6000
RUDDER = math.radians(10.0)
SHIPS = {"sr108-mss": (8.0, 80.0), "kvlcc2-bj": (8.036910965296892, 91.6), "kvlcc2-mmg": (7.97, 91.6)}
REFERENCE = "sr108-mss"


CENSUS = (("sincos (range reduction: floor)", ("floor",)), ("sqrt, rsqrt, divide", ("sqrt", "rsqrt", "divide")),
          ("library transcendental", ("sine", "cosine", "atan2", "exponential", "tanh", "log")),
          ("clip or select (actuators, signs)", ("maximum", "minimum", "select")))


def kernel_census(hlo: str) -> dict:
    """The fused kernels of the innermost loop body by what they contain (first match of CENSUS, in
    order; 'other' for the rest): what splits a step into many kernels."""
    import re

    comps = dict(re.findall(r"\n%?([\w.\-]+) [^\n]*\{\n(.*?)\n\}", hlo, re.S))
    out: dict = {}
    for body in set(re.findall(r"body=%?([\w.\-]+)", hlo)):
        for callee in re.findall(r"kind=\w+, calls=%?([\w.\-]+)", comps.get(body, "")):
            ops = set(re.findall(r"= \S+ (\w[\w\-]*)\(", comps.get(callee, "")))
            label = next((name for name, marks in CENSUS if ops & set(marks)), "other")
            out[label] = out.get(label, 0) + 1
    return out


def _jaxship_cases():
    cases, info = {}, {}
    for name, (u0, rpm) in SHIPS.items():
        ship = jaxship.load_ship(name)
        args = (ship, ship.initial_state(u=u0, n=rpm), jaxship.Control(jnp.asarray(RUDDER), jnp.asarray(rpm)))
        for save in ("final", "trajectory"):
            f = jax.jit(lambda s, x, c, save=save: jaxship.simulate(s, x, c, DT, STEPS, check=False, backend="fast",
                                                                    save=save))
            compiled = f.lower(*args).compile()
            hlo = compiled.as_text()
            cases[f"{name} {save}"] = (compiled, args)
            info[f"{name} {save}"] = {"kernels_per_step": max(count_loop_kernels(hlo).values(), default=0),
                                      "one_kernel_loop": "xla_cpu_small_call" in hlo,
                                      "kernel_census": kernel_census(hlo)}
    return cases, info


def _numba_cases():
    if not numba_peer.available():
        return {}
    u0, rpm = SHIPS[REFERENCE]
    x0 = np.array([u0, 0, 0, 0, 0, 0, 0, 0, 0, rpm], float)
    controls = np.tile([RUDDER, rpm], (STEPS, 1))
    numba_peer.final_state(x0, controls, DT)            # compile outside the timing
    numba_peer.trajectory(x0, controls, DT)
    return {f"numba {REFERENCE} final": (lambda: numba_peer.final_state(x0, controls, DT), ()),
            f"numba {REFERENCE} trajectory": (lambda: numba_peer.trajectory(x0, controls, DT), ())}


def interleaved(cases: dict, reps: int, seed: int = 0) -> dict:
    """{case: {wall_min_ms, wall_median_ms, cpu_min_ms, cpu_median_ms}}, cases alternating in shuffled order."""
    rng = random.Random(seed)
    wall = {k: [] for k in cases}
    cpu = {k: [] for k in cases}
    for f, a in cases.values():
        jax.block_until_ready(f(*a))
    for _ in range(reps):
        order = list(cases)
        rng.shuffle(order)
        for k in order:
            f, a = cases[k]
            t0, c0 = time.perf_counter(), time.process_time()
            jax.block_until_ready(f(*a))
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    return {k: {"wall_min_ms": 1e3 * min(wall[k]), "wall_median_ms": 1e3 * float(np.median(wall[k])),
                "cpu_min_ms": 1e3 * min(cpu[k]), "cpu_median_ms": 1e3 * float(np.median(cpu[k]))} for k in cases}


def _agreement(cases):
    """Max relative difference of numba's final state from jaxship's (same model, same inputs)."""
    if f"numba {REFERENCE} final" not in cases:
        return None
    f, a = cases[f"{REFERENCE} final"]
    ours = np.array([float(v) for v in f(*a)])
    theirs = cases[f"numba {REFERENCE} final"][0]()
    return float(np.max(np.abs(ours - theirs) / (np.abs(theirs) + 1e-9)))


def ratios(times: dict, key: str = "wall_min_ms") -> dict:
    t = {k: v[key] for k, v in times.items()}
    out = {}
    for save in ("final", "trajectory"):
        peer = t.get(f"numba {REFERENCE} {save}")
        if peer:
            out[f"{REFERENCE} {save} / numba"] = t[f"{REFERENCE} {save}"] / peer
        for name in SHIPS:
            if name != REFERENCE:
                out[f"{name} / {REFERENCE} ({save})"] = t[f"{name} {save}"] / t[f"{REFERENCE} {save}"]
    for name in SHIPS:
        out[f"{name} trajectory / final"] = t[f"{name} trajectory"] / t[f"{name} final"]
    return out


def unroll_cases(name: str = REFERENCE, unrolls=(1, 2, 4, 8)) -> dict:
    """The lever `lax.scan(unroll=k)`: the same stacked RK4 step as simulate's fast backend
    (benchmarks.suite.stacked_step), final state, in a bare scan for each k."""
    from benchmarks.suite import stacked_step

    u0, rpm = SHIPS[name]
    ship = jaxship.load_ship(name)
    v0 = jnp.stack(list(ship.initial_state(u=u0, n=rpm)))
    c = jaxship.Control(jnp.asarray(RUDDER), jnp.asarray(rpm))
    cases = {}
    for k in unrolls:
        def run(s, v, c, k=k):
            _, step = stacked_step(s)
            return jax.lax.scan(lambda x, _: (step(x, c), None), v, None, length=STEPS, unroll=k)[0]
        cases[f"bare scan unroll={k}"] = (jax.jit(run).lower(ship, v0, c).compile(), (ship, v0, c))
    return cases


def _final_case(name):
    u0, rpm = SHIPS[name]
    ship = jaxship.load_ship(name)
    args = (ship, ship.initial_state(u=u0, n=rpm), jaxship.Control(jnp.asarray(RUDDER), jnp.asarray(rpm)))
    jax.clear_caches()   # trace anew: simulate's own jit would reuse a trace made before the patch
    f = jax.jit(lambda s, x, c: jaxship.simulate(s, x, c, DT, STEPS, check=False, backend="fast", save="final"))
    return f.lower(*args).compile(), args


def _chain_sum(terms, start=0.0):
    return sum(terms, start)


class _SelectCond:
    """jax.lax.cond as a select (both branches computed): the GZ table as it was before the branch."""

    def __getattr__(self, name):
        return getattr(jax.lax, name)

    @staticmethod
    def cond(pred, true_fun, false_fun):
        return jnp.where(pred, true_fun(), false_fun())


class _JaxWithSelectCond:
    lax = _SelectCond()

    def __getattr__(self, name):
        return getattr(jax, name)


def variant_cases() -> dict:
    """Each kept change of issue 23 undone alone, final state (the levers' effects, same run)."""
    from jaxship.models import blanke_jensen, mmg, son_nomoto

    cases = {}
    undo = {  # label: (ship, [(object, attribute, replacement)])
        "sr108-mss, hull sums left to right": ("sr108-mss", [(son_nomoto, "pairwise_sum", _chain_sum)]),
        "kvlcc2-bj, hull sums left to right": ("kvlcc2-bj", [(blanke_jensen, "pairwise_sum", _chain_sum)]),
        "kvlcc2-bj, GZ table by select": ("kvlcc2-bj", [(blanke_jensen, "jax", _JaxWithSelectCond())]),
        "kvlcc2-mmg, no fast form": ("kvlcc2-mmg", [(mmg, "FAST", None)]),
    }
    for label, (name, patches) in undo.items():
        saved = [(obj, attr, getattr(obj, attr)) for obj, attr, _ in patches]
        try:
            for obj, attr, new in patches:
                setattr(obj, attr, new)
            cases[label] = _final_case(name)
        finally:
            for obj, attr, old in saved:
                setattr(obj, attr, old)
    jax.clear_caches()
    return cases


def measure(reps: int, with_numba: bool = True) -> dict:
    cases, info = _jaxship_cases()
    if with_numba:
        cases.update(_numba_cases())
    levers = {**unroll_cases(), **variant_cases()}
    times = interleaved({**cases, **levers}, reps)
    lever_times = {k: times.pop(k) for k in levers}
    return {"levers": lever_times, "steps": STEPS, "dt": DT, "reps": reps, "xla_options": xla_options.status(), "cases": times,
            "compiled": info, "ratios_wall_min": ratios(times, "wall_min_ms"), "ratios_cpu_median": ratios(times, "cpu_median_ms"),
            "numba": numba_peer.version() if with_numba and numba_peer.available() else None,
            "numba_max_rel_diff_final": _agreement(cases) if with_numba else None}


def child_without_option(reps: int) -> dict:
    """The jaxship cases in a child process with XLA's default loop threshold (JAXSHIP_XLA_LOOPS=0)."""
    env = dict(os.environ, JAXSHIP_XLA_LOOPS="0", XLA_FLAGS=xla_options.without(os.environ.get("XLA_FLAGS", "")))
    code = ("import json, sys; from benchmarks.single_trial import measure; "
            f"print('JSON' + json.dumps(measure({reps}, with_numba=False)))")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True)
    line = next(ln for ln in run.stdout.splitlines() if ln.startswith("JSON"))
    return json.loads(line[4:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.single_trial", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=25)
    ap.add_argument("--no-child", action="store_true", help="skip the run with XLA's default loop threshold")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    res = {"command": "python -m benchmarks.single_trial" + (f" --reps {args.reps}" if args.reps != 25 else "")
           + (" --no-child" if args.no_child else ""), "environment": environment()}
    res.update(measure(args.reps))
    if not args.no_child:
        res["without_option"] = child_without_option(args.reps)
        res["option_speedup_wall_min"] = {k: res["without_option"]["cases"][k]["wall_min_ms"] / v["wall_min_ms"]
                                         for k, v in res["cases"].items() if k in res["without_option"]["cases"]}
    res["environment"]["load_average_end"] = list(os.getloadavg())
    for k, v in res["cases"].items():
        print(f"  {k:32s} wall min {v['wall_min_ms']:7.2f} ms  cpu median {v['cpu_median_ms']:7.2f} ms")
    for k, v in res["ratios_wall_min"].items():
        print(f"  {k:40s} {v:5.2f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text(json.dumps(res, indent=1))
    tmp.replace(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
