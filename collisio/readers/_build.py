"""Turn a parsed table into a :class:`~collisio.readers.frame.Frame` (after parsing:
sort by id, ints for id/type, absolute coordinates, radius)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from collisio.readers import _kernels as K
from collisio.readers._header import FrameHeader, HeaderError
from collisio.readers._parse import BodyError, ParsedTable
from collisio.readers.frame import Frame

__all__ = ["INT_COLUMNS", "build_frame", "check_columns", "derivable"]

INT_COLUMNS = frozenset({"id", "type", "mol", "proc", "procp1"})
_AXES = ("x", "y", "z")


def _coordinate_source(axis: str, names: Iterable[str]) -> str | None:
    names = set(names)
    for suffix in ("", "u", "s", "su"):
        if axis + suffix in names:
            return axis + suffix
    return None


def derivable(names: Iterable[str]) -> set[str]:
    """Column names a frame built from a header with `names` will have."""
    names = set(names)
    out = set(names)
    for a in _AXES:
        if _coordinate_source(a, names):
            out.add(a)
    if "radius" in names or "diameter" in names:
        out.add("radius")
    return out


def check_columns(header: FrameHeader, require: Iterable[str]) -> None:
    """Raise :class:`HeaderError` at the ``ITEM: ATOMS`` line if a required column is missing."""
    have = derivable(header.columns)
    missing = [c for c in ("id", *require) if c not in have]
    if missing:
        raise HeaderError(
            header.body_line - 1,
            f"missing required column(s) {', '.join(dict.fromkeys(missing))}; the ITEM: "
            f"{header.kind} line has {' '.join(header.columns)}; add them to the dump "
            "custom command",
        )


def build_frame(header: FrameHeader, parsed: ParsedTable, source: str) -> Frame:
    """Build the sorted, absolute-coordinate :class:`Frame` of a parsed frame.

    Raises
    ------
    BodyError
        For a repeated id, or an integer column holding a non-integer (offset
        is the frame's first data line: the row is not tracked after sorting).
    """
    names = header.columns
    table, has_dup, dup = K.sort_columns_by_id(
        parsed.rows, parsed.nrows, parsed.ncols, names.index("id")
    )
    if has_dup:
        raise BodyError(
            header.body,
            f"id {dup:.17g} appears twice in the frame at step {header.step}; every "
            "particle must be dumped once per frame",
        )
    cols: dict[str, np.ndarray] = {}
    for name, row in zip(names, table, strict=True):
        if name in INT_COLUMNS:
            ints = row.astype(np.int64)
            if not np.array_equal(ints, row):
                raise BodyError(
                    header.body,
                    f"column {name!r} of the frame at step {header.step} holds non-integer values",
                )
            cols[name] = ints
        else:
            cols[name] = row
    box = header.box
    lo = box[:, 0]
    length = box[:, 1] - box[:, 0]
    srcs = {a: _coordinate_source(a, names) for a in _AXES}
    scaled = {a: s for a, s in srcs.items() if s is not None and s[1:].startswith("s")}
    if scaled and not np.all(np.isfinite(box)):
        raise BodyError(header.body, "scaled coordinates need the ITEM: BOX BOUNDS of the frame")
    for a, s in srcs.items():
        if s is None or a in cols:
            continue
        if a in scaled:
            k = _AXES.index(a)
            v = lo[k] + cols[s] * length[k]
            if header.tilt is not None:
                xy, xz, yz = header.tilt
                if a == "x":
                    v = v + _scaled(cols, scaled, "y") * xy + _scaled(cols, scaled, "z") * xz
                elif a == "y":
                    v = v + _scaled(cols, scaled, "z") * yz
            cols[a] = v
        else:
            cols[a] = cols[s]
    if "radius" not in cols and "diameter" in cols:
        cols["radius"] = 0.5 * cols["diameter"]
    used = [names.index(s) for s in srcs.values() if s is not None]
    precision = int(parsed.digits[used].max()) if used else None
    return Frame(
        step=header.step,
        box=box,
        periodic=header.periodic,
        ids=cols["id"],
        columns=cols,
        tilt=header.tilt,
        source=source,
        precision=precision,
    )


def _scaled(cols: dict[str, np.ndarray], scaled: dict[str, str], axis: str) -> np.ndarray | float:
    s = scaled.get(axis)
    return cols[s] if s is not None else 0.0
