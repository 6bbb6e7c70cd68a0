"""numba as a peer for the single-trial benchmark (issue 23): the MSS container.m transcription of
tests/mss_container.py compiled with numba.njit as it stands (no second copy of the equations),
stepped by RK4 in a compiled loop, for one ship: the final state, and the whole trajectory into a
preallocated array. Optional: `pip install -e ".[bench]"` installs numba; without it, `available()`
is False and the suite leaves the peer out.

    final_state(x0, controls, dt)  ->  x after len(controls) steps     x0 (10,), controls (steps, 2)
    trajectory(x0, controls, dt)   ->  (steps + 1, 10) states
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
_COMPILED: dict = {}


def available() -> bool:
    return importlib.util.find_spec("numba") is not None and (ROOT / "tests" / "mss_container.py").exists()


def _compiled():
    if _COMPILED:
        return _COMPILED
    import numba

    spec = importlib.util.spec_from_file_location("mss_container_numba", ROOT / "tests" / "mss_container.py")
    mss = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mss)
    container = numba.njit(cache=False)(mss.container)

    @numba.njit(cache=False)
    def rk4(x, ui, h):
        k1 = container(x, ui)
        k2 = container(x + h / 2 * k1, ui)
        k3 = container(x + h / 2 * k2, ui)
        k4 = container(x + h * k3, ui)
        return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    @numba.njit(cache=False)
    def final_state(x0, controls, h):
        x = x0.copy()
        for k in range(controls.shape[0]):
            x = rk4(x, controls[k], h)
        return x

    @numba.njit(cache=False)
    def trajectory(x0, controls, h):
        out = np.empty((controls.shape[0] + 1, x0.shape[0]))
        out[0] = x0
        for k in range(controls.shape[0]):
            out[k + 1] = rk4(out[k], controls[k], h)
        return out

    _COMPILED.update(final_state=final_state, trajectory=trajectory, version=numba.__version__)
    return _COMPILED


def final_state(x0: np.ndarray, controls: np.ndarray, dt: float) -> np.ndarray:
    return _compiled()["final_state"](np.asarray(x0, float), np.asarray(controls, float), float(dt))


def trajectory(x0: np.ndarray, controls: np.ndarray, dt: float) -> np.ndarray:
    return _compiled()["trajectory"](np.asarray(x0, float), np.asarray(controls, float), float(dt))


def version() -> str:
    return _compiled()["version"]
