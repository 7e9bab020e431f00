"""collisio.workflows: the one layer that opens dumps, stores and clusters.

Everything below it is pure (frames in, tables out; tables in, datasets out);
everything a user runs end to end is here, for a notebook as for the CLI:

* :mod:`~collisio.workflows.parameters` -- :func:`resolve_run_parameters`, the
  single resolver of a run's parameters (flags > sidecar > log > dump), with
  the provenance of each value.
* :mod:`~collisio.workflows.extraction` -- :func:`extract` (frames -> store,
  resumable) and :func:`run` (dump files + sidecar -> store), the input
  fingerprints.
* :mod:`~collisio.workflows.run` -- :func:`analyze_run`: one run end to end
  (store, observables, ``summary.json``) with its caches.
* :mod:`~collisio.workflows.cluster` -- the one dask.distributed driver.
* :mod:`~collisio.workflows.sweep` -- :func:`sweep`: many runs, combined and fitted.
* :mod:`~collisio.workflows.campaign` -- :func:`run_campaign`: the paper's grid,
  simulated, analyzed, resumable.
"""

from collisio.lazy import lazy_exports

#: Public name -> module; imported on first access (PEP 562).
_EXPORTS = {
    "AnalysisResult": "collisio.workflows.run",
    "AnalysisSettings": "collisio.workflows.run",
    "Case": "collisio.workflows.campaign",
    "RunParameters": "collisio.workflows.parameters",
    "analyze_run": "collisio.workflows.run",
    "extract": "collisio.workflows.extraction",
    "resolve_run_parameters": "collisio.workflows.parameters",
    "run": "collisio.workflows.extraction",
    "run_campaign": "collisio.workflows.campaign",
    "sweep": "collisio.workflows.sweep",
}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
