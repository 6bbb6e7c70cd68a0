"""CLI start-up: wall time of repeated `jaxship` commands with a warm compilation cache.

    python -m benchmarks.cli_startup [--repeats 5] [--out benchmarks/results/cli_startup.json]

(benchmarks/render.py puts that JSON's table into docs/benchmarks.md.)

Each command runs once into a fresh cache folder (the cold run: it compiles and
fills the cache), then --repeats more times (warm: every compilation is read back
from the cache). Baselines measured in the same run, the same way: `python -c pass`
(the interpreter) and `python -c "import jax"` (the floor that no jaxship command
can go below). Reported: the median and the minimum warm wall time, their ratios to the import-jax
floor's median and minimum (the warm runs go round robin over the commands), and the cold time. The issue's target is a warm `manoeuvre sr108 turning`
of at most 2 s on 2 cores; a loaded machine inflates every figure alike, so read
the load average printed with them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

COMMANDS = [
    ["manoeuvre", "sr108", "turning"],
    ["manoeuvre", "sr108", "zigzag"],
    ["simulate", "sr108"],
    ["linearize", "sr108"],
    ["manoeuvre", "sr108", "imo"],
    ["manoeuvre", "kvlcc2-mmg", "turning"],
]


def _wall(argv, env):
    t = time.perf_counter()
    done = subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed ({done.returncode}): {done.stderr[-500:]}")
    return wall


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks.cli_startup", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5, help="warm runs per command (default 5)")
    ap.add_argument("--out", help="also write the figures to this JSON file")
    args = ap.parse_args(argv)
    py = sys.executable
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if not k.startswith("JAXSHIP_")}
        env["JAXSHIP_CACHE_DIR"] = os.path.join(tmp, "cache")
        base = {"python -c pass": [py, "-c", "pass"], "python -c 'import jax'": [py, "-c", "import jax"]}
        argvs = dict(base)
        for name, cmd in base.items():
            _wall(cmd, env)
            rows[name] = {"warm_s": []}
        for cmd in COMMANDS:
            name = "jaxship " + " ".join(cmd)
            argvs[name] = [py, "-m", "jaxship.cli"] + cmd
            rows[name] = {"cold_s": _wall(argvs[name], env), "warm_s": []}
        # warm runs round robin, so that a change of load reaches every command alike
        for _ in range(args.repeats):
            for name, full in argvs.items():
                rows[name]["warm_s"].append(_wall(full, env))
    floor = statistics.median(rows["python -c 'import jax'"]["warm_s"])
    floor_min = min(rows["python -c 'import jax'"]["warm_s"])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average (1 min) {load:.2f}; {args.repeats} warm runs each, round robin; median [min-max] wall; "
          f"ratios of medians, and of minima")
    for name, r in rows.items():
        r["median_s"] = statistics.median(r["warm_s"])
        r["ratio_to_import_jax"] = r["median_s"] / floor
        r["min_s"] = min(r["warm_s"])
        r["min_ratio_to_import_jax"] = r["min_s"] / floor_min
        cold = f"   cold {r['cold_s']:.2f} s" if "cold_s" in r else ""
        print(f"  {name:42s} {r['median_s']:5.2f} s [{min(r['warm_s']):.2f}-{max(r['warm_s']):.2f}]"
              f"  {r['ratio_to_import_jax']:4.2f}x  (min {r['min_ratio_to_import_jax']:4.2f}x) import jax{cold}")
    if args.out:
        from jaxship import atomic

        atomic.write_json(args.out, {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                                     "load_average": load, "repeats": args.repeats, "rows": rows})
    return 0


if __name__ == "__main__":
    sys.exit(main())
