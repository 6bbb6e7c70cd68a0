"""The size of the verdict's whiteness test: how often white residuals are
called correlated, at the nominal level, with the chi2(m) p-value and with
the permutation p-value the verdict uses (identification.adequacy.calibrated_p).

    python -m benchmarks.whiteness_size [--n 200] [--series 20000] [--levels 0.01 0.002]

Per series: n white Gaussian values (seeded), the Ljung-Box Q with m =
min(20, n // 5) lags, both p-values at each level (the permutation one
sequential, capped at max(1000, 4 / level), as in the verdict). Reported per
level: rejected fraction / level (the size ratio) with a 95% Clopper-Pearson
interval. Levels: 0.01 (the verdict's level for a one-channel fit) and
0.002 (its Bonferroni level per channel for five channels).
Writes benchmarks/results/whiteness_size.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

from identification import adequacy
from jaxship import atomic

ROOT = Path(__file__).resolve().parents[1]


def _interval(k, n, conf=0.95):
    a = (1 - conf) / 2
    lo = stats.beta.ppf(a, k, n - k + 1) if k > 0 else 0.0
    hi = stats.beta.ppf(1 - a, k + 1, n - k) if k < n else 1.0
    return float(lo), float(hi)


def size(n=200, levels=(0.01, 0.002), series=20000, seed=0):
    rng = np.random.default_rng(seed)
    counts = {lv: [0, 0] for lv in levels}
    t0 = time.perf_counter()
    for _ in range(series):
        e = rng.normal(size=n)
        q, p_chi2, m, _ = adequacy.ljung_box(e)
        for lv in levels:
            p, _ = adequacy.calibrated_p(e, q, m, level=lv)
            counts[lv][0] += p < lv
            counts[lv][1] += p_chi2 < lv
    out = {"n": n, "lags": int(min(20, n // 5)), "series": series, "seed": seed,
           "seconds": time.perf_counter() - t0, "levels": {}}
    for lv, (k_perm, k_chi2) in counts.items():
        lo, hi = _interval(k_perm, series)
        lo2, hi2 = _interval(k_chi2, series)
        out["levels"][str(lv)] = {"series": series, "rejected_permutation": int(k_perm), "rejected_chi2": int(k_chi2),
                                  "size_ratio_permutation": k_perm / series / lv,
                                  "size_ratio_permutation_ci95": [lo / lv, hi / lv],
                                  "size_ratio_chi2": k_chi2 / series / lv,
                                  "size_ratio_chi2_ci95": [lo2 / lv, hi2 / lv]}
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--series", type=int, default=20000)
    ap.add_argument("--levels", type=float, nargs="+", default=[0.01, 0.002])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "whiteness_size.json"))
    args = ap.parse_args(argv)
    out = size(args.n, tuple(args.levels), args.series, args.seed)
    out["command"] = "python -m benchmarks.whiteness_size " + " ".join(argv if argv is not None else sys.argv[1:])
    atomic.write_text(args.out, json.dumps(out, indent=1) + "\n")
    for lv, row in out["levels"].items():
        print(f"n {args.n}, level {lv}: permutation {row['size_ratio_permutation']:.3f}x nominal "
              f"(95% {row['size_ratio_permutation_ci95'][0]:.2f}-{row['size_ratio_permutation_ci95'][1]:.2f}), "
              f"chi2 {row['size_ratio_chi2']:.3f}x ({row['size_ratio_chi2_ci95'][0]:.2f}-"
              f"{row['size_ratio_chi2_ci95'][1]:.2f})")
    print(f"wrote {args.out} ({out['seconds']:.0f} s)")
    return out


if __name__ == "__main__":
    main()
