"""Janssen profile: the horizontal force on the side walls against height (Fig. 3).

The event store of this version records no wall forces (its tables are listed
in ``docs/ARCHITECTURE.md``); this function works on any wall-force table, for
example one built from a LIGGGHTS ``fix wall/gran ... store_force yes`` dump.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from collisio.errors import ParameterError

__all__ = ["janssen_profile"]


def janssen_profile(
    wall_forces: pd.DataFrame, edges: np.ndarray, *, base_z: float = 0.0
) -> tuple[np.ndarray, np.ndarray, int]:
    """Time-averaged horizontal wall force per height bin.

    Parameters
    ----------
    wall_forces : DataFrame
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
    missing = [c for c in ("step", "z", "fx") if c not in wall_forces.columns]
    if missing:
        raise ParameterError(f"wall-force table lacks column(s) {missing}")
    edges = np.asarray(edges, dtype=np.float64)
    nb = edges.size - 1
    steps, frame = np.unique(wall_forces["step"].to_numpy(np.int64), return_inverse=True)
    h = wall_forces["z"].to_numpy(np.float64) - base_z
    b = np.searchsorted(edges, h, side="right") - 1
    ok = (b >= 0) & (b < nb)
    grid = np.zeros((steps.size, nb))
    np.add.at(grid, (frame[ok], b[ok]), np.abs(wall_forces["fx"].to_numpy(np.float64)[ok]))
    n = steps.size
    mean = grid.mean(axis=0) if n else np.full(nb, np.nan)
    err = grid.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.full(nb, np.nan)
    return mean, err, int(n)
