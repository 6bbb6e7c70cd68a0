"""The shipped synthetic SR108 logs: readable, small, reproducible (within a stated tolerance:
XLA differs in the last bits between CPUs), formatted byte for byte,
and their noise is what the metadata declares."""

import json
from pathlib import Path

import numpy as np
import pytest

from datasets import generate     # a module of the repository (python -m datasets.generate), no path set-up
from identification.trials import read_trial, write_trial

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "datasets" / "sr108"


def test_shipped_logs_read_and_are_small():
    files = sorted(DATA.glob("*.csv"))
    assert {f.stem for f in files} == set(generate.TRIALS)
    total = sum(f.stat().st_size + f.with_suffix(".json").stat().st_size for f in files)
    assert total < 1_000_000
    for f in files:
        log = read_trial(f)
        assert log.meta["sample_rate"] == 1.0 and log.rudder_input == "delta_c"
        assert set(log.channels) == set(generate.CHANNELS)


# XLA's floating point differs in the last bits between CPUs (vector width, FMA):
# on an AMD EPYC host 1658 of 5213 cells of this log differed in the last digit,
# at most 1.8e-12 relative. So the regenerated values are held to the shipped ones
# within a stated tolerance, and the byte check is kept only for the formatting of
# values already given (the writer applied to the shipped log itself).
REGEN_RTOL = 1e-9         # 500x the largest cross-CPU difference seen; a changed generator moves values by >1e-6


def _assert_close_tree(new, old, where):
    if isinstance(old, dict):
        assert isinstance(new, dict) and set(new) == set(old), (where, sorted(set(new) ^ set(old)))
        for k in old:
            _assert_close_tree(new[k], old[k], f"{where}.{k}")
    elif isinstance(old, float) or isinstance(new, float):
        np.testing.assert_allclose(new, old, rtol=REGEN_RTOL, atol=1e-15, err_msg=where)
    else:
        assert new == old, (where, new, old)


def test_regenerating_reproduces_the_shipped_log_within_tolerance(tmp_path):
    name = "turning_35_stbd"
    generate.generate(tmp_path, only=[name])
    new, old = read_trial(tmp_path / f"{name}.csv"), read_trial(DATA / f"{name}.csv")
    assert list(new.columns) == list(old.columns)
    np.testing.assert_allclose(new.t, old.t, rtol=0, atol=1e-12)
    for ch in old.columns:
        col_old = np.asarray(old.columns[ch], dtype=float)
        scale = max(float(np.max(np.abs(col_old))), 1e-300)
        np.testing.assert_allclose(new.columns[ch], col_old, rtol=REGEN_RTOL, atol=REGEN_RTOL * scale, err_msg=ch)
    meta_new = json.loads((tmp_path / f"{name}.json").read_text())
    meta_old = json.loads((DATA / f"{name}.json").read_text())
    _assert_close_tree(meta_new, meta_old, name)


def test_writer_reproduces_the_shipped_files_byte_for_byte(tmp_path):
    """Formatting only: the values are the shipped ones, so no host arithmetic is compared."""
    for f in sorted(DATA.glob("*.csv")):
        out = write_trial(read_trial(f), tmp_path / f.name)
        assert out.read_bytes() == f.read_bytes(), f.name
        assert out.with_suffix(".json").read_bytes() == f.with_suffix(".json").read_bytes(), f.name


def test_tolerance_check_catches_a_changed_generator(tmp_path, monkeypatch):
    """The tolerance is tight enough to see a real change (a 1e-6 change of one sigma)."""
    name = "turning_35_stbd"
    sig = dict(generate.SIGMAS)
    sig["u"] *= 1 + 1e-6
    monkeypatch.setattr(generate, "SIGMAS", sig)
    generate.generate(tmp_path, only=[name])
    new, old = read_trial(tmp_path / f"{name}.csv"), read_trial(DATA / f"{name}.csv")
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(new.columns["u"], old.columns["u"], rtol=REGEN_RTOL,
                                   atol=REGEN_RTOL * float(np.max(np.abs(old.columns["u"]))))


def test_noise_matches_declared_sigmas(sr108):
    log = read_trial(DATA / "turning_35_stbd.csv")
    clean = generate.make_log(sr108, "turning_35_stbd", seed=None)
    np.testing.assert_allclose(log.columns["delta_c"], clean.columns["delta_c"], rtol=1e-8, atol=1e-12)
    for ch in generate.CHANNELS:
        noise = log.columns[ch] - clean.columns[ch]
        ratio = np.std(noise) / log.sigma(ch)
        assert 0.85 < ratio < 1.15, (ch, ratio)          # 401 samples: +-7% is 2 sd
        assert abs(np.mean(noise)) < 4 * log.sigma(ch) / np.sqrt(len(noise))


# --- the scripts as modules (issue 21: python -m datasets.NAME, no path set-up, one PRBS generator) -----

SCRIPTS = sorted(p.stem for p in (ROOT / "datasets").glob("*.py") if p.stem != "__init__")


@pytest.mark.parametrize("name", SCRIPTS)
def test_dataset_scripts_are_modules_without_path_hacks(name):
    import importlib

    source = (ROOT / "datasets" / f"{name}.py").read_text()
    assert "sys.path" not in source and "spec_from_file_location" not in source, name
    module = importlib.import_module(f"datasets.{name}")      # importing runs nothing (no data needed)
    assert module.__doc__ and (name == "kvlcc2_data" or callable(getattr(module, "main", None))), name


def test_running_a_script_as_a_file_says_how_to_run_it():
    import subprocess
    import sys

    got = subprocess.run([sys.executable, str(ROOT / "datasets" / "generate.py")], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    assert got.returncode == 1 and "python -m datasets.generate" in got.stderr, got.stderr


def test_one_prbs_generator_behind_the_shipped_log_and_the_acceptance_logs():
    import math

    from identification import acceptance, synthetic

    for path in (ROOT / "datasets" / "generate.py", ROOT / "identification" / "acceptance.py"):
        assert "default_rng" not in path.read_text(), path        # the sequence comes from synthetic.prbs_switches
    # the shipped prbs_15 log's switches: its rudder command changes exactly there
    log = read_trial(DATA / "prbs_15.csv")
    switches = synthetic.prbs_switches(15 * generate.DEG_TO_RAD, 600.0, generate.SEEDS["prbs_15"], generate.EXECUTE)
    times = np.array([t for t, _ in switches])
    changed = log.t[1:][np.diff(log.columns["delta_c"]) != 0]
    # commands are held at the 1 Hz log rate: each switch appears at the first sample at or after it
    np.testing.assert_array_equal(changed, np.ceil(times - 1e-6))     # the first at execute, 10 s
    levels = np.array([v for _, v in switches])
    np.testing.assert_array_equal(np.unique(log.columns["delta_c"]), np.unique(np.r_[0.0, levels]))
    # the acceptance logs' schedule: the same generator, amplitude in deg, switches off the 2 Hz grid
    sched = acceptance.prbs(25, 400, 3)
    assert sched["switches"][0] == (0.0, 0.0) and sched["switches"][1][0] == 5.37
    assert all(abs(v) <= 25 * math.pi / 180 for _, v in sched["switches"])
    assert sched["switches"][1:] == [(t, v * synthetic.DEG_TO_RAD) for t, v in synthetic.prbs_switches(25, 400, 3, 5.37,
                                                                                                 (8.0, 30.0), 0.13)]
