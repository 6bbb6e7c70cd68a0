"""Make the sample raw logger export shipped with jaxship (datasets/logger_sample/).

    python -m datasets.logger_sample            # writes datasets/logger_sample/
    python -m datasets.logger_sample --out DIR

Two zigzag trials of the sr108 ship (15 and 20 deg rudder, 150 s each), the
logs of docs/fit_your_own_ship.ipynb: simulated on a 0.05 s step with the
rudder commands switching at arbitrary instants, sampled at 2 Hz with sensor
noise (identification.synthetic.SIGMAS, a 0.05 deg roll sensor), and written
the way a ship's logger exports them: semicolons, decimal commas, a UTF-8 BOM,
ISO timestamps, heading 0-360 deg, rate of turn in deg/min, speed in knots,
lat/lon, a text column, a trailing blank line, values rounded as a logger
rounds them (ROUNDING, below every sensor's noise). map.toml maps the columns
onto jaxship's channels (`jaxship log import RAW.csv --map map.toml --out NAME`).

The files install with the package as jaxship.sample_logger
(jaxship.samples.logger_sample() finds them); the true coefficients are those
of jaxship/ships/sr108.toml. Seeds are fixed, so a rerun writes the same
values up to XLA's last-bit differences across CPUs (then rounded).
"""

from __future__ import annotations

import argparse
from pathlib import Path

HERE = Path(__file__).resolve().parent / "logger_sample"

#: (name, rudder amplitude deg, seed): the trials
TRIALS = (("trial_1", 15, 1), ("trial_2", 20, 2))
CHANNELS = ("u", "r", "x", "y", "psi", "phi", "delta", "n")
#: digits after the decimal mark, per raw column (each step far below the sensor's sigma)
ROUNDING = {"time_s": 2, "heading_deg": 3, "rudder_deg": 3, "rpm": 2, "speed_kn": 4, "lat": 8, "lon": 8,
            "roll_deg": 4, "rot_deg_min": 3}


def make(out: Path = HERE) -> list[Path]:
    import jaxship
    from identification import synthetic
    from jaxship.manoeuvres.runners import approach_state

    jaxship.enable_x64()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ship = jaxship.load_ship("sr108")
    x0 = approach_state(ship, 80.0)
    sensors = {**synthetic.SIGMAS, "phi": 0.05 * synthetic.DEG_TO_RAD}
    paths = []
    for name, amplitude, seed in TRIALS:
        log = synthetic.logger_log(ship, synthetic.zigzag_schedule(amplitude, 44, 5.3, 150), x0, rate_hz=2.0,
                                   fine_dt=0.05, seed=seed, name=name, channels=CHANNELS, sigmas=sensors)
        paths.append(synthetic.write_logger_export(out / f"{name}_export.csv", log, decimals=ROUNDING))
    (out / "map.toml").write_text(synthetic.LOGGER_MAP, encoding="utf-8")
    paths.append(out / "map.toml")
    return paths


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=HERE, help=f"folder to write (default {HERE})")
    for path in make(p.parse_args(argv).out):
        print(f"wrote {path} ({path.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
