"""CRLB and minimal priors of the MMG structure on the MARIN zigzags (zz_10, zz_20), at the start
of datasets.fit_kvlcc2_mmg, and the sensitivity of kvlcc2-mmg's 35 deg turn to the parameter
choices where the published sources disagree. Writes docs/img/kvlcc2_mmg_identifiability.json.

    python -m datasets.kvlcc2_mmg_identifiability [--data DIR]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

if __name__ == "__main__" and not __package__:   # run as a file: the imports need the repository root
    raise SystemExit("run it from the repository root as a module: python -m datasets.kvlcc2_mmg_identifiability")

import numpy as np

import identification  # noqa: F401  (float64)
from datasets import fit_kvlcc2_mmg as F, kvlcc2_data
from identification import losses, uncertainty, validation
from jaxship import models

OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "kvlcc2_mmg_identifiability.json"
# the choices where the published sources disagree (S1-S3: docs/kvlcc2.md), as parameter overrides
ALTERNATIVES = (("as filed", {}), ("x_P -0.69 (S1)", {"x_P": -0.69}), ("k_2 -0.1359 (S2,S3)", {"k_2": -0.1359}),
                ("x_G 0.25 m model (S1)", {"x_G": 0.25 * 45.7}))
TURN_KEYS = ("advance_L", "tactical_diameter_L", "steady_diameter_L", "speed_loss_frac")


def identifiability(d) -> dict:
    """CRLB (relative) and minimal priors on the model's default free set, less its redundant terms."""
    train = F.read_logs(d, ["zz_10", "zz_20"])
    pub, start, info = F.start_ship(d, train)
    free = models.default_free(start)
    redundant = models.redundant_terms(start, free)
    free = [n for n in free if n not in redundant]
    t0 = time.perf_counter()
    oe = losses.OutputError(start, train, free=free, dt=0.5)
    z0 = oe.z0()
    rel = uncertainty.crlb(oe, z0)
    weak = uncertainty.minimal_priors(oe, z0, 0.3, 0.1)
    return {"default_free": free, "redundant_fixed": redundant, "crlb_rel": {n: float(r) for n, r in zip(free, rel)},
            "minimal_priors": weak, "crlb_s": time.perf_counter() - t0}, pub


def turning_sensitivity(d, pub) -> dict:
    """kvlcc2-mmg's starboard 35 deg turn (91.6 rpm) under each alternative, and MARIN's propeller."""
    out = {}
    for label, over in ALTERNATIVES + (("D_P 0.204 m + MARIN K_T", F.marin_propeller(d)[0]),):
        ship = pub.replace(**{k: np.float64(v) for k, v in over.items()})
        tp = F.turning_predictions(ship, 91.6, 0.0)
        out[label] = {"speed_m_s": tp["approach_speed_m_s"], **{k: round(tp["starboard"][k], 4) for k in TURN_KEYS}}
        print(label, out[label])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=None, help="folder of the MARIN files (default: $JAXSHIP_KVLCC2_DIR)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    d = kvlcc2_data.data_dir(args.data)
    out, pub = identifiability(d)
    print(json.dumps(out, indent=1))
    out["sensitivity_turning_stbd"] = turning_sensitivity(d, pub)
    validation.write_json(out, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
