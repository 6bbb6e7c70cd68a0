"""jaxship.fast at an older git revision against the working tree, same process, same inputs:

    python -m benchmarks.compare_revisions 9f75d6c

B = 10^4 final-state throughput (float64/float32, 1 and 2 host devices) and one
600 s trial at B = 1 (final_state and simulate). The old fast.py is read with
`git show REV:jaxship/fast.py` into a temporary module; it must import against
the current jaxship (the core modules it uses have not changed).
"""

import os
import subprocess
import sys
import tempfile

os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip()

import importlib.util  # noqa: E402
from pathlib import Path  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

jax.config.update("jax_enable_x64", True)

import jaxship  # noqa: E402
from jaxship import fast  # noqa: E402
from benchmarks.suite import batch_inputs, measure, place  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def load_revision(rev):
    src = subprocess.run(["git", "show", f"{rev}:jaxship/fast.py"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    path = Path(tempfile.mkdtemp()) / "fast_old.py"
    path.write_text(src)
    spec = importlib.util.spec_from_file_location("fast_old", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def final_fn(mod, steps, ndev):
    if ndev == 1:
        return jax.jit(lambda s, x, c: mod.final_state(s, x, c, 0.1, steps))
    P = jax.sharding.PartitionSpec
    mesh = jax.sharding.Mesh(np.array(jax.local_devices()[:ndev]), ("batch",))
    return jax.jit(jax.shard_map(lambda s, x, c: mod.final_state(s, x, c, 0.1, steps), mesh=mesh,
                                 in_specs=(P(), P("batch"), P("batch")), out_specs=P("batch"), check_vma=False))


def main(rev):
    old = load_revision(rev)
    ship = jaxship.load_ship("sr108-mss")
    print(f"load average {os.getloadavg()}", flush=True)
    for dn in ("float64", "float32"):
        with jax.enable_x64(dn == "float64"):
            for ndev in (1, 2):
                for name, mod in ((rev, old), ("working tree", fast)):
                    B, steps = 10_000, 100
                    x0, c = batch_inputs(B, jnp.dtype(dn))
                    x0, c = place(x0, ndev), place(c, ndev)
                    f = final_fn(mod, steps, ndev)
                    jax.block_until_ready(f(ship, x0, c))
                    st = measure(f, 7, setup=lambda: (ship, x0, c))
                    print(f"{dn} {ndev} dev B=10^4 {name:>12}: {B * steps / st['median'] / 1e6:6.2f} M ship-steps/s "
                          f"[{B * steps / st['max'] / 1e6:.2f}-{B * steps / st['min'] / 1e6:.2f}]", flush=True)
    x0 = ship.initial_state(u=8.0, n=80.0)
    c = jaxship.Control(jnp.asarray(np.radians(10.0)), jnp.asarray(80.0))
    for what in ("final_state", "simulate"):
        for name, mod in ((rev, old), ("working tree", fast)):
            f = jax.jit(lambda s, x, c: getattr(mod, what)(s, x, c, 0.1, 6000))
            jax.block_until_ready(f(ship, x0, c))
            st = measure(f, 9, setup=lambda: (ship, x0, c))
            print(f"B=1 6000 steps {what:>11} {name:>12}: {st['median'] * 1e3:6.2f} ms", flush=True)
    print(f"load average {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "9f75d6c")
