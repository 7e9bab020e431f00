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
import pandas as pd

from collisio.errors import ParameterError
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
    events : DataFrame
        The counted ``contact_begin`` rows (``step``, ``i``, ``j``, ...), sorted by step.
    n_in_window : int
        Events in the window before the flow and flag filters.
    n_clogged : int
        Events in the window dropped because they fall in a clog.
    n_flagged_excluded : int
        Events in the window and in flow dropped for ``flags & 2``.
    n_after_gap : int
        Counted events with ``flags & 1`` (their frame follows a gap in the dump).
    """

    events: pd.DataFrame
    n_in_window: int
    n_clogged: int
    n_flagged_excluded: int
    n_after_gap: int


def _require(df: pd.DataFrame, name: str, columns: tuple[str, ...]) -> None:
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ParameterError(
            f"table {name!r} lacks column(s) {missing}; it has {list(df.columns)}. "
            "Rebuild the event store with this collisio version"
        )


def _centres_inside(events: pd.DataFrame, samples: pd.DataFrame, box: WindowBox) -> np.ndarray:
    """For each event, whether the centre of ``i`` or of ``j`` is in the window.

    Centres come from the latest ``samples`` frame at or before the event.
    """
    xyz = ["x", "y", "z"] if box.is_3d else ["x", "z"]
    _require(samples, "samples", ("step", "id", *xyz))
    smp = samples[["step", "id", *xyz]].sort_values("step", kind="stable")
    ev = events[["step", "i", "j"]].reset_index(drop=True)
    ev["_row"] = np.arange(len(ev))
    ev = ev.sort_values("step", kind="stable")
    inside = np.zeros(len(ev), dtype=bool)
    for col in ("i", "j"):
        merged = pd.merge_asof(
            ev, smp.rename(columns={"id": col}), on="step", by=col, direction="backward"
        )
        ok = box.contains(merged["x"].to_numpy(), merged["z"].to_numpy(),
                          merged["y"].to_numpy() if box.is_3d else None)
        inside[merged["_row"].to_numpy()] |= ok
    return inside


def select_collisions(
    begin: pd.DataFrame,
    box: WindowBox,
    intervals: FlowIntervals,
    *,
    include_flagged: bool = False,
    samples: pd.DataFrame | None = None,
) -> CollisionSelection:
    """Select the counted collisions from the ``contact_begin`` table.

    Parameters
    ----------
    begin : DataFrame
        ``contact_begin`` (``step``, ``i``, ``j``, ``cx``, ``cz``, ``flags``).
    box : WindowBox
        The window; ``box.rule`` picks the contact-point or the centre rule.
    intervals : FlowIntervals
        The record and its clogs.
    include_flagged : bool
        Count events with ``flags & 2`` too.
    samples : DataFrame, optional
        Needed for ``rule="centre"``.

    Returns
    -------
    CollisionSelection
    """
    _require(begin, "contact_begin", ("step", "i", "j", "cx", "cz", "flags"))
    if box.rule == "contact":
        inside = box.contains(begin["cx"].to_numpy(), begin["cz"].to_numpy(),
                              begin["cy"].to_numpy() if box.is_3d else None)
    else:
        if samples is None or not len(samples):
            raise ParameterError(
                "window rule 'centre' needs the samples table (particle positions); the store "
                "has none: use rule='contact' or rebuild the store with samples"
            )
        inside = _centres_inside(begin, samples, box)
    steps = begin["step"].to_numpy(np.int64)
    flags = begin["flags"].to_numpy(np.int64)
    flowing = intervals.is_flowing(steps)
    membership = (flags & FLAG_MEMBERSHIP) != 0
    keep = inside & flowing & (include_flagged | ~membership)
    events = begin[keep].sort_values(["step", "i", "j"], kind="stable").reset_index(drop=True)
    return CollisionSelection(
        events=events,
        n_in_window=int(inside.sum()),
        n_clogged=int((inside & ~flowing).sum()),
        n_flagged_excluded=0 if include_flagged else int((inside & flowing & membership).sum()),
        n_after_gap=int(((flags[keep] & FLAG_GAP) != 0).sum()),
    )


def _empty_like(columns: list[str], table: pd.DataFrame | None) -> pd.DataFrame:
    if table is not None:
        return table.iloc[:0]
    return pd.DataFrame({c: np.empty(0) for c in columns})


def select_collisions_by_segment(
    segments: Iterable[tuple[pd.DataFrame, pd.DataFrame | None]],
    box: WindowBox,
    intervals: FlowIntervals,
    *,
    include_flagged: bool = False,
    samples: pd.DataFrame | None = None,
) -> tuple[CollisionSelection, pd.DataFrame | None]:
    """:func:`select_collisions` reduced segment by segment, with the contact ends it needs.

    Parameters
    ----------
    segments : iterable of (DataFrame, DataFrame or None)
        ``(contact_begin, contact_end)`` rows of each store segment in commit
        order (e.g. from :meth:`collisio.store.EventStore.iter_segments`);
        ``contact_end`` None when the store has no such table.
    box, intervals, include_flagged, samples
        As in :func:`select_collisions`.

    Returns
    -------
    selection : CollisionSelection
        Equal to ``select_collisions`` of the concatenated ``contact_begin``.
    ends : DataFrame or None
        The ``contact_end`` rows whose pair is a counted collision's (in store
        order): :func:`window_contact_durations` of them equals that of the
        whole table.  Only the counted rows and these ends are kept, so the
        memory is one segment's plus the selection's, not the whole store's.
    """
    kept: list[pd.DataFrame] = []
    ends: list[pd.DataFrame] = []
    counted_keys = np.empty(0, dtype=np.int64)
    n_in = n_clogged = n_flagged = n_gap = 0
    first_begin: pd.DataFrame | None = None
    first_end: pd.DataFrame | None = None
    has_end = False
    for begin, end in segments:
        if first_begin is None:
            first_begin = begin.iloc[:0].copy()  # the columns and dtypes (a copy: a view
            # would keep the whole segment alive)
        part = select_collisions(begin, box, intervals, include_flagged=include_flagged,
                                 samples=samples) if len(begin) else None
        if part is not None:
            n_in += part.n_in_window
            n_clogged += part.n_clogged
            n_flagged += part.n_flagged_excluded
            n_gap += part.n_after_gap
            if len(part.events):
                kept.append(part.events)
                keys = _pair_key(part.events["i"].to_numpy(np.int64),
                                 part.events["j"].to_numpy(np.int64))
                counted_keys = np.union1d(counted_keys, keys)
        part = None
        if end is not None:
            has_end = True
            if first_end is None:
                first_end = end.iloc[:0].copy()
            if len(end) and counted_keys.size:
                _require(end, "contact_end", ("i", "j", "begin_step", "duration"))
                keys = _pair_key(end["i"].to_numpy(np.int64), end["j"].to_numpy(np.int64))
                hit = np.isin(keys, counted_keys, assume_unique=False)
                if hit.any():
                    ends.append(end[hit])
        del begin, end  # one segment in memory: not this one while the next is read
    if kept:
        events = pd.concat(kept, ignore_index=True)
        events = events.sort_values(["step", "i", "j"], kind="stable").reset_index(drop=True)
    else:
        events = _empty_like(["step", "i", "j", "cx", "cz", "flags"], first_begin)
        events = events.reset_index(drop=True)
    sel = CollisionSelection(events=events, n_in_window=n_in, n_clogged=n_clogged,
                             n_flagged_excluded=n_flagged, n_after_gap=n_gap)
    if not has_end:
        return sel, None
    end_rows = (pd.concat(ends, ignore_index=True) if ends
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


def window_contact_durations(
    end: pd.DataFrame | None, counted: pd.DataFrame
) -> tuple[np.ndarray, int]:
    """Durations of the contacts whose beginning was a counted collision.

    Parameters
    ----------
    end : DataFrame or None
        ``contact_end`` (``i``, ``j``, ``begin_step``, ``duration``).
    counted : DataFrame
        Counted ``contact_begin`` rows (``step``, ``i``, ``j``).

    Returns
    -------
    durations : ndarray, shape (m,), float64
        Contact durations (s).
    n_unfinished : int
        Counted contacts with no ``contact_end`` (still open at the last frame).
    """
    if end is None or not len(end) or not len(counted):
        return np.empty(0), int(len(counted))
    _require(end, "contact_end", ("i", "j", "begin_step", "duration"))
    keys = counted[["step", "i", "j"]].rename(columns={"step": "begin_step"})
    merged = keys.merge(
        end[["i", "j", "begin_step", "duration"]], on=["i", "j", "begin_step"], how="left"
    )
    dur = merged["duration"].to_numpy(np.float64)
    finished = np.isfinite(dur)
    return dur[finished], int((~finished).sum())
