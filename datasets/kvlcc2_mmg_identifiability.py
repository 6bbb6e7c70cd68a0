"""CRLB and minimal priors of the MMG structure on the MARIN zigzags (zz_10, zz_20), at the start
of datasets/fit_kvlcc2_mmg.py, and the sensitivity of kvlcc2-mmg's 35 deg turn to the parameter
choices where the published sources disagree. Writes docs/img/kvlcc2_mmg_identifiability.json.

    .venv/bin/python datasets/kvlcc2_mmg_identifiability.py
"""
import json, sys, time
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import identification  # noqa: F401  (float64)
import numpy as np
from datasets import fit_kvlcc2_mmg as F
from identification import losses, uncertainty
import jaxship
from jaxship import models
d=F.bj.data_dir(None)
train=F.read_logs(d,["zz_10","zz_20"])
pub,start,info=F.start_ship(d,train)
out={}
# CRLB and minimal priors on the model's default free set (IDENTIFICATION hints)
free=models.default_free(start)
red=models.redundant_terms(start, free)
free=[n for n in free if n not in red]
t0=time.perf_counter()
oe=losses.OutputError(start, train, free=free, dt=0.5)
z0=oe.z0()
rel=uncertainty.crlb(oe, z0)
weak=uncertainty.minimal_priors(oe, z0, 0.3, 0.1)
out["default_free"]=free; out["redundant_fixed"]=red
out["crlb_rel"]={n: float(r) for n,r in zip(free, rel)}
out["minimal_priors"]=weak; out["crlb_s"]=time.perf_counter()-t0
print(json.dumps(out, indent=1))
# sensitivity of kvlcc2-mmg's predictions to the choices where sources disagree
sens={}
for label, over in (("as filed", {}), ("x_P -0.69 (S1)", {"x_P": -0.69}), ("k_2 -0.1359 (S2,S3)", {"k_2": -0.1359}),
                    ("x_G 0.25 m model (S1)", {"x_G": 0.25*45.7}), ("D_P 0.204 m + MARIN K_T", F.marin_propeller(d)[0])):
    sh=pub.replace(**{k: np.float64(v) for k,v in over.items()})
    tp=F.turning_predictions(sh, 91.6, 0.0)
    sens[label]={"speed_m_s": tp["approach_speed_m_s"], **{f"{k}": round(tp["starboard"][k],4) for k in ("advance_L","tactical_diameter_L","steady_diameter_L","speed_loss_frac")}}
    print(label, sens[label])
out["sensitivity_turning_stbd"]=sens
from identification import validation
validation.write_json(out, Path(__file__).resolve().parents[1] / "docs" / "img" / "kvlcc2_mmg_identifiability.json")
