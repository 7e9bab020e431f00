"""Deprecation aliases of moved names: resolved by module name on first access.

A moved module keeps a stub whose ``__getattr__`` calls :func:`moved_attribute`,
and a package maps moved names in its ``__getattr__``.  The target is imported
by name (:func:`importlib.import_module`) on access only, so a stub adds no
import to its layer; ``tests/test_layering.py`` checks the stubs' targets exist.
"""

from __future__ import annotations

import warnings
from importlib import import_module
from typing import Any

__all__ = ["moved_attribute"]


def moved_attribute(old_module: str, name: str, new_module: str, *,
                    new_name: str | None = None) -> Any:
    """``new_module.new_name``, with a :class:`DeprecationWarning` naming the new place.

    Raises
    ------
    AttributeError
        If ``new_module`` has no such name (as a missing attribute of ``old_module``).
    """
    target = import_module(new_module)
    attr = new_name or name
    if name.startswith("__") or not hasattr(target, attr):
        raise AttributeError(f"module {old_module!r} has no attribute {name!r}")
    warnings.warn(f"{old_module}.{name} moved to {new_module}.{attr}; the old name goes in "
                  "the next release", DeprecationWarning, stacklevel=3)
    return getattr(target, attr)
