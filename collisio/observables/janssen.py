"""Janssen profile: the horizontal force on the side walls against height (Fig. 3).

The event store of this version records no wall forces (its tables are listed
in ``docs/ARCHITECTURE.md``); this function works on any wall-force table, for
example one built from a LIGGGHTS ``fix wall/gran ... store_force yes`` dump.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from collisio.errors import ParameterError
from collisio.observables._tables import Table, column, column_names, like

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["janssen_profile", "wall_force_columns", "wall_forces_from_frames"]

#: Per-atom columns of the bundled deck's wall dump: x-force on the walls x = 0 and x = W (N).
WALL_FX_COLUMNS = ("f_force_wxlo[1]", "f_force_wxhi[1]")


def janssen_profile(
    wall_forces: Table, edges: np.ndarray, *, base_z: float = 0.0
) -> tuple[np.ndarray, np.ndarray, int]:
    """Time-averaged horizontal wall force per height bin.

    Parameters
    ----------
    wall_forces : DataFrame or mapping of str to ndarray
        One row per particle-wall contact and frame: ``step``, ``z`` (m, height
        of the particle), ``fx`` (N, the horizontal force of the particle on a
        side wall).
    edges : ndarray, shape (n_bins + 1,)
        Bin edges of the height above the base (m).
    base_z : float
        z of the base (m).

    Returns
    -------
    force : ndarray, shape (n_bins,)
        Mean over frames of the summed ``|fx|`` in each bin (N).
    stderr : ndarray, shape (n_bins,)
        Standard error of that mean over frames (N); NaN with fewer than 2 frames.
    n_frames : int
        Frames averaged.
    """
    have = column_names(wall_forces)
    missing = [c for c in ("step", "z", "fx") if c not in have]
    if missing:
        raise ParameterError(f"wall-force table lacks column(s) {missing}")
    edges = np.asarray(edges, dtype=np.float64)
    nb = edges.size - 1
    steps, frame = np.unique(column(wall_forces, "step", np.int64), return_inverse=True)
    h = column(wall_forces, "z", np.float64) - base_z
    b = np.searchsorted(edges, h, side="right") - 1
    ok = (b >= 0) & (b < nb)
    grid = np.zeros((steps.size, nb))
    np.add.at(grid, (frame[ok], b[ok]), np.abs(column(wall_forces, "fx", np.float64)[ok]))
    n = steps.size
    mean = grid.mean(axis=0) if n else np.full(nb, np.nan)
    err = grid.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.full(nb, np.nan)
    return mean, err, int(n)


def wall_force_columns(
    frames: Iterable[Any],
    *,
    first_step: int | None = None,
    columns: tuple[str, ...] = WALL_FX_COLUMNS,
) -> dict[str, np.ndarray]:
    """:func:`wall_forces_from_frames` as a mapping of columns (no pandas).

    Parameters
    ----------
    frames, first_step, columns
        As in :func:`wall_forces_from_frames`.

    Returns
    -------
    dict of str to ndarray
        ``step`` (int64), ``id`` (int64), ``z`` (m, float64) and ``fx`` (N,
        float64), each of shape (n,): the columns of
        :func:`wall_forces_from_frames`'s table, in its order.

    Raises
    ------
    ParameterError
        A frame lacks the force columns.
    """
    parts: list[dict[str, np.ndarray]] = []
    for frame in frames:
        if first_step is not None and frame.step < first_step:
            continue
        missing = [c for c in columns if c not in frame.columns]
        if missing:
            raise ParameterError(
                f"{frame.source}: frame at step {frame.step} has no column(s) {missing}; "
                "is this a wall-force dump (walls.dump)?"
            )
        fx = np.zeros(frame.natoms)
        for c in columns:
            fx += np.abs(np.asarray(frame.columns[c], dtype=np.float64))
        touching = fx > 0
        parts.append({
            "step": np.full(int(touching.sum()), frame.step, dtype=np.int64),
            "id": frame.ids[touching],
            "z": np.asarray(frame.columns["z"], dtype=np.float64)[touching],
            "fx": fx[touching],
        })
    if not parts:
        return {"step": np.empty(0, np.int64), "id": np.empty(0, np.int64),
                "z": np.empty(0), "fx": np.empty(0)}
    return {c: np.concatenate([p[c] for p in parts]) for c in parts[0]}


def wall_forces_from_frames(
    frames: Iterable[Any],
    *,
    first_step: int | None = None,
    columns: tuple[str, ...] = WALL_FX_COLUMNS,
) -> pd.DataFrame:
    """Wall-force table from the frames of a wall dump (``fix wall/gran ... store_force yes``).

    Parameters
    ----------
    frames : iterable of Frame
        Frames of the bundled deck's ``walls.dump`` (``collisio.readers.open_dump``).
    first_step : int, optional
        Skip frames before this step (e.g. the sidecar's ``stages.open_step``,
        so that only the discharge is averaged).
    columns : tuple of str
        The per-atom columns holding the x-force on each side wall (N).

    Returns
    -------
    pandas.DataFrame
        One row per particle touching a side wall per frame: ``step``, ``id``,
        ``z`` (m), ``fx`` (N, the magnitude of the horizontal force summed over
        the side walls).  :func:`wall_force_columns` gives the same columns
        without pandas.

    Raises
    ------
    ParameterError
        A frame lacks the force columns.
    """
    return like(None, wall_force_columns(frames, first_step=first_step, columns=columns))
