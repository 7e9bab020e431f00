"""The ``ITEM:`` header of one dump frame (``dump custom``/``atom`` or ``dump local``)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import isfinite

import numpy as np

__all__ = ["FrameHeader", "HeaderError", "HeaderShape", "count_error", "parse_header",
           "parse_like", "shape_of"]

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
    named, open_ = _column_kinds(columns)
    if not open_:
        return named
    tokens = first_line.split() if first_line is not None else []
    found = []
    for k in open_:
        if k < len(tokens) and tokens[k][0] in _LETTER:
            low = tokens[k].lower()
            if not (low.startswith(b"nan") or low.startswith(b"inf")):
                found.append(k)
    return tuple(sorted((*named, *found))) if found else named


@lru_cache(maxsize=64)
def _column_kinds(columns: tuple[str, ...]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """``(text, open)``: the columns named as text (:data:`TEXT`), and those neither
    text nor :data:`NUMERIC`, whose first data line decides."""
    return (tuple(k for k, name in enumerate(columns) if name in TEXT),
            tuple(k for k, name in enumerate(columns) if name not in TEXT
                  and name not in NUMERIC))


@lru_cache(maxsize=64)
def _box_item(item: str) -> tuple[bool, tuple[bool, bool, bool] | None, list[str]]:
    """``(triclinic, periodic or None, flags)`` of a ``BOX BOUNDS ...`` item (its words
    after ``BOX BOUNDS``; ``flags`` are checked by the caller)."""
    words = item.split()[2:]
    triclinic = words[:3] == ["xy", "xz", "yz"]
    flags = words[3:] if triclinic else words
    periodic = tuple(f == "pp" for f in flags) if len(flags) == 3 else None
    return triclinic, periodic, flags  # type: ignore[return-value]


def _box(rows: list[list[float]], triclinic: bool, rel: int) -> tuple[np.ndarray,
                                                                       np.ndarray | None]:
    """The (3, 2) box and the tilt (or None) of the BOX BOUNDS rows ending before line
    `rel`, checked: finite, finite extents, upper bounds not below lower ones."""
    tilt = None
    if triclinic:
        xy, xz, yz = rows[0][2], rows[1][2], rows[2][2]
        tilt = (xy, xz, yz)
        bounds = [
            (rows[0][0] - min(0.0, xy, xz, xy + xz), rows[0][1] - max(0.0, xy, xz, xy + xz)),
            (rows[1][0] - min(0.0, yz), rows[1][1] - max(0.0, yz)),
            (rows[2][0], rows[2][1]),
        ]
    else:
        bounds = [(r[0], r[1]) for r in rows]
    # Python floats: an overflowing extent is inf, inf - inf is NaN, no exception
    if not all(isfinite(lo) and isfinite(hi) and isfinite(hi - lo) for lo, hi in bounds):
        raise HeaderError(rel - 3, "BOX BOUNDS contain NaN or inf (or overflow)")
    if tilt is not None and not all(isfinite(t) for t in tilt):
        raise HeaderError(rel - 3, "the box's tilt factors are NaN or inf")
    for k, (lo, hi) in enumerate(bounds):
        if hi < lo:
            raise HeaderError(
                rel - 3 + k,
                f"BOX BOUNDS: the upper bound {hi:g} is below the lower bound {lo:g}; the "
                "header is damaged",
            )
    return (np.array(bounds, dtype=np.float64),
            None if tilt is None else np.array(tilt, dtype=np.float64))


def parse_header(data: bytes | memoryview) -> FrameHeader:
    """Parse the header of a frame whose bytes start at ``ITEM: TIMESTEP``.

    Only the first :data:`_MAX_HEADER_LINES` lines and :data:`_MAX_HEADER_BYTES`
    bytes are looked at.

    Raises
    ------
    HeaderError
        With the 0-based line within the frame and what is wrong.
    """
    buf = bytes(data[:_MAX_HEADER_BYTES])
    pos = 0
    rel = 0
    step = count = None
    box = None
    periodic: tuple[bool, bool, bool] = (False, False, False)
    tilt = None
    units: str | None = None
    time: float | None = None
    count_pos = 0

    def line() -> bytes:
        nonlocal pos, rel
        end = buf.find(b"\n", pos) if rel < _MAX_HEADER_LINES else -1
        if end < 0:  # a header line must end with a newline
            raise HeaderError(rel, "the frame's header is cut short (truncated file?)",
                              truncated=True)
        out = buf[pos:end]
        pos = end + 1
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
            if item.split()[2:4] == ["abc", "origin"]:
                raise HeaderError(
                    item_rel,
                    "a general triclinic box (ITEM: BOX BOUNDS abc origin) is not supported; "
                    "write the dump without 'dump_modify triclinic/general yes' (LAMMPS then "
                    "writes the restricted triclinic box, which collisio reads)",
                )
            triclinic, flagged, flags = _box_item(item)
            if flags:
                if flagged is None:
                    raise HeaderError(item_rel, f"expected 3 boundary flags, got {flags}")
                periodic = flagged
            rows = []
            want = 3 if triclinic else 2
            for _ in range(3):
                r0 = rel
                vals = line().split()
                if len(vals) != want:
                    raise HeaderError(r0, f"a BOX BOUNDS line needs {want} numbers, got {vals}")
                try:
                    rows.append([float(v) for v in vals])
                except ValueError:
                    raise HeaderError(r0, f"BOX BOUNDS values are not numbers: {vals}") from None
            box, tilt = _box(rows, triclinic, rel)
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
                end = buf.find(b"\n", pos)
                if (end < 0 or rel >= _MAX_HEADER_LINES) and len(data) < _MAX_HEADER_BYTES:
                    raise HeaderError(rel, "the frame's header is cut short (truncated file?)",
                                      truncated=True)
                first = buf[pos:] if end < 0 else buf[pos:end]
            text = text_columns(columns, first)
            return FrameHeader(
                step, count, box, periodic, tilt, columns, kind, pos, rel, units, time, text,
                count_pos,
            )
        else:
            # Other one-value items (none known today): skip the value line.
            line()
    raise HeaderError(0, "no 'ITEM: ATOMS' line in the first 64 lines of the frame")


# --------------------------------------------------------------- series of files
@dataclass(frozen=True, slots=True)
class HeaderShape:
    """The lines of a parsed header that the first frames of the next files of a series
    (one ``dump custom`` command, a file a step) repeat byte for byte.

    Attributes
    ----------
    header : FrameHeader
        The header these lines were parsed into (by :func:`parse_header`).
    items : tuple of 4 bytes
        Its ``ITEM: TIMESTEP``, ``ITEM: NUMBER OF ATOMS``, ``ITEM: BOX BOUNDS ...`` and
        ``ITEM: ATOMS ...`` lines (lines 0, 2, 4 and 8, without their newlines).
    box_lines : tuple of 3 bytes
        Its three ``BOX BOUNDS`` value lines (5, 6 and 7).
    """

    header: FrameHeader
    items: tuple[bytes, bytes, bytes, bytes]
    box_lines: tuple[bytes, bytes, bytes]


def shape_of(data: bytes | memoryview, header: FrameHeader) -> HeaderShape | None:
    """The :class:`HeaderShape` of `header`, parsed from `data`; None unless its header is
    the plain nine lines (``TIMESTEP``, ``NUMBER OF ATOMS``, an orthogonal ``BOX BOUNDS``,
    ``ATOMS``; no ``UNITS``, ``TIME`` nor CR), the only one :func:`parse_like` takes."""
    if (header.body_line != 9 or header.kind != "ATOMS" or header.units is not None
            or header.time is not None or header.tilt is not None):
        return None
    lines = bytes(data[:header.body]).split(b"\n")
    if len(lines) != 10 or any(b"\r" in line for line in lines):
        return None
    return HeaderShape(header, (lines[0], lines[2], lines[4], lines[8]),
                       (lines[5], lines[6], lines[7]))


def parse_like(data: bytes, shape: HeaderShape) -> FrameHeader | None:
    """:func:`parse_header` of `data` when its header has the lines of `shape` (but its
    step, count and box values): the same header, without parsing the repeated lines
    again (a series has a file a frame, and each file's first header is read at open).

    Returns None whenever the header differs in anything else, or any value is one
    :func:`parse_header` would refuse: the caller then parses it (and reports it) in
    full.  A test checks the two agree on every header of the fixtures, and on damaged
    ones.
    """
    lines = data.split(b"\n", 9)
    items = shape.items
    if (len(lines) != 10 or lines[0] != items[0] or lines[2] != items[1]
            or lines[4] != items[2] or lines[8] != items[3]
            or b"\r" in b"".join(lines[i] for i in (1, 3, 5, 6, 7))):
        return None
    body = len(data) - len(lines[9])  # after the nine header lines and their newlines
    if body >= _MAX_HEADER_BYTES:
        return None
    try:
        step = _int(lines[1], 2, "the TIMESTEP")
        count = _int(lines[3], 4, "NUMBER OF ATOMS")
        prev = shape.header
        if (lines[5], lines[6], lines[7]) == shape.box_lines:
            box = prev.box.copy()
        else:
            rows = [[float(v) for v in line.split()] for line in lines[5:8]]
            if any(len(r) != 2 for r in rows):
                return None
            box, _ = _box(rows, False, 8)
    except (HeaderError, ValueError):
        return None
    first = None
    if count > 0:
        end = data.find(b"\n", body)
        if end < 0 or end >= _MAX_HEADER_BYTES:
            return None  # a cut frame, or a first line past the window: the full parse
        first = data[body:end]
    # the columns neither named text nor numeric: the first data line tells (as there)
    return FrameHeader(step, count, box, prev.periodic, None, prev.columns, "ATOMS", body, 9,
                       None, None, text_columns(prev.columns, first),
                       len(lines[0]) + len(lines[1]) + len(lines[2]) + 3)
