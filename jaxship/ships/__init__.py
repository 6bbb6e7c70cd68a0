"""Ship data files: find, read, validate and write them.

A ship file is TOML with top-level `name`, `model`, optional `description`,
`source`, `extends` (a ship to start from), an optional free-form `[info]`
table, and one table for each parameter section the model declares
(jaxship.models). Keys ending in `_deg` hold degrees (deg/s for rates) and
become radians without the suffix. A missing or unknown key is an error that
names the file, section and key.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from jaxship.errors import ShipFileError
from jaxship.models import get as get_model

SHIP_DIR = Path(__file__).resolve().parent
TOP_LEVEL = {"name", "model", "description", "source", "extends", "info"}


def builtin_ships():
    return sorted(p.stem for p in SHIP_DIR.glob("*.toml"))


def resolve(name_or_path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.exists():
            raise ShipFileError(f"{p}: no such ship file")
        return p
    candidate = SHIP_DIR / f"{name_or_path}.toml"
    if candidate.exists():
        return candidate
    raise ShipFileError(
        f"unknown ship {name_or_path!r}: not a file, and not one of the built-in ships {builtin_ships()}")


def _read(path: Path, seen=()) -> dict:
    if path in seen:
        raise ShipFileError(f"{path}: 'extends' forms a cycle through {[str(s) for s in seen]}")
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ShipFileError(f"{path}: not valid TOML: {exc}") from None
    base = data.pop("extends", None)
    if base is None:
        return data
    merged = _read(resolve(base), seen + (path,))
    for key, value in data.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


def parse(data: dict, origin: str):
    """Validated (model, params, groups, meta) from a ship-file dict."""
    for key in data:
        if key not in TOP_LEVEL and not isinstance(data[key], dict):
            raise ShipFileError(f"{origin}: unknown top-level key {key!r}")
    if "model" not in data:
        raise ShipFileError(f"{origin}: missing top-level key 'model' (one of the model names, e.g. 'son_nomoto')")
    try:
        model = get_model(data["model"])
    except KeyError as exc:
        raise ShipFileError(f"{origin}: key 'model': {exc.args[0]}") from None
    required = model.PARAMETERS
    optional = getattr(model, "OPTIONAL", {})
    sections = set(required) | set(optional)
    params, groups = {}, {}
    for section in data:
        if section in TOP_LEVEL:
            continue
        if section not in sections:
            raise ShipFileError(
                f"{origin}: unknown section [{section}] for model {model.NAME!r}; valid sections: {sorted(sections)}")
    for section in list(required) + [s for s in optional if s not in required]:
        table = data.get(section, {})
        need = set(required.get(section, ()))
        allowed = need | set(optional.get(section, ()))
        given = {}
        for key, value in table.items():
            name = key[:-4] if key.endswith("_deg") else key
            if name not in allowed:
                raise ShipFileError(
                    f"{origin}: unknown key {key!r} in [{section}]; valid keys: {sorted(allowed)}")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ShipFileError(f"{origin}: [{section}] {key} must be a number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                raise ShipFileError(f"{origin}: [{section}] {key} is not finite ({value})")
            given[name] = math.radians(value) if key.endswith("_deg") else value
        missing = sorted(need - set(given))
        if missing:
            raise ShipFileError(f"{origin}: missing key(s) {missing} in [{section}]")
        ordered = list(required.get(section, ())) + [n for n in optional.get(section, ()) if n not in need]
        for name in ordered:  # declared order, so written files are stable
            params[name] = np.float64(given.get(name, 0.0))
            groups[name] = section
    if hasattr(model, "validate_params"):
        for msg in model.validate_params(params):
            raise ShipFileError(f"{origin}: {msg}")
    meta = {k: data[k] for k in ("name", "description", "source", "info") if k in data}
    meta.setdefault("name", Path(origin).stem)
    return model, params, groups, meta


def load(name_or_path):
    path = resolve(name_or_path)
    return parse(_read(path), str(path))


def _fmt(value) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(float(value))


ANGLE_KEYS = {"delta_max", "delta_dot_max"}


def dump(model, params, groups, meta, comments=None) -> str:
    """TOML text that `load` reads back to the same params."""
    lines = []
    for line in (comments or []):
        lines.append(f"# {line}")
    for key in ("name", "description", "source"):
        if key in meta:
            lines.append(f"{key} = {_fmt(meta[key])}")
    lines.append(f"model = {_fmt(model.NAME)}")
    if meta.get("info"):
        lines.append("\n[info]")
        for k, v in meta["info"].items():
            lines.append(f"{k} = {_fmt(v)}")
    sections = list(model.PARAMETERS) + [s for s in getattr(model, "OPTIONAL", {}) if s not in model.PARAMETERS]
    for section in sections:
        names = [n for n in params if groups.get(n) == section]
        if not names:
            continue
        lines.append(f"\n[{section}]")
        for name in names:
            value = float(np.asarray(params[name]))
            if name in ANGLE_KEYS:
                lines.append(f"{name}_deg = {math.degrees(value)!r}")
            else:
                lines.append(f"{name} = {value!r}")
    return "\n".join(lines) + "\n"
