"""The shipped synthetic SR108 logs: readable, small, reproducible bit for bit,
and their noise is what the metadata declares."""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "datasets" / "sr108"
sys.path.insert(0, str(ROOT))

from datasets import generate  # noqa: E402
from identification.trials import read_trial  # noqa: E402


def test_shipped_logs_read_and_are_small():
    files = sorted(DATA.glob("*.csv"))
    assert {f.stem for f in files} == set(generate.TRIALS)
    total = sum(f.stat().st_size + f.with_suffix(".json").stat().st_size for f in files)
    assert total < 1_000_000
    for f in files:
        log = read_trial(f)
        assert log.meta["sample_rate"] == 1.0 and log.rudder_input == "delta_c"
        assert set(log.channels) == set(generate.CHANNELS)


def test_regenerating_reproduces_bytes(tmp_path):
    name = "turning_35_stbd"
    generate.generate(tmp_path, only=[name])
    for ext in (".csv", ".json"):
        assert (tmp_path / f"{name}{ext}").read_bytes() == (DATA / f"{name}{ext}").read_bytes()


def test_noise_matches_declared_sigmas(sr108):
    log = read_trial(DATA / "turning_35_stbd.csv")
    clean = generate.make_log(sr108, "turning_35_stbd", seed=None)
    np.testing.assert_allclose(log.columns["delta_c"], clean.columns["delta_c"], rtol=1e-8, atol=1e-12)
    for ch in generate.CHANNELS:
        noise = log.columns[ch] - clean.columns[ch]
        ratio = np.std(noise) / log.sigma(ch)
        assert 0.85 < ratio < 1.15, (ch, ratio)          # 401 samples: +-7% is 2 sd
        assert abs(np.mean(noise)) < 4 * log.sigma(ch) / np.sqrt(len(noise))
