"""Compatibility shim: the trial-log format moved to identification.trials.

This module exists only so that old imports (`from jaxship.trials import
read_trial`) keep working. jaxship itself never imports identification (data
flows one way), so the names are forwarded lazily, on first use; note that
importing identification switches JAX to float64. New code: import from
identification.trials.
"""


def __getattr__(name):
    import identification.trials

    try:
        return getattr(identification.trials, name)
    except AttributeError:
        raise AttributeError(f"module 'jaxship.trials' has no attribute {name!r} "
                             "(the trial-log format lives in identification.trials)") from None


def __dir__():
    import identification.trials

    return sorted(identification.trials.__all__)
