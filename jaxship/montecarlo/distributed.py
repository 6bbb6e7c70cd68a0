"""Start JAX's distributed runtime for a Monte-Carlo over several processes
(and hosts).

    from jaxship.montecarlo import distributed
    distributed.initialize()                                   # SLURM, Open MPI, ...: auto-detected
    distributed.initialize("10.0.0.1:12355", 4, process_id)    # explicit
    res = mc.run(fn, sampler, n, chunk_size, out_dir="/shared/run1")   # chunks divided among processes

jax.distributed.initialize detects the cluster where JAX knows it (SLURM:
SLURM_JOB_ID, SLURM_PROCID, SLURM_NTASKS, the first node of
SLURM_STEP_NODELIST as coordinator; Open MPI; mpi4py; TPU pods; K8s). On CPU
no cross-process collective is used: each process computes its own chunks
into the shared folder and reads the others' (montecarlo.run), so the
default CPU client is enough (no gloo).
"""

from __future__ import annotations

import jax


def initialize(coordinator=None, num_processes=None, process_id=None, timeout_s=300):
    """jax.distributed.initialize with explicit settings, or auto-detection when
    all three are None. Returns (process_index, process_count). An error says
    what was missing."""
    given = [v is not None for v in (coordinator, num_processes, process_id)]
    if any(given) and not all(given):
        raise ValueError("give all of --coordinator HOST:PORT, --num-processes and --process-id, "
                         "or none of them (cluster auto-detection)")
    if all(given):
        if int(num_processes) < 1:
            raise ValueError(f"--num-processes must be at least 1, got {num_processes}")
        if not 0 <= int(process_id) < int(num_processes):
            raise ValueError(f"--process-id must be in 0 .. {int(num_processes) - 1}, got {process_id}")
        if ":" not in str(coordinator):
            raise ValueError(f"--coordinator must be HOST:PORT, got {coordinator!r}")
        jax.distributed.initialize(coordinator_address=str(coordinator), num_processes=int(num_processes),
                                   process_id=int(process_id), initialization_timeout=int(timeout_s))
    else:
        try:
            jax.distributed.initialize(initialization_timeout=int(timeout_s))
        except (ValueError, RuntimeError) as e:
            raise ValueError(f"no cluster detected for jax.distributed ({e}); run under SLURM (srun) or give "
                             "--coordinator HOST:PORT --num-processes N --process-id I") from None
    return jax.process_index(), jax.process_count()


__all__ = ["initialize"]
