"""collisio.events: contact kernels, collision events and the extraction pipeline.

Layers (each module small, named for what it owns):

* :mod:`~collisio.events.kernels` -- numba kernels, arrays in, arrays out,
  ``@njit(cache=True, nogil=True)``, compiled on first call (never at import):
  :func:`find_contacts` (cell list, periodic axes), :func:`match_sorted`
  (sorted-merge diff of int64 pair keys), :func:`contact_geometry`.
* :mod:`~collisio.events.precision` -- printed-precision bound and the
  corrections of ``%g`` contact flips: the kinematic one (the default; its
  kernels in :mod:`~collisio.events.kernels.kinematic`) and the hysteresis
  (definitions and measured figures in its docstring, ``docs/precision.md``).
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

from importlib import import_module
from typing import Any

#: Public name -> module; imported on first access (PEP 562), so that importing a light
#: submodule such as :mod:`collisio.events.schema` (the store does) loads no numba.
_EXPORTS = {
    "DataQualityWarning": "collisio.events.guards",
    "EventExtractor": "collisio.events.extractor",
    "ExtractorConfig": "collisio.events.extractor",
    "contact_geometry": "collisio.events.kernels",
    "extract": "collisio.events.pipeline",
    "find_contacts": "collisio.events.kernels",
    "hertz_contact_time": "collisio.physics",
    "match_sorted": "collisio.events.kernels",
    "pair_keys": "collisio.events.kernels",
    "run": "collisio.events.runner",
    "split_keys": "collisio.events.kernels",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'collisio.events' has no attribute {name!r}")
    value = getattr(import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
