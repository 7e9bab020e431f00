"""Column schemas of the event tables (names, dtypes, units, long names) and flow codes.

Imported by the events (which write the tables), the store and the observables.

The store writes and reads exactly these columns, in this order; see
``docs/ARCHITECTURE.md``.  ``flags`` is a bit field:

* ``FLAG_GAP`` (1): the event's frame follows a gap in steps (a step
  difference above the dump interval, i.e. missing frames);
* ``FLAG_MEMBERSHIP`` (2): a particle of the pair entered or left the dumped
  set at this frame (the contact may have begun or ended unseen);
* ``FLAG_OPEN_AT_START`` (4): the contact was already open at the first frame,
  so its begin is unknown (``begin_step`` = -1, ``duration`` = NaN).
"""

from __future__ import annotations

import numpy as np

__all__ = ["FLAG_GAP", "FLAG_MEMBERSHIP", "FLAG_OPEN_AT_START", "FLOW_ARCH_REMOVAL",
           "FLOW_CLOG_END", "FLOW_CLOG_START", "FLOW_KINDS", "FLOW_SOURCES", "SOURCE_SIDECAR",
           "SOURCE_TRAJECTORY", "TABLES", "TABLE_NAMES", "empty_table"]

FLAG_GAP = 1
FLAG_MEMBERSHIP = 2
FLAG_OPEN_AT_START = 4

#: ``flow.kind`` names; a kind is stored as its int8 index here (the codes below).
FLOW_KINDS = ("clog_start", "clog_end", "arch_removal")
FLOW_CLOG_START, FLOW_CLOG_END, FLOW_ARCH_REMOVAL = (FLOW_KINDS.index(k) for k in FLOW_KINDS)
#: ``flow.source`` names, stored likewise as their index.
FLOW_SOURCES = ("trajectory", "sidecar")
SOURCE_TRAJECTORY, SOURCE_SIDECAR = (FLOW_SOURCES.index(k) for k in FLOW_SOURCES)

_I8 = np.dtype(np.int64)
_F8 = np.dtype(np.float64)
_B1 = np.dtype(np.int8)

#: table -> tuple of (column, dtype, units, long_name)
TABLES: dict[str, tuple[tuple[str, np.dtype, str, str], ...]] = {
    "contact_begin": (
        ("step", _I8, "1", "timestep of the first frame with the contact"),
        ("time", _F8, "s", "step * dt"),
        ("i", _I8, "1", "id of the first particle (i < j)"),
        ("j", _I8, "1", "id of the second particle"),
        ("cx", _F8, "m", "contact point x (midpoint between the surfaces)"),
        ("cy", _F8, "m", "contact point y"),
        ("cz", _F8, "m", "contact point z"),
        ("overlap", _F8, "m", "r_i + r_j - |x_j - x_i| at the first frame"),
        ("vn", _F8, "m s-1", "normal approach speed (v_i - v_j).n, > 0 approaching"),
        ("flags", _B1, "1", "1 after a gap, 2 particle entered/left the dumped set"),
    ),
    "contact_end": (
        ("step", _I8, "1", "timestep of the first frame without the contact"),
        ("time", _F8, "s", "step * dt"),
        ("i", _I8, "1", "id of the first particle (i < j)"),
        ("j", _I8, "1", "id of the second particle"),
        ("begin_step", _I8, "1", "timestep of the contact's first frame (-1: before the dump)"),
        ("duration", _F8, "s", "(step - begin_step) * dt, NaN when the begin is unknown"),
        ("peak_overlap", _F8, "m", "largest overlap over the contact's frames"),
        ("flags", _B1, "1", "1 after a gap, 2 entered/left the dumped set, 4 open at start"),
    ),
    "exit": (
        ("step", _I8, "1", "timestep of the first frame below the outlet plane"),
        ("time", _F8, "s", "step * dt"),
        ("id", _I8, "1", "particle id"),
        ("x", _F8, "m", "position x"),
        ("y", _F8, "m", "position y"),
        ("z", _F8, "m", "position z"),
        ("vx", _F8, "m s-1", "velocity x"),
        ("vy", _F8, "m s-1", "velocity y"),
        ("vz", _F8, "m s-1", "velocity z"),
    ),
    "flow": (
        ("step", _I8, "1", "timestep"),
        ("time", _F8, "s", "step * dt"),
        ("kind", _B1, "1", "0 clog_start, 1 clog_end, 2 arch_removal"),
        ("source", _B1, "1", "0 trajectory, 1 sidecar"),
    ),
    "frames": (
        ("step", _I8, "1", "timestep"),
        ("time", _F8, "s", "step * dt"),
        ("natoms", _I8, "1", "particles in the frame"),
        ("ncontacts", _I8, "1", "open contacts after the frame"),
        ("kinetic_energy", _F8, "J", "translational kinetic energy of the dumped particles"),
        ("gap", _B1, "1", "1 when the frame follows a gap in steps"),
    ),
    "samples": (
        ("step", _I8, "1", "timestep"),
        ("time", _F8, "s", "step * dt"),
        ("id", _I8, "1", "particle id"),
        ("x", _F8, "m", "position x"),
        ("y", _F8, "m", "position y"),
        ("z", _F8, "m", "position z"),
        ("vx", _F8, "m s-1", "velocity x"),
        ("vy", _F8, "m s-1", "velocity y"),
        ("vz", _F8, "m s-1", "velocity z"),
        ("radius", _F8, "m", "radius"),
    ),
}

#: The table names, in the store's order.
TABLE_NAMES: tuple[str, ...] = tuple(TABLES)


def empty_table(name: str) -> dict[str, np.ndarray]:
    """Zero-row columns of table ``name``, as a dict column -> ndarray."""
    return {col: np.empty(0, dtype=dt) for col, dt, _, _ in TABLES[name]}
