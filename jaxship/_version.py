"""The package version: the one place it is written (pyproject.toml reads it from here)."""

__version__ = "0.1.0"


def version() -> str:
    """The installed distribution's version (package metadata), else the source tree's __version__."""
    try:
        from importlib.metadata import PackageNotFoundError, version as dist_version

        return dist_version("jaxship")
    except (ImportError, PackageNotFoundError):
        return __version__
