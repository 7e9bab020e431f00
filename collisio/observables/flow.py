"""Flowing time, clogs and avalanches, from the ``flow`` table.

A clogged interval runs from a ``clog_start`` to the first following
``clog_end`` or ``arch_removal`` (of either ``source``), half open:
``[start, end)`` in steps.  Events of the two sources describing the same clog
overlap and are merged; a clog that never ends runs to the last frame.  A clog
whose start and end share a step (the sidecar logs detection and removal at the
same check) is a zero-length clog: it adds no clogged time but counts as a clog
and separates two avalanches.  Only clogs that touch the record count.  The
paper counts collisions "between the removal of one clog and the next", that
is, in the flowing parts only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collisio.errors import ParameterError
from collisio.observables._tables import Table, column, n_rows
from collisio.schema import FLOW_KINDS

__all__ = ["FlowIntervals", "clog_intervals"]

_STARTS = {FLOW_KINDS[0]}
_ENDS = set(FLOW_KINDS[1:])


@dataclass(frozen=True)
class FlowIntervals:
    """The clogged intervals of one record.

    Attributes
    ----------
    first_step, last_step : int
        First and last frame of the record (steps).
    starts, ends : ndarray, shape (K,), int64
        Clog ``k`` covers steps ``[starts[k], ends[k])``, clipped to the record.
    open_end : bool
        True when the last clog has no end (it runs to ``last_step``).
    """

    first_step: int
    last_step: int
    starts: np.ndarray
    ends: np.ndarray
    open_end: bool

    @property
    def n_clogs(self) -> int:
        """Number of clogs."""
        return int(self.starts.size)

    def flowing_steps(self) -> int:
        """Steps of flow in ``[first_step, last_step]``: the record minus the clogs."""
        clogged = int(np.sum(self.ends - self.starts))
        return int(self.last_step - self.first_step) - clogged

    def is_flowing(self, steps: np.ndarray) -> np.ndarray:
        """Boolean mask, shape of ``steps``: the step is in the record and in no clog."""
        s = np.asarray(steps, dtype=np.int64)
        inside = (s >= self.first_step) & (s <= self.last_step)
        if not self.starts.size:
            return inside
        k = np.searchsorted(self.starts, s, side="right") - 1
        in_clog = (k >= 0) & (s < self.ends[np.clip(k, 0, None)])
        if self.open_end:
            in_clog |= s >= self.starts[-1]
        return inside & ~in_clog

    def segment(self, steps: np.ndarray) -> np.ndarray:
        """Index of the flowing interval of each step (shape of ``steps``), int64.

        Flowing interval ``k`` lies between the end of clog ``k - 1`` and the
        start of clog ``k``; two flowing steps with the same index have no clog
        between them.
        """
        return np.searchsorted(self.starts, np.asarray(steps, dtype=np.int64), side="right")

    def near_removal(self, steps: np.ndarray, margin: int) -> np.ndarray:
        """Mask of steps inside a clog or within ``margin`` steps after its end.

        Exits there are particles displaced by the arch removal, not flow.
        """
        s = np.asarray(steps, dtype=np.int64)
        if not self.starts.size:
            return np.zeros(s.shape, dtype=bool)
        k = np.searchsorted(self.starts, s, side="right") - 1
        kk = np.clip(k, 0, None)
        out = (k >= 0) & (s <= self.ends[kk] + margin)
        if self.open_end:
            out |= s >= self.starts[-1]
        return out


def clog_intervals(flow: Table | None, first_step: int, last_step: int) -> FlowIntervals:
    """Merge the ``flow`` events into clogged intervals.

    Parameters
    ----------
    flow : DataFrame or mapping of str to ndarray, or None
        The ``flow`` table (columns ``step``, ``kind``: the names, or the store's
        int codes); None or empty means no clog.
    first_step, last_step : int
        The record's first and last frame (steps).

    Returns
    -------
    FlowIntervals
    """
    if last_step < first_step:
        raise ParameterError(f"last_step {last_step} precedes first_step {first_step}")
    starts: list[int] = []
    ends: list[int] = []
    open_start: int | None = None
    if flow is not None and n_rows(flow):
        kind_col = column(flow, "kind")
        if kind_col.dtype.kind in "iu":
            # The store's int8 codes (collisio.schema.FLOW_KINDS order).
            if kind_col.min() < 0 or kind_col.max() >= len(FLOW_KINDS):
                raise ParameterError(f"flow table: kind codes must be 0..{len(FLOW_KINDS) - 1}")
            kind = [FLOW_KINDS[c] for c in kind_col.astype(np.int64).tolist()]
        else:
            kind = [str(k) for k in kind_col.tolist()]
        kinds = set(kind)
        bad = kinds - _STARTS - _ENDS
        if bad:
            raise ParameterError(
                f"flow table: unknown kind(s) {sorted(bad)}; expected clog_start, clog_end, "
                "arch_removal"
            )
        by_step: dict[int, set[str]] = {}
        for step, k in zip(column(flow, "step", np.int64).tolist(), kind, strict=True):
            by_step.setdefault(int(step), set()).add(k)
        for step in sorted(by_step):
            here = by_step[step]
            has_start, has_end = bool(here & _STARTS), bool(here & _ENDS)
            if open_start is not None:
                if has_end:
                    # The open clog ends here.  A start at the same step is the other
                    # source's record of this clog (the sidecar logs detection and
                    # removal at one step), not a new clog.
                    starts.append(open_start)
                    ends.append(step)
                    open_start = None
            elif has_start and has_end:
                # Detected and removed at the same step (the sidecar's log): a clog of
                # unknown, zero-length duration. It still separates two avalanches.
                starts.append(step)
                ends.append(step)
            elif has_start:
                open_start = step
    open_end = open_start is not None
    if open_end:
        starts.append(int(open_start))
        ends.append(max(int(open_start), int(last_step)))
    s_raw = np.asarray(starts, dtype=np.int64)
    e_raw = np.asarray(ends, dtype=np.int64)
    # Only clogs that touch the record count.
    keep = (e_raw >= first_step) & (s_raw <= last_step)
    s = np.clip(s_raw[keep], first_step, last_step)
    e = np.clip(e_raw[keep], first_step, last_step)
    open_end = bool(open_end and keep.size and keep[-1])
    return FlowIntervals(int(first_step), int(last_step), s, e, open_end)
