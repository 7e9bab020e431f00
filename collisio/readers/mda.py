"""MDAnalysis plug-in: the ``"LIGGGHTS"`` format (a reader and a topology parser).

Importing this module registers both with MDAnalysis, after which::

    import MDAnalysis as mda
    import collisio.readers.mda  # noqa: F401  (registers format="LIGGGHTS")

    u = mda.Universe("dump.liggghts", format="LIGGGHTS")
    u = mda.Universe("dump.*.liggghts", format="LIGGGHTS")  # a series / glob works too

The topology (ids, types, radii, masses when a ``mass`` column exists) comes from
the first frame of the dump; coordinates are parsed by
:func:`collisio.readers.open_dump` (exact, fast, multi-file, gz/bz2/xz).

Units follow MDAnalysis's own LAMMPS readers: the keywords ``lengthunit`` and
``timeunit`` say what the dump's numbers are in, and the reader converts to
MDAnalysis's base units explicitly (``convert_units`` has nothing left to do).
Their defaults come from the dump's ``ITEM: UNITS`` (``dump_modify units yes``)
when it has one, else LIGGGHTS's ``units si`` (m, s):

============  =====================================  ======================
quantity      dump                                   MDAnalysis
============  =====================================  ======================
position      ``lengthunit`` (si: m, real: Å, ...)   Å
velocity      ``lengthunit/timeunit``                Å/ps
force         the style's force unit (si: N)         kJ/(mol·Å)
radius        ``lengthunit``                         Å
mass          the style's mass unit (si: kg)         u (g/mol)
time          ``ITEM: TIME`` in ``timeunit``, else   ps
              step · dt (``dt`` in ps, default 1)
============  =====================================  ======================

``lengthunit`` is any MDAnalysis length unit or ``m``, ``cm``, ``mm``, ``um``;
``timeunit`` any MDAnalysis time unit.  A ``units lj`` dump needs both.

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
:func:`collisio.readers.open_dump`.  Every problem of the file is a
:class:`~collisio.errors.DumpFormatError` (never a ``KeyError`` or a stray
``StopIteration``); a bad ``lengthunit``/``timeunit`` is a
:class:`~collisio.errors.ParameterError`.
"""

from __future__ import annotations

import numpy as np
from MDAnalysis import units as mda_units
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

from collisio.errors import DumpFormatError, ParameterError
from collisio.readers.dump import DumpTrajectory, open_dump
from collisio.readers.frame import Frame
from collisio.readers.units import STYLES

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

#: Å per unit of length: MDAnalysis's units and the metric ones it lacks.
ANGSTROM_PER = {
    **{k: 1.0 / v for k, v in mda_units.lengthUnit_factor.items()},
    "m": 1e10, "meter": 1e10, "cm": 1e8, "mm": 1e7, "um": 1e4, "µm": 1e4, "micrometer": 1e4,
}  # fmt: skip
#: ps per unit of time (MDAnalysis's units).
PS_PER = {k: 1.0 / v for k, v in mda_units.timeUnit_factor.items()}
#: The length and time unit names of each LAMMPS style.
STYLE_UNITS = {
    "si": ("m", "s"), "cgs": ("cm", "s"), "micro": ("um", "us"), "nano": ("nm", "ns"),
    "real": ("Angstrom", "fs"), "metal": ("Angstrom", "ps"),
}  # fmt: skip

_VARIABLE_HINT = (
    "MDAnalysis needs the same atoms in every frame; read this dump with "
    "collisio.readers.open_dump, which handles changing particle counts"
)


def _dimensions(frame: Frame, to_angstrom: float = ANGSTROM_PER_M) -> np.ndarray:
    """``[a, b, c, alpha, beta, gamma]`` (Å, degrees) of a frame's box."""
    lx, ly, lz = (frame.box[:, 1] - frame.box[:, 0]) * to_angstrom
    if frame.tilt is None:
        return np.array([lx, ly, lz, 90.0, 90.0, 90.0])
    xy, xz, yz = np.asarray(frame.tilt) * to_angstrom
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
        traj = open_dump(self.filename, to_si=False)
        scale = _Scale(traj, kwargs.get("lengthunit"), kwargs.get("timeunit"), self.filename)
        frame = traj.first()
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
            attrs.append(Radii(cols["radius"] * scale.length))
        if "mass" in cols:
            attrs.append(Masses(cols["mass"] * scale.mass))
        return Topology(n, 1, 1, attrs=attrs, atom_resindex=np.zeros(n, dtype=np.int64))


class _Scale:
    """Factors from a dump's numbers to MDAnalysis's base units."""

    def __init__(
        self, traj: DumpTrajectory, lengthunit: str | None, timeunit: str | None, path: str
    ) -> None:
        style = traj.units
        if style is not None and style not in STYLE_UNITS and not (lengthunit and timeunit):
            raise DumpFormatError(
                path, 2,
                f"the dump is in LAMMPS 'units {style}': pass lengthunit= and timeunit= to "
                "say what its numbers are in",
            )  # fmt: skip
        default_l, default_t = STYLE_UNITS.get(style or "si", ("m", "s"))
        self.length_unit = lengthunit or default_l
        self.time_unit = timeunit or default_t
        if self.length_unit not in ANGSTROM_PER:
            raise ParameterError(
                f"lengthunit={self.length_unit!r} is not a length unit; use one of "
                f"{', '.join(sorted(ANGSTROM_PER))}"
            )
        if self.time_unit not in PS_PER:
            raise ParameterError(
                f"timeunit={self.time_unit!r} is not a time unit; use one of "
                f"{', '.join(sorted(PS_PER))}"
            )
        u = STYLES.get(style or "si", STYLES["si"])
        self.length = ANGSTROM_PER[self.length_unit]
        self.time = PS_PER[self.time_unit]
        self.velocity = self.length / self.time
        self.force = u.force * FORCE_FACTOR
        # g/mol (real, metal) is MDAnalysis's u: exactly 1, not 1e-3/N_A kg in u
        self.mass = 1.0 if style in ("real", "metal") else u.mass * U_PER_KG


class LiggghtsReader(ReaderBase):
    """MDAnalysis reader of LIGGGHTS/LAMMPS ``dump custom`` files (see the module docstring).

    Parameters
    ----------
    filename : str
        A dump file, or a glob of several (a series, restarts).
    lengthunit, timeunit : str, optional
        What the dump's lengths and times are in (see the module docstring);
        by default from its ``ITEM: UNITS``, else m and s.
    **kwargs
        ``dt`` (ps per step, default 1.0 so that ``ts.time`` is the step
        number when the dump has no ``ITEM: TIME``) and the other
        :class:`~MDAnalysis.coordinates.base.ReaderBase` keywords.
    """

    format = "LIGGGHTS"
    units = {
        "time": "ps",
        "length": "Angstrom",
        "velocity": "Angstrom/ps",
        "force": "kJ/(mol*Angstrom)",
    }

    def __init__(self, filename, lengthunit=None, timeunit=None, **kwargs) -> None:
        super().__init__(filename, **kwargs)
        self._traj: DumpTrajectory = open_dump(self.filename, require=("x", "y", "z"),
                                               to_si=False)
        self._scale = _Scale(self._traj, lengthunit, timeunit, self.filename)
        self.units = dict(self.units)  # instance level, as MDAnalysis's LAMMPS readers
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
        frame = next(self._it, None)
        if frame is None:  # the index promised more frames than the file gives
            raise DumpFormatError(
                self.filename, None,
                f"frame {self._next} of {self.n_frames} could not be read: the file "
                "changed while it was open?",
            )  # fmt: skip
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
        sc = self._scale
        origin = frame.box[:, 0]
        cols = frame.columns
        ts.positions = (np.column_stack([cols["x"], cols["y"], cols["z"]]) - origin) * sc.length
        if self._has["velocities"]:
            ts.velocities = np.column_stack([cols["vx"], cols["vy"], cols["vz"]]) * sc.velocity
        if self._has["forces"]:
            ts.forces = np.column_stack([cols["fx"], cols["fy"], cols["fz"]]) * sc.force
        ts.dimensions = _dimensions(frame, sc.length)
        ts.data["step"] = frame.step
        ts.data["time"] = frame.time * sc.time if frame.time is not None else frame.step * ts.dt
        ts.data["origin"] = origin * sc.length
        for name, values in cols.items():
            ts.data[name] = values

    def close(self) -> None:
        """Nothing stays open between frames."""
        self._it = None
