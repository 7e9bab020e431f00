"""The frame-to-frame diff of contact sets: sorted merges of int64 pair keys."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from collisio.errors import ParameterError
from collisio.jit import njit

if TYPE_CHECKING:
    from collisio.events.kernels.search import ContactWorkspace

__all__ = ["match_sorted", "take_pairs", "update_contacts"]


@njit(cache=True, nogil=True)
def _match_kernel(prev, cur):  # pragma: no cover - compiled
    """Sorted merge; see :func:`match_sorted`."""
    n = prev.shape[0]
    m = cur.shape[0]
    cur_to_prev = np.full(m, -1, dtype=np.int64)
    prev_kept = np.zeros(n, dtype=np.bool_)
    a = 0
    b = 0
    while a < n and b < m:
        pa = prev[a]
        cb = cur[b]
        if pa < cb:
            a += 1
        elif pa > cb:
            b += 1
        else:
            cur_to_prev[b] = a
            prev_kept[a] = True
            a += 1
            b += 1
    return cur_to_prev, prev_kept


@njit(cache=True, nogil=True)
def _update_kernel(prev_keys, prev_begin, prev_peak, prev_flags, keys, ov, tol, step, first,
                   open_flag, sel, new_begin, new_peak, new_flags, begins,
                   ends):  # pragma: no cover - compiled
    """Merge step of :func:`update_contacts`; returns the counts (kept, begins, ends)."""
    n = prev_keys.shape[0]
    m = keys.shape[0]
    kept_prev = np.zeros(n, dtype=np.bool_)
    a = 0
    mk = 0
    nb = 0
    for b in range(m):
        kb = keys[b]
        while a < n and prev_keys[a] < kb:
            a += 1
        matched = a < n and prev_keys[a] == kb
        if matched:
            if ov[b] > -tol[b]:
                kept_prev[a] = True
                sel[mk] = b
                new_begin[mk] = prev_begin[a]
                pk = prev_peak[a]
                new_peak[mk] = pk if pk > ov[b] else ov[b]
                new_flags[mk] = prev_flags[a]
                mk += 1
        elif ov[b] > tol[b]:
            sel[mk] = b
            new_peak[mk] = ov[b]
            if first:
                new_begin[mk] = -1
                new_flags[mk] = open_flag
            else:
                new_begin[mk] = step
                new_flags[mk] = 0
                begins[nb] = mk
                nb += 1
            mk += 1
    ne = 0
    for a in range(n):
        if not kept_prev[a]:
            ends[ne] = a
            ne += 1
    return mk, nb, ne


def update_contacts(prev_keys: np.ndarray, prev_begin: np.ndarray, prev_peak: np.ndarray,
                    prev_flags: np.ndarray, keys: np.ndarray, overlap: np.ndarray,
                    tol: np.ndarray, step: int, first: bool, open_flag: int = 4,
                    workspace: ContactWorkspace | None = None):
    """Advance the open-contact set by one frame (one sorted merge).

    Parameters
    ----------
    prev_keys : ndarray, shape (n,), int64
        Open contacts after the previous frame, strictly increasing keys.
    prev_begin, prev_peak, prev_flags : ndarray, shape (n,)
        Their begin step (int64, -1 unknown), peak overlap (m) and flags (int8).
    keys : ndarray, shape (m,), int64
        Candidate pairs of this frame, strictly increasing.
    overlap : ndarray, shape (m,), float64
        Their overlaps, m.
    tol : ndarray, shape (m,), float64
        Hysteresis half-width per candidate, m (0: plain ``overlap > 0``).  A
        candidate is open if ``overlap > tol`` (new) or ``overlap > -tol``
        (open at the previous frame).
    step : int
        This frame's step (the begin step of new contacts).
    first : bool
        First frame: new contacts get begin -1 and ``open_flag``, and are not begins.
    open_flag : int
        Flags of contacts open at the first frame.
    workspace : ContactWorkspace, optional
        When given, ``sel``, ``begins`` and ``ends`` are views into its
        buffers (valid until its next use; the open state is always fresh).

    Returns
    -------
    sel : ndarray, shape (k,), int64
        Candidate index of each open contact (its row in ``keys``).
    begin, peak, flags : ndarray, shape (k,)
        State of the open contacts.
    begins : ndarray, int64
        Indices into ``sel`` of the contacts that began at this frame.
    ends : ndarray, int64
        Indices into ``prev_keys`` of the contacts that ended.
    """
    m = keys.shape[0]
    n = prev_keys.shape[0]
    if workspace is None:
        sel = np.empty(m, dtype=np.int64)
        begins = np.empty(m, dtype=np.int64)
        ends = np.empty(n, dtype=np.int64)
    else:
        sel, begins, ends = workspace.update_buffers(m, n)
    nbeg = np.empty(m, dtype=np.int64)
    npk = np.empty(m)
    nfl = np.empty(m, dtype=np.int8)
    mk, nb, ne = _update_kernel(
        np.ascontiguousarray(prev_keys, dtype=np.int64),
        np.ascontiguousarray(prev_begin, dtype=np.int64),
        np.ascontiguousarray(prev_peak, dtype=np.float64),
        np.ascontiguousarray(prev_flags, dtype=np.int8),
        np.ascontiguousarray(keys, dtype=np.int64),
        np.ascontiguousarray(overlap, dtype=np.float64),
        np.ascontiguousarray(tol, dtype=np.float64), int(step), bool(first), np.int8(open_flag),
        sel, nbeg, npk, nfl, begins, ends)
    return sel[:mk], nbeg[:mk], npk[:mk], nfl[:mk], begins[:nb], ends[:ne]


@njit(cache=True, nogil=True)
def _take_kernel(sel, ci, cj, ov, keys, oi, oj, oo, ok):  # pragma: no cover - compiled
    for t in range(sel.shape[0]):
        s = sel[t]
        oi[t] = ci[s]
        oj[t] = cj[s]
        oo[t] = ov[s]
        ok[t] = keys[s]


def take_pairs(sel: np.ndarray, i: np.ndarray, j: np.ndarray, overlap: np.ndarray,
               keys: np.ndarray, workspace: ContactWorkspace | None = None):
    """``i[sel], j[sel], overlap[sel], keys[sel]`` in one compiled pass.

    Parameters
    ----------
    sel : ndarray, shape (k,), int64
        Indices into the pairs (e.g. ``sel`` of :func:`update_contacts`), in range.
    i, j : ndarray, shape (M,), int64
        Row indices of the pairs.
    overlap : ndarray, shape (M,), float64
        Overlaps, m.
    keys : ndarray, shape (M,), int64
        Pair keys.
    workspace : ContactWorkspace, optional
        When given, the returned ``i``, ``j`` and ``overlap`` are views into
        its buffers (valid until its next use); ``keys`` is always fresh.

    Returns
    -------
    i, j, overlap, keys : ndarray, shape (k,)
        The selected entries.
    """
    s = np.ascontiguousarray(sel, dtype=np.int64)
    k = s.shape[0]
    if workspace is None:
        oi = np.empty(k, dtype=np.int64)
        oj = np.empty(k, dtype=np.int64)
        oo = np.empty(k)
    else:
        oi, oj, oo = workspace.take_buffers(k)
    ok = np.empty(k, dtype=np.int64)
    _take_kernel(s, np.ascontiguousarray(i, dtype=np.int64),
                 np.ascontiguousarray(j, dtype=np.int64),
                 np.ascontiguousarray(overlap, dtype=np.float64),
                 np.ascontiguousarray(keys, dtype=np.int64), oi, oj, oo, ok)
    return oi, oj, oo, ok


def match_sorted(prev: np.ndarray, cur: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Diff two strictly increasing int64 key arrays with one sorted merge.

    Parameters
    ----------
    prev : ndarray, shape (n,), int64
        Keys at the previous frame, strictly increasing.
    cur : ndarray, shape (m,), int64
        Keys at the current frame, strictly increasing.

    Returns
    -------
    cur_to_prev : ndarray, shape (m,), int64
        Index in ``prev`` of each current key, or -1 when it is new (a begin).
    prev_kept : ndarray, shape (n,), bool
        Whether each previous key is still present (False: it ended).
    """
    p = np.ascontiguousarray(prev, dtype=np.int64)
    c = np.ascontiguousarray(cur, dtype=np.int64)
    if p.ndim != 1 or c.ndim != 1:
        raise ParameterError("keys must be 1-D arrays")
    return _match_kernel(p, c)
