"""Collisions in the window: selection, time lags and contact durations.

A *collision* is a ``contact_begin`` event (a pair in contact at a frame and not
at the previous one).  It is *counted* when it is in the window (by its contact
point, or by either centre), in flowing time, and not flagged 2 (a particle of
the pair entered or left the dumped set, so the "new" contact may be old).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from collisio.errors import ParameterError
from collisio.observables._tables import (
    Table,
    column,
    column_names,
    columns_of,
    concat,
    like,
    n_rows,
    take,
)
from collisio.observables.flow import FlowIntervals
from collisio.observables.window import WindowBox

__all__ = [
    "CollisionSelection",
    "select_collisions",
    "select_collisions_by_segment",
    "window_time_lags",
    "particle_time_lags",
    "window_contact_durations",
]

FLAG_GAP = 1
FLAG_MEMBERSHIP = 2


@dataclass(frozen=True)
class CollisionSelection:
    """Counted collisions and what was left out.

    Attributes
    ----------
    events : DataFrame or dict of str to ndarray
        The counted ``contact_begin`` rows (``step``, ``i``, ``j``, ...), sorted by
        ``(step, i, j)``; a DataFrame when the rows were given as one, else a
        mapping of columns.
    n_in_window : int
        Events in the window before the flow and flag filters.
    n_clogged : int
        Events in the window dropped because they fall in a clog.
    n_flagged_excluded : int
        Events in the window and in flow dropped for ``flags & 2``.
    n_after_gap : int
        Counted events with ``flags & 1`` (their frame follows a gap in the dump).
    """

    events: Table
    n_in_window: int
    n_clogged: int
    n_flagged_excluded: int
    n_after_gap: int


def _require(df: Table, name: str, columns: tuple[str, ...]) -> None:
    have = column_names(df)
    missing = [c for c in columns if c not in have]
    if missing:
        raise ParameterError(
            f"table {name!r} lacks column(s) {missing}; it has {have}. "
            "Rebuild the event store with this collisio version"
        )


def _dense_codes(left: list[np.ndarray], right: list[np.ndarray]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """One int64 code per row for the key tuples of two tables, equal where the tuples are.

    ``left`` and ``right`` hold the key columns of each table, in the same
    order; the codes are dense (0 .. number of distinct tuples - 1) and ordered
    as the tuples are lexicographically.
    """
    n_left = left[0].size
    code: np.ndarray | None = None
    for a, b in zip(left, right, strict=True):
        _, inv = np.unique(np.concatenate([a, b]), return_inverse=True)
        inv = inv.astype(np.int64).ravel()
        if code is None:
            code = inv
        else:  # both below the row count: the product fits in int64
            _, code = np.unique(code * (int(inv.max(initial=0)) + 1) + inv,
                                return_inverse=True)
            code = code.astype(np.int64).ravel()
    assert code is not None
    return code[:n_left], code[n_left:]


def _latest_rows(ev_step: np.ndarray, ev_id: np.ndarray, s_step: np.ndarray,
                 s_id: np.ndarray) -> np.ndarray:
    """For each event, the samples row of its id at the latest step at or before its own.

    ``pandas.merge_asof(events, samples, on="step", by="id", direction="backward")``
    as row positions into the samples (-1 where no such row): of several rows of
    one id at that step, the last in the samples' order.
    """
    if not s_step.size or not ev_step.size:
        return np.full(ev_step.size, -1, dtype=np.int64)
    order = np.lexsort((s_step, s_id))  # stable: rows of one (id, step) keep their order
    sid, sst = s_id[order], s_step[order]
    uid = np.unique(sid)
    ust = np.unique(sst)
    width = ust.size + 1
    # one int64 key ordered as (id, step): id rank * width + step rank + 1
    s_key = np.searchsorted(uid, sid) * width + np.searchsorted(ust, sst) + 1
    k = np.clip(np.searchsorted(uid, ev_id), 0, uid.size - 1)
    known = uid[k] == ev_id
    e_key = k * width + np.searchsorted(ust, ev_step, side="right")
    pos = np.searchsorted(s_key, e_key, side="right") - 1
    hit = known & (pos >= 0)
    pos_c = np.clip(pos, 0, None)
    hit &= sid[pos_c] == ev_id  # the latest row is this id's (not the previous id's)
    return np.where(hit, order[pos_c], -1)


def _centres_inside(events: Table, samples: Table, box: WindowBox) -> np.ndarray:
    """For each event, whether the centre of ``i`` or of ``j`` is in the window.

    Centres come from the latest ``samples`` frame at or before the event.
    """
    xyz = ["x", "y", "z"] if box.is_3d else ["x", "z"]
    _require(samples, "samples", ("step", "id", *xyz))
    s_step = column(samples, "step", np.int64)
    s_id = column(samples, "id", np.int64)
    pos = {c: column(samples, c) for c in xyz}
    ev_step = column(events, "step", np.int64)
    inside = np.zeros(ev_step.size, dtype=bool)
    for col in ("i", "j"):
        row = _latest_rows(ev_step, column(events, col, np.int64), s_step, s_id)
        found = row >= 0
        at = row[found]
        inside[found] |= box.contains(pos["x"][at], pos["z"][at],
                                      pos["y"][at] if box.is_3d else None)
    return inside


def select_collisions(
    begin: Table,
    box: WindowBox,
    intervals: FlowIntervals,
    *,
    include_flagged: bool = False,
    samples: Table | None = None,
) -> CollisionSelection:
    """Select the counted collisions from the ``contact_begin`` table.

    Parameters
    ----------
    begin : DataFrame or mapping of str to ndarray
        ``contact_begin`` (``step``, ``i``, ``j``, ``cx``, ``cz``, ``flags``), as a
        DataFrame or as columns (name -> array of one length).
    box : WindowBox
        The window; ``box.rule`` picks the contact-point or the centre rule.
    intervals : FlowIntervals
        The record and its clogs.
    include_flagged : bool
        Count events with ``flags & 2`` too.
    samples : DataFrame or mapping of str to ndarray, optional
        Needed for ``rule="centre"``.

    Returns
    -------
    CollisionSelection
        Its ``events`` are the kind of table ``begin`` is.
    """
    _require(begin, "contact_begin", ("step", "i", "j", "cx", "cz", "flags"))
    if box.rule == "contact":
        inside = box.contains(column(begin, "cx"), column(begin, "cz"),
                              column(begin, "cy") if box.is_3d else None)
    else:
        if samples is None or not n_rows(samples):
            raise ParameterError(
                "window rule 'centre' needs the samples table (particle positions); the store "
                "has none: use rule='contact' or rebuild the store with samples"
            )
        inside = _centres_inside(begin, samples, box)
    steps = column(begin, "step", np.int64)
    flags = column(begin, "flags", np.int64)
    flowing = intervals.is_flowing(steps)
    membership = (flags & FLAG_MEMBERSHIP) != 0
    keep = inside & flowing & (include_flagged | ~membership)
    events = _sorted_events(take(columns_of(begin), keep))
    return CollisionSelection(
        events=like(begin, events),
        n_in_window=int(inside.sum()),
        n_clogged=int((inside & ~flowing).sum()),
        n_flagged_excluded=0 if include_flagged else int((inside & flowing & membership).sum()),
        n_after_gap=int(((flags[keep] & FLAG_GAP) != 0).sum()),
    )


def _sorted_events(cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The rows in ``(step, i, j)`` order, ties in their order (``DataFrame.sort_values(
    ["step", "i", "j"], kind="stable")``, which is ``np.lexsort`` of the keys)."""
    order = np.lexsort((cols["j"], cols["i"], cols["step"]))
    return take(cols, order)


def _empty_of(table: Table) -> Table:
    """``table`` without rows (its columns, dtypes, kind and attrs; none of its data)."""
    return like(table, {c: np.empty(0, dtype=column(table, c).dtype)
                        for c in column_names(table)})


def _empty_like(columns: list[str], table: Table | None) -> Table:
    """``table`` (a table without rows), or float64 ``columns`` without rows when None."""
    if table is not None:
        return table
    return like(None, {c: np.empty(0) for c in columns})


def select_collisions_by_segment(
    segments: Iterable[tuple[Table, Table | None]],
    box: WindowBox,
    intervals: FlowIntervals,
    *,
    include_flagged: bool = False,
    samples: Table | None = None,
) -> tuple[CollisionSelection, Table | None]:
    """:func:`select_collisions` reduced segment by segment, with the contact ends it needs.

    Parameters
    ----------
    segments : iterable of (Table, Table or None)
        ``(contact_begin, contact_end)`` rows of each store segment in commit
        order (e.g. from :meth:`collisio.store.EventStore.iter_segments`, as
        DataFrames, or :meth:`~collisio.store.EventStore.iter_segment_arrays`, as
        columns); ``contact_end`` None when the store has no such table.
    box, intervals, include_flagged, samples
        As in :func:`select_collisions`.

    Returns
    -------
    selection : CollisionSelection
        Equal to ``select_collisions`` of the concatenated ``contact_begin``.
    ends : DataFrame or dict of str to ndarray, or None
        The ``contact_end`` rows whose pair is a counted collision's (in store
        order): :func:`window_contact_durations` of them equals that of the
        whole table.  Only the counted rows and these ends are kept, so the
        memory is one segment's plus the selection's, not the whole store's.
        Both tables are the kind the segments are (a DataFrame without any
        segment).
    """
    kept: list[dict[str, np.ndarray]] = []
    ends: list[dict[str, np.ndarray]] = []
    counted_keys = np.empty(0, dtype=np.int64)
    n_in = n_clogged = n_flagged = n_gap = 0
    first_begin: Table | None = None  # the segments' columns, dtypes and kind, no rows
    first_end: Table | None = None
    has_end = False
    for begin, end in segments:
        if first_begin is None:
            first_begin = _empty_of(begin)  # not a view: that would keep the segment alive
        part = select_collisions(begin, box, intervals, include_flagged=include_flagged,
                                 samples=samples) if n_rows(begin) else None
        if part is not None:
            n_in += part.n_in_window
            n_clogged += part.n_clogged
            n_flagged += part.n_flagged_excluded
            n_gap += part.n_after_gap
            if n_rows(part.events):
                cols = columns_of(part.events)
                kept.append(cols)
                keys = _pair_key(cols["i"].astype(np.int64), cols["j"].astype(np.int64))
                counted_keys = np.union1d(counted_keys, keys)
                del cols
        part = None
        if end is not None:
            has_end = True
            if first_end is None:
                first_end = _empty_of(end)
            if n_rows(end) and counted_keys.size:
                _require(end, "contact_end", ("i", "j", "begin_step", "duration"))
                keys = _pair_key(column(end, "i", np.int64), column(end, "j", np.int64))
                hit = np.isin(keys, counted_keys, assume_unique=False)
                if hit.any():
                    ends.append(take(columns_of(end), hit))
        del begin, end  # one segment in memory: not this one while the next is read
    if kept:
        events = like(first_begin, _sorted_events(concat(kept)))
    else:
        events = _empty_like(["step", "i", "j", "cx", "cz", "flags"], first_begin)
    sel = CollisionSelection(events=events, n_in_window=n_in, n_clogged=n_clogged,
                             n_flagged_excluded=n_flagged, n_after_gap=n_gap)
    if not has_end:
        return sel, None
    end_rows = (like(first_end, concat(ends)) if ends
                else _empty_like(["i", "j", "begin_step", "duration"], first_end))
    return sel, end_rows


def _pair_key(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """One int64 per pair of ids (ids below 2**32, as the store's pair keys)."""
    return (i << 32) | (j & 0xFFFFFFFF)


def window_time_lags(steps: np.ndarray, dt: float, intervals: FlowIntervals) -> np.ndarray:
    """Window-wide time lags: time between successive counted collisions.

    Parameters
    ----------
    steps : array_like, shape (n,), int
        Steps of the counted collisions (any order).
    dt : float
        Time step (s).
    intervals : FlowIntervals
        Lags across a clog are dropped.

    Returns
    -------
    ndarray, shape (m,), float64
        Lags (s) in time order; 0 for collisions in the same frame.
    """
    s = np.sort(np.asarray(steps, dtype=np.int64))
    if s.size < 2:
        return np.empty(0)
    seg = intervals.segment(s)
    same = seg[1:] == seg[:-1]
    return (np.diff(s)[same]).astype(np.float64) * dt


def particle_time_lags(
    steps: np.ndarray, i: np.ndarray, j: np.ndarray, dt: float, intervals: FlowIntervals
) -> np.ndarray:
    """Per-particle time lags: time between one particle's successive counted collisions.

    Each collision ``(step, i, j)`` is a collision of ``i`` and of ``j``.

    Returns
    -------
    ndarray, shape (m,), float64
        Lags (s), ordered by the time of the later collision.
    """
    s = np.asarray(steps, dtype=np.int64)
    pid = np.concatenate([np.asarray(i, dtype=np.int64), np.asarray(j, dtype=np.int64)])
    ss = np.concatenate([s, s])
    if ss.size < 2:
        return np.empty(0)
    order = np.lexsort((ss, pid))
    pid, ss = pid[order], ss[order]
    seg = intervals.segment(ss)
    ok = (pid[1:] == pid[:-1]) & (seg[1:] == seg[:-1])
    later = ss[1:][ok]
    lags = np.diff(ss)[ok].astype(np.float64) * dt
    return lags[np.argsort(later, kind="stable")]


def _left_join(left: list[np.ndarray], right: list[np.ndarray]) -> np.ndarray:
    """For each row of a left table, in order, the rows of the right one with equal keys.

    Positions into the right table, one per row of ``pandas.merge(how="left")``
    of the two on these key columns: each left row once per matching right row
    (those in the right table's order), or once as -1 when none matches.
    """
    lc, rc = _dense_codes(left, right)
    order = np.argsort(rc, kind="stable")
    rc_sorted = rc[order]
    lo = np.searchsorted(rc_sorted, lc, side="left")
    count = np.searchsorted(rc_sorted, lc, side="right") - lo
    reps = np.maximum(count, 1)
    first = np.cumsum(reps) - reps  # the first output row of each left row
    within = np.arange(int(reps.sum())) - np.repeat(first, reps)
    at = np.repeat(lo, reps) + within
    matched = np.repeat(count, reps) > 0
    return np.where(matched, order[np.clip(at, 0, max(order.size - 1, 0))], -1)


def window_contact_durations(
    end: Table | None, counted: Table
) -> tuple[np.ndarray, int]:
    """Durations of the contacts whose beginning was a counted collision.

    Parameters
    ----------
    end : DataFrame or mapping of str to ndarray, or None
        ``contact_end`` (``i``, ``j``, ``begin_step``, ``duration``).
    counted : DataFrame or mapping of str to ndarray
        Counted ``contact_begin`` rows (``step``, ``i``, ``j``).

    Returns
    -------
    durations : ndarray, shape (m,), float64
        Contact durations (s), in the order of ``counted`` (a contact's
        ``contact_end`` rows in their order).
    n_unfinished : int
        Counted contacts with no ``contact_end`` (still open at the last frame).
    """
    if end is None or not n_rows(end) or not n_rows(counted):
        return np.empty(0), int(n_rows(counted))
    _require(end, "contact_end", ("i", "j", "begin_step", "duration"))
    row = _left_join(
        [column(counted, "i"), column(counted, "j"), column(counted, "step")],
        [column(end, "i"), column(end, "j"), column(end, "begin_step")])
    dur = np.where(row >= 0, column(end, "duration", np.float64)[np.clip(row, 0, None)],
                   np.nan)
    finished = np.isfinite(dur)
    return dur[finished], int((~finished).sum())
