"""``run``: dump files + sidecar -> event store, resuming when the store exists.

This is what ``collisio analyze`` calls.  Inputs are checked against the
store: the store remembers its input files (absolute path, size, and a
SHA-256 of their first 64 KiB).  Running again is allowed when the same files
grew (and optionally new files were appended to the series); anything else
(another file, a shrunk or rewritten file, other parameters) raises
:class:`~collisio.errors.StoreError` unless ``rebuild=True``, which deletes
the store's segments and starts from scratch.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from collisio.errors import StoreError

__all__ = ["HEAD_BYTES", "fingerprint", "run"]

#: Bytes hashed at the head of each input file.
HEAD_BYTES = 65536


def _head_hash(path: str | os.PathLike[str], nbytes: int) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read(nbytes)).hexdigest()


def fingerprint(paths: Sequence[str | os.PathLike[str]]) -> list[dict[str, Any]]:
    """``[{"path", "size", "head_bytes", "head_sha256"}]`` of each input file.

    ``head_sha256`` hashes the first ``head_bytes = min(size, HEAD_BYTES)`` bytes.
    """
    out = []
    for p in paths:
        ap = Path(p).resolve()
        size = ap.stat().st_size
        nb = min(size, HEAD_BYTES)
        out.append({"path": str(ap), "size": size, "head_bytes": nb,
                    "head_sha256": _head_hash(ap, nb)})
    return out


def _check_grown(store_path: Path, old: list[dict[str, Any]], new: list[dict[str, Any]]) -> None:
    if len(new) < len(old):
        raise StoreError(f"{store_path}: store was built from {len(old)} file(s), now given "
                         f"{len(new)}; pass the same files (or rebuild=True / --rebuild)")
    for o, n in zip(old, new, strict=False):
        if o["path"] != n["path"]:
            raise StoreError(f"{store_path}: store was built from {o['path']}, not "
                             f"{n['path']}; analyze into a new store (or rebuild=True)")
        if n["size"] < o["size"] or _head_hash(n["path"], o["head_bytes"]) != o["head_sha256"]:
            raise StoreError(f"{store_path}: {n['path']} changed since the store was built "
                             "(shrunk or rewritten, not appended to); rebuild=True / --rebuild")


def run(dump_paths: Sequence[str | os.PathLike[str]], store_dir: str | os.PathLike[str], *,
        sidecar: str | os.PathLike[str] | dict[str, Any] | None = None,
        rebuild: bool = False,
        progress: Callable[[int, int | None], None] | None = None,
        **options: Any) -> dict[str, Any]:
    """Open the dumps, load the sidecar, and extract (or resume) into ``store_dir``.

    Parameters
    ----------
    dump_paths : sequence of path-like
        Trajectory dump files (one series, in order).
    store_dir : path-like
        Event store folder (created when missing).
    sidecar : path-like or dict, optional
        ``run.json`` (or its loaded dict); default: found beside the first dump.
    rebuild : bool
        Delete an existing store built from other inputs or parameters and start over.
    progress : callable, optional
        ``progress(frames_done, frames_total_or_None)``.
    **options
        Passed to :func:`collisio.events.extract` (``dt``, ``geometry``,
        ``material``, ``correction``, ``precision``, ``sample_every``, ...).

    Returns
    -------
    dict
        The summary of :func:`collisio.events.extract`.
    """
    from collisio.events.pipeline import extract
    from collisio.readers import open_dump
    from collisio.sidecar import find_sidecar, load_sidecar
    from collisio.store import EventStore

    paths = [Path(p) for p in dump_paths]
    if not paths:
        raise StoreError("no dump files given")
    if isinstance(sidecar, dict):
        info = sidecar
    else:
        sp = sidecar if sidecar is not None else find_sidecar(paths)
        info = load_sidecar(sp) if sp is not None else None
    inputs = fingerprint(paths)
    with EventStore.open(store_dir, "a") as st:
        if not st.is_empty:
            old = (st.attrs.get("inputs") or [])
            try:
                _check_grown(st.path, old, inputs)
            except StoreError:
                if not rebuild:
                    raise
                st.clear()
        traj = open_dump([str(p) for p in paths])
        try:
            return _extract_rebuilding(extract, traj, st, info, inputs, rebuild, progress,
                                       options)
        finally:
            close = getattr(traj, "close", None)
            if close is not None:
                close()


def _extract_rebuilding(extract, traj, st, info, inputs, rebuild, progress, options):
    try:
        return extract(traj, st, sidecar=info, inputs=inputs, progress=progress, **options)
    except StoreError:
        if not rebuild or st.is_empty:
            raise
        st.clear()
        return extract(traj, st, sidecar=info, inputs=inputs, progress=progress, **options)
