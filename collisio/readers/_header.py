"""The ``ITEM:`` header of one dump frame (``dump custom``/``atom`` or ``dump local``)."""

from __future__ import annotations

from dataclasses import dataclass
from math import isfinite

import numpy as np

__all__ = ["FrameHeader", "HeaderError", "count_error", "parse_header"]

_MAX_HEADER_LINES = 64
#: Bytes of a frame looked at for its header (and the start of its first data line).
_MAX_HEADER_BYTES = 16384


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
    units : str or None
        The ``ITEM: UNITS`` value (LAMMPS's ``units`` style, ``dump_modify
        units yes``), written once before a file's first frame; None elsewhere.
    time : float or None
        The ``ITEM: TIME`` value (``dump_modify time yes``): the simulated time
        of the frame in the dump's time unit.
    text : tuple of int
        Columns that hold text (e.g. ``element``, or ``type`` written as type
        labels): parsed as skipped tokens, never as numbers.
    count_pos : int
        Offset in the frame's bytes of the ``NUMBER OF`` value line (where a
        count the file cannot hold is reported).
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
    units: str | None = None
    time: float | None = None
    text: tuple[int, ...] = ()
    count_pos: int = 0

    def with_own_arrays(self) -> FrameHeader:
        """The same header with copies of ``box`` and ``tilt`` (a header reused for another
        frame must not share them); cheaper than ``dataclasses.replace``."""
        return FrameHeader(
            self.step, self.count, self.box.copy(), self.periodic,
            None if self.tilt is None else self.tilt.copy(), self.columns, self.kind,
            self.body, self.body_line, self.units, self.time, self.text, self.count_pos,
        )


#: LAMMPS's ``bigint`` (int64) bounds every step and count.
MAX_BIGINT = 2**63 - 1

#: Columns that must hold numbers (a letter there is damage, not a text column).
NUMERIC = frozenset(
    "id x y z xu yu zu xs ys zs xsu ysu zsu ix iy iz vx vy vz fx fy fz radius diameter "
    "mass omegax omegay omegaz".split()
)
#: Columns LAMMPS always writes as text.
TEXT = frozenset({"element"})

_LETTER = frozenset(b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_")


def _int(text: bytes, rel: int, what: str) -> int:
    try:
        v = int(text)
    except ValueError:
        got = text.strip()[:40]
        raise HeaderError(rel - 1, f"{what} must be an integer, got {got!r}") from None
    if not 0 <= v <= MAX_BIGINT:
        raise HeaderError(
            rel - 1,
            f"{what} is {v}: LAMMPS writes a number from 0 to 2^63-1 here; the header is "
            "damaged",
        )
    return v


def count_error(header: FrameHeader) -> str:
    """The message of a count that the rest of the file cannot hold."""
    return (
        f"NUMBER OF {header.kind} is {header.count}, more than the rest of the file can "
        "hold before the next frame; the header is damaged"
    )


def text_columns(columns: tuple[str, ...], first_line: bytes | None) -> tuple[int, ...]:
    """Indices of the columns that hold text: named ``element``, or (outside
    :data:`NUMERIC`) a token of the first data line that starts with a letter
    (not ``nan``/``inf``)."""
    tokens = first_line.split() if first_line is not None else []
    out = []
    for k, name in enumerate(columns):
        if name in TEXT:
            out.append(k)
        elif name not in NUMERIC and k < len(tokens) and tokens[k][0] in _LETTER:
            low = tokens[k].lower()
            if not (low.startswith(b"nan") or low.startswith(b"inf")):
                out.append(k)
    return tuple(out)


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
    units: str | None = None
    time: float | None = None
    count_pos = 0
    pieces = bytes(data[:_MAX_HEADER_BYTES]).split(b"\n", _MAX_HEADER_LINES)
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
            if step is not None:
                raise HeaderError(item_rel, "a second ITEM: TIMESTEP before ITEM: ATOMS")
            step = _int(line(), rel, "the TIMESTEP")
        elif item == "UNITS":
            units = line().strip().decode("ascii", "replace")[:40]
        elif item == "TIME":
            r0 = rel
            v = line().strip()
            try:
                time = float(v)
            except ValueError:
                raise HeaderError(r0, f"ITEM: TIME must be a number, got {v[:40]!r}") from None
            if not isfinite(time):
                raise HeaderError(r0, "ITEM: TIME is NaN or inf")
        elif item in ("NUMBER OF ATOMS", "NUMBER OF ENTRIES"):
            count_pos = pos
            count = _int(line(), rel, item)
            if count < 0:
                raise HeaderError(rel - 1, f"{item} is negative ({count})")
        elif item.startswith("BOX BOUNDS"):
            words = item.split()[2:]
            if words[:2] == ["abc", "origin"]:
                raise HeaderError(
                    item_rel,
                    "a general triclinic box (ITEM: BOX BOUNDS abc origin) is not supported; "
                    "write the dump without 'dump_modify triclinic/general yes' (LAMMPS then "
                    "writes the restricted triclinic box, which collisio reads)",
                )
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
            # Python floats, not small numpy arrays: a series of one-frame files parses
            # one header a file (same IEEE arithmetic, so the same bits).
            if triclinic:
                (x0, x1, xy), (y0, y1, xz), (z0, z1, yz) = rows
                tilt_t = (xy, xz, yz)
                bounds = [[x0 - min(0.0, xy, xz, xy + xz), x1 - max(0.0, xy, xz, xy + xz)],
                          [y0 - min(0.0, yz), y1 - max(0.0, yz)], [z0, z1]]
            else:
                tilt_t = None
                bounds = rows
            # float subtraction overflows to inf (no exception), as numpy's did
            if not all(isfinite(v) for lo, hi in bounds for v in (lo, hi, hi - lo)):
                raise HeaderError(rel - 3, "BOX BOUNDS contain NaN or inf (or overflow)")
            if tilt_t is not None and not all(isfinite(v) for v in tilt_t):
                raise HeaderError(rel - 3, "the box's tilt factors are NaN or inf")
            for k, (lo, hi) in enumerate(bounds):
                if hi < lo:
                    raise HeaderError(
                        rel - 3 + k,
                        f"BOX BOUNDS: the upper bound {hi:g} is below the lower bound "
                        f"{lo:g}; the header is damaged",
                    )
            box = np.array(bounds, dtype=np.float64)
            if tilt_t is not None:
                tilt = np.array(tilt_t, dtype=np.float64)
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
            first = None
            if count > 0:
                # the first data line decides the text columns; of a line longer than
                # the bytes looked at, its first tokens
                if rel >= complete and len(data) < _MAX_HEADER_BYTES:
                    raise HeaderError(rel, "the frame's header is cut short (truncated file?)",
                                      truncated=True)
                first = pieces[rel].split(b"\n", 1)[0]
            text = text_columns(columns, first)
            return FrameHeader(
                step, count, box, periodic, tilt, columns, kind, pos, rel, units, time, text,
                count_pos,
            )
        else:
            # Other one-value items (none known today): skip the value line.
            line()
    raise HeaderError(0, "no 'ITEM: ATOMS' line in the first 64 lines of the frame")
