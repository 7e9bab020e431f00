"""collisio.readers: LIGGGHTS/LAMMPS dump ingestion.

- :func:`open_dump` -> :class:`DumpTrajectory` of :class:`Frame` (``dump custom``),
- :func:`open_local_dump` -> :class:`LocalDumpTrajectory` of :class:`LocalFrame`
  (``dump local`` of ``compute pair/gran/local``),
- :func:`write_dump`, a ``dump custom`` writer,
- :func:`read_print_series`, a ``fix print`` series (the deck's ``energy.txt``),
- ``collisio.readers.mda`` (import it to register the MDAnalysis ``"LIGGGHTS"``
  format) and the xarray backend ``engine="liggghts"``.

Names are imported lazily, so ``import collisio.readers`` does not import numba.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "DumpTrajectory",
    "DumpWarning",
    "FileHead",
    "Frame",
    "FrameBlock",
    "LocalDumpTrajectory",
    "LocalFrame",
    "open_dump",
    "open_local_dump",
    "read_print_series",
    "write_dump",
]

_WHERE = {
    "DumpTrajectory": "dump",
    "DumpWarning": "dump",
    "FileHead": "dump",
    "open_dump": "dump",
    "Frame": "frame",
    "FrameBlock": "block",
    "LocalDumpTrajectory": "local",
    "LocalFrame": "local",
    "open_local_dump": "local",
    "write_dump": "writer",
    "read_print_series": "series",
}


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        mod = importlib.import_module(f"collisio.readers.{_WHERE[name]}")
        return getattr(mod, name)
    raise AttributeError(f"module 'collisio.readers' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
