"""Two processes on jax.distributed (127.0.0.1) give, bit for bit, what one
process gives: the CSV's bytes and every chunk file's arrays."""

import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["montecarlo", "sr108", "--n", "40", "--chunk", "10", "--perturb", "N_r=gauss:0.1", "--perturb",
        "Y_v=uniform:0.2", "--u0-sd", "0.3", "--duration", "20", "--dt", "0.5", "--seed", "5"]


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(cache):
    # One local device per process, as the one-process run has. A compilation cache shared by the four
    # processes: the executable is the same either way (one machine, one XLA), the test is about which
    # process computes which chunk and how they are merged; it saves three compilations.
    env = dict(os.environ, JAX_PLATFORMS="cpu", PYTHONPATH=str(ROOT), JAX_COMPILATION_CACHE_DIR=str(cache),
               JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0", JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="0")
    env.pop("XLA_FLAGS", None)
    return env


def _cmd(extra):
    return [sys.executable, "-m", "jaxship.cli", *ARGS, *extra]


@pytest.mark.slow
def test_two_processes_give_the_bytes_of_one(tmp_path):
    one = subprocess.run(_cmd(["--out-dir", str(tmp_path / "one"), "--out", str(tmp_path / "one.csv")]),
                         capture_output=True, text=True, timeout=300, env=_env(tmp_path / "xla_cache"), cwd=ROOT)
    assert one.returncode == 0, one.stderr[-2000:]
    port = _free_port()
    shared = tmp_path / "shared"
    procs = [subprocess.Popen(_cmd(["--out-dir", str(shared), "--out", str(tmp_path / "two.csv"),
                                    "--coordinator", f"127.0.0.1:{port}", "--num-processes", "2",
                                    "--process-id", str(i)]),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(tmp_path / "xla_cache"), cwd=ROOT)
             for i in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err[-2000:]
    # each process computed its own half of the chunks: 0 and 2, 1 and 3
    assert "(2 of 4 chunks computed now)" in outs[0][0] and "(2 of 4 chunks computed now)" in outs[1][0]
    assert (tmp_path / "two.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()
    for c in range(4):
        name = f"chunk_{c:06d}.npz"
        with np.load(tmp_path / "one" / name) as a, np.load(shared / name) as b:
            assert sorted(a.files) == sorted(b.files)
            for k in a.files:
                assert a[k].tobytes() == b[k].tobytes(), (name, k)
    # a rerun of one process on the two-process folder resumes from it: nothing to compute
    again = subprocess.run(_cmd(["--out-dir", str(shared), "--out", str(tmp_path / "again.csv")]),
                           capture_output=True, text=True, timeout=300, env=_env(tmp_path / "xla_cache"), cwd=ROOT)
    assert again.returncode == 0 and "(0 of 4 chunks computed now)" in again.stdout, again.stderr[-2000:]
    assert (tmp_path / "again.csv").read_bytes() == (tmp_path / "one.csv").read_bytes()


def test_several_processes_need_a_shared_folder_and_all_three_settings(capsys):
    from jaxship import cli

    rc = cli.main(ARGS + ["--coordinator", "127.0.0.1:1", "--num-processes", "2", "--process-id", "0"])
    assert rc == 2 and "need --out-dir" in capsys.readouterr().err
    rc = cli.main(ARGS + ["--coordinator", "127.0.0.1:1", "--out-dir", "x"])
    assert rc == 2 and "give all of --coordinator" in capsys.readouterr().err
    rc = cli.main(ARGS + ["--coordinator", "127.0.0.1:1", "--num-processes", "2", "--process-id", "2",
                          "--out-dir", "x"])
    assert rc == 2 and "--process-id must be in 0 .. 1" in capsys.readouterr().err
