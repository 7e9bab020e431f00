"""Brute-force twins of the reader kernels: obviously correct, slow, pure Python/NumPy."""

from __future__ import annotations

import numpy as np


def naive_parse_table(text: bytes, ncols: int) -> tuple[np.ndarray, np.ndarray]:
    """Parse whitespace-separated numbers, one row per line, with Python's ``float``.

    Returns
    -------
    rows : ndarray, shape (nrows * ncols,), float64
        Row-major values.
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
    return np.array(values, dtype=np.float64), digits


def naive_sort_columns(rows: np.ndarray, nrows: int, ncols: int, id_col: int) -> np.ndarray:
    """Column-major table ordered by the id column, via ``np.argsort``."""
    table = rows.reshape(nrows, ncols)
    return np.ascontiguousarray(table[np.argsort(table[:, id_col], kind="stable")].T)
