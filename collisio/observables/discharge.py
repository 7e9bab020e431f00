"""Avalanches over a run's whole discharge, from the deck's clog log and exit counter.

The every-step record is a fraction of a second: too short to hold more than a
clog or two.  The deck, however, logs every clog it detects (and removes) from
the opening on, and counts every grain that leaves (``n_exited``, minus the
sum of z image flags: exact).  This module projects those two series onto
avalanches.

Definitions (the paper and Janda et al. 2008 leave them implicit):

- the clog times are the *detection* steps ``c_1 < ... < c_K`` (translational
  Ek below the deck's threshold, checked every ``check_every`` steps); the
  arch is removed between ``c_k`` and ``c_k + 1``;
- avalanche ``k`` runs from ``c_k`` to ``c_{k+1}``: it is *complete*.  The
  stretch from the opening to ``c_1`` (it starts from a settled packing, not
  from a removed arch) and the one from ``c_K`` to the end (cut by the end of
  the run) are *censored*: counted but left out of the means;
- its duration is ``(c_{k+1} - c_k) dt``: flowing time plus the time the
  arrested packing takes to fall below the Ek threshold;
- its size is the number of grains that left between the two detections,
  ``n_exited(c_{k+1}) - n_exited(c_k)``, *including* the ``n_moved`` grains of
  the removed arch (as in an experiment that weighs the discharge).  The
  arch grains are given per avalanche, to subtract them if wanted.  At a
  detection no grain is falling (a falling grain alone exceeds the Ek
  threshold), so the counter is complete there.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from collisio.errors import ParameterError

__all__ = ["discharge_avalanches"]


def discharge_avalanches(
    open_step: int,
    end_step: int,
    dt: float,
    clog_steps: Sequence[int] | np.ndarray,
    arch_sizes: Sequence[int] | np.ndarray | None = None,
    counter_steps: np.ndarray | None = None,
    n_exited: np.ndarray | None = None,
) -> dict[str, Any]:
    """Avalanche durations and sizes between the clogs of a whole discharge.

    Parameters
    ----------
    open_step, end_step : int
        Steps of the outlet's opening and of the end of the run.
    dt : float
        Time step, s.
    clog_steps : array_like of int, shape (K,)
        Detection steps of the clogs, within ``(open_step, end_step]``.
    arch_sizes : array_like of int, shape (K,), optional
        Grains displaced at each removal (the deck's ``n_moved``).
    counter_steps, n_exited : ndarray of int, shape (n,), optional
        The cumulative exit counter and its steps (increasing).  Without them
        the sizes are NaN and only durations are given.

    Returns
    -------
    dict
        ``duration`` (s, shape (K-1,)), ``size`` (grains, float, shape (K-1,), NaN
        without a counter), ``arch_size`` (grains of the arch removed at the
        avalanche's start, shape (K-1,)), ``start_step`` (shape (K-1,)),
        ``n_clogs``, ``n_censored``, ``discharge_time`` (s),
        ``n_exited_total`` (grains from opening to end, NaN without a counter),
        ``initial_size`` (grains before the first clog, or before the end if
        none; NaN without a counter) and ``has_counter``.

    Raises
    ------
    ParameterError
        Clog steps outside the discharge or not increasing, or a counter that
        does not cover the opening and every clog (past its last sample, the
        censored end uses that sample).
    """
    c = np.asarray(clog_steps, dtype=np.int64).reshape(-1)
    if c.size and (c.min() <= open_step or c.max() > end_step or np.any(np.diff(c) <= 0)):
        raise ParameterError(f"clog steps must increase within ({open_step}, {end_step}]; "
                             f"got {c.min()}..{c.max()}")
    if end_step <= open_step or not dt > 0:
        raise ParameterError(f"need open_step < end_step and dt > 0, got {open_step}, "
                             f"{end_step}, {dt}")
    arch = (np.zeros(c.size, dtype=np.int64) if arch_sizes is None
            else np.asarray(arch_sizes, dtype=np.int64).reshape(-1))
    if arch.size != c.size:
        raise ParameterError(f"{arch.size} arch sizes for {c.size} clogs")
    has_counter = counter_steps is not None and n_exited is not None
    if has_counter:
        ts = np.asarray(counter_steps, dtype=np.int64)
        ne = np.asarray(n_exited, dtype=np.int64)
        need = int(c.max()) if c.size else open_step
        if ts.size == 0 or ts[0] > open_step or ts[-1] < need or np.any(np.diff(ts) <= 0):
            raise ParameterError("the exit counter must have increasing steps covering the "
                                 f"discharge from {open_step} to the last clog at {need}")

        def count(steps: np.ndarray) -> np.ndarray:
            # the latest sample at or before each step: exact at a detection (no grain falls)
            return ne[np.searchsorted(ts, steps, side="right") - 1].astype(np.float64)
    else:
        def count(steps: np.ndarray) -> np.ndarray:
            return np.full(np.shape(steps), np.nan)

    edges = np.concatenate([[open_step], c, [end_step]])
    n_at = count(edges)
    duration = np.diff(c) * dt
    size = np.diff(n_at[1:-1]) if c.size > 1 else np.empty(0)
    return {
        "duration": duration.astype(np.float64),
        "size": size.astype(np.float64),
        "arch_size": arch[:-1] if c.size > 1 else np.empty(0, dtype=np.int64),
        "start_step": c[:-1],
        "n_clogs": int(c.size),
        "n_censored": 1 if c.size == 0 else 2 if c[-1] < end_step else 1,
        "discharge_time": float((end_step - open_step) * dt),
        "n_exited_total": float(n_at[-1] - n_at[0]),
        "initial_size": float(n_at[1] - n_at[0]),
        "has_counter": bool(has_counter),
    }
