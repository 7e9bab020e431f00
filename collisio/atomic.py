"""One atomic write for every file collisio produces: a temporary file, then ``os.replace``.

A reader never sees a half-written file: the data go to a temporary file in the
same folder, which replaces the target in one rename once it is complete (and,
with ``durable=True``, flushed to disk with its folder).  A failed write leaves
the target as it was and removes the temporary file.

:func:`atomic_path` is the primitive (for writers that want a path, such as
``to_netcdf`` or ``np.savez``); :func:`write_bytes`, :func:`write_text` and
:func:`write_netcdf` cover the common cases.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["atomic_path", "fsync_dir", "write_bytes", "write_netcdf", "write_text"]


def fsync_dir(path: str | os.PathLike[str]) -> None:
    """Flush a folder's entries (a rename into it) to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, suffix: str = "",
                durable: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path``.

    Parameters
    ----------
    path : path-like
        The file to write.
    suffix : str, optional
        Ending of the temporary name (e.g. ``".npz"``, which ``np.savez`` would
        otherwise append).
    durable : bool, optional
        Flush the file and its folder to disk (for the event store's files).

    Yields
    ------
    Path
        ``.<name>.tmp-<pid><suffix>`` in the same folder.
    """
    dst = Path(path)
    tmp = dst.with_name(f".{dst.name}.tmp-{os.getpid()}{suffix}")
    try:
        yield tmp
        if durable:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, dst)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    if durable:
        fsync_dir(dst.parent)


def write_bytes(path: str | os.PathLike[str], data: bytes, *, durable: bool = False) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path, durable=durable) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | os.PathLike[str], text: str, *, encoding: str | None = None,
               durable: bool = False) -> None:
    """Write ``text`` to ``path`` atomically (``encoding`` as :meth:`Path.write_text`)."""
    with atomic_path(path, durable=durable) as tmp:
        tmp.write_text(text, encoding=encoding)


def write_netcdf(ds: Any, path: str | os.PathLike[str], **kwargs: Any) -> None:
    """``ds.to_netcdf`` into ``path`` atomically (an xarray or plain dataset).

    ``kwargs`` go to ``to_netcdf`` (``engine``, ``encoding``, ...).
    """
    with atomic_path(path, suffix=".nc") as tmp:
        ds.to_netcdf(tmp, **kwargs)
