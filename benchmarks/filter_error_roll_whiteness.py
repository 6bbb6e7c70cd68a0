"""Why the roll innovations of Son & Nomoto (sr108) are not white in the
filter-error study with roll measured (benchmarks/filter_error_study.py
--channels psi,r,u,phi): one log (seed 0, 150 s) generated in calm water, in
wind only, in waves only and in both, fitted by filter error with the study's
settings (disturbance states u, v, r, p, a wave state on r, starts 3 and 8 s);
per case the roll innovations' calibrated Ljung-Box p, their autocorrelation
at lags 1-8 s and the period of their periodogram's peak.

    python -m benchmarks.filter_error_roll_whiteness [--family sn] [--seed 0]
        # -> benchmarks/results/filter_error_roll_whiteness_FAMILY.json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

import identification  # noqa: F401  (float64)
import jaxship
from benchmarks import filter_error_study as st
from identification import adequacy
from identification.filter_error import FilterError, fit_wave_starts
from identification.losses import OutputError
from jaxship import atomic

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", default="sn", choices=sorted(st.FAMILIES))
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    name, free, given = st.FAMILIES[args.family]
    truth = jaxship.load_ship(name)
    point = st.approach(truth, given)
    st.SIGMAS = {c: {**st.SIGMAS, **st.MORE_SIGMAS}[c] for c in ("psi", "r", "u", "phi")}
    wind, sea = st.WIND, st.SEA
    out = {"command": "python -m benchmarks.filter_error_roll_whiteness " + " ".join(argv or sys.argv[1:]),
           "ship": name, "seed": args.seed, "cases": {}}
    for label, w, s in (("calm", None, None), ("wind only", wind, None), ("waves only", None, sea),
                        ("wind and waves", wind, sea)):
        st.WIND, st.SEA = w, s
        lg = st.generate(truth, args.seed, 150.0, point)
        oe = OutputError(truth, [lg], free=list(free), dt=st.FIT_DT)
        prob = FilterError(oe, linearisation="continuous", disturbance=("u", "v", "r", "p"), waves=("r",),
                           wave_period=5.0)
        res = fit_wave_starts(prob, (3.0, 8.0), max_iter=80, progress=False)
        ad = adequacy.assess(prob, res.z)
        row = {}
        for _, ch, _, e in adequacy.residual_series(prob, res.z):
            acf = adequacy.autocorrelation(e, 8)[1:]
            f = np.fft.rfftfreq(len(e), st.SAMPLE_DT)
            P = np.abs(np.fft.rfft(e - e.mean())) ** 2
            row[ch] = {"ljung_box_p": ad["channels"][lg.name][ch]["ljung_box_p"],
                       "white": ad["channels"][lg.name][ch]["white"],
                       "acf_1_8": [round(float(a), 3) for a in acf],
                       "psd_peak_period_s": float(1.0 / f[1:][np.argmax(P[1:])])}
        out["cases"][label] = {"verdict": ad["verdict"], "channels": row}
        print(label, json.dumps(row["phi"]), flush=True)
    path = ROOT / "benchmarks" / "results" / f"filter_error_roll_whiteness_{args.family}.json"
    atomic.write_text(path, json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
