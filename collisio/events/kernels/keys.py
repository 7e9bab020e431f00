"""Pair keys: ``id_i << 32 | id_j`` with ``id_i < id_j``, so that sorting by key is by (i, j)."""

from __future__ import annotations

import numpy as np

from collisio.errors import ParameterError
from collisio.jit import njit

__all__ = ["KEY_SHIFT", "pair_keys", "row_pair_keys", "split_keys"]

#: Pair keys are ``id_i << KEY_SHIFT | id_j``; ids must be below ``2**31``.
KEY_SHIFT = 32
_MAX_ID = 2**31 - 1


def pair_keys(ids_i: np.ndarray, ids_j: np.ndarray) -> np.ndarray:
    """Pair keys ``id_i * 2**32 + id_j``, shape (M,), int64.

    Raises
    ------
    ParameterError
        If an id is negative or not below ``2**31``.
    """
    a = np.asarray(ids_i, dtype=np.int64)
    b = np.asarray(ids_j, dtype=np.int64)
    if a.size and (min(a.min(), b.min()) < 0 or max(a.max(), b.max()) > _MAX_ID):
        raise ParameterError(f"particle ids must lie in 0..{_MAX_ID} to form pair keys")
    return (a << KEY_SHIFT) | b


@njit(cache=True, nogil=True)
def _row_keys_kernel(ids, ii, jj, out):  # pragma: no cover - compiled
    """``out[p] = ids[ii[p]] << 32 | ids[jj[p]]``.

    Returns 0, or 1 if a row index is out of range (``out`` is then incomplete),
    or 2 if an id is out of range.
    """
    n = ids.shape[0]
    bad = False
    for p in range(ii.shape[0]):
        r = ii[p]
        q = jj[p]
        if r < 0 or q < 0 or r >= n or q >= n:
            return 1
        a = ids[r]
        b = ids[q]
        bad |= (a < 0) | (b < 0) | (a > 2147483647) | (b > 2147483647)
        out[p] = (a << 32) | b
    return 2 if bad else 0


def row_pair_keys(ids: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Pair keys of row pairs: ``pair_keys(ids[i], ids[j])`` in one compiled pass.

    Parameters
    ----------
    ids : ndarray, shape (N,), int64
        Particle ids of the rows.
    i, j : ndarray, shape (M,), int64
        Row indices of the pairs (as returned by :func:`find_contacts`).

    Returns
    -------
    keys : ndarray, shape (M,), int64
        ``ids[i] * 2**32 + ids[j]``.

    Raises
    ------
    ParameterError
        If a paired id is negative or not below ``2**31``.
    """
    a = np.ascontiguousarray(ids, dtype=np.int64)
    ii = np.ascontiguousarray(i, dtype=np.int64)
    jj = np.ascontiguousarray(j, dtype=np.int64)
    if ii.shape != jj.shape or ii.ndim != 1:
        raise ParameterError(f"i and j must be 1-D of one length, got {ii.shape} and {jj.shape}")
    out = np.empty(ii.shape[0], dtype=np.int64)
    code = _row_keys_kernel(a, ii, jj, out)
    if code == 1:
        raise ParameterError(f"row indices must lie in 0..{a.shape[0] - 1}")
    if code == 2:
        raise ParameterError(f"particle ids must lie in 0..{_MAX_ID} to form pair keys")
    return out


def split_keys(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`pair_keys`: ``(id_i, id_j)``, each shape (M,), int64."""
    k = np.asarray(keys, dtype=np.int64)
    return k >> KEY_SHIFT, k & ((1 << KEY_SHIFT) - 1)
