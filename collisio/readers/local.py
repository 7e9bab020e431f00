"""LIGGGHTS ``dump local`` files of ``compute pair/gran/local``: :func:`open_local_dump`.

Each frame lists the contacts of one step.  With the compute's keywords
``id pos force delta contactPoint`` LIGGGHTS 3.8 writes 16 columns in a fixed
order whatever order the ``dump local`` line names them in; their header names
are just ``c_ID[1]`` .. ``c_ID[16]``, so they are renamed to
:data:`PAIR_GRAN_LOCAL_COLUMNS`.  Any other layout keeps its header names, or
takes the names passed as ``names=``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from collisio.readers._header import FrameHeader, HeaderError
from collisio.readers._parse import BodyError, ParsedTable
from collisio.readers.dump import DumpTrajectory, PathArg, expand_paths

__all__ = ["PAIR_GRAN_LOCAL_COLUMNS", "LocalDumpTrajectory", "LocalFrame", "open_local_dump"]

PAIR_GRAN_LOCAL_COLUMNS = (
    "x_i y_i z_i x_j y_j z_j id_i id_j periodic_flag fx fy fz delta cp_x cp_y cp_z".split()
)
"""Columns of ``compute pair/gran/local id pos force delta contactPoint`` (LIGGGHTS 3.8):
positions of both particles (m), their ids, a periodic-image flag, the contact force
on i (N), the overlap ``delta`` (m) and the contact point (m)."""

_INT_LOCAL = frozenset({"id_i", "id_j", "periodic_flag"})
_COMPUTE_COL = re.compile(r"^c_([^\[\]]+)\[(\d+)\]$")


@dataclass(frozen=True, slots=True)
class LocalFrame:
    """The entries of one ``dump local`` step, in file order.

    Attributes
    ----------
    step : int
        Timestep.
    columns : dict of str to ndarray, each shape (n_entries,)
        float64, except ``id_i``, ``id_j`` and ``periodic_flag`` (int64).
    box : ndarray, shape (3, 2), float64
        Box bounds, as in :class:`~collisio.readers.frame.Frame`.
    periodic : tuple of 3 bool
        Periodicity flags.
    source : str
        File the frame was read from.
    """

    step: int
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    box: np.ndarray | None = None
    periodic: tuple[bool, bool, bool] = (False, False, False)
    source: str = ""

    def __len__(self) -> int:
        return next(iter(self.columns.values())).shape[0] if self.columns else 0


def local_names(header_columns: Sequence[str], names: Sequence[str] | None) -> tuple[str, ...]:
    """The column names of a ``dump local`` header (see the module docstring)."""
    if names is not None:
        return tuple(names)
    m = [_COMPUTE_COL.match(c) for c in header_columns]
    if (
        len(header_columns) == len(PAIR_GRAN_LOCAL_COLUMNS)
        and all(m)
        and len({x.group(1) for x in m}) == 1  # type: ignore[union-attr]
        and [int(x.group(2)) for x in m] == list(range(1, 17))  # type: ignore[union-attr]
    ):
        return tuple(PAIR_GRAN_LOCAL_COLUMNS)
    return tuple(header_columns)


class LocalDumpTrajectory(DumpTrajectory):
    """A lazy trajectory of :class:`LocalFrame` (same access as :class:`DumpTrajectory`)."""

    names: tuple[str, ...] | None = None

    def __init__(self, files, *, names=None, _parent=None, **kw) -> None:
        self.names = tuple(names) if names is not None else getattr(_parent, "names", None)
        super().__init__(files, _parent=_parent, **kw)

    def _setup_units(self, assumed: str | None, to_si: bool) -> None:
        """``dump local`` columns have no known dimension: never converted."""
        self.units = next((h.units for h in self._first if h.units), assumed)
        self.to_si = False
        self._scale = None

    def _check(self, header: FrameHeader) -> None:
        if header.kind != "ENTRIES":
            raise HeaderError(
                header.body_line - 1,
                "this is a per-atom dump (ITEM: ATOMS); read it with collisio.readers.open_dump",
            )
        if self.names is not None and len(self.names) != len(header.columns):
            raise HeaderError(
                header.body_line - 1,
                f"names= gives {len(self.names)} columns but ITEM: ENTRIES has "
                f"{len(header.columns)}",
            )

    def _make(self, header: FrameHeader, parsed: ParsedTable, path: str) -> LocalFrame:  # type: ignore[override]
        table = parsed.values.reshape(parsed.ncols, parsed.nrows)
        cols: dict[str, np.ndarray] = {}
        for name, row in zip(local_names(header.columns, self.names), table, strict=True):
            if name in _INT_LOCAL:
                ints = row.astype(np.int64)
                if not np.array_equal(ints, row):
                    raise BodyError(
                        header.body, f"column {name!r} at step {header.step} is not integral"
                    )
                cols[name] = ints
            else:
                cols[name] = np.ascontiguousarray(row)
        return LocalFrame(header.step, cols, header.box, header.periodic, path)

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names of the frames (renamed as described in the module docstring)."""
        return local_names(self._first[0].columns, self.names)

    @property
    def precision(self) -> None:  # type: ignore[override]
        """Not defined for ``dump local`` files."""
        return None


def open_local_dump(
    paths: PathArg, *, names: Iterable[str] | None = None, threads: int = 1
) -> LocalDumpTrajectory:
    """Open LIGGGHTS ``dump local`` files (e.g. of ``compute pair/gran/local``).

    Parameters
    ----------
    paths : path, glob, or list of paths/globs
        As for :func:`~collisio.readers.open_dump` (ordering, restarts,
        truncation and compression are handled the same way).
    names : iterable of str, optional
        Column names to use instead of the header's.
    threads : int
        Frames parsed concurrently when iterating.

    Returns
    -------
    LocalDumpTrajectory
        :class:`LocalFrame` objects in timestep order.
    """
    return LocalDumpTrajectory(
        expand_paths(paths), names=None if names is None else tuple(names), threads=threads
    )
