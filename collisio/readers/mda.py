"""MDAnalysis plug-in: the ``"LIGGGHTS"`` format (a reader and a topology parser).

Importing this module registers both with MDAnalysis, after which::

    import MDAnalysis as mda
    import collisio.readers.mda  # noqa: F401  (registers format="LIGGGHTS")

    u = mda.Universe("dump.liggghts", format="LIGGGHTS")
    u = mda.Universe("dump.*.liggghts", format="LIGGGHTS")  # a series / glob works too

The topology (ids, types, radii, masses when a ``mass`` column exists) comes from
the first frame of the dump; coordinates are parsed by
:func:`collisio.readers.open_dump` (exact, fast, multi-file, gz/bz2/xz).

Units: the dump is read as LIGGGHTS ``units si`` and converted to MDAnalysis's
base units explicitly (``convert_units`` has nothing left to do):

============  ==================  ============================  ======================
quantity      dump (SI)           MDAnalysis                    factor
============  ==================  ============================  ======================
position      m                   Å                             1e10
velocity      m/s                 Å/ps                          1e-2
force         N                   kJ/(mol·Å)                    N_A·1e-13 = 6.02214076e10
radius        m                   Å                             1e10
mass          kg                  u (g/mol)                     1 / 1.66053906660e-27
time          step · dt           ps (``dt`` in ps, default 1)  —
============  ==================  ============================  ======================

Following MDAnalysis's LAMMPS ``DumpReader``, positions are shifted so that the
box starts at the origin (MDAnalysis's periodic-distance code assumes it); the
LIGGGHTS origin ``(xlo, ylo, zlo)`` is kept in ``ts.data["origin"]`` (Å).  Every
dumped column is also in ``ts.data[name]``, sorted by id, unconverted (SI),
with ``ts.data["step"]``.

MDAnalysis stores coordinates as float32 (about 7 significant digits: at 0.05 m
that is ~3e-9 m, comparable to contact overlaps).  Collision statistics need
:func:`collisio.readers.open_dump`, whose frames are float64.

MDAnalysis needs the same atoms in every frame: a dump whose particle count or
ids change gets a :class:`~collisio.errors.DumpFormatError` that points to
:func:`collisio.readers.open_dump`.
"""

from __future__ import annotations

import numpy as np
from MDAnalysis.coordinates.base import ReaderBase
from MDAnalysis.core.topology import Topology
from MDAnalysis.core.topologyattrs import (
    Atomids,
    Atomtypes,
    Masses,
    Radii,
    Resids,
    Resnums,
    Segids,
)
from MDAnalysis.topology.base import TopologyReaderBase

from collisio.errors import DumpFormatError
from collisio.readers.dump import DumpTrajectory, open_dump
from collisio.readers.frame import Frame

__all__ = [
    "ANGSTROM_PER_M",
    "FORCE_FACTOR",
    "LiggghtsParser",
    "LiggghtsReader",
    "U_PER_KG",
    "VELOCITY_FACTOR",
]

ANGSTROM_PER_M = 1e10
"""m -> Å."""
VELOCITY_FACTOR = 1e10 / 1e12
"""m/s -> Å/ps."""
FORCE_FACTOR = 1e-3 * 6.02214076e23 * 1e-10
"""N = J/m -> kJ/(mol·Å): 1e-3 kJ/J, N_A per mol, 1e-10 m/Å."""
U_PER_KG = 1.0 / 1.66053906660e-27
"""kg -> u (g/mol)."""

_VARIABLE_HINT = (
    "MDAnalysis needs the same atoms in every frame; read this dump with "
    "collisio.readers.open_dump, which handles changing particle counts"
)


def _dimensions(frame: Frame) -> np.ndarray:
    """``[a, b, c, alpha, beta, gamma]`` (Å, degrees) of a frame's box."""
    lx, ly, lz = (frame.box[:, 1] - frame.box[:, 0]) * ANGSTROM_PER_M
    if frame.tilt is None:
        return np.array([lx, ly, lz, 90.0, 90.0, 90.0])
    xy, xz, yz = np.asarray(frame.tilt) * ANGSTROM_PER_M
    a = lx
    b = np.hypot(ly, xy)
    c = np.sqrt(lz**2 + xz**2 + yz**2)
    alpha = np.degrees(np.arccos((xy * xz + ly * yz) / (b * c)))
    beta = np.degrees(np.arccos(xz / c))
    gamma = np.degrees(np.arccos(xy / b))
    return np.array([a, b, c, alpha, beta, gamma])


class LiggghtsParser(TopologyReaderBase):
    """Topology of a LIGGGHTS dump from its first frame: ids, types, radii (Å), masses (u).

    One residue and one segment (``"SYSTEM"``) hold every particle.
    """

    format = "LIGGGHTS"

    def parse(self, **kwargs) -> Topology:
        """Build the :class:`~MDAnalysis.core.topology.Topology`."""
        frame = open_dump(self.filename).first()
        n = frame.natoms
        cols = frame.columns
        types = cols["type"] if "type" in cols else np.ones(n, dtype=np.int64)
        attrs = [
            Atomids(frame.ids.astype(np.int64)),
            Atomtypes(np.array([str(t) for t in types], dtype=object)),
            Resids(np.array([1])),
            Resnums(np.array([1])),
            Segids(np.array(["SYSTEM"], dtype=object)),
        ]
        if "radius" in cols:
            attrs.append(Radii(cols["radius"] * ANGSTROM_PER_M))
        if "mass" in cols:
            attrs.append(Masses(cols["mass"] * U_PER_KG))
        return Topology(n, 1, 1, attrs=attrs, atom_resindex=np.zeros(n, dtype=np.int64))


class LiggghtsReader(ReaderBase):
    """MDAnalysis reader of LIGGGHTS/LAMMPS ``dump custom`` files (see the module docstring).

    Parameters
    ----------
    filename : str
        A dump file, or a glob of several (a series, restarts).
    **kwargs
        ``dt`` (ps per step, default 1.0 so that ``ts.time`` is the step
        number) and the other :class:`~MDAnalysis.coordinates.base.ReaderBase`
        keywords.
    """

    format = "LIGGGHTS"
    units = {
        "time": "ps",
        "length": "Angstrom",
        "velocity": "Angstrom/ps",
        "force": "kJ/(mol*Angstrom)",
    }

    def __init__(self, filename, **kwargs) -> None:
        super().__init__(filename, **kwargs)
        self._traj: DumpTrajectory = open_dump(self.filename)
        natoms = self._traj.natoms
        if natoms.size and np.any(natoms != natoms[0]):
            k = int(np.flatnonzero(natoms != natoms[0])[0])
            raise DumpFormatError(
                self.filename,
                None,
                f"the frame at step {int(self._traj.steps[k])} has {int(natoms[k])} "
                f"particles but the first has {int(natoms[0])}: {_VARIABLE_HINT}",
            )
        first = self._traj.first()
        self._ids = first.ids
        self.n_atoms = first.natoms
        cols = first.columns
        self._has = {
            "velocities": all(c in cols for c in ("vx", "vy", "vz")),
            "forces": all(c in cols for c in ("fx", "fy", "fz")),
        }
        self._ts_kwargs.setdefault("dt", 1.0)
        self._it = None
        self._next = 0
        self._reopen()
        self._read_next_timestep()

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return len(self._traj)

    def _reopen(self) -> None:
        self.ts = self._Timestep(
            self.n_atoms,
            velocities=self._has["velocities"],
            forces=self._has["forces"],
            reader=self,
            **self._ts_kwargs,
        )
        self.ts.frame = -1
        self._it = None
        self._next = 0

    def _read_frame(self, frame: int):
        self._it = None
        self._next = frame
        self.ts.frame = frame - 1
        return self._read_next_timestep()

    def _read_next_timestep(self, ts=None):
        ts = self.ts if ts is None else ts
        if self._next >= self.n_frames:
            raise EOFError
        if self._it is None:
            self._it = iter(self._traj[self._next :])
        frame = next(self._it)
        self._next += 1
        ts.frame += 1
        self._fill(ts, frame)
        return ts

    def _fill(self, ts, frame: Frame) -> None:
        if frame.natoms != self.n_atoms or not np.array_equal(frame.ids, self._ids):
            raise DumpFormatError(
                frame.source,
                None,
                f"the particles of the frame at step {frame.step} differ from the first "
                f"frame's: {_VARIABLE_HINT}",
            )
        origin = frame.box[:, 0]
        ts.positions = (frame.positions - origin) * ANGSTROM_PER_M
        if self._has["velocities"]:
            ts.velocities = frame.velocities * VELOCITY_FACTOR
        if self._has["forces"]:
            ts.forces = frame._stack(("fx", "fy", "fz")) * FORCE_FACTOR
        ts.dimensions = _dimensions(frame)
        ts.data["step"] = frame.step
        ts.data["time"] = frame.step * ts.dt
        ts.data["origin"] = origin * ANGSTROM_PER_M
        for name, values in frame.columns.items():
            ts.data[name] = values

    def close(self) -> None:
        """Nothing stays open between frames."""
        self._it = None
