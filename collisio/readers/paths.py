"""Expanding the paths a user gives (files, globs, lists) into dump files; no numba here."""

from __future__ import annotations

import glob as _glob
import os
from collections.abc import Iterable

from collisio.errors import DumpFormatError

__all__ = ["PathArg", "expand_paths"]

PathArg = str | os.PathLike[str] | Iterable[str | os.PathLike[str]]


def expand_paths(paths: PathArg) -> list[str]:
    """Expand a path, a glob or a list of either into a list of existing files.

    Raises
    ------
    DumpFormatError
        When a path does not exist or a glob matches nothing.
    """
    items = [paths] if isinstance(paths, str | os.PathLike) else list(paths)
    out: list[str] = []
    for item in items:
        p = os.fspath(item)
        if _glob.has_magic(p) and not os.path.exists(p):
            hits = sorted(_glob.glob(p))
            if not hits:
                raise DumpFormatError(p, None, "the glob matches no file; check the pattern")
            out.extend(hits)
        elif os.path.isfile(p):
            out.append(p)
        else:
            raise DumpFormatError(p, None, "no such file; check the path")
    if not out:
        raise DumpFormatError("<none>", None, "no dump file given")
    return out
