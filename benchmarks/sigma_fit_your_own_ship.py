"""Issue 22's "Fit your own ship" symptom, re-checked: a clean synthetic
1 Hz logger export (identification.synthetic.logger_log, the notebook's
channels, the default sensor sigmas synthetic.SIGMAS: roll 0.02 deg),
imported with `jaxship log import` (which guesses the sigmas from a
high-pass residual), fitted as in docs/fit_your_own_ship.ipynb step 4 with
--sigmas auto (the importer's guesses) and with --sigmas estimate.

    python -m benchmarks.sigma_fit_your_own_ship [--work DIR]

Writes benchmarks/results/sigma_fit_your_own_ship.json.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RAD_TO_DEG = 180.0 / math.pi
ANGULAR = ("psi", "phi", "delta", "r", "p")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", default=None, help="folder for the logs and reports (default: a temporary one)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sigma_fit_your_own_ship.json"))
    args = ap.parse_args(argv)
    import jaxship
    from identification import synthetic
    from jaxship import atomic
    from jaxship.cli import main as cli
    from jaxship.manoeuvres.runners import approach_state

    tmp = None if args.work else tempfile.TemporaryDirectory()
    work = Path(args.work or tmp.name)
    work.mkdir(parents=True, exist_ok=True)
    ship = jaxship.load_ship("sr108")
    x0 = approach_state(ship, 80.0)
    channels = ("u", "r", "x", "y", "psi", "phi", "delta", "n")
    for name, amplitude, seed in (("trial_1", 15, 1), ("trial_2", 20, 2)):
        log = synthetic.logger_log(ship, synthetic.zigzag_schedule(amplitude, 44, 5.3, 150), x0, rate_hz=1.0,
                                   fine_dt=0.05, seed=seed, name=name, channels=channels)
        synthetic.write_logger_export(work / f"{name}_export.csv", log)
    (work / "map.toml").write_text(synthetic.LOGGER_MAP)
    for name in ("trial_1", "trial_2"):
        assert cli(["log", "import", str(work / f"{name}_export.csv"), "--map", str(work / "map.toml"),
                    "--out", str(work / name), "--force"]) == 0

    def shown(c, v):
        return v * RAD_TO_DEG if c in ANGULAR else v

    truth = {c: shown(c, synthetic.SIGMAS[c]) for c in channels}
    out = {"command": "python -m benchmarks.sigma_fit_your_own_ship", "truth_sigmas_deg_or_si": truth, "runs": {}}
    for mode in ("auto", "estimate"):
        argv_fit = ["fit", "sr108", str(work / "trial_1.csv"), "--free", "N_v,N_r", "--start-offset", "0.2", "--seed",
                    "4", "--validate", str(work / "trial_2.csv"), "--report", str(work / f"report_{mode}.json"),
                    "--no-progress", "--sigmas", mode]
        t0 = time.perf_counter()
        status = cli(argv_fit)
        rep = json.loads((work / f"report_{mode}.json").read_text())
        (log_name,) = rep["adequacy"]["channels"]
        ch = rep["adequacy"]["channels"][log_name]
        out["runs"][mode] = {
            "command": "jaxship " + " ".join(a if "/" not in a else Path(a).name for a in argv_fit),
            "exit_status": status, "wall_s": time.perf_counter() - t0, "verdict": rep["verdict"],
            "iterations": rep["iterations"], "reduced_chi2": rep["adequacy"]["reduced_chi2"],
            "sigmas": {c: {"value": shown(c, r["sigma"]), "source": r["source"]}
                       for c, r in rep["sigmas"]["logs"][log_name].items()},
            "channels": {c: {"reduced_chi2": r["reduced_chi2"], "ljung_box_p": r["ljung_box_p"],
                             "ljung_box_p_chi2": r["ljung_box_p_chi2"]} for c, r in ch.items()},
            "coefficients": {n: {"error_rel": c["error_rel"], "ci_covers_true": c["ci_covers_true"]}
                             for n, c in rep["coefficients"].items()},
        }
        print(mode, out["runs"][mode]["verdict"], "phi sigma", out["runs"][mode]["sigmas"]["phi"], flush=True)
    atomic.write_text(args.out, json.dumps(out, indent=1) + "\n")
    print(f"wrote {args.out}")
    if tmp is not None:
        tmp.cleanup()
    return out


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
