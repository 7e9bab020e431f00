"""Flow arrest (clog) detection from the trajectory, and the sidecar's clog log.

Rules (the paper's protocol, Sec. II: "a clog is Ek < 1e-10 J", and the arch
is removed by moving the lowest particles in the outlet below the base):

* **clog_start** at the first frame whose kinetic energy of the dumped
  particles is below ``clog_energy`` (default 1e-10 J, the paper's threshold
  for the whole silo) while no particle exits at that frame;
* while clogged, the first frame at which the arch is seen to be removed gives
  **arch_removal** and **clog_end**, so that the clog ends at the removal step
  (the paper: a clog lasts from its detection to the removal of its arch, and
  every collision from one removal to the next detection counts).  The
  removal is found in the trajectory itself: a grain exits (crosses the outlet
  plane), a grain jumps by more than its diameter in one frame (the deck
  mirrors the arch to below the base), or a grain over the outlet vanishes from
  the dump (a region dump that does not reach the displaced grains);
* after a removal, no new clog is detected until the flow is seen again (the
  kinetic energy above ``clog_energy``, or an exit): the grains freed by the
  removal start from rest, and the deck's next check comes ``check_every``
  steps later, not at the next step;
* while clogged, a frame with kinetic energy above ``resume_energy``
  (default ``100 * clog_energy``) without an exit gives **clog_end** alone
  (flow resumed by itself, or the outlet was opened after settling).

The paper's threshold is for the whole silo.  When the dump holds fewer
particles than the run (``n_particles`` of the sidecar, e.g. a dump restricted
to a region near the outlet), both thresholds are scaled by
``natoms / n_particles``: the criterion becomes one on the mean kinetic energy
per particle.  On such region dumps the trajectory sees the outlet region stop
*before* the whole silo's energy falls below 1e-10 J (the bulk still settles),
so trajectory clogs start earlier than the sidecar's; the sidecar rows
(source ``sidecar``) are the paper's criterion evaluated by the simulation.

The sidecar's ``clogs`` entries (``detected_step``, ``removed_step``) become
``clog_start`` and ``arch_removal`` + ``clog_end`` rows with source
``sidecar``, emitted at the first frame at or after their step; entries before
the first frame are outside the record and dropped.
"""

from __future__ import annotations

import math

import numpy as np

from collisio.physics import CLOG_ENERGY
from collisio.schema import FLOW_ARCH_REMOVAL, FLOW_CLOG_END, FLOW_CLOG_START

__all__ = ["CLOG_ENERGY", "ClogDetector", "sidecar_flow_events"]


def sidecar_flow_events(clogs: list[dict] | None) -> np.ndarray:
    """Flow events from a sidecar ``clogs`` log.

    Returns
    -------
    ndarray, shape (K, 2), int64
        ``(step, kind)`` rows sorted by step then kind (kind codes as in
        :data:`collisio.schema.FLOW_KINDS`).
    """
    rows: list[tuple[int, int]] = []
    for c in clogs or []:
        if c.get("detected_step") is not None:
            rows.append((int(c["detected_step"]), FLOW_CLOG_START))
        if c.get("removed_step") is not None:
            rows.append((int(c["removed_step"]), FLOW_ARCH_REMOVAL))
            rows.append((int(c["removed_step"]), FLOW_CLOG_END))
    order = {FLOW_CLOG_START: 0, FLOW_ARCH_REMOVAL: 1, FLOW_CLOG_END: 2}
    rows.sort(key=lambda r: (r[0], order[r[1]]))
    return np.array(rows, dtype=np.int64).reshape(-1, 2)


class ClogDetector:
    """State machine over (kinetic energy, exits) per frame; see the module docstring.

    Parameters
    ----------
    clog_energy : float
        Threshold below which the flow is arrested, J.
    resume_energy : float or None
        Threshold above which an arrested flow has resumed without exits, J
        (default ``100 * clog_energy``).
    n_particles : int or None
        Particles in the run; thresholds scale by ``natoms / n_particles``.
    clogged : bool
        Initial state (restored from a checkpoint).
    armed : bool
        False between an arch removal and the first frame with flow (restored
        from a checkpoint).
    """

    def __init__(self, clog_energy: float = CLOG_ENERGY, resume_energy: float | None = None,
                 n_particles: int | None = None, clogged: bool = False,
                 armed: bool = True) -> None:
        self.clog_energy = float(clog_energy)
        self.resume_energy = float(100 * clog_energy if resume_energy is None else resume_energy)
        self.n_particles = None if not n_particles else int(n_particles)
        self.clogged = bool(clogged)
        self.armed = bool(armed)

    def update(self, kinetic_energy: float, n_exits: int, natoms: int | None = None,
               n_removed: int = 0) -> list[int]:
        """Advance by one frame; return the kind codes of the flow events at this frame.

        Parameters
        ----------
        kinetic_energy : float
            Kinetic energy of the dumped particles, J (NaN: no decision).
        n_exits : int
            Exits at this frame.
        natoms : int, optional
            Dumped particles (for the scaling by ``natoms / n_particles``).
        n_removed : int
            Grains seen displaced by an arch removal at this frame (a jump of
            more than a diameter since the previous frame, or a grain over the
            outlet that vanished); only looked at while clogged.
        """
        if not math.isfinite(kinetic_energy):
            return []
        scale = 1.0
        if self.n_particles and natoms is not None:
            scale = min(natoms / self.n_particles, 1.0)
        if not self.clogged:
            if not self.armed:
                self.armed = kinetic_energy > self.clog_energy * scale or n_exits > 0
                return []
            if kinetic_energy < self.clog_energy * scale and n_exits == 0:
                self.clogged = True
                return [FLOW_CLOG_START]
            return []
        if n_exits > 0 or n_removed > 0:
            self.clogged = False
            self.armed = False
            return [FLOW_ARCH_REMOVAL, FLOW_CLOG_END]
        if kinetic_energy > self.resume_energy * scale:
            self.clogged = False
            return [FLOW_CLOG_END]
        return []
