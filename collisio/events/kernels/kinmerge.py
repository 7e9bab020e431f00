"""The kinematic ``%g`` correction's contact step fused into one compiled pass.

:func:`kinematic_update_contacts` is, bit for bit, the composition the extractor
ran as five calls::

    keys = row_pair_keys(ids, i, j)
    tol = kinematic_tolerance(half, est, state, box, periodic, i, j, keys, overlap,
                              prev_keys, margin, width)
    sel, begin, peak, flags, b, e = update_contacts(prev_keys, ..., keys, overlap, tol,
                                                    step, first, open_flag)
    i, j, overlap, keys = take_pairs(sel, i, j, overlap, keys)
    begin[b] = step - begin_backdate(est, radius, ids, i[b], j[b], keys[b], prev_ids,
                                     prev_state, state, box, periodic, dt, ended_prev)
    begin_pairs = sel[b]

in one sorted merge of the candidate pairs with the open contacts.  The merge
already knows whether a pair was open (no binary search per pair), and a pair's
threshold is computed only where it can change the outcome: an open pair with
``overlap > 0`` stays open and a new pair with ``overlap <= 0`` does not begin
whatever its (non-negative) threshold, and a pair farther than ``margin`` from
contact has threshold 0.  The per-pair formulas are the inline helpers shared
with :mod:`.kinematic` (``_pair_threshold``, ``_backdate_one``), so the fused and
the separate kernels cannot drift apart.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from collisio.errors import ParameterError
from collisio.events.kernels.kinematic import (
    STATE_COLUMNS,
    _backdate_one,
    _pair_threshold,
    _state_half_sum,
)
from collisio.jit import njit

if TYPE_CHECKING:
    from collisio.events.kernels.search import ContactWorkspace

__all__ = ["kinematic_update_contacts"]

_MAX_ID = 2147483647


@njit(cache=True, nogil=True, inline="always")
def _threshold(est, st, length, periodic, i, j, was_open, width):  # pragma: no cover - compiled
    return _pair_threshold(_state_half_sum(st, i, j, 0), _state_half_sum(st, i, j, 1),
                           _state_half_sum(st, i, j, 2), est, st, length, periodic, i, j,
                           was_open, width)


@njit(cache=True, nogil=True)
def _kin_update_kernel(prev_keys, prev_begin, prev_peak, prev_flags, ids, ci, cj, ov, est, st,
                       box, periodic, margin, width, step, first, open_flag, backdate, radius,
                       prev_ids, prev, dt, ended_prev, wi, fi, ff,
                       new_flags):  # pragma: no cover - compiled
    """One merge; returns ``(code, kept, begins, ends)`` (code 1: a row out of range,
    2: an id out of range, as :func:`~collisio.events.kernels.keys.row_pair_keys`).

    Outputs (few arguments: each costs the dispatcher time on small frames):
    ``wi`` (>= 2M + n int64: begins, their candidate indices, ends), ``fi`` (>= 2M
    int64: keys, begin steps), ``ff`` (>= M: peaks), ``new_flags`` (M).  The kept
    pairs' rows and overlaps are not copied: only the begins' are read later, by
    their candidate index.
    The half-widths are those of the state rows, ``(HI - LO) / 2`` (as the bounds
    kernel forms them).
    """
    n = prev_keys.shape[0]
    m = ci.shape[0]
    nid = ids.shape[0]
    begins = wi[:m]
    begin_pairs = wi[m: 2 * m]
    ends = wi[2 * m: 2 * m + n]
    ok = fi[:m]
    new_begin = fi[m: 2 * m]
    new_peak = ff[:m]
    length = np.empty(3)
    for ax in range(3):
        length[ax] = box[ax, 1] - box[ax, 0]
    kept_prev = np.zeros(n, dtype=np.bool_)
    bad = False
    a = 0
    mk = 0
    nb = 0
    for b in range(m):
        r = ci[b]
        q = cj[b]
        if r < 0 or q < 0 or r >= nid or q >= nid:
            return 1, 0, 0, 0
        id_r = ids[r]
        id_q = ids[q]
        if id_r < 0 or id_q < 0 or id_r > 2147483647 or id_q > 2147483647:
            bad = True
            continue
        kb = (id_r << 32) | id_q
        while a < n and prev_keys[a] < kb:
            a += 1
        o = ov[b]
        if a < n and prev_keys[a] == kb:  # open at the previous frame
            keep = o > 0.0  # > -tol for any tol >= 0
            if not keep and o >= -margin:
                keep = o > -_threshold(est, st, length, periodic, r, q, True, width)
            if keep:
                kept_prev[a] = True
                ok[mk] = kb
                new_begin[mk] = prev_begin[a]
                pk = prev_peak[a]
                new_peak[mk] = pk if pk > o else o
                new_flags[mk] = prev_flags[a]
                mk += 1
        else:
            start = o > margin  # tol 0 beyond the margin
            if not start and o > 0.0:  # ov <= 0 never exceeds a tol >= 0
                start = o > _threshold(est, st, length, periodic, r, q, False, width)
            if start:
                ok[mk] = kb
                new_peak[mk] = o
                if first:
                    new_begin[mk] = -1
                    new_flags[mk] = open_flag
                else:
                    back = 0
                    if backdate:
                        back = _backdate_one(est, radius, ids, r, q, kb, prev_ids, prev, st,
                                            length, periodic, dt, ended_prev)
                    new_begin[mk] = step - back
                    new_flags[mk] = 0
                    begins[nb] = mk
                    begin_pairs[nb] = b
                    nb += 1
                mk += 1
    if bad:
        return 2, 0, 0, 0
    ne = 0
    for a in range(n):
        if not kept_prev[a]:
            ends[ne] = a
            ne += 1
    return 0, mk, nb, ne


def kinematic_update_contacts(prev_keys: np.ndarray, prev_begin: np.ndarray,
                              prev_peak: np.ndarray, prev_flags: np.ndarray, ids: np.ndarray,
                              i: np.ndarray, j: np.ndarray, overlap: np.ndarray,
                              est: np.ndarray, state: np.ndarray, box: np.ndarray, periodic,
                              margin: float, width: float, step: int, first: bool,
                              open_flag: int, backdate: bool, radius: np.ndarray,
                              prev_ids: np.ndarray, prev_state: np.ndarray, dt: float,
                              ended_prev: np.ndarray,
                              workspace: ContactWorkspace | None = None):
    """Advance the open contacts by one frame under the kinematic correction (one pass).

    Equal, bit for bit, to the five separate calls of the module docstring:
    pair keys, :func:`~collisio.events.kernels.kinematic.kinematic_tolerance`,
    :func:`~collisio.events.kernels.update_contacts`,
    :func:`~collisio.events.kernels.take_pairs` and (when ``backdate``) the begin
    steps of :func:`~collisio.events.kernels.kinematic.begin_backdate`, with the
    half-widths ``half`` of :func:`~collisio.events.kernels.kinematic.kinematic_bounds`
    (here formed from ``state``'s intervals, as that kernel forms them).

    Parameters
    ----------
    prev_keys : ndarray, shape (n,), int64
        Open contacts after the previous frame, strictly increasing keys.
    prev_begin, prev_peak, prev_flags : ndarray, shape (n,)
        Their begin step (int64), peak overlap (m) and flags (int8).
    ids : ndarray, shape (N,), int64
        Particle ids of the rows, strictly increasing.
    i, j : ndarray, shape (M,), int64
        Rows of the candidate pairs, sorted by ``(i, j)`` (:func:`find_contacts`).
    overlap : ndarray, shape (M,), float64
        Their overlaps from the estimated positions, m.
    est : ndarray, shape (N, 3), float64
        Estimated positions, m (:func:`~collisio.events.kernels.kinematic.kinematic_bounds`).
    state : ndarray, shape (N, 12), float64
        This frame's state rows: the intervals (finite; their half-widths are the
        rounding bounds), velocities (m/s) and accelerations (m/s^2).
    box : ndarray, shape (3, 2)
        Box bounds, m.
    periodic : sequence of 3 bool
        Periodic axes.
    margin : float
        Search margin, m (at least the largest threshold).
    width : float
        Half-width in rounding bounds (0 at the first frame: decided by the sign).
    step : int
        This frame's step.
    first : bool
        First frame: new contacts get begin -1 and ``open_flag``, and are not begins.
    open_flag : int
        Flags of contacts open at the first frame.
    backdate : bool
        Move each begin back one step when its gap most probably closed there
        (the previous frame is one step earlier).
    radius : ndarray, shape (N,), float64
        Radii, m.
    prev_ids : ndarray, shape (P,), int64
        Ids of the previous frame, strictly increasing.
    prev_state : ndarray, shape (P, 12), float64
        Its state rows.
    dt : float
        The step, s.
    ended_prev : ndarray, shape (E,), int64
        Sorted keys of the contacts that ended at the previous frame.
    workspace : ContactWorkspace, optional
        When given, the returned ``begins``, ``begin_pairs`` and ``ends`` are views
        into its buffers (valid until its next use).

    Returns
    -------
    keys : ndarray, shape (k,), int64
        Keys of the open contacts after this frame.
    begin, peak, flags : ndarray, shape (k,)
        Their state; a begin's step is already moved back when backdated.
    begins : ndarray, int64
        Indices (into ``keys``) of the contacts that began at this frame.
    begin_pairs : ndarray, int64
        The same begins as indices into the candidates ``i, j, overlap`` as given
        (for :func:`~collisio.events.kernels.begin_columns`; the kept pairs' rows and
        overlaps are not copied out).
    ends : ndarray, int64
        Indices into ``prev_keys`` of the contacts that ended.

    Raises
    ------
    ParameterError
        If a row index or a paired id is out of range (as ``row_pair_keys``).
    """
    c = np.ascontiguousarray
    ii = c(i, dtype=np.int64)
    jj = c(j, dtype=np.int64)
    a = c(ids, dtype=np.int64)
    if ii.shape != jj.shape or ii.ndim != 1:
        raise ParameterError(f"i and j must be 1-D of one length, got {ii.shape} and {jj.shape}")
    m = ii.shape[0]
    n = prev_keys.shape[0]
    if workspace is None:
        wi = np.empty(2 * m + n, dtype=np.int64)
    else:
        wi = workspace.merge_buffer(2 * m + n)
    fi = np.empty(2 * m, dtype=np.int64)
    ff = np.empty(m)
    fl = np.empty(m, dtype=np.int8)
    code, mk, nb, ne = _kin_update_kernel(
        c(prev_keys, dtype=np.int64), c(prev_begin, dtype=np.int64),
        c(prev_peak, dtype=np.float64), c(prev_flags, dtype=np.int8), a, ii, jj,
        c(overlap, dtype=np.float64), c(est, dtype=np.float64),
        c(state, dtype=np.float64).reshape(-1, STATE_COLUMNS), c(box, dtype=np.float64),
        c(periodic, dtype=np.bool_), float(margin), float(width), int(step), bool(first),
        int(open_flag), bool(backdate), c(radius, dtype=np.float64),
        c(prev_ids, dtype=np.int64), c(prev_state, dtype=np.float64).reshape(-1, STATE_COLUMNS),
        float(dt), c(ended_prev, dtype=np.int64), wi, fi, ff, fl)
    if code == 1:
        raise ParameterError(f"row indices must lie in 0..{a.shape[0] - 1}")
    if code == 2:
        raise ParameterError(f"particle ids must lie in 0..{_MAX_ID} to form pair keys")
    return fi[:mk], fi[m: m + mk], ff[:mk], fl[:mk], wi[:nb], wi[m: m + nb], wi[2 * m: 2 * m + ne]
