"""Lazy public names of a package (PEP 562): imported from their module on first access.

A package lists ``name -> module`` and takes its ``__getattr__``/``__dir__`` from
:func:`lazy_exports`, so that importing it loads none of those modules; moved
names resolve through :func:`collisio.deprecation.moved_attribute`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping
from importlib import import_module
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: Mapping[str, str], *,
                 moved: Mapping[str, str] | None = None
                 ) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package`` (its ``__name__``).

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : mapping of str to str
        Public name -> the module it is imported from on first access (then
        cached in the package's namespace).
    moved : mapping of str to str, optional
        Old names -> their new module, resolved with a ``DeprecationWarning``.
    """
    moved = dict(moved or {})

    def __getattr__(name: str) -> Any:
        if name in moved:
            from collisio.deprecation import moved_attribute

            return moved_attribute(package, name, moved[name])
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(exports[name]), name)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__() -> list[str]:
        return sorted([*vars(sys.modules[package]), *exports])

    return __getattr__, __dir__
