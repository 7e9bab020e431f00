"""Write frames as a LAMMPS/LIGGGHTS ``dump custom`` text file: :func:`write_dump`.

Used for write->read round trips and to re-print real dumps at a lower
precision (``fmt="%g"`` is LIGGGHTS's default), e.g. to measure what ``%g``
does to contact detection.
"""

from __future__ import annotations

import bz2
import lzma
import os
from collections.abc import Iterable, Sequence
from typing import BinaryIO

import numpy as np

from collisio.errors import ParameterError
from collisio.readers.frame import Frame

__all__ = ["write_dump"]


def _open_out(path: str, compresslevel: int | None) -> BinaryIO:
    if path.endswith(".gz"):
        from isal import igzip

        return igzip.open(path, "wb", compresslevel=1 if compresslevel is None else compresslevel)
    if path.endswith(".bz2"):
        return bz2.open(path, "wb", compresslevel=9 if compresslevel is None else compresslevel)
    if path.endswith(".xz"):
        return lzma.open(path, "wb", preset=compresslevel)
    return open(path, "wb")


def _box_lines(frame: Frame) -> str:
    flags = " ".join("pp" if p else "ff" for p in frame.periodic)
    box = np.asarray(frame.box, dtype=np.float64)
    if frame.tilt is None:
        rows = [f"{lo:.17g} {hi:.17g}" for lo, hi in box]
        return f"ITEM: BOX BOUNDS {flags}\n" + "\n".join(rows) + "\n"
    xy, xz, yz = (float(t) for t in frame.tilt)
    bounds = [
        (box[0, 0] + min(0.0, xy, xz, xy + xz), box[0, 1] + max(0.0, xy, xz, xy + xz), xy),
        (box[1, 0] + min(0.0, yz), box[1, 1] + max(0.0, yz), xz),
        (box[2, 0], box[2, 1], yz),
    ]
    rows = [f"{lo:.17g} {hi:.17g} {t:.17g}" for lo, hi, t in bounds]
    return f"ITEM: BOX BOUNDS xy xz yz {flags}\n" + "\n".join(rows) + "\n"


def format_frame(frame: Frame, columns: Sequence[str], fmt: str) -> bytes:
    """One frame as dump text (header and data lines), ASCII bytes."""
    arrays = []
    fmts = []
    for name in columns:
        if name == "id" and "id" not in frame.columns:
            a = frame.ids
        else:
            a = np.asarray(frame.columns[name])
        if a.shape != (frame.natoms,):
            raise ParameterError(
                f"column {name!r} of the frame at step {frame.step} has shape {a.shape}, "
                f"expected ({frame.natoms},)"
            )
        if a.dtype.kind in "iub":
            arrays.append(a.astype(np.int64).tolist())
            fmts.append("%d")
        else:
            arrays.append(a.astype(np.float64).tolist())
            fmts.append(fmt)
    row = " ".join(fmts) + "\n"
    head = (
        f"ITEM: TIMESTEP\n{int(frame.step)}\nITEM: NUMBER OF ATOMS\n{frame.natoms}\n"
        + _box_lines(frame)
        + "ITEM: ATOMS "
        + " ".join(columns)
        + "\n"
    )
    body = "".join(row % r for r in zip(*arrays, strict=True)) if arrays else ""
    return (head + body).encode("ascii")


def write_dump(
    path: str | os.PathLike[str],
    frames: Frame | Iterable[Frame],
    fmt: str = "%.15g",
    *,
    columns: Sequence[str] | None = None,
    compresslevel: int | None = None,
) -> int:
    """Write frames as one multi-frame ``dump custom`` text file.

    Parameters
    ----------
    path : path
        Output file; ``.gz`` (isal), ``.bz2`` and ``.xz`` suffixes compress.
    frames : Frame or iterable of Frame
        Written in the order given, rows in each frame's id order.
    fmt : str
        printf format of the float columns (``"%g"`` = LIGGGHTS's default, 6
        significant digits; ``"%.17g"`` round-trips binary64 exactly).  Integer
        columns (``id``, ``type``) are written with ``%d``; the box with ``%.17g``.
    columns : sequence of str, optional
        Columns to write, in order; default: ``id`` then every column of the
        first frame (derived ones such as ``x`` from ``xs`` included).
    compresslevel : int, optional
        Compression level for compressed outputs.

    Returns
    -------
    int
        Number of frames written.
    """
    if isinstance(frames, Frame):
        frames = [frames]
    try:
        fmt % 1.0
    except (TypeError, ValueError):
        raise ParameterError(f"fmt={fmt!r} is not a printf format for one float") from None
    n = 0
    with _open_out(os.fspath(path), compresslevel) as f:
        for frame in frames:
            cols = list(columns) if columns is not None else None
            if cols is None:
                cols = ["id"] + [c for c in frame.columns if c != "id"]
            f.write(format_frame(frame, cols, fmt))
            n += 1
    return n
