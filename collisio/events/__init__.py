"""collisio.events: contact kernels and collision events, frames in, event tables out.

Layers (each module small, named for what it owns):

* :mod:`~collisio.events.kernels` -- numba kernels, arrays in, arrays out,
  ``@njit(cache=True, nogil=True)``, compiled on first call (never at import),
  split by job: ``search`` (:func:`find_contacts`, cell list, periodic axes;
  :func:`contact_geometry`), ``diff`` (:func:`match_sorted`, sorted merges of
  int64 pair keys), ``tolerances`` (rounding bounds), ``keys`` (pair keys).
* :mod:`~collisio.events.precision` -- printed-precision bound and the
  corrections of ``%g`` contact flips: the kinematic one (the default; its
  kernels in :mod:`~collisio.events.kernels.kinematic`) and the hysteresis
  (definitions and measured figures in its docstring, ``docs/precision.md``).
* :mod:`~collisio.events.guards` -- Hertz contact time against the dump
  interval, :class:`DataQualityWarning`.
* :mod:`~collisio.events.clogs` -- clog / arch-removal detection from the
  trajectory and from the sidecar's log.
* :mod:`~collisio.events.extractor` -- :class:`EventExtractor`, one frame at a
  time, with a checkpoint state.

The events layer never opens a file nor a store: streaming frames into a store
(``extract``, ``run``) is :mod:`collisio.workflows.extraction`; the old names
``collisio.events.extract`` and ``collisio.events.run`` still resolve there for
one release, with a :class:`DeprecationWarning`.

A collision is a pair in contact at frame t and not at frame t-1 (Arevalo
2022).  Tables and flags are documented in :mod:`collisio.schema` and
``docs/ARCHITECTURE.md``; the store in :mod:`collisio.store`.
"""

from collisio.lazy import lazy_exports

#: Public name -> module; imported on first access (PEP 562), so that importing a light
#: submodule such as :mod:`collisio.schema` (the store does) loads no numba.
_EXPORTS = {
    "DataQualityWarning": "collisio.events.guards",
    "EventExtractor": "collisio.events.extractor",
    "ExtractorConfig": "collisio.events.extractor",
    "FRAME_COLUMNS": "collisio.events.extractor",
    "contact_geometry": "collisio.events.kernels",
    "find_contacts": "collisio.events.kernels",
    "hertz_contact_time": "collisio.physics",
    "match_sorted": "collisio.events.kernels",
    "pair_keys": "collisio.events.kernels",
    "split_keys": "collisio.events.kernels",
}

#: Moved names -> their new module (DeprecationWarning on access; removed next release).
_MOVED = {"extract": "collisio.workflows.extraction", "run": "collisio.workflows.extraction"}

__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, moved=_MOVED)
