"""The suite runs in float64 (identification and linearisation need it);
tests that cover float32 switch it off locally with `jax.enable_x64(False)`."""

import os
from pathlib import Path

# The suite compiles far more than it runs (a reverse-mode compile of the 4-DOF scan takes
# 10-17 s here, its run milliseconds). XLA's CPU backend at optimisation level 0 compiles
# about a quarter faster (tests/test_backends.py adjoint test, kvlcc2-bj: 52 s -> 39 s); the
# tests compare results within stated tolerances, never bit for bit across compilations, and
# the benchmarks (benchmarks/, outside pytest) keep XLA's default level. Subprocesses inherit it.
if "--xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0").strip()

import jax  # noqa: E402
import pytest  # noqa: E402

import jaxship  # noqa: E402,F401  (first, as a user's script: its XLA loop option needs the backend unstarted)

jax.config.update("jax_enable_x64", True)

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
KVLCC2_DIR = Path(os.environ.get("JAXSHIP_KVLCC2_DIR", SHARED / "datasets" / "kvlcc2_marin"))


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_code():
    """After each test file, drop JAX's compiled executables. XLA's CPU backend maps memory for every
    executable it keeps: measured here, one process grew from about 1,400 to 10,000 memory maps over
    four test files (tests/test_zigzag_reading.py, test_command_levels.py, test_losses_layout.py,
    test_manoeuvres.py), and a CI worker that runs half the suite passes Linux's vm.max_map_count
    (65530), where a compile's mmap fails and XLA segfaults (seen twice in 3 clean-clone runs, in
    different tests, each passing alone). Cleared after each file, the maps fall back to about 700."""
    yield
    import gc

    jax.clear_caches()
    gc.collect()


@pytest.fixture(scope="session")
def sr108():
    import jaxship

    return jaxship.load_ship("sr108")


@pytest.fixture(scope="session")
def sr108_mss():
    import jaxship

    return jaxship.load_ship("sr108-mss")


KVLCC2_SKIP = "KVLCC2 trial data not found"


@pytest.fixture(scope="session")
def kvlcc2_dir():
    if not KVLCC2_DIR.is_dir():
        pytest.skip(f"{KVLCC2_SKIP} at {KVLCC2_DIR} (set JAXSHIP_KVLCC2_DIR); "
                    "download steps: docs/kvlcc2.md, 'Getting the data'")
    return KVLCC2_DIR


def _skip_reason(report):
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2])
    return str(longrepr)


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """Say loudly, at the end of every run (also under xdist), how many real-data
    tests did not run and why: a green run without the MARIN data has not
    checked the KVLCC2 reader or fit."""
    skipped = [r for r in terminalreporter.stats.get("skipped", []) if KVLCC2_SKIP in _skip_reason(r)]
    if not skipped:
        return
    terminalreporter.section("MARIN KVLCC2 real-data tests SKIPPED", sep="=", yellow=True, bold=True)
    terminalreporter.write_line(
        f"{len(skipped)} test(s) skipped: {KVLCC2_SKIP} at {KVLCC2_DIR}. This run did NOT check the KVLCC2 "
        "reader, fit or predictions; set JAXSHIP_KVLCC2_DIR to the folder of the MARIN free-running "
        "zigzag .dat files (SIMMAN 2008) to run them.", yellow=True)
    for r in skipped:
        terminalreporter.write_line(f"  skipped: {r.nodeid}")
