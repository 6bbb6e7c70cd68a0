"""jaxship benchmarks, one process, one run:  python -m benchmarks [--quick]

Measures (see docs/benchmarks.md for the table this writes):
  * ship-steps/s of the one rollout, jaxship.simulate(..., save="final", backend="fast"),
    for batch sizes 1 .. 10^5, float32 and float64, on 1 and on all local CPU devices
    (--devices, default 2, forced with XLA_FLAGS=--xla_force_host_platform_device_count
    before jax starts), for Son & Nomoto (sr108-mss) and, beside it at the same B, dtype
    and devices, Blanke & Jensen (kvlcc2-bj), with their ratio;
  * the readable backend (simulate(..., backend="readable"), a jax.vmap of one ship) at B = 10^4;
  * single-trial latency (600 s, 6000 RK4 steps) after compilation, and compile times;
  * gradient of a trajectory loss (adjoint='checkpoint' and 'parallel') and residual jacobian (64
    coefficients), relative to the forward rollout;
  * Monte-Carlo samples/s, and peak resident memory of a 10^6-sample run of final states (child process);
  * XLA cost analysis of one step, and a float64 matmul for the machine's flop rate;
  * the standard SR108 fit time (benchmarks/fit_timing.py: read from its JSON, rerun with --with-fit);
  * baselines on the same model and inputs: NumPy per-step (tests/mss_container.py, the MSS
    container.m transcription), NumPy vectorised over the batch (benchmarks/numpy_batch.py),
    scipy solve_ivp.
Every figure is a median of repeated runs, with min/max and quartiles.
Writes benchmarks/results/benchmarks.json and docs/benchmarks.md.
"""

import argparse
import os
import sys


def parse(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer sizes and repeats (a few minutes)")
    ap.add_argument("--devices", type=int, default=2, help="host CPU devices to create (default 2)")
    ap.add_argument("--out", default=None, help="JSON path (default benchmarks/results/benchmarks.json)")
    ap.add_argument("--with-fit", action="store_true", help="rerun benchmarks/fit_timing.py (about 5 min)")
    ap.add_argument("--only", default=None, help="comma list of sections to run (for debugging)")
    return ap.parse_args(argv)


ARGS = parse()
os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") +
                           f" --xla_force_host_platform_device_count={ARGS.devices}").strip()

from benchmarks import suite  # noqa: E402  (imports jax, after XLA_FLAGS)

sys.exit(suite.main(ARGS))
