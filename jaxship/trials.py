"""Trial logs: the on-disk format, reader, writer, validation, and a reader for
the MARIN KVLCC2 free-running .dat files.

On disk a trial log is two files with one stem:

    turning_35.csv    time series. The header row names every column with its
                      unit in brackets: ``t [s],psi [rad],r [deg/s],...``.
                      An empty cell is a missing sample (allowed, not fitted);
                      a literal nan/inf is an error.
    turning_35.json   metadata (the "sidecar"):
                        format        "jaxship-trial-1"
                        ship          ship name or file the log belongs to
                        manoeuvre     free text ("zigzag 10/10", ...)
                        sample_rate   declared rate in Hz, or null if irregular
                        sigmas        {channel: noise standard deviation, in
                                       the column's declared unit}
                        initial_state {state field: value, SI/rad/rpm}: the
                                       approach condition before the manoeuvre
                                       (optional; the fit falls back on the
                                       first samples)
                        anything else (seed, generator, true_ship, ...) is kept.

Columns. ``t`` is required. Inputs: a commanded rudder ``delta_c`` or, if only
the actual rudder ``delta`` is logged, that (prescribed to the simulation);
shaft speed ``n_c`` or ``n`` likewise. Measured channels are any subset of the
state fields u v r x y psi p phi delta n (GPS x north/y east, compass psi,
gyro r and p, inclinometer phi, speed log u, v). A channel that is absent is
simply not fitted.

Units accepted: s; m; m/s, kn; rad, deg; rad/s, deg/s; rpm, rps. In memory
everything is SI, radians and rpm, like jaxship.state. Commanded inputs are
held (zero-order) from one sample to the next; a prescribed actual rudder or
shaft speed is interpolated linearly.

Validation raises jaxship.TrialLogError naming the file, column and row (row
numbers count the CSV's data rows from 1, the header being row 0).
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jaxship.errors import TrialLogError
from jaxship.state import DIMENSION, SI_UNIT, STATE_FIELDS, UNIT_TO_SI as UNITS  # the one unit table

FORMAT = "jaxship-trial-1"
INPUT_COMMANDS = ("delta_c", "n_c")
ANGLES = ("psi", "phi", "delta", "delta_c")
RATES = ("r", "p")
KNOWN_COLUMNS = ("t",) + STATE_FIELDS + INPUT_COMMANDS

# Physical plausibility limits in SI: a value in "rad" beyond these is almost
# certainly degrees.
ANGLE_LIMITS = {"phi": math.radians(60.0), "delta": math.radians(60.0), "delta_c": math.radians(60.0)}
RATE_LIMIT = 1.0  # rad/s (57 deg/s): no ship turns or rolls this fast
HEADING_RATE_LIMIT = 1.0  # rad/s between samples, after removing compass wraps
SAMPLE_RATE_TOLERANCE = 0.05


@dataclass
class TrialLog:
    """One trial in memory: times, columns (SI, rad, rpm; NaN = missing) and metadata."""

    t: np.ndarray
    columns: dict
    meta: dict = field(default_factory=dict)
    path: str | None = None

    @property
    def name(self) -> str:
        return self.meta.get("name") or (Path(self.path).stem if self.path else "trial")

    @property
    def rudder_input(self) -> str:
        """'delta_c' (commanded, through the steering machine) or 'delta' (prescribed)."""
        return "delta_c" if "delta_c" in self.columns else "delta"

    @property
    def shaft_input(self) -> str:
        return "n_c" if "n_c" in self.columns else "n"

    @property
    def channels(self) -> list[str]:
        """Measured state channels that a fit compares (inputs excluded)."""
        used = {self.rudder_input, self.shaft_input} - set(INPUT_COMMANDS)
        return [f for f in STATE_FIELDS if f in self.columns and f not in used]

    def sigma(self, name) -> float:
        """Noise standard deviation of a channel, SI units."""
        sig = self.meta.get("sigmas", {})
        if name not in sig:
            raise TrialLogError(f"{self.path or self.name}: no noise sigma for channel {name!r} in the metadata 'sigmas'")
        return float(sig[name])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def initial_state(self) -> dict:
        """Approach condition: metadata initial_state, else the first finite samples, else 0."""
        given = dict(self.meta.get("initial_state") or {})
        out = {}
        for f in STATE_FIELDS:
            if f in given:
                out[f] = float(given[f])
            elif f in self.columns:
                col = self.columns[f]
                finite = np.flatnonzero(np.isfinite(col))
                out[f] = float(col[finite[0]]) if finite.size else 0.0
            else:
                out[f] = 0.0
        if "n" not in given and "n" not in self.columns and "n_c" in self.columns:
            out["n"] = float(self.columns["n_c"][0])
        if "delta" not in given and "delta" not in self.columns and "delta_c" in self.columns:
            out["delta"] = 0.0
        return out

    def subset(self, t_max=None, channels=None) -> "TrialLog":
        """A copy limited to t <= t_max and/or to some measured channels (inputs kept)."""
        keep = np.ones_like(self.t, dtype=bool) if t_max is None else self.t <= t_max + 1e-9
        cols = {}
        for k, v in self.columns.items():
            if channels is None or k in channels or k in (self.rudder_input, self.shaft_input):
                cols[k] = v[keep]
        return TrialLog(self.t[keep], cols, dict(self.meta), self.path)


def _err(path, msg):
    return TrialLogError(f"{path}: {msg}")


_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[\s*([^\]]*?)\s*\])?\s*$")


def sidecar_path(csv_path) -> Path:
    return Path(csv_path).with_suffix(".json")


def read_trial(path) -> TrialLog:
    """Read a trial log (CSV + JSON sidecar), convert to SI and validate."""
    path = Path(path)
    if not path.is_file():
        raise TrialLogError(f"{path}: no such trial log")
    meta = {}
    side = sidecar_path(path)
    if side.is_file():
        try:
            meta = json.loads(side.read_text())
        except json.JSONDecodeError as exc:
            raise _err(side, f"metadata is not valid JSON: {exc}") from None
        if meta.get("format", FORMAT) != FORMAT:
            raise _err(side, f"format {meta.get('format')!r} is not {FORMAT!r}")
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise _err(path, "empty file (expected a header row)")
    names, units = [], {}
    side_units = meta.get("units", {})
    for j, head in enumerate(rows[0]):
        m = _HEADER.match(head)
        if not m:
            raise _err(path, f"header column {j + 1} {head!r} is not 'name' or 'name [unit]'")
        name, unit = m.group(1), m.group(2)
        if name in names:
            raise _err(path, f"column {name!r} appears twice in the header")
        unit = unit or side_units.get(name)
        if name in DIMENSION:
            dim = DIMENSION[name]
            unit = unit or SI_UNIT[dim]
            if unit not in UNITS or UNITS[unit][0] != dim:
                ok = [u for u, (d, _) in UNITS.items() if d == dim]
                raise _err(path, f"column {name!r}: unit {unit!r} is not a {dim} unit; use one of {ok}")
        names.append(name)
        units[name] = unit
    data = {n: np.empty(len(rows) - 1) for n in names}
    for i, row in enumerate(rows[1:], start=1):
        if len(row) != len(names):
            raise _err(path, f"row {i} has {len(row)} fields, the header has {len(names)}")
        for name, cell in zip(names, row):
            cell = cell.strip()
            if cell == "":
                data[name][i - 1] = np.nan
                continue
            try:
                value = float(cell)
            except ValueError:
                raise _err(path, f"column {name!r}, row {i}: {cell!r} is not a number") from None
            if not math.isfinite(value):
                raise _err(path, f"column {name!r}, row {i}: value {cell!r} is not finite "
                                 "(leave the cell empty for a missing sample)")
            data[name][i - 1] = value
    columns = {}
    for name in names:
        if name in DIMENSION:
            columns[name] = data[name] * UNITS[units[name]][1]
        else:
            columns[name] = data[name]  # extra columns ride along unchanged
    sigmas = {}
    for name, value in (meta.get("sigmas") or {}).items():
        unit = units.get(name) or (SI_UNIT[DIMENSION[name]] if name in DIMENSION else None)
        factor = UNITS[unit][1] if unit in UNITS else 1.0
        sigmas[name] = float(value) * factor
    meta = dict(meta)
    meta["sigmas"] = sigmas
    meta["units"] = units
    t = columns.pop("t", None)
    if t is None:
        raise _err(path, f"missing required column 't' (time, s); columns are {names}")
    log = TrialLog(t, columns, meta, str(path))
    validate(log, declared_units=units)
    if "psi" in log.columns:
        log.columns["psi"] = _unwrap_nan(log.columns["psi"])
    return log


def _unwrap_nan(psi):
    out = psi.copy()
    ok = np.isfinite(psi)
    out[ok] = np.unwrap(psi[ok])
    return out


def validate(log: TrialLog, declared_units=None):
    """Raise TrialLogError naming the file, column and row of the first problem."""
    path = log.path or log.name
    declared_units = declared_units or {}
    t = np.asarray(log.t, dtype=float)
    if t.size < 2:
        raise _err(path, "a trial log needs at least two rows")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise _err(path, f"column 't', row {bad[0] + 1}: time is missing or not finite")
    step = np.diff(t)
    back = np.flatnonzero(step <= 0)
    if back.size:
        i = back[0]
        raise _err(path, f"column 't', row {i + 2}: time {t[i + 1]:g} s does not increase "
                         f"(previous row {i + 1} is {t[i]:g} s); time must be strictly increasing")
    for need, options in (("rudder", ("delta_c", "delta")), ("shaft speed", ("n_c", "n"))):
        if not any(o in log.columns for o in options):
            raise _err(path, f"missing required column: {need} input, one of {list(options)}")
    for name in (log.rudder_input, log.shaft_input):
        miss = np.flatnonzero(~np.isfinite(log.columns[name]))
        if miss.size:
            raise _err(path, f"column {name!r}, row {miss[0] + 1}: input is missing (inputs need every sample)")
    if not log.channels:
        raise _err(path, f"no measured channel: give at least one of {list(STATE_FIELDS)} besides the inputs")
    for name, col in log.columns.items():
        if name not in DIMENSION:
            continue
        if np.isinf(col).any():
            i = int(np.flatnonzero(np.isinf(col))[0])
            raise _err(path, f"column {name!r}, row {i + 1}: value is not finite")
        unit = declared_units.get(name, SI_UNIT[DIMENSION[name]])
        if unit not in ("rad", "rad/s"):
            continue
        finite = np.where(np.isfinite(col), col, 0.0)
        limit = ANGLE_LIMITS.get(name, RATE_LIMIT if name in RATES else None)
        if limit is not None:
            over = np.flatnonzero(np.abs(finite) > limit)
            if over.size:
                i = over[0]
                raise _err(path, f"column {name!r}, row {i + 1}: {col[i]:g} {unit} is implausible for a ship "
                                 f"(limit {limit:.3g} {unit}); the values look like degrees where {unit} is declared")
        if name == "psi":
            ok = np.flatnonzero(np.isfinite(col))
            d = np.diff(col[ok])
            d = np.where(np.abs(np.abs(d) - 2 * math.pi) < 0.5, 0.0, d)  # compass wraps
            rate = np.abs(d) / np.diff(t[ok])
            over = np.flatnonzero(rate > HEADING_RATE_LIMIT)
            if over.size or (np.abs(finite).max() > 100 * math.pi):
                i = ok[over[0] + 1] if over.size else int(np.argmax(np.abs(finite)))
                raise _err(path, f"column 'psi', row {i + 1}: heading changes implausibly fast for radians "
                                 f"({col[i]:g} rad); the values look like degrees where rad is declared")
    rate = log.meta.get("sample_rate")
    if rate is not None:
        rate = float(rate)
        if not rate > 0:
            raise _err(sidecar_path(path), f"sample_rate {rate!r} must be > 0 Hz (or null for irregular sampling)")
        median = float(np.median(step))
        if abs(median * rate - 1.0) > SAMPLE_RATE_TOLERANCE:
            raise _err(path, f"column 't': median sample interval {median:g} s means {1 / median:.4g} Hz, "
                             f"inconsistent with the declared sample_rate {rate:g} Hz in the metadata")
    for name in log.channels:
        if name in log.meta.get("sigmas", {}):
            if not float(log.meta["sigmas"][name]) > 0:
                raise _err(sidecar_path(path), f"sigmas[{name!r}] must be > 0")
    return log


def _fmt(v):
    return "" if not np.isfinite(v) else f"{v:.9g}"


def write_trial(log: TrialLog, path, units=None) -> Path:
    """Write CSV + JSON sidecar. units: {column: unit} to write in (default SI, rad)."""
    path = Path(path)
    units = dict(units or {})
    names = ["t"] + [c for c in KNOWN_COLUMNS[1:] if c in log.columns] + \
        [c for c in log.columns if c not in KNOWN_COLUMNS]
    out_units, factors = {}, {}
    for name in names:
        if name in DIMENSION:
            unit = units.get(name, SI_UNIT[DIMENSION[name]])
            if UNITS.get(unit, (None,))[0] != DIMENSION[name]:
                raise TrialLogError(f"{path}: cannot write column {name!r} in unit {unit!r}")
            out_units[name], factors[name] = unit, UNITS[unit][1]
        else:
            out_units[name], factors[name] = None, 1.0
    header = [f"{n} [{out_units[n]}]" if out_units[n] else n for n in names]
    cols = [np.asarray(log.t if n == "t" else log.columns[n], dtype=float) / factors[n] for n in names]
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        fh.write(",".join(header) + "\n")
        for row in zip(*cols):
            fh.write(",".join(_fmt(v) for v in row) + "\n")
    meta = {k: v for k, v in log.meta.items() if k not in ("units",)}
    meta["format"] = FORMAT
    meta["sigmas"] = {k: float(v) / factors.get(k, 1.0) for k, v in (log.meta.get("sigmas") or {}).items()}
    meta = {"format": FORMAT, **{k: v for k, v in meta.items() if k != "format"}}
    sidecar_path(path).write_text(json.dumps(meta, indent=2, sort_keys=False) + "\n")
    return path


def from_trajectory(traj, channels, every=1, sigmas=None, seed=None, inputs=("delta_c", "n_c"), meta=None,
                    t_offset=0.0) -> TrialLog:
    """A TrialLog sampled from a simulated Trajectory (every `every`-th step).

    With `seed`, Gaussian noise of the given SI sigmas is added to the measured
    channels (inputs stay exact, as logged commands are). Without, the log is
    noise-free but still carries the sigmas as the fit's weights.
    """
    cols = traj.columns()
    idx = np.arange(0, len(cols["t"]), every)
    sigmas = dict(sigmas or {})
    rng = np.random.default_rng(seed) if seed is not None else None
    out = {}
    for name in list(inputs) + [c for c in channels if c not in inputs]:
        col = np.asarray(cols[name], dtype=float)[idx].copy()
        if rng is not None and name in channels and name not in INPUT_COMMANDS:
            col = col + rng.normal(0.0, sigmas[name], size=col.shape)
        out[name] = col
    m = dict(meta or {})
    m.setdefault("sigmas", {k: float(sigmas[k]) for k in channels if k in sigmas})
    dt = float(cols["t"][1] - cols["t"][0]) * every
    m.setdefault("sample_rate", 1.0 / dt)
    return TrialLog(np.asarray(cols["t"], dtype=float)[idx] + t_offset, out, m, None)


# --- MARIN KVLCC2 free-running .dat files ------------------------------------

KVLCC2_COLUMNS = ("t", "x", "y", "phi", "psi", "u_earth", "v_earth", "p", "r", "delta", "n")
# Quantisation of the printed values (three significant digits) as noise levels.
KVLCC2_SIGMAS = {"x": 3.0, "y": 3.0, "psi": math.radians(0.05), "phi": math.radians(0.01),
                 "r": math.radians(0.005), "p": math.radians(0.01), "u": 0.02, "v": 0.02}


def read_kvlcc2_dat(path) -> TrialLog:
    """Read a MARIN KVLCC2 zigzag .dat file into a TrialLog (SI, radians, body u/v).

    Degrees become radians; earth-fixed velocities are rotated by psi into
    body surge/sway; the time column (three significant digits, so repeated
    past 100 s) is rebuilt as a uniform grid fitted to the printed times;
    trailing empty rows are dropped. The actual rudder angle ``delta`` and
    shaft speed ``n`` are the inputs (prescribed).

    Rudder sign: the files print the rudder with the SNAME sign (positive =
    trailing edge to port, which turns the ship to port: in zz_10, +10 deg
    first, the heading first decreases). jaxship's convention is positive
    rudder = turn to starboard (as MSS and Son & Nomoto), so ``delta`` is
    negated here; ``meta["rudder_sign"]`` records it.
    """
    path = Path(path)
    lines = path.read_text().splitlines()
    title = " ".join(line.strip() for line in lines[:2])
    rows = []
    for i, line in enumerate(lines[2:], start=3):
        fields = line.split()
        if not fields:
            continue
        if len(fields) != len(KVLCC2_COLUMNS):
            raise TrialLogError(f"{path}: line {i} has {len(fields)} fields, expected {len(KVLCC2_COLUMNS)}")
        try:
            rows.append([float(f) for f in fields])
        except ValueError:
            raise TrialLogError(f"{path}: line {i} is not numeric: {line.strip()!r}") from None
    a = np.array(rows)
    raw = dict(zip(KVLCC2_COLUMNS, a.T))
    k = np.arange(len(a))
    slope, intercept = np.polyfit(k, raw["t"], 1)
    t = intercept + slope * k
    worst = np.max(np.abs(t - raw["t"]) / np.maximum(np.abs(raw["t"]), 1.0))
    if worst > 0.01:
        raise TrialLogError(f"{path}: column time is not uniformly sampled (printed times differ from a uniform "
                            f"grid by {worst:.2%}); cannot rebuild the time axis")
    deg = math.pi / 180.0
    psi = np.unwrap(raw["psi"] * deg)
    ue, ve = raw["u_earth"], raw["v_earth"]
    cols = {
        "delta": -raw["delta"] * deg, "n": raw["n"],  # SNAME sign in the file; see the docstring
        "u": np.cos(psi) * ue + np.sin(psi) * ve, "v": -np.sin(psi) * ue + np.cos(psi) * ve,
        "r": raw["r"] * deg, "x": raw["x"], "y": raw["y"], "psi": psi,
        "p": raw["p"] * deg, "phi": raw["phi"] * deg,
    }
    m = re.search(r"(-?\d+)\s*/\s*(-?\d+)", title)
    manoeuvre = f"zigzag {m.group(1)}/{m.group(2)}" if m else title
    meta = {"format": FORMAT, "ship": "kvlcc2", "manoeuvre": manoeuvre, "sample_rate": 1.0 / slope,
            "sigmas": dict(KVLCC2_SIGMAS), "source": f"MARIN free-running KVLCC2 (SIMMAN 2008): {path.name}",
            "title": title, "name": path.stem,
            "rudder_sign": "negated from the file's SNAME sign (+ = port turn) to jaxship's (+ = starboard turn)"}
    log = TrialLog(t, cols, meta, str(path))
    validate(log)
    return log


def read_any(path) -> TrialLog:
    """A jaxship trial CSV or a MARIN .dat file, by extension."""
    return read_kvlcc2_dat(path) if str(path).endswith(".dat") else read_trial(path)
