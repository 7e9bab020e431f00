"""How the dumped steps are spaced: regular (with gaps), or logarithmic.

LAMMPS dumps at log-spaced steps with ``dump_modify every v_s`` and a
``logfreq``/``logfreq2``/``logfreq3`` variable (steps 0, 1, 2, ..., 9, 10,
20, ..., 90, 100, 200, ...): their step differences grow by decades, which is
a spacing, not missing frames.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["StepSpacing", "step_spacing"]


@dataclass(frozen=True, slots=True)
class StepSpacing:
    """The spacing of a trajectory's steps.

    Attributes
    ----------
    kind : str
        ``"single"`` (one frame), ``"regular"`` (one interval, larger
        differences being gaps) or ``"log"`` (differences that only grow, by
        factors of at least 2, e.g. ``logfreq``).
    interval : int or None
        The most common difference (the smallest of equally common ones);
        for ``"log"`` the smallest.
    intervals : tuple of int
        The distinct differences, increasing.
    """

    kind: str
    interval: int | None
    intervals: tuple[int, ...]


def step_spacing(steps: np.ndarray) -> StepSpacing:
    """Classify the spacing of increasing `steps`, shape (n,), int64."""
    d = np.diff(np.asarray(steps, dtype=np.int64))
    if d.size == 0:
        return StepSpacing("single", None, ())
    vals, counts = np.unique(d, return_counts=True)
    common = int(vals[np.argmax(counts)])
    grows = bool(np.all(d[1:] >= d[:-1])) and vals.size >= 2 and bool(
        np.all(vals[1:] >= 2 * vals[:-1])
    )
    if grows and (vals.size >= 3 or bool(np.all(counts >= 2))):
        return StepSpacing("log", int(vals[0]), tuple(int(v) for v in vals))
    return StepSpacing("regular", common, tuple(int(v) for v in vals))
