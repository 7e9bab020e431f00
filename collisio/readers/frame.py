"""The :class:`Frame`: one dumped timestep, the contract between readers and events."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Frame"]


@dataclass(frozen=True, slots=True)
class Frame:
    """One timestep of a particle dump, sorted by id, in absolute coordinates.

    Attributes
    ----------
    step : int
        LIGGGHTS/LAMMPS timestep number.
    box : ndarray, shape (3, 2), float64
        Box bounds ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]`` in m (for a
        triclinic box these are the bounds of the parallelepiped's origin cell,
        as LAMMPS defines ``xlo``..``zhi``, not the bounding box).
    periodic : tuple of bool, length 3
        Periodicity flag per axis (``pp`` in the ``ITEM: BOX BOUNDS`` line).
    ids : ndarray, shape (N,), int64
        Particle ids, strictly increasing.
    columns : dict of str to ndarray, each shape (N,)
        Every per-atom column by its header name, in the row order of ``ids``:
        float64, except ``id`` and ``type`` (int64).  Scaled (``xs``) and
        unwrapped (``xu``) coordinates are also available as absolute
        ``x``/``y``/``z``.  ``radius`` exists whenever the dump has ``radius``
        or ``diameter``.
    tilt : ndarray, shape (3,), float64, or None
        Triclinic tilt factors ``(xy, xz, yz)`` in m, or None for an orthogonal box.
    source : str
        File the frame was read from.
    precision : int or None
        Significant digits of the positions as printed: the largest count of
        significant digits of any position token of this frame (its columns
        ``x``/``xu``/``xs``/``xsu`` as dumped), i.e. the printf precision, since
        ``%g`` drops trailing zeros (6 for LIGGGHTS's default ``%g``, 15 for
        ``%.15g``), or None when unknown (e.g. a frame built in memory).
    time : float or None
        The frame's ``ITEM: TIME`` (LAMMPS ``dump_modify time yes``), s, or
        None when the dump does not write it.
    """

    step: int
    box: np.ndarray
    periodic: tuple[bool, bool, bool]
    ids: np.ndarray
    columns: dict[str, np.ndarray] = field(default_factory=dict)
    tilt: np.ndarray | None = None
    source: str = ""
    precision: int | None = None
    time: float | None = None

    @property
    def natoms(self) -> int:
        """Number of particles in the frame."""
        return int(self.ids.shape[0])

    def _stack(self, names: tuple[str, str, str]) -> np.ndarray:
        missing = [n for n in names if n not in self.columns]
        if missing:
            raise KeyError(
                f"frame at step {self.step} of {self.source or '<memory>'} has no column(s) "
                f"{', '.join(missing)}; columns are {sorted(self.columns)}"
            )
        return np.column_stack([self.columns[n] for n in names])

    @property
    def positions(self) -> np.ndarray:
        """Positions, shape (N, 3), m."""
        return self._stack(("x", "y", "z"))

    @property
    def velocities(self) -> np.ndarray:
        """Velocities, shape (N, 3), m/s."""
        return self._stack(("vx", "vy", "vz"))

    @property
    def radius(self) -> np.ndarray:
        """Radii, shape (N,), m."""
        if "radius" not in self.columns:
            raise KeyError(
                f"frame at step {self.step} of {self.source or '<memory>'} has neither a "
                "'radius' nor a 'diameter' column; pass a radius explicitly"
            )
        return self.columns["radius"]
