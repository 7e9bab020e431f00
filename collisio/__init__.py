"""collisio: event-sourced collision statistics for granular (DEM) dump trajectories.

Data flows one way: decks -> dumps -> readers -> frames -> events -> store ->
observables -> fits -> report, with one orchestration layer (``workflows``)
that alone opens dumps, stores and clusters, and a thin ``cli`` over it.  See
``docs/ARCHITECTURE.md``.

The public API, imported on first use (``import collisio`` loads nothing heavy):

========================  ==========================================================
``open_dump``             read LIGGGHTS/LAMMPS dumps (:mod:`collisio.readers`)
``extract``               frames -> event store, resumable (:mod:`collisio.workflows`)
``EventStore``            the event store (:mod:`collisio.store`)
``analyze``, ``summary``  events -> observables dataset, and its summary
                          (:mod:`collisio.observables`)
``analyze_run``           one run end to end: dumps -> store -> ``observables.nc``
``resolve_run_parameters`` a run's dt, geometry and material (flags > sidecar > log > dump)
``sweep``                 many runs on dask, combined and fitted to Table I
``run_campaign``          the paper's grid, simulated with LIGGGHTS and analyzed
``fit_curve``, ``table_one``, ``fit_powerlaw_tail``, ``fit_avalanche_growth``
                          the fits (:mod:`collisio.fits`)
========================  ==========================================================
"""

from collisio.lazy import lazy_exports
from collisio.version import __version__

#: Public name -> module; imported on first access (PEP 562).
_EXPORTS = {
    "EventStore": "collisio.store",
    "analyze": "collisio.observables",
    "analyze_run": "collisio.workflows.run",
    "extract": "collisio.workflows.extraction",
    "fit_avalanche_growth": "collisio.fits",
    "fit_curve": "collisio.fits",
    "fit_powerlaw_tail": "collisio.fits",
    "open_dump": "collisio.readers",
    "resolve_run_parameters": "collisio.workflows.parameters",
    "run_campaign": "collisio.workflows.campaign",
    "summary": "collisio.observables",
    "sweep": "collisio.workflows.sweep",
    "table_one": "collisio.fits",
}

__all__ = ["__version__", *sorted(_EXPORTS)]

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
