"""Turn a parsed table into a :class:`~collisio.readers.frame.Frame` (after parsing:
sort by id, ints for id/type, absolute coordinates, radius)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from collisio.readers import _kernels as K
from collisio.readers._header import FrameHeader, HeaderError
from collisio.readers._parse import BodyError, ParsedTable
from collisio.readers.frame import Frame
from collisio.readers.units import DIMENSIONS, UnitStyle

__all__ = ["INT_COLUMNS", "build_frame", "check_columns", "derivable", "skipped_columns"]

INT_COLUMNS = frozenset({"id", "type", "mol", "proc", "procp1", "ix", "iy", "iz"})
_AXES = ("x", "y", "z")


def _coordinate_source(axis: str, names: Iterable[str]) -> str | None:
    names = set(names)
    for suffix in ("", "u", "s", "su"):
        if axis + suffix in names:
            return axis + suffix
    return None


@lru_cache(maxsize=128)
def _derivable(names: tuple[str, ...]) -> frozenset[str]:
    return frozenset(derivable(names))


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


@lru_cache(maxsize=128)
def skipped_columns(names: tuple[str, ...], keep: frozenset[str] | None) -> tuple[int, ...]:
    """The columns of a header with `names` that frames of only the columns `keep` skip.

    Parameters
    ----------
    names : tuple of str
        The ``ITEM: ATOMS`` columns.
    keep : frozenset of str or None
        Frame column names (``x``/``y``/``z`` whatever the dump's coordinate style,
        ``radius`` also from ``diameter``); None keeps every column.

    Returns
    -------
    tuple of int
        Indices into `names`, increasing: every column but ``id``, the coordinate
        columns the positions come from (all three axes: a tilted box mixes them, and
        the precision is theirs), the ``diameter`` a kept ``radius`` comes from, and the
        columns `keep` names.
    """
    if keep is None:
        return ()
    need = {"id"} | (set(keep) & set(names))
    need.update(s for a in _AXES if (s := _coordinate_source(a, names)) is not None)
    if "radius" in keep and "radius" not in names:
        need.add("diameter")
    return tuple(k for k, n in enumerate(names) if n not in need)


def check_columns(header: FrameHeader, require: Iterable[str]) -> None:
    """Raise :class:`HeaderError` at the ``ITEM: ATOMS`` line if a required column is missing."""
    have = _derivable(header.columns)
    missing = [c for c in ("id", *require) if c not in have]
    if missing:
        raise HeaderError(
            header.body_line - 1,
            f"missing required column(s) {', '.join(dict.fromkeys(missing))}; the ITEM: "
            f"{header.kind} line has {' '.join(header.columns)}; add them to the dump "
            "custom command",
        )


@dataclass(frozen=True, slots=True)
class _Plan:
    """What to do with the columns of a header (computed once per distinct header)."""

    id_col: int
    int_cols: tuple[int, ...]
    sources: dict[str, str | None]
    scaled: dict[str, str]
    position_cols: tuple[int, ...]


@lru_cache(maxsize=128)
def _plan(names: tuple[str, ...]) -> _Plan:
    sources = {a: _coordinate_source(a, names) for a in _AXES}
    return _Plan(
        id_col=names.index("id"),
        int_cols=tuple(k for k, n in enumerate(names) if n in INT_COLUMNS),
        sources=sources,
        scaled={a: s for a, s in sources.items() if s is not None and s[1:].startswith("s")},
        position_cols=tuple(names.index(s) for s in sources.values() if s is not None),
    )


def build_frame(
    header: FrameHeader, parsed: ParsedTable, source: str, scale: UnitStyle | None = None,
    skip: tuple[int, ...] = (),
) -> Frame:
    """Build the sorted, absolute-coordinate :class:`Frame` of a parsed frame.

    Text columns (``header.text``) and the columns `skip` lists (indices, as
    :func:`skipped_columns` gives them: parsed as text) are left out.  With `scale` (a non-SI
    LAMMPS style), the box, the tilt, ``ITEM: TIME`` and every column of known
    dimension (:data:`~collisio.readers.units.DIMENSIONS`) are converted to SI.

    Raises
    ------
    BodyError
        For a repeated id, or an integer column holding a non-integer (offset
        is the frame's first data line: the row is not tracked after sorting).
    """
    names = header.columns
    plan = _plan(names)
    table, has_dup, dup = K.sort_columns_by_id(
        parsed.values, parsed.nrows, parsed.ncols, plan.id_col
    )
    if has_dup:
        raise BodyError(
            header.body,
            f"id {dup:.17g} appears twice in the frame at step {header.step}; every "
            "particle must be dumped once per frame",
        )
    cols: dict[str, np.ndarray] = dict(zip(names, table, strict=True))
    int_cols = [k for k in plan.int_cols if k not in header.text and k not in skip]
    if int_cols:
        floats = table[int_cols]
        ints = floats.astype(np.int64)
        if (ints != floats).any():
            bad = [names[k] for j, k in enumerate(int_cols) if (ints[j] != floats[j]).any()]
            raise BodyError(
                header.body,
                f"column {bad[0]!r} of the frame at step {header.step} holds non-integer values",
            )
        for j, k in enumerate(int_cols):
            cols[names[k]] = ints[j]
    for k in {*header.text, *skip}:  # (a text column may be one to skip too)
        del cols[names[k]]
    box, tilt, time = header.box, header.tilt, header.time
    if scale is not None:
        box = box * scale.length
        tilt = None if tilt is None else tilt * scale.length
        time = None if time is None else time * scale.time
        for name in list(cols):
            dim = DIMENSIONS.get(name, "1")
            if dim != "1":
                cols[name] = cols[name] * scale.factor(dim)
    scaled = plan.scaled
    if scaled and not np.all(np.isfinite(box)):
        raise BodyError(header.body, "scaled coordinates need the ITEM: BOX BOUNDS of the frame")
    for a, s in plan.sources.items():
        if s is None or a in cols:
            continue
        if a in scaled:
            k = _AXES.index(a)
            v = box[k, 0] + cols[s] * (box[k, 1] - box[k, 0])
            if tilt is not None:
                xy, xz, yz = tilt
                if a == "x":
                    v = v + _scaled(cols, scaled, "y") * xy + _scaled(cols, scaled, "z") * xz
                elif a == "y":
                    v = v + _scaled(cols, scaled, "z") * yz
            cols[a] = v
        else:
            cols[a] = cols[s]
    if "radius" not in cols and "diameter" in cols:
        cols["radius"] = 0.5 * cols["diameter"]
    used = plan.position_cols
    precision = int(max(parsed.digits[k] for k in used)) if used else None
    return Frame(
        step=header.step,
        box=box,
        periodic=header.periodic,
        ids=cols["id"],
        columns=cols,
        tilt=tilt,
        source=source,
        precision=precision,
        time=time,
    )


def _scaled(cols: dict[str, np.ndarray], scaled: dict[str, str], axis: str) -> np.ndarray | float:
    s = scaled.get(axis)
    return cols[s] if s is not None else 0.0
