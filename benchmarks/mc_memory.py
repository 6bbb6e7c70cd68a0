"""Peak resident memory of a Monte-Carlo run of final states (jaxship.montecarlo on
jaxship.simulate(save="final"), the one rollout), in its own process
(so the figure is this run's, not the benchmark's):

    python -m benchmarks.mc_memory --n 1000000 --steps 100 --chunk 50000 --devices 2

Prints one JSON line: n, steps, wall_s, samples_per_s, peak RSS (GiB, VmHWM
of /proc/self/status: this process's high-water mark; getrusage's ru_maxrss
would carry over the parent's across exec on Linux), and the size of the
result arrays.
"""

import argparse
import json
import os
import resource
import sys
import time

ap = argparse.ArgumentParser()
ap.add_argument("--n", type=int, default=1_000_000)
ap.add_argument("--steps", type=int, default=100)
ap.add_argument("--chunk", type=int, default=50_000)
ap.add_argument("--devices", type=int, default=2)
args = ap.parse_args()
if "xla_force_host_platform_device_count" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                               f" --xla_force_host_platform_device_count={args.devices}").strip()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import math  # noqa: E402

import jaxship  # noqa: E402
from jaxship import montecarlo as mc  # noqa: E402

ship = jaxship.load_ship("sr108-mss")
sampler = mc.Sampler(ship, ship.initial_state(u=8.0, n=80.0),
                     params={"N_r": mc.Gaussian(0.1), "Y_v": mc.Gaussian(0.1), "A_R": mc.Uniform(0.1)},
                     state={"u": mc.Gaussian(0.2, relative=False)}, seed=0)
fn = mc.final_state_metric(jaxship.Control(math.radians(10.0), 80.0), dt=0.1, steps=args.steps)


def high_water_gib():
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 2**20  # kB -> GiB
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


rss0 = high_water_gib()
t0 = time.perf_counter()
res = mc.run(fn, sampler, n=args.n, chunk_size=args.chunk)
wall = time.perf_counter() - t0
peak = high_water_gib()
nbytes = sum(a.nbytes for a in jax.tree.leaves(res.outputs)) + sum(a.nbytes for a in res.samples.values())
print(json.dumps({"n": args.n, "steps": args.steps, "chunk": args.chunk, "devices": len(jax.local_devices()),
                  "wall_s_incl_compile": wall, "samples_per_s": args.n / wall, "peak_rss_gib": peak,
                  "rss_after_import_gib": rss0, "result_arrays_gib": nbytes / 2**30,
                  "finite": bool(all(bool(jax.numpy.isfinite(a).all()) for a in jax.tree.leaves(res.outputs)))}))
sys.stdout.flush()
