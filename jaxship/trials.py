"""Deprecated: the trial-log format lives in identification.trials.

`from jaxship.trials import read_trial` still works and warns (DeprecationWarning). jaxship
never imports identification itself (data flows one way), so the names are forwarded on first
use. That import used to switch JAX to float64 as a side effect (`import identification` does,
as documented there); this shim no longer does: it puts JAX's float64 setting back as it was.
A fit needs float64: `import identification` (before creating arrays) or `jaxship.enable_x64()`.
New code: import from identification.trials.
"""

import warnings


def _forward():
    import sys

    import jax

    if "identification" in sys.modules:
        import identification.trials

        return identification.trials
    before = jax.config.jax_enable_x64
    try:
        import identification.trials
    finally:
        jax.config.update("jax_enable_x64", before)   # no global side effect from a jaxship module
    return identification.trials


def __getattr__(name):
    if name.startswith("__"):
        raise AttributeError(name)
    warnings.warn("jaxship.trials is deprecated: import identification.trials instead", DeprecationWarning,
                  stacklevel=2)
    try:
        return getattr(_forward(), name)
    except AttributeError:
        raise AttributeError(f"module 'jaxship.trials' has no attribute {name!r} "
                             "(the trial-log format lives in identification.trials)") from None


def __dir__():
    return sorted(_forward().__all__)
