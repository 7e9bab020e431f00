"""Deprecated: moved to :mod:`collisio.report.reproduction` (kept one release, with a
DeprecationWarning)."""

from __future__ import annotations

from typing import Any

from collisio.deprecation import moved_attribute

__all__: list[str] = []


def __getattr__(name: str) -> Any:
    return moved_attribute(__name__, name, "collisio.report.reproduction")
