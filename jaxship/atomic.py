"""Atomic file outputs: write a temporary file in the target's folder, then
os.replace it over the target, so a kill or a full disk never leaves a
truncated file and the previous version survives until the new one is whole."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def target(path):
    """Yield a temporary path beside `path` (same suffix, so writers that pick
    the format by extension still work); on success it replaces `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path, text: str) -> Path:
    """Write text (UTF-8, line endings as given) to path atomically."""
    with target(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
    return Path(path)


def write_json(path, obj, indent=1) -> Path:
    """json.dump obj to path atomically (a trailing newline)."""
    import json

    return write_text(path, json.dumps(obj, indent=indent) + "\n")
