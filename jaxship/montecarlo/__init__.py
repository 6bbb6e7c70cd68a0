"""Monte-Carlo: seeded samples of a ship's coefficients and initial state,
evaluated chunk by chunk (over local devices, and over processes with
jax.distributed), resumable from a shared folder.

  core.py         Gaussian / Uniform perturbations, Sampler, DesignSampler,
                  run() (chunks, keyed manifest, atomic chunk files, processes)
  fromfit.py      FitSampler: coefficients drawn from a fit report's covariance
                  (a multivariate normal in the fit's scaling) or its bootstrap
  manoeuvres.py   manoeuvre_metric(): a standard manoeuvre, its metrics, its
                  IMO criteria and a decimated track, per sample, inside the chunk
  summary.py      bands (percentiles), track bands, IMO pass probabilities,
                  non-finite samples and which drawn values drove them
  distributed.py  jax.distributed start-up (SLURM auto-detection or explicit)

`from jaxship import montecarlo as mc` keeps every name the single module had.
"""

from jaxship.montecarlo.core import (BadChunk, DesignSampler, Gaussian, Result, Sampler, Uniform, batched, exact,
                                     final_state_metric, function_spec, run, ship_fingerprint, state_fingerprint,
                                     versions, write_json_atomic)
from jaxship.montecarlo.fromfit import FitSampler, read_fit_report
from jaxship.montecarlo.manoeuvres import KINDS, manoeuvre_metric
from jaxship.montecarlo.summary import (DEFAULT_PERCENTILES, bands, imo_probabilities, metric_bands,
                                        nonfinite_report, nonfinite_samples, track_bands)
from jaxship.montecarlo import distributed  # noqa: E402

__all__ = ["Gaussian", "Uniform", "Sampler", "DesignSampler", "FitSampler", "read_fit_report", "Result",
           "BadChunk", "batched", "run", "final_state_metric", "manoeuvre_metric", "KINDS", "bands",
           "metric_bands", "track_bands", "imo_probabilities", "nonfinite_samples", "nonfinite_report",
           "DEFAULT_PERCENTILES", "ship_fingerprint", "state_fingerprint", "function_spec", "versions", "exact",
           "write_json_atomic", "distributed"]
