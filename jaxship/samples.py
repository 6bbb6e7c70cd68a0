"""Sample files shipped with jaxship, found the same way installed or in a source tree.

logger_sample(): the folder of a raw logger export and its map file
(trial_1_export.csv, trial_2_export.csv, map.toml; made by
datasets/logger_sample.py, installed as the data package jaxship.sample_logger),
the input of `jaxship log import` in docs/identification.md and
docs/fit_your_own_ship.ipynb:

    SAMPLE=$(python -c "import jaxship.samples as s; print(s.logger_sample())")
    jaxship log import "$SAMPLE/trial_1_export.csv" --map "$SAMPLE/map.toml" --out trial_1
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

SOURCE_SAMPLE = Path(__file__).resolve().parents[1] / "datasets" / "logger_sample"
SAMPLE_FILES = ("trial_1_export.csv", "trial_2_export.csv", "map.toml")


def logger_sample() -> Path:
    """The folder holding the sample logger export and its map file: the installed package data
    jaxship.sample_logger, else the source tree's datasets/logger_sample (an editable install)."""
    try:
        folder = Path(str(resources.files("jaxship.sample_logger")))
        if all((folder / name).is_file() for name in SAMPLE_FILES):
            return folder
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError, TypeError):
        pass
    if all((SOURCE_SAMPLE / name).is_file() for name in SAMPLE_FILES):
        return SOURCE_SAMPLE
    raise FileNotFoundError(f"the sample logger export was not found (package data jaxship.sample_logger, or "
                            f"{SOURCE_SAMPLE}); run python -m datasets.logger_sample")


__all__ = ["logger_sample"]
