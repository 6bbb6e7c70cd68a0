"""The MARIN KVLCC2 free-running zigzags (SIMMAN 2008) as the KVLCC2 scripts
read them: where the data are, the model-scale particulars, and the logs
prepared for a fit. Shared by datasets.fit_kvlcc2 (Blanke & Jensen),
datasets.fit_kvlcc2_mmg (MMG) and the studies built on them; not a script.

    from datasets import kvlcc2_data
    d = kvlcc2_data.data_dir(None)            # --data, else $JAXSHIP_KVLCC2_DIR, else the default folder
    train = kvlcc2_data.read_logs(d, ["zz_10", "zz_20"])

Data: the folder given, else $JAXSHIP_KVLCC2_DIR, else shared/datasets/
kvlcc2_marin beside the checkout (how to download them: docs/kvlcc2.md,
"Getting the data"); nothing of it is copied into the repository. Files:
MARIN_FREE_KVLCC2_zz_{10,20,-10,-20}_m.dat and model_scale_ship_data.yml.

Preparation of each log (identification.trials.prepare_log, in memory): the
yaw-rate channel minus its offset against d(psi)/dt, the initial state the
mean of the first 1 s, fitted channels CHANNELS with the weights FIT_SIGMAS
(SI): scales of the model error accepted, not noise levels.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

from identification.trials import prepare_log, read_kvlcc2_dat

ROOT = Path(__file__).resolve().parents[1]
DEG_TO_RAD = math.pi / 180.0
DEFAULT_DIR = ROOT.parent / "shared" / "datasets" / "kvlcc2_marin"
ZIGZAGS = {"zz_10": "MARIN_FREE_KVLCC2_zz_10_m.dat", "zz_20": "MARIN_FREE_KVLCC2_zz_20_m.dat",
           "zz_-10": "MARIN_FREE_KVLCC2_zz_-10_m.dat", "zz_-20": "MARIN_FREE_KVLCC2_zz_-20_m.dat"}
TRAIN = (ZIGZAGS["zz_10"], ZIGZAGS["zz_20"])
PREDICT = (ZIGZAGS["zz_-10"], ZIGZAGS["zz_-20"])
YML = "model_scale_ship_data.yml"
CHANNELS = ("psi", "r", "phi", "p", "u", "v")
# weights of the fitted channels (SI): scales of the model error we accept, not noise
FIT_SIGMAS = {"psi": 0.5 * DEG_TO_RAD, "r": 0.01 * DEG_TO_RAD, "phi": 0.03 * DEG_TO_RAD, "p": 0.01 * DEG_TO_RAD, "u": 0.05, "v": 0.05}
# Model-scale particulars (model_scale_ship_data.yml); read from the file, these are the keys used.
YML_KEYS = ("L", "B", "T", "CB", "rho", "x_G", "m", "I_z", "volume", "scale_factor", "x_r", "A_R", "H_R")


def data_dir(given=None) -> Path:
    """The data folder (given, else $JAXSHIP_KVLCC2_DIR, else DEFAULT_DIR); exits naming what is missing."""
    d = Path(given or os.environ.get("JAXSHIP_KVLCC2_DIR") or DEFAULT_DIR)
    if not d.is_dir():
        sys.exit(f"KVLCC2 data folder {d} not found. It holds the MARIN SIMMAN 2008 zigzags "
                 "(MARIN_FREE_KVLCC2_zz_*_m.dat and model_scale_ship_data.yml); pass --data DIR or set "
                 "JAXSHIP_KVLCC2_DIR.")
    for f in TRAIN + PREDICT + (YML,):
        if not (d / f).is_file():
            sys.exit(f"KVLCC2 data: {d / f} is missing")
    return d


def read_yml(path) -> dict:
    """The flat 'key: number  # comment' yml (no yaml dependency)."""
    out = {}
    for line in Path(path).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if ":" in line:
            k, v = (s.strip() for s in line.split(":", 1))
            try:
                out[k] = float(v)
            except ValueError:
                pass
    missing = [k for k in YML_KEYS if k not in out]
    if missing:
        sys.exit(f"{path}: missing keys {missing}")
    return out


def prepared(path):
    """One MARIN .dat file read and prepared for a fit (the module docstring's preparation)."""
    return prepare_log(read_kvlcc2_dat(path), channels=CHANNELS, sigmas=FIT_SIGMAS, remove_offsets=("r",),
                       average_initial_s=1.0)


def read_logs(d, keys):
    """The prepared logs of the zigzags named by ZIGZAGS keys ("zz_10", ...) in folder d."""
    return [prepared(Path(d) / ZIGZAGS[k]) for k in keys]
