"""The ``ITEM:`` header of one dump frame (``dump custom``/``atom`` or ``dump local``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FrameHeader", "HeaderError", "parse_header"]

_MAX_HEADER_LINES = 64


class HeaderError(Exception):
    """Internal: a header problem at a line relative to the frame's first line (0-based).

    ``truncated`` is True when the header's lines simply ran out (a cut file).
    """

    def __init__(self, rel_line: int, message: str, truncated: bool = False) -> None:
        super().__init__(message)
        self.rel_line = rel_line
        self.message = message
        self.truncated = truncated


@dataclass(frozen=True, slots=True)
class FrameHeader:
    """What the ``ITEM:`` lines of a frame say.

    Attributes
    ----------
    step : int
        Timestep.
    count : int
        ``NUMBER OF ATOMS`` (or ``NUMBER OF ENTRIES`` for ``dump local``).
    box : ndarray, shape (3, 2), float64
        ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` in the dump's length unit; for
        a triclinic box the origin cell's bounds (the printed bounding box
        minus the tilt extents, as LAMMPS defines them).
    periodic : tuple of 3 bool
        True where the boundary flag is ``pp``.
    tilt : ndarray, shape (3,), or None
        ``(xy, xz, yz)`` for a triclinic box.
    columns : tuple of str
        Column names of the ``ITEM: ATOMS``/``ITEM: ENTRIES`` line.
    kind : str
        ``"ATOMS"`` or ``"ENTRIES"``.
    body : int
        Offset in the frame's bytes of the first data line.
    body_line : int
        0-based line of the first data line within the frame.
    """

    step: int
    count: int
    box: np.ndarray
    periodic: tuple[bool, bool, bool]
    tilt: np.ndarray | None
    columns: tuple[str, ...]
    kind: str
    body: int
    body_line: int


def _int(text: bytes, rel: int, what: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise HeaderError(rel, f"{what} must be an integer, got {text.strip()[:40]!r}") from None


def parse_header(data: bytes | memoryview) -> FrameHeader:
    """Parse the header of a frame whose bytes start at ``ITEM: TIMESTEP``.

    Raises
    ------
    HeaderError
        With the 0-based line within the frame and what is wrong.
    """
    pos = 0
    rel = 0
    step = count = None
    box = None
    periodic = (False, False, False)
    tilt = None
    pieces = bytes(data[:16384]).split(b"\n", _MAX_HEADER_LINES)
    complete = len(pieces) - 1  # the last piece has no newline after it

    def line() -> bytes:
        nonlocal pos, rel
        if rel >= complete:  # a header line must end with a newline
            raise HeaderError(rel, "the frame's header is cut short (truncated file?)",
                              truncated=True)
        out = pieces[rel]
        pos += len(out) + 1
        rel += 1
        return out.rstrip(b"\r")

    while rel < _MAX_HEADER_LINES:
        item_rel = rel
        text = line()
        if not text.startswith(b"ITEM:"):
            raise HeaderError(item_rel, f"expected an 'ITEM:' line, got {text[:60]!r}")
        item = text[5:].strip().decode("ascii", "replace")
        if item == "TIMESTEP":
            step = _int(line(), rel, "the TIMESTEP")
        elif item in ("NUMBER OF ATOMS", "NUMBER OF ENTRIES"):
            count = _int(line(), rel, item)
            if count < 0:
                raise HeaderError(rel - 1, f"{item} is negative ({count})")
        elif item.startswith("BOX BOUNDS"):
            words = item.split()[2:]
            triclinic = words[:3] == ["xy", "xz", "yz"]
            flags = words[3:] if triclinic else words
            if flags:
                if len(flags) != 3:
                    raise HeaderError(item_rel, f"expected 3 boundary flags, got {flags}")
                periodic = tuple(f == "pp" for f in flags)  # type: ignore[assignment]
            rows = []
            for _ in range(3):
                r0 = rel
                vals = line().split()
                want = 3 if triclinic else 2
                if len(vals) != want:
                    raise HeaderError(r0, f"a BOX BOUNDS line needs {want} numbers, got {vals}")
                try:
                    rows.append([float(v) for v in vals])
                except ValueError:
                    raise HeaderError(r0, f"BOX BOUNDS values are not numbers: {vals}") from None
            b = np.array(rows, dtype=np.float64)
            if triclinic:
                xy, xz, yz = b[0, 2], b[1, 2], b[2, 2]
                tilt = np.array([xy, xz, yz])
                box = np.empty((3, 2))
                box[0, 0] = b[0, 0] - min(0.0, xy, xz, xy + xz)
                box[0, 1] = b[0, 1] - max(0.0, xy, xz, xy + xz)
                box[1, 0] = b[1, 0] - min(0.0, yz)
                box[1, 1] = b[1, 1] - max(0.0, yz)
                box[2] = b[2, :2]
            else:
                box = b
            if not np.all(np.isfinite(box)):
                raise HeaderError(rel - 3, "BOX BOUNDS contain NaN or inf")
        elif item.startswith("ATOMS") or item.startswith("ENTRIES"):
            kind = "ATOMS" if item.startswith("ATOMS") else "ENTRIES"
            columns = tuple(item.split()[1:])
            if step is None or count is None:
                raise HeaderError(item_rel, f"ITEM: {kind} before TIMESTEP and NUMBER OF {kind}")
            if not columns:
                raise HeaderError(item_rel, f"ITEM: {kind} names no columns")
            if len(set(columns)) != len(columns):
                dup = sorted({c for c in columns if columns.count(c) > 1})
                raise HeaderError(item_rel, f"column name(s) {dup} appear twice")
            if box is None:
                box = np.full((3, 2), np.nan)
            return FrameHeader(step, count, box, periodic, tilt, columns, kind, pos, rel)
        else:
            # Optional items of newer LAMMPS (UNITS, TIME) carry one value line.
            line()
    raise HeaderError(0, "no 'ITEM: ATOMS' line in the first 64 lines of the frame")
