"""collisio.events: contact kernels, collision events and the extraction pipeline.

Layers (each module small, named for what it owns):

* :mod:`~collisio.events.kernels` -- numba kernels, arrays in, arrays out,
  ``@njit(cache=True, nogil=True)``, compiled on first call (never at import):
  :func:`find_contacts` (cell list, periodic axes), :func:`match_sorted`
  (sorted-merge diff of int64 pair keys), :func:`contact_geometry`.
* :mod:`~collisio.events.precision` -- printed-precision bound and the
  hysteresis correction of ``%g`` contact flips (measured figures in its docstring).
* :mod:`~collisio.events.guards` -- Hertz contact time against the dump
  interval, :class:`DataQualityWarning`.
* :mod:`~collisio.events.clogs` -- clog / arch-removal detection from the
  trajectory and from the sidecar's log.
* :mod:`~collisio.events.schema` -- the table columns, units and flag bits.
* :mod:`~collisio.events.extractor` -- :class:`EventExtractor`, one frame at a
  time, with a checkpoint state.
* :mod:`~collisio.events.pipeline` -- :func:`extract`: frames -> store, resumable.
* :mod:`~collisio.events.runner` -- :func:`run`: dump files + sidecar -> store
  (what ``collisio analyze`` calls), with input fingerprints.

A collision is a pair in contact at frame t and not at frame t-1 (Arevalo
2022).  Tables and flags are documented in :mod:`collisio.events.schema` and
``docs/ARCHITECTURE.md``; the store in :mod:`collisio.store`.
"""

from collisio.events.extractor import EventExtractor, ExtractorConfig
from collisio.events.guards import DataQualityWarning, hertz_contact_time
from collisio.events.kernels import (
    contact_geometry,
    find_contacts,
    match_sorted,
    pair_keys,
    split_keys,
)
from collisio.events.pipeline import extract
from collisio.events.runner import run

__all__ = ["DataQualityWarning", "EventExtractor", "ExtractorConfig", "contact_geometry",
           "extract", "find_contacts", "hertz_contact_time", "match_sorted", "pair_keys", "run",
           "split_keys"]
