"""The suite runs in float64 (identification and linearisation need it);
tests that cover float32 switch it off locally with `jax.enable_x64(False)`."""

import os
from pathlib import Path

import jax
import pytest

jax.config.update("jax_enable_x64", True)

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
KVLCC2_DIR = Path(os.environ.get("JAXSHIP_KVLCC2_DIR", SHARED / "datasets" / "kvlcc2_marin"))


@pytest.fixture(scope="session")
def sr108():
    import jaxship

    return jaxship.load_ship("sr108")


@pytest.fixture(scope="session")
def sr108_mss():
    import jaxship

    return jaxship.load_ship("sr108-mss")


@pytest.fixture(scope="session")
def kvlcc2_dir():
    if not KVLCC2_DIR.is_dir():
        pytest.skip(f"KVLCC2 trial data not found at {KVLCC2_DIR} (set JAXSHIP_KVLCC2_DIR); "
                    "the real-data tests need ../shared/datasets/kvlcc2_marin")
    return KVLCC2_DIR
