"""Brute-force twins of the reader kernels: obviously correct, slow, pure Python/NumPy."""

from __future__ import annotations

import numpy as np


def naive_parse_table(text: bytes, ncols: int) -> tuple[np.ndarray, np.ndarray]:
    """Parse whitespace-separated numbers, one row per line, with Python's ``float``.

    Returns
    -------
    values : ndarray, shape (ncols * nrows,), float64
        Column-major values: column ``c`` of line ``r`` at ``c * nrows + r``.
    digits : ndarray, shape (ncols,), int64
        Largest count of significant digits per column.
    """
    values = []
    digits = np.zeros(ncols, dtype=np.int64)
    for line in text.decode("ascii").splitlines():
        toks = line.split()
        if not toks:
            continue
        assert len(toks) == ncols
        for c, t in enumerate(toks):
            values.append(float(t))
            mant = t.lstrip("+-").lower().split("e")[0].replace(".", "").lstrip("0")
            digits[c] = max(digits[c], len(mant))
    table = np.array(values, dtype=np.float64).reshape(-1, ncols)
    return np.ascontiguousarray(table.T).ravel(), digits


def naive_sort_columns(values: np.ndarray, nrows: int, ncols: int, id_col: int) -> np.ndarray:
    """Table of shape (ncols, nrows) of column-major `values`, lines ordered by the
    id column, via ``np.argsort``."""
    table = values.reshape(ncols, nrows)
    return table[:, np.argsort(table[id_col], kind="stable")]
