"""Read a LIGGGHTS ``fix print`` series: one title line of names, then rows of numbers.

The silo deck writes its kinetic-energy and exit-counter series this way
(``energy.txt``: ``# step natoms ke_translational_J ke_rotational_J n_below_base
n_exited``).  A series from an older deck simply lacks the later columns.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from collisio.errors import DumpFormatError

__all__ = ["read_print_series"]


def read_print_series(path: str | os.PathLike[str]) -> dict[str, np.ndarray]:
    """Columns of a ``fix print`` file, by the names of its ``#`` title line.

    Parameters
    ----------
    path : path-like
        The file, e.g. a run's ``energy.txt``.

    Returns
    -------
    dict of str to ndarray, each shape (n_rows,)
        float64 columns; ``step`` (and any name starting with ``n``) as int64.
        Units are those of the file (the deck's are SI and say so in the names).

    Raises
    ------
    DumpFormatError
        No title line, or a row whose field count or numbers are wrong (the
        error names the file and line).  A last line cut short by an
        interrupted run is the one exception: it is dropped.
    """
    p = Path(path)
    names: list[str] | None = None
    rows: list[list[float]] = []
    with p.open() as fh:
        lines = fh.read().split("\n")
    last = max((i for i, s in enumerate(lines) if s.strip()), default=-1)
    for lineno, text in enumerate(lines, start=1):
        fields = text.split()
        if not fields:
            continue
        if text.lstrip().startswith("#"):
            if names is None:
                names = text.lstrip()[1:].split()
            continue
        if names is None:
            raise DumpFormatError(p, lineno, "a row comes before the '# name ...' title line "
                                  "of a LIGGGHTS fix print series")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            values = []
        if len(values) != len(names) or not np.all(np.isfinite(values)):
            if lineno - 1 == last and len(values) < len(names):
                break  # the last line of an interrupted run
            raise DumpFormatError(p, lineno, f"expected {len(names)} finite numbers "
                                  f"({' '.join(names)}), got {text.strip()!r}")
        rows.append(values)
    if names is None:
        raise DumpFormatError(p, 1, "no '# name ...' title line: not a LIGGGHTS fix print "
                              "series")
    table = np.array(rows, dtype=np.float64).reshape(len(rows), len(names))
    out: dict[str, np.ndarray] = {}
    for k, name in enumerate(names):
        col = table[:, k]
        if name == "step" or name.startswith("n"):
            out[name] = col.astype(np.int64)
        else:
            out[name] = col
    return out
