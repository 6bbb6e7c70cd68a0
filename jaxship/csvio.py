"""The one CSV dialect of jaxship: a header row of ``name [unit]`` cells, then
one row of numbers per sample (each the shortest decimal that reads back to
exactly the same float64, Python's repr; an empty cell is a missing value,
NaN). Trial logs use it, and so does every CSV the command line writes.

    write_columns("run.csv", {"t": t, "psi": psi}, {"t": "s", "psi": "rad"})
    columns, units = read_columns("run.csv")

Files are written atomically (a temporary file in the same folder, then
os.replace), so a reader never sees half a file. Row numbers in errors count
the data rows from 1, the header being row 0.
"""

from __future__ import annotations

import csv
import io
import math
import re
from pathlib import Path

import numpy as np

from jaxship import atomic
from jaxship.errors import CSVFormatError
from jaxship.state import CONTROL_UNITS, STATE_UNITS

HEADER_CELL = re.compile(r"^\s*([^\[\]\s][^\[\]]*?)\s*\[([^\[\]]*)\]\s*$")
TRAJECTORY_COLUMNS = ("t", "u", "v", "r", "p", "phi", "psi", "x", "y", "delta", "n", "delta_c", "n_c")


def header_cell(name: str, unit: str) -> str:
    return f"{name} [{unit}]"


def parse_header_cell(cell: str, path="<csv>", column: int = 0) -> tuple[str, str]:
    """'psi [rad]' -> ('psi', 'rad'); anything else is a CSVFormatError (a ValueError) naming file and column."""
    m = HEADER_CELL.match(cell)
    if not m:
        raise CSVFormatError(f"{path}: header column {column + 1} {cell!r} is not 'name [unit]'")
    return m.group(1), m.group(2).strip()


def format_number(v) -> str:
    """A float64 as the shortest text that reads back to exactly the same value ('' for NaN).

    repr is Python's shortest round-trip form: float(format_number(v)) == v for
    every finite v and for +-inf, so a file jaxship writes reads back bit for bit
    (times of 1.5e9 s stay distinct to the last microsecond).
    """
    v = float(v)
    if math.isnan(v):
        return ""
    return repr(v)


_format = format_number   # the old private name


def write_columns(path, columns: dict, units: dict) -> Path:
    """Write equal-length 1-D columns with ``name [unit]`` headers, atomically.

    columns: name -> 1-D array; units: name -> unit string ("-" for a pure
    number). NaN is written as an empty cell. Parent folders are created.
    """
    return atomic.write_text(path, columns_text(columns, units, path))


def columns_text(columns: dict, units: dict, path="<columns>") -> str:
    """The CSV text write_columns writes (path only names the target in errors)."""
    names = list(columns)
    if not names:
        raise CSVFormatError(f"{path}: no columns to write")
    data = []
    for name in names:
        if name not in units:
            raise CSVFormatError(f"{path}: column {name!r} has no unit")
        if "[" in name or "]" in name or "," in name or not name.strip():
            raise CSVFormatError(f"{path}: column name {name!r} may not contain '[', ']' or ','")
        a = np.asarray(columns[name], dtype=float)
        if a.ndim != 1:
            raise CSVFormatError(f"{path}: column {name!r} must be 1-D, got shape {a.shape}")
        data.append(a)
    n = len(data[0])
    for name, a in zip(names, data):
        if len(a) != n:
            raise CSVFormatError(f"{path}: column {name!r} has {len(a)} rows, {names[0]!r} has {n}")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([header_cell(k, units[k]) for k in names])
    for row in zip(*data):
        w.writerow([_format(v) for v in row])
    return buf.getvalue()


def read_columns(path) -> tuple[dict, dict]:
    """(columns: name -> float array, units: name -> unit) of a ``name [unit]`` CSV.

    Strict: every header cell must be ``name [unit]`` with a unique name, every
    row must have one cell per column, and every cell must be a number or
    empty (NaN). Errors are CSVFormatErrors (ValueErrors) naming the file, column and row.
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError as exc:
        raise CSVFormatError(f"{path}: not a UTF-8 text file (byte {exc.start}); expected a 'name [unit]' CSV") from None
    except csv.Error as exc:
        raise CSVFormatError(f"{path}: not a valid CSV file: {exc}") from None
    if not rows:
        raise CSVFormatError(f"{path}: empty file, expected a 'name [unit]' header row")
    names, units = [], {}
    for j, cell in enumerate(rows[0]):
        name, unit = parse_header_cell(cell, path, j)
        if name in units:
            raise CSVFormatError(f"{path}: column {name!r} appears twice in the header")
        names.append(name)
        units[name] = unit
    values = np.empty((len(rows) - 1, len(names)))
    for i, row in enumerate(rows[1:], start=1):
        if len(row) != len(names):
            raise CSVFormatError(f"{path}: row {i} has {len(row)} cells, the header has {len(names)}")
        for j, cell in enumerate(row):
            cell = cell.strip()
            if not cell:
                values[i - 1, j] = np.nan
                continue
            try:
                values[i - 1, j] = float(cell)
            except ValueError:
                raise CSVFormatError(f"{path}: column {names[j]!r}, row {i}: {cell!r} is not a number") from None
    return {k: values[:, j].copy() for j, k in enumerate(names)}, units


def trajectory_columns(traj) -> tuple[dict, dict]:
    """(columns, units) of one trajectory in the `jaxship simulate` layout (SI, rad, rpm)."""
    cols = traj.columns()
    units = {"t": "s", **STATE_UNITS, **CONTROL_UNITS}
    return {k: cols[k] for k in TRAJECTORY_COLUMNS}, {k: units[k] for k in TRAJECTORY_COLUMNS}


def write_trajectory(path, traj) -> Path:
    """Write one (unbatched) trajectory: t, u, v, r, p, phi, psi, x, y, delta, n, delta_c, n_c."""
    return write_columns(path, *trajectory_columns(traj))


def trajectory_text(traj) -> str:
    """The CSV text write_trajectory writes (for a stream such as stdout)."""
    return columns_text(*trajectory_columns(traj), path="<stdout>")
