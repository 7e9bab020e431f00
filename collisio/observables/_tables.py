"""The two kinds of table the projections take: a DataFrame, or a mapping of columns.

A *table* is either a :class:`pandas.DataFrame` (what the store's table
readers give a notebook) or a mapping ``column name -> 1-d array`` of equal
lengths (what :meth:`collisio.store.EventStore.arrays` gives ``collisio
analyze``, which so never imports pandas).  The projections read both through
these helpers, and a function that returns a table returns the kind it was
given (:func:`like`).  pandas is never imported here: a DataFrame can only
exist once its caller has imported pandas, so it is looked up in
``sys.modules``.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from typing import Any

import numpy as np

#: A ``pandas.DataFrame`` or a ``Mapping[str, array_like]`` of equal-length columns.
Table = Any


def is_dataframe(table: Any) -> bool:
    """True for a :class:`pandas.DataFrame` (without importing pandas)."""
    pd = sys.modules.get("pandas")
    return pd is not None and isinstance(table, pd.DataFrame)


def column_names(table: Table) -> list[str]:
    """The column names of ``table``, in its order."""
    return list(table.columns) if is_dataframe(table) else list(table)


def n_rows(table: Table) -> int:
    """The number of rows of ``table`` (0 for a mapping without columns)."""
    if is_dataframe(table):
        return len(table)
    for values in table.values():
        return int(np.shape(values)[0])
    return 0


def column(table: Table, name: str, dtype: Any = None) -> np.ndarray:
    """Column ``name`` of ``table`` as a numpy array (``Series.to_numpy(dtype)``'s values).

    Parameters
    ----------
    table : Table
        A DataFrame or a mapping of columns.
    name : str
        The column.
    dtype : numpy dtype, optional
        Cast to this dtype (no copy when it already has it).

    Returns
    -------
    ndarray, shape (n_rows,)
    """
    return np.asarray(table[name], dtype=dtype)


def columns_of(table: Table, names: list[str] | tuple[str, ...] | None = None
               ) -> dict[str, np.ndarray]:
    """``names`` (default every column) of ``table`` as a dict of numpy arrays."""
    names = column_names(table) if names is None else names
    return {c: column(table, c) for c in names}


def take(cols: Mapping[str, np.ndarray], index: np.ndarray) -> dict[str, np.ndarray]:
    """The rows ``index`` (a boolean mask or integer positions) of every column."""
    return {c: np.asarray(a)[index] for c, a in cols.items()}


def concat(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The rows of ``parts`` (tables with the same columns) one after the other.

    As ``pandas.concat(parts, ignore_index=True)`` of DataFrames of these
    columns: numpy promotes the dtypes of a column as pandas does for numbers.
    """
    return {c: np.concatenate([p[c] for p in parts]) for c in parts[0]}


def like(template: Table | None, cols: dict[str, np.ndarray]) -> Table:
    """``cols`` as the kind of table ``template`` is.

    A DataFrame (with a fresh ``RangeIndex`` and ``template``'s ``attrs``) when
    ``template`` is one, else ``cols`` itself.  ``template=None`` (no table was
    given at all) gives a DataFrame, as these functions always returned.
    """
    if template is not None and not is_dataframe(template):
        return cols
    import pandas as pd

    out = pd.DataFrame(cols)
    if template is not None and template.attrs:
        out.attrs.update(template.attrs)
    return out
