"""Deprecated: moved to :mod:`collisio.workflows.parameters` and, for the log,
:mod:`collisio.readers.log` (kept one release, with a DeprecationWarning)."""

from __future__ import annotations

from typing import Any

from collisio.deprecation import moved_attribute

__all__: list[str] = []

_LOG = {"LOG_NAMES", "find_log", "timestep_from_log"}


def __getattr__(name: str) -> Any:
    new = "collisio.readers.log" if name in _LOG else "collisio.workflows.parameters"
    return moved_attribute(__name__, name, new)
