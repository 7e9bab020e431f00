"""Per-frame event extraction: contacts -> begins/ends, exits, flow, frames, samples.

:class:`EventExtractor` consumes :class:`~collisio.readers.frame.Frame` objects
one at a time, in increasing step order, and keeps only what the next frame
needs (the previous frame's ids and heights, the open contacts, the clog
state).  That state is its checkpoint (:meth:`EventExtractor.state`), from
which :meth:`EventExtractor.from_state` continues exactly where it stopped.

Definitions
-----------
* A **collision** (``contact_begin``) is a pair in contact at frame t and not
  at frame t-1 (the paper's definition).  Contacts open at the first frame are
  not collisions; they end with ``begin_step = -1`` and flag 4.
* In contact means ``overlap = r_i + r_j - |x_j - x_i| > 0`` (minimum image on
  periodic axes).  With ``correction="hysteresis"`` the threshold is
  ``+k tol`` to begin and ``-k tol`` to continue, ``tol`` being the rounding
  bound of the pair's printed distance (:mod:`collisio.events.precision`).
  With ``correction="kinematic"`` the positions are first narrowed by the
  motion (each coordinate's interval carried forward by the velocity-Verlet
  step and intersected with the printed one), ``tol`` is the bound left, and a
  begin moves back one frame when the gap most probably closed before it.
* An **exit** is a particle present in two consecutive frames, at or above the
  outlet plane (``z >= base_z``) in the first and below it in the second.
* ``duration`` of a contact is ``(end step - begin step) * dt`` where the end
  step is the first frame without the contact.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from collisio.errors import DumpFormatError, ParameterError
from collisio.events.clogs import CLOG_ENERGY, ClogDetector, sidecar_flow_events
from collisio.events.guards import DataQualityWarning
from collisio.events.kernels import (
    ContactWorkspace,
    begin_columns,
    find_contacts,
    near_tolerance,
    row_pair_keys,
    take_pairs,
    update_contacts,
)
from collisio.events.kernels.block import BlockContacts, block_contacts
from collisio.events.kernels.kinematic import STATE_COLUMNS, kinematic_bounds
from collisio.events.kernels.kinmerge import kinematic_update_contacts
from collisio.events.precision import DEFAULT_WIDTH, coordinate_quantum, max_quantum
from collisio.schema import (
    FLAG_GAP,
    FLAG_MEMBERSHIP,
    FLAG_OPEN_AT_START,
    SOURCE_SIDECAR,
    SOURCE_TRAJECTORY,
    TABLES,
    empty_table,
)

if TYPE_CHECKING:
    from collisio.readers.block import FrameBlock

__all__ = ["FRAME_COLUMNS", "EventExtractor", "ExtractorConfig"]

#: Every frame column the extractor reads, besides the ids: positions, radii, velocities,
#: masses, and the forces of the kinematic correction.  A reader may leave a dump's other
#: columns unparsed (:func:`collisio.readers.open_dump`'s ``columns``): the events are the
#: same (``tests/events/test_frame_columns.py``).
FRAME_COLUMNS = frozenset({"x", "y", "z", "radius", "vx", "vy", "vz", "mass", "fx", "fy", "fz"})



@dataclass(frozen=True)
class ExtractorConfig:
    """Everything that determines the events (stored in the store's attrs).

    Attributes
    ----------
    dt : float
        Time step, s.
    dump_interval : int
        Steps between consecutive frames; a larger difference is a gap.
    base_z : float or None
        Height of the outlet plane, m (None: no exits).
    correction : str
        ``"kinematic"``, ``"hysteresis"`` or ``"none"`` (already resolved from ``"auto"``).
    precision : int or None
        Significant digits of the printed positions.
    width : float
        Hysteresis half-width in units of the pair's rounding bound.
    sample_every : int
        Store particle states every this many frames (0: never).
    radius : float or None
        Radius for dumps without a radius column, m.
    density : float or None
        Particle density for the kinetic energy when the dump has no ``mass``, kg/m^3.
    clog_energy : float
        Clog threshold for the whole run, J.
    n_particles : int or None
        Particles in the run (scales the clog threshold to the dumped ones).
    sidecar_clogs : list of dict
        The sidecar's clog log.
    outlet_center_x, outlet_width : float or None
        The outlet (m): while clogged, a grain over it that vanishes from the
        dump is a grain of the removed arch (None: only exits and jumps of
        more than a diameter tell the removal).
    """

    dt: float
    dump_interval: int
    base_z: float | None = None
    correction: str = "none"
    precision: int | None = None
    width: float = DEFAULT_WIDTH
    sample_every: int = 100
    radius: float | None = None
    density: float | None = None
    clog_energy: float = CLOG_ENERGY
    n_particles: int | None = None
    sidecar_clogs: list[dict] = field(default_factory=list)
    outlet_center_x: float | None = None
    outlet_width: float | None = None

    def __post_init__(self) -> None:
        if not (self.dt > 0):
            raise ParameterError(f"dt must be > 0 s, got {self.dt}")
        if int(self.dump_interval) < 1:
            raise ParameterError(f"dump_interval must be >= 1 step, got {self.dump_interval}")
        if self.sample_every < 0:
            raise ParameterError(f"sample_every must be >= 0, got {self.sample_every}")
        if self.correction not in ("none", "hysteresis", "kinematic"):
            raise ParameterError(f"correction must be resolved, got {self.correction!r}")
        if self.correction != "none" and self.precision is None:
            raise ParameterError(f"{self.correction} needs the printed precision (digits)")
        if not (self.width >= 1.0):
            raise ParameterError(
                f"hysteresis width must be >= 1 rounding bound, got {self.width}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {
            "dt": self.dt, "dump_interval": int(self.dump_interval), "base_z": self.base_z,
            "correction": self.correction, "precision": self.precision, "width": self.width,
            "sample_every": int(self.sample_every), "radius": self.radius,
            "density": self.density, "clog_energy": self.clog_energy,
            "n_particles": self.n_particles, "sidecar_clogs": list(self.sidecar_clogs),
            "outlet_center_x": self.outlet_center_x, "outlet_width": self.outlet_width,
        }


def _empty_i8() -> np.ndarray:
    return np.empty(0, dtype=np.int64)


class EventExtractor:
    """Streaming event extraction; see the module docstring.

    Parameters
    ----------
    config : ExtractorConfig
        Parameters of the extraction.
    """

    def __init__(self, config: ExtractorConfig) -> None:
        self.config = config
        self.n_frames = 0
        self.last_step: int | None = None
        self.prev_ids = _empty_i8()
        self.prev_z = np.empty(0)
        self.prev_x = np.empty(0)
        self.prev_y = np.empty(0)
        self.open_keys = _empty_i8()
        self.open_begin = _empty_i8()
        self.open_peak = np.empty(0)
        self.open_flags = np.empty(0, dtype=np.int8)
        self.clogs = ClogDetector(config.clog_energy, n_particles=config.n_particles)
        self._sidecar = sidecar_flow_events(config.sidecar_clogs)
        self.sidecar_next = 0
        self._warned_precision = False
        # the frame's pairs live in the workspace until the next frame (no fresh arrays)
        self._workspace = ContactWorkspace(views=True)
        self._tol = np.zeros(0)  # hysteresis half-widths, reused across frames
        # mass cache: (radius copy, mass, the radius array last asked for, at which frame)
        self._mass: tuple[np.ndarray, np.ndarray, np.ndarray, int] | None = None
        # kinematic correction: previous frame's state rows (coordinate intervals,
        # velocities, accelerations; rows of prev_ids) and the keys of the contacts it ended
        self.kin_state = np.empty((0, STATE_COLUMNS))
        self.kin_ended = _empty_i8()
        self._kin_bufs: list[np.ndarray] = []  # two state buffers (alternating), est, half
        self._reset_buffers()

    # ---------------------------------------------------------------- state
    def state(self) -> dict[str, Any]:
        """Checkpoint: arrays and scalars enough to continue (see :meth:`from_state`)."""
        return {
            "n_frames": self.n_frames,
            "last_step": -1 if self.last_step is None else self.last_step,
            "clogged": int(self.clogs.clogged),
            "armed": int(self.clogs.armed),
            "sidecar_next": self.sidecar_next,
            "prev_ids": self.prev_ids, "prev_z": self.prev_z,
            "prev_x": self.prev_x, "prev_y": self.prev_y,
            "open_keys": self.open_keys, "open_begin": self.open_begin,
            "open_peak": self.open_peak, "open_flags": self.open_flags,
        } | ({} if self.config.correction != "kinematic" else {
            "kin_state": self.kin_state.ravel(), "kin_ended": self.kin_ended})

    @classmethod
    def from_state(cls, config: ExtractorConfig, state: dict[str, Any]) -> EventExtractor:
        """An extractor that continues after the checkpoint ``state``."""
        ex = cls(config)
        ex.n_frames = int(state["n_frames"])
        ls = int(state["last_step"])
        ex.last_step = None if ls < 0 else ls
        ex.clogs.clogged = bool(int(state["clogged"]))
        ex.clogs.armed = bool(int(state.get("armed", 1)))
        ex.sidecar_next = int(state["sidecar_next"])
        ex.prev_ids = np.asarray(state["prev_ids"], dtype=np.int64)
        ex.prev_z = np.asarray(state["prev_z"], dtype=np.float64)
        nan = np.full(ex.prev_z.shape, np.nan)  # checkpoints written before x, y were kept
        ex.prev_x = np.asarray(state.get("prev_x", nan), dtype=np.float64)
        ex.prev_y = np.asarray(state.get("prev_y", nan), dtype=np.float64)
        ex.open_keys = np.asarray(state["open_keys"], dtype=np.int64)
        ex.open_begin = np.asarray(state["open_begin"], dtype=np.int64)
        ex.open_peak = np.asarray(state["open_peak"], dtype=np.float64)
        ex.open_flags = np.asarray(state["open_flags"], dtype=np.int8)
        if config.correction == "kinematic" and "kin_state" in state:
            ex.kin_state = np.asarray(state["kin_state"],
                                      dtype=np.float64).reshape(-1, STATE_COLUMNS)
            ex.kin_ended = np.asarray(state["kin_ended"], dtype=np.int64)
        elif config.correction == "kinematic":  # checkpoint of another correction: restart
            ex.kin_state = np.full((ex.prev_ids.shape[0], STATE_COLUMNS), np.nan)
        return ex

    # -------------------------------------------------------------- buffers
    def _reset_buffers(self) -> None:
        self._buf: dict[str, list[dict[str, np.ndarray]]] = {t: [] for t in TABLES}
        self._frame_rows: list[tuple] = []  # the frames table, one tuple per frame
        self.buffered_frames = 0
        #: bytes of the event rows buffered since the last flush (frames table aside)
        self.buffered_bytes = 0

    def _emit(self, table: str, **cols: Any) -> None:
        # copies: a view (the samples of a frame of a block) would keep its whole block's
        # arrays alive until the segment is committed
        out = {col: np.array(cols[col], dtype=dt) for col, dt, _, _ in TABLES[table]}
        n = max((a.shape[0] for a in out.values() if a.ndim), default=1)
        for col in out:
            if out[col].ndim == 0:
                out[col] = np.full(n, out[col], dtype=out[col].dtype)
        self._buf[table].append(out)
        self.buffered_bytes += sum(a.nbytes for a in out.values())

    def flush(self) -> dict[str, dict[str, np.ndarray]]:
        """Return the tables of the frames processed since the last flush, and clear them."""
        return self.assemble(self.take())

    def take(self) -> tuple[dict[str, list[dict[str, np.ndarray]]], list[tuple]]:
        """The raw buffers of the frames processed since the last flush, and clear them.

        :meth:`assemble` turns them into the tables of :meth:`flush`; the two
        halves let another thread do the concatenation (the buffered arrays are
        the extractor's no longer: it never writes into them again).
        """
        raw = (self._buf, self._frame_rows)
        self._reset_buffers()
        return raw

    @staticmethod
    def assemble(raw: tuple[dict[str, list[dict[str, np.ndarray]]], list[tuple]]
                 ) -> dict[str, dict[str, np.ndarray]]:
        """The tables (name -> column -> 1-D array) of the buffers of :meth:`take`."""
        buf, frame_rows = raw
        buf = dict(buf)
        if frame_rows:
            cols = list(zip(*frame_rows, strict=True))
            buf["frames"] = [{c: np.asarray(v, dtype=dt) for (c, dt, _, _), v
                              in zip(TABLES["frames"], cols, strict=True)}]
        tables = {}
        for t, parts in buf.items():
            if parts:  # each column's parts are let go once joined (memory: one column more)
                tables[t] = {c: np.concatenate([p.pop(c) for p in parts]) for c in list(parts[0])}
            else:
                tables[t] = empty_table(t)
        return tables

    # ---------------------------------------------------------------- frame
    def _radius(self, frame) -> np.ndarray:
        if "radius" in frame.columns:
            return np.asarray(frame.columns["radius"], dtype=np.float64)
        if self.config.radius is None:
            raise ParameterError(
                f"{frame.source or '<memory>'}: frame at step {frame.step} has no radius or "
                "diameter column; pass radius= (or a sidecar with material.diameter)")
        return np.full(frame.natoms, float(self.config.radius))

    @staticmethod
    def _velocities(frame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(vx, vy, vz)``, each shape (N,), m/s (NaN when the dump has no velocities)."""
        if all(c in frame.columns for c in ("vx", "vy", "vz")):
            return tuple(np.asarray(frame.columns[c], dtype=np.float64)
                         for c in ("vx", "vy", "vz"))
        nan = np.full(frame.natoms, np.nan)
        return nan, nan, nan

    def _kin_buffers(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Reused buffers of the kinematic bounds: (state, est, half), rows >= n.

        The state buffer alternates between two, so that the previous frame's
        state (a view of the other) stays intact.
        """
        b = self._kin_bufs
        if not b or b[0].shape[0] < n:
            m = int(n * 1.25) + 16
            b[:] = [np.empty((m, STATE_COLUMNS)), np.empty((m, STATE_COLUMNS)),
                    np.empty((m, 3)), np.empty((m, 3))]
        b[0], b[1] = b[1], b[0]
        return b[0], b[2], b[3]

    def _masses(self, frame, rad: np.ndarray) -> np.ndarray | None:
        """Masses, kg, shape (N,) (None without a mass column or a density)."""
        if "mass" in frame.columns:
            return np.asarray(frame.columns["mass"], dtype=np.float64)
        if self.config.density is not None:
            c = self._mass
            if c is not None and ((c[2] is rad and c[3] == self.n_frames)  # this frame again
                                  or (c[0].shape == rad.shape and np.array_equal(c[0], rad))):
                self._mass = (c[0], c[1], rad, self.n_frames)
                return c[1]  # same radii as the last frame (rad**3 is slow)
            m = self.config.density * (4.0 / 3.0) * np.pi * rad**3
            self._mass = (rad.copy(), m, rad, self.n_frames)
            return m
        return None

    def _kinetic_energy(self, frame, rad: np.ndarray, vel) -> float:
        m = self._masses(frame, rad)
        if m is None:
            return float("nan")
        vx, vy, vz = vel
        return float(0.5 * (np.dot(m, vx * vx) + np.dot(m, vy * vy) + np.dot(m, vz * vz)))

    def process(self, frame) -> None:
        """Consume one frame; its events go to the buffers (see :meth:`flush`).

        The frame is checked, then goes through the contact step (begins and
        ends), the exit step, the flow step (clogs from the trajectory and from
        the sidecar's log) and the record step (the frames row, the samples).

        Raises
        ------
        DumpFormatError
            If the frame's step is not above the previous one, or its ids are
            not strictly increasing.
        """
        f = self._frame_view(frame)
        keys = self._contact_step(frame, f)
        n_exits = self._exit_step(f)
        ke = self._flow_step(frame, f, n_exits)
        self._record_step(f, keys, ke)

    def process_block(self, block: FrameBlock) -> None:
        """Consume the frames of a block, as ``for f in block.frames(): self.process(f)``.

        The buffered rows (every table, column, dtype and row order), the state
        afterwards, the errors and the warnings are those of the per-frame path;
        with ``correction="none"`` or ``"hysteresis"`` the frame checks, contacts,
        begins, ends and exits of all the frames are one compiled call
        (:func:`~collisio.events.kernels.block.block_contacts`), and the rest (the
        kinetic energy, clogs, sidecar rows, samples and frames rows, the
        hysteresis margins) a short loop over the frames.  ``"kinematic"`` and tilted
        boxes (``block.tilts``) take the per-frame path, and so does any frame that
        fails a check or warns.

        Parameters
        ----------
        block : FrameBlock
            Consecutive frames (:class:`collisio.readers.block.FrameBlock`),
            after the last frame processed.

        Raises
        ------
        DumpFormatError
            As :meth:`process`, at the first frame that fails its checks (the
            frames before it are processed).
        """
        cfg = self.config
        cols = block.columns
        if (cfg.correction == "kinematic" or block.n_frames == 0 or block.tilts is not None
                or not all(c in cols for c in ("x", "y", "z"))
                or ("radius" not in cols and cfg.radius is None)):
            for f in block.frames():  # the per-frame path, its errors included
                self.process(f)
            return
        nrows = block.ids.shape[0]
        pos = np.column_stack([cols["x"], cols["y"], cols["z"]])
        rad = (np.asarray(cols["radius"], dtype=np.float64) if "radius" in cols
               else np.full(nrows, float(self.config.radius)))
        if all(c in cols for c in ("vx", "vy", "vz")):
            vel = tuple(np.asarray(cols[c], dtype=np.float64) for c in ("vx", "vy", "vz"))
        else:
            nan = np.full(nrows, np.nan)
            vel = (nan, nan, nan)
        blk = _BlockView(block=block, pos=pos, rad=rad, vel=vel,
                         mass=self._block_masses(block, rad))
        nf = block.n_frames
        margins, special = None, np.zeros(nf, dtype=bool)
        if cfg.correction == "hysteresis":
            margins, special = self._block_margins(block, pos)
        k = 0
        while k < nf:
            end = k + int(np.argmax(special[k:])) if special[k:].any() else nf
            res = block_contacts(
                block.steps, block.offsets, block.boxes, block.periodic, block.ids, pos, rad,
                vel, start=k, end=end, last_step=self.last_step,
                dump_interval=cfg.dump_interval, dt=cfg.dt, base_z=cfg.base_z,
                prev_ids=self.prev_ids, prev_z=self.prev_z, open_keys=self.open_keys,
                open_begin=self.open_begin, open_peak=self.open_peak,
                open_flags=self.open_flags, gap_flag=FLAG_GAP, member_flag=FLAG_MEMBERSHIP,
                open_flag=FLAG_OPEN_AT_START, margins=margins, width=cfg.width,
                digits=0 if cfg.precision is None else cfg.precision)
            self._commit_block(blk, k, res)
            k = res.stop
            if k < nf:  # a frame that failed a check, or warns: process() raises / warns
                self.process(block.frame(k))
                k += 1

    def _block_margins(self, block: FrameBlock, pos: np.ndarray) -> tuple[np.ndarray,
                                                                         np.ndarray]:
        """Hysteresis search margins of the frames (m, shape (F,)), as :meth:`_contact_step`
        computes them, and which frames (bool, shape (F,)) must take the per-frame path
        (the first one that warns of its precision, and any whose margin warns)."""
        cfg = self.config
        digits = cfg.precision
        nf = block.n_frames
        margins = np.zeros(nf)
        special = np.zeros(nf, dtype=bool)
        if not self._warned_precision:
            low = np.flatnonzero((block.precisions >= 0) & (block.precisions < digits))
            if low.size:
                special[low[0]] = True
        # max_quantum(pos, box, digits) of each frame: its extent from the per-frame maxima and
        # minima (exact, NaN propagating as ndarray.max does), the same Python max() of the
        # floats, then coordinate_quantum once per distinct extent (mostly the box's)
        nat = np.diff(block.offsets)
        full = np.flatnonzero(nat > 0)
        pmax = np.zeros(nf)
        pmin = np.zeros(nf)
        if full.size:
            starts = block.offsets[full]
            pmax[full] = np.maximum.reduceat(pos.max(axis=1), starts)
            pmin[full] = np.minimum.reduceat(pos.min(axis=1), starts)
        bmax = np.abs(block.boxes).max(axis=(1, 2)).tolist()
        has = (nat > 0).tolist()
        pmax_l, pmin_l = pmax.tolist(), pmin.tolist()
        quanta: dict[float, float] = {}
        for k in range(nf):
            extent = max(max(abs(pmax_l[k]), abs(pmin_l[k])) if has[k] else 0.0, bmax[k])
            q = quanta.get(extent)
            if q is None:
                try:
                    with np.errstate(over="raise", under="raise", invalid="raise",
                                     divide="raise"):
                        q = float(coordinate_quantum(np.array([extent]), digits)[0])
                except FloatingPointError:  # it warns: the per-frame path, for its warning
                    special[k] = True
                    continue
                quanta[extent] = q
            margins[k] = cfg.width * 2.0 * q
        return margins, special

    def _block_masses(self, block: FrameBlock, rad: np.ndarray) -> np.ndarray | None:
        """Masses of every row of the block, kg, shape (R,) (as :meth:`_masses` per frame)."""
        if "mass" in block.columns:
            return np.asarray(block.columns["mass"], dtype=np.float64)
        if self.config.density is not None:
            return self.config.density * (4.0 / 3.0) * np.pi * rad**3
        return None

    def _commit_block(self, blk: _BlockView, k0: int, res: BlockContacts) -> None:
        """Buffer the rows of frames ``k0 .. res.stop - 1`` of a block and advance the state."""
        cfg = self.config
        block = blk.block
        k1 = res.stop
        if k1 == k0:
            return
        dt = cfg.dt
        if res.begin_int.shape[1]:
            bi, bf = res.begin_int, res.begin_float
            self._emit("contact_begin", step=bi[0], time=bi[0] * dt, i=bi[1], j=bi[2],
                       cx=bf[0], cy=bf[1], cz=bf[2], overlap=bf[3], vn=bf[4], flags=bi[3])
        if res.end_int.shape[1]:
            ei, ef = res.end_int, res.end_float
            self._emit("contact_end", step=ei[0], time=ei[0] * dt, i=ei[1], j=ei[2],
                       begin_step=ei[3], duration=ef[0], peak_overlap=ef[1], flags=ei[4])
        if res.exit_int.shape[1]:
            xi, xf = res.exit_int, res.exit_float
            self._emit("exit", step=xi[0], time=xi[0] * dt, id=xi[1], x=xf[0], y=xf[1],
                       z=xf[2], vx=xf[3], vy=xf[4], vz=xf[5])
        off = block.offsets.tolist()
        steps = block.steps[k0:k1].tolist()
        n_exits = res.n_exits[k0:k1].tolist()
        n_open = res.n_open[k0:k1].tolist()
        gaps = res.gap[k0:k1].tolist()
        same = res.same_set[k0:k1].tolist()
        ids, pos, rad, vel, m = block.ids, blk.pos, blk.rad, blk.vel, blk.mass
        x, y, z = blk.columns_xyz()
        vv = None
        if m is not None:
            try:  # the squares at once, unless one warns (then per frame, as process() does)
                with np.errstate(over="raise", under="raise", invalid="raise", divide="raise"):
                    vv = [v[off[k0]:off[k1]] * v[off[k0]:off[k1]] for v in vel]
            except FloatingPointError:
                vv = None
        every = cfg.sample_every
        rows = self._frame_rows
        for t in range(k1 - k0):
            k = k0 + t
            a, b = off[k], off[k + 1]
            step = steps[t]
            time = step * dt
            first = self.last_step is None
            # _kinetic_energy's expression on the frame's rows (its floats, its warnings)
            if m is None:
                ke = float("nan")
            elif vv is not None:
                mk = m[a:b]
                r0, r1 = a - off[k0], b - off[k0]
                ke = float(0.5 * (mk.dot(vv[0][r0:r1]) + mk.dot(vv[1][r0:r1])
                                  + mk.dot(vv[2][r0:r1])))
            else:
                mk, vx, vy, vz = m[a:b], vel[0][a:b], vel[1][a:b], vel[2][a:b]
                ke = float(0.5 * (np.dot(mk, vx * vx) + np.dot(mk, vy * vy)
                                  + np.dot(mk, vz * vz)))
            n_removed = 0
            if self.clogs.clogged and not first and n_exits[t] == 0:
                if t == 0:  # the previous frame: the state's, or the block's frame k - 1
                    prev = (self.prev_ids, self.prev_x, self.prev_y, self.prev_z)
                else:
                    pa = off[k - 1]
                    prev = (ids[pa:a], x[pa:a], y[pa:a], z[pa:a])
                n_removed = self._arch_removed(ids[a:b], pos[a:b], rad[a:b], block.boxes[k],
                                               block.periodic, same[t], *prev)
            self._flow_rows(step, time, first, ke, n_exits[t], b - a, n_removed)
            rows.append((step, time, b - a, n_open[t], ke, int(gaps[t])))
            if every and self.n_frames % every == 0:
                self._emit("samples", step=step, time=time, id=ids[a:b], x=pos[a:b, 0],
                           y=pos[a:b, 1], z=pos[a:b, 2], vx=vel[0][a:b], vy=vel[1][a:b],
                           vz=vel[2][a:b], radius=rad[a:b])
            self.last_step = step
            self.n_frames += 1
            self.buffered_frames += 1
        a, b = off[k1 - 1], off[k1]
        self.prev_ids, self.prev_x, self.prev_y, self.prev_z = (
            ids[a:b].copy(), x[a:b].copy(), y[a:b].copy(), z[a:b].copy())
        self.open_keys, self.open_begin = res.open_keys, res.open_begin
        self.open_peak, self.open_flags = res.open_peak, res.open_flags

    def _frame_view(self, frame) -> _FrameView:
        """Check the frame against the previous one and read its columns."""
        cfg = self.config
        step = int(frame.step)
        where = frame.source or "<memory>"
        if self.last_step is not None and step <= self.last_step:
            raise DumpFormatError(
                where, None,
                f"frame at step {step} follows step {self.last_step}: frames must come in "
                "increasing step order; sort the files or remove the duplicated frames")
        ids = np.asarray(frame.ids, dtype=np.int64)
        if ids.size > 1 and not np.all(ids[1:] > ids[:-1]):
            raise DumpFormatError(where, None,
                                  f"frame at step {step}: ids are not strictly increasing")
        if frame.tilt is not None and np.any(np.asarray(frame.tilt) != 0) and any(frame.periodic):
            tilt = " ".join(f"{float(t):g}" for t in frame.tilt)
            raise DumpFormatError(
                where, None,
                f"frame at step {step}: triclinic box (tilt xy xz yz {tilt}) with periodic "
                "axes; minimum images across a tilted box are not supported: dump an "
                "orthogonal box or make the tilted axes non-periodic")
        try:
            pos = frame.positions
        except KeyError as exc:
            raise DumpFormatError(where, None, str(exc.args[0])) from None
        first = self.last_step is None
        gap = (not first) and (step - self.last_step) > cfg.dump_interval
        same_set = ids.shape == self.prev_ids.shape and np.array_equal(ids, self.prev_ids)
        return _FrameView(step=step, time=step * cfg.dt, where=where, ids=ids, pos=pos,
                          rad=self._radius(frame), vel=self._velocities(frame), first=first,
                          gap=gap, gap_flag=np.int8(FLAG_GAP if gap else 0), same_set=same_set)

    def _contact_step(self, frame, f: _FrameView) -> np.ndarray:
        """Contacts of the frame against the open ones: begins and ends; returns the open keys."""
        cfg = self.config
        step, pos, ids = f.step, f.pos, f.ids
        digits = cfg.precision
        if cfg.correction != "none":
            fp = frame.precision
            if fp is not None and fp < digits and not self._warned_precision:
                self._warned_precision = True
                warnings.warn(
                    f"{f.where}: frame at step {step} has positions printed with {fp} "
                    f"significant digits, fewer than the {digits} the precision correction "
                    "assumes; re-run with precision set to the lowest precision of the dumps",
                    DataQualityWarning, stacklevel=4)
        kin = None
        if cfg.correction == "kinematic":
            kin = self._kinematic_positions(frame, f)
            cpos, half, kin_state, hmax = kin
            # tol <= width * sqrt(3) * 2 max(half) < width * 3.5 max(half)
            margin = cfg.width * 3.5 * hmax
        elif cfg.correction == "hysteresis":
            cpos = pos
            margin = cfg.width * 2.0 * max_quantum(pos, frame.box, digits)
        else:
            cpos = pos
            margin = 0.0
        try:
            ci, cj, ov, _, _ = find_contacts(cpos, f.rad, frame.box, frame.periodic, margin,
                                             geometry=False, workspace=self._workspace)
            if kin is not None:
                # keys, thresholds, the merge with the open contacts, the selection and the
                # begins' back-dating in one compiled pass (kernels.kinmerge); at the first
                # frame the open contacts are the most probable ones (they are no
                # collisions, and one missed there would begin, as a collision, later)
                keys, n_begin, n_peak, n_flags, b, bpairs, e = kinematic_update_contacts(
                    self.open_keys, self.open_begin, self.open_peak, self.open_flags, ids, ci,
                    cj, ov, cpos, kin_state, frame.box, frame.periodic, margin,
                    0.0 if f.first else cfg.width, step, f.first, FLAG_OPEN_AT_START,
                    not f.first and step - self.last_step == 1, f.rad, self.prev_ids,
                    self.kin_state, cfg.dt, self.kin_ended, workspace=self._workspace)
            else:
                keys = row_pair_keys(ids, ci, cj)
        except ParameterError as exc:
            raise DumpFormatError(f.where, None, f"frame at step {step}: {exc}") from None
        if kin is None:
            n_begin, n_peak, n_flags, b, e, ci, cj, ov, keys = self._update(
                pos, ci, cj, ov, keys, margin, step, f.first)
            bpairs = b  # the pairs are the open contacts' (selected)

        # Membership changes against the previous frame.
        if f.first or f.same_set:
            entered = np.zeros(ids.shape[0], dtype=bool)
        else:
            entered = ~_isin_sorted(ids, self.prev_ids)
        # -- begins (b: rows of the open contacts that began at this frame)
        if not f.first and b.size:
            cols = begin_columns(cpos, f.rad, frame.box, frame.periodic, ids, ci, cj, ov,
                                 bpairs, f.vel, entered, int(f.gap_flag), FLAG_MEMBERSHIP)
            if kin is not None and step - self.last_step == 1:
                # begun at the step where the gap most probably closed (one step back at most)
                bstep = n_begin[b]
                self._emit("contact_begin", step=bstep, time=bstep * cfg.dt, **cols)
            else:
                self._emit("contact_begin", step=step, time=f.time, **cols)
        # -- ends (e: rows of the previous open contacts that ended)
        if e.size:
            ek = self.open_keys[e]
            ei, ej = ek >> 32, ek & 0xFFFFFFFF
            if f.same_set:
                left = np.zeros(e.size, dtype=bool)
            else:
                left = ~(_isin_sorted(ei, ids) & _isin_sorted(ej, ids))
            eflags = self.open_flags[e] | f.gap_flag
            eflags = eflags | np.where(left, FLAG_MEMBERSHIP, 0).astype(np.int8)
            eb = self.open_begin[e]
            dur = np.where(eb >= 0, (step - eb) * cfg.dt, np.nan)
            self._emit("contact_end", step=step, time=f.time, i=ei, j=ej, begin_step=eb,
                       duration=dur, peak_overlap=self.open_peak[e], flags=eflags)
        # -- open contacts after this frame ("open at start" travels from begin to end)
        self.open_begin, self.open_peak, self.open_flags = n_begin, n_peak, n_flags
        self.open_keys = keys
        if kin is not None:
            self.kin_state = kin_state
            self.kin_ended = ek if e.size else _empty_i8()
        return keys

    def _update(self, pos, ci, cj, ov, keys, margin, step, first):
        """The merge of ``correction="none"`` / ``"hysteresis"``: new open state, begins, ends,
        and the pairs (rows, overlaps, keys) of the open contacts."""
        cfg = self.config
        m = ov.shape[0]
        if self._tol.shape[0] < m:  # reused across frames: fresh arrays cost page faults
            self._tol = np.zeros(int(m * 1.25) + 16)
        if cfg.correction == "hysteresis":
            # only pairs within the margin can be decided by the tolerance: |ov| > margin
            # >= width * tol means ov > tol <=> ov > -tol <=> ov > 0
            tol = near_tolerance(pos, ci, cj, ov, margin, cfg.width, cfg.precision,
                                 out=self._tol)
        else:
            tol = self._tol[:m]  # stays all zeros
        sel, n_begin, n_peak, n_flags, b, e = update_contacts(
            self.open_keys, self.open_begin, self.open_peak, self.open_flags, keys, ov, tol,
            step, first, FLAG_OPEN_AT_START, workspace=self._workspace)
        if sel.shape[0] != keys.shape[0]:
            ci, cj, ov, keys = take_pairs(sel, ci, cj, ov, keys, workspace=self._workspace)
        return n_begin, n_peak, n_flags, b, e, ci, cj, ov, keys

    def _kinematic_positions(self, frame, f: _FrameView):
        """Estimated positions and their half-widths (N, 3), state rows (N, 12), max half, m.

        See :func:`~collisio.events.kernels.kinematic.kinematic_bounds`: the motion
        is carried from the previous frame only when it is one step earlier.
        """
        dstep = 0 if f.first else f.step - self.last_step
        fc = frame.columns
        fx, fy, fz = fc.get("fx"), fc.get("fy"), fc.get("fz")
        forces = None if fx is None or fy is None or fz is None else (fx, fy, fz)
        kin_state, cpos, half, _, hmax = kinematic_bounds(
            self.prev_ids, self.kin_state, f.ids, f.pos, f.vel, forces,
            None if forces is None else self._masses(frame, f.rad), dstep * self.config.dt,
            dstep == 1 and not f.gap, self.config.precision,
            out=self._kin_buffers(f.ids.shape[0]))
        return cpos, half, kin_state, hmax

    def _exit_step(self, f: _FrameView) -> int:
        """Particles that crossed the base since the previous frame; returns their number."""
        base_z = self.config.base_z
        ids, pos = f.ids, f.pos
        if base_z is None or f.first or not ids.size or not self.prev_ids.size:
            return 0
        z = pos[:, 2]
        if f.same_set:
            crossed = (self.prev_z >= base_z) & (z < base_z)
        else:
            loc = np.searchsorted(self.prev_ids, ids)
            loc = np.minimum(loc, self.prev_ids.shape[0] - 1)
            both = self.prev_ids[loc] == ids
            crossed = both & (self.prev_z[loc] >= base_z) & (z < base_z)
        x = np.flatnonzero(crossed)
        if x.size:
            vel = f.vel
            self._emit("exit", step=f.step, time=f.time, id=ids[x], x=pos[x, 0], y=pos[x, 1],
                       z=pos[x, 2], vx=vel[0][x], vy=vel[1][x], vz=vel[2][x])
        return int(x.size)

    def _flow_step(self, frame, f: _FrameView, n_exits: int) -> float:
        """Clog starts/ends from the trajectory and from the sidecar's log; returns the KE (J)."""
        ke = self._kinetic_energy(frame, f.rad, f.vel)
        n_removed = 0
        if self.clogs.clogged and not f.first and n_exits == 0:
            n_removed = self._arch_removed(f.ids, f.pos, f.rad, frame.box, frame.periodic,
                                           f.same_set, self.prev_ids, self.prev_x,
                                           self.prev_y, self.prev_z)
        self._flow_rows(f.step, f.time, f.first, ke, n_exits, f.ids.shape[0], n_removed)
        return ke

    def _flow_rows(self, step: int, time: float, first: bool, ke: float, n_exits: int,
                   natoms: int, n_removed: int) -> None:
        """The clog detector's update and the flow rows of one frame (trajectory, sidecar)."""
        kinds = self.clogs.update(ke, n_exits, natoms, n_removed)
        if kinds:
            self._emit("flow", step=step, time=time, kind=np.array(kinds),
                       source=SOURCE_TRAJECTORY)
        sc = self._sidecar
        if first:  # clogs logged before the record are outside it
            while self.sidecar_next < sc.shape[0] and sc[self.sidecar_next, 0] < step:
                self.sidecar_next += 1
        k0 = self.sidecar_next
        k1 = k0
        while k1 < sc.shape[0] and sc[k1, 0] <= step:
            k1 += 1
        if k1 > k0:
            self._emit("flow", step=sc[k0:k1, 0], time=sc[k0:k1, 0] * self.config.dt,
                       kind=sc[k0:k1, 1], source=SOURCE_SIDECAR)
            self.sidecar_next = k1

    def _record_step(self, f: _FrameView, keys: np.ndarray, ke: float) -> None:
        """The frames row and (every ``sample_every`` frames) the particle samples."""
        cfg = self.config
        ids, pos, vel = f.ids, f.pos, f.vel
        self._frame_rows.append((f.step, f.time, ids.shape[0], keys.shape[0], ke, int(f.gap)))
        if cfg.sample_every and self.n_frames % cfg.sample_every == 0:
            self._emit("samples", step=f.step, time=f.time, id=ids, x=pos[:, 0], y=pos[:, 1],
                       z=pos[:, 2], vx=vel[0], vy=vel[1], vz=vel[2], radius=f.rad)
        self.prev_ids = ids
        self.prev_z = np.ascontiguousarray(pos[:, 2])
        self.prev_x = np.ascontiguousarray(pos[:, 0])
        self.prev_y = np.ascontiguousarray(pos[:, 1])
        self.last_step = f.step
        self.n_frames += 1
        self.buffered_frames += 1

    def _arch_removed(self, ids: np.ndarray, pos: np.ndarray, rad: np.ndarray,
                      box: np.ndarray, periodic, same_set: bool, prev_ids: np.ndarray,
                      prev_x: np.ndarray, prev_y: np.ndarray, prev_z: np.ndarray) -> int:
        """Grains displaced by an arch removal since the previous frame (while clogged).

        A grain present in both frames that moved by more than its diameter
        (minimum image on periodic axes, so a wrap is no jump), plus the grains
        over the outlet, at or above the base, that vanished from the dump.
        ``ids`` (N,), ``pos`` (N, 3, m), ``rad`` (N,, m) are the frame's, ``box``
        (3, 2, m) and ``periodic`` (3 bool) its box, ``prev_*`` (P,) the previous frame's
        ids and coordinates (m).
        """
        cfg = self.config
        prev = np.column_stack([prev_x, prev_y, prev_z])
        if same_set:
            here = np.arange(ids.shape[0])
            there = here
        else:
            loc = np.minimum(np.searchsorted(prev_ids, ids), prev_ids.shape[0] - 1)
            here = np.flatnonzero(prev_ids[loc] == ids)
            there = loc[here]
        d = pos[here] - prev[there]
        box = np.asarray(box, dtype=np.float64)
        for a in range(3):
            if periodic[a]:
                length = box[a, 1] - box[a, 0]
                d[:, a] -= length * np.round(d[:, a] / length)
        n = int(np.count_nonzero(np.einsum("ij,ij->i", d, d) > (2.0 * rad[here]) ** 2))
        if (not same_set and cfg.base_z is not None and cfg.outlet_center_x is not None
                and cfg.outlet_width is not None):
            gone = ~_isin_sorted(prev_ids, ids)
            over = (np.abs(prev_x - cfg.outlet_center_x) < 0.5 * cfg.outlet_width) & (
                prev_z >= cfg.base_z)
            n += int(np.count_nonzero(gone & over))
        return n


@dataclass(frozen=True)
class _BlockView:
    """A block's columns as :meth:`EventExtractor.process_block` reads them.

    ``pos`` (R, 3, m), ``rad`` (R,, m), ``vel`` three (R,) arrays (m/s, NaN when
    not dumped), ``mass`` (R,, kg) or None.
    """

    block: FrameBlock
    pos: np.ndarray
    rad: np.ndarray
    vel: tuple[np.ndarray, np.ndarray, np.ndarray]
    mass: np.ndarray | None

    def columns_xyz(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The ``x``, ``y``, ``z`` columns, each (R,), float64, contiguous, m."""
        return tuple(np.ascontiguousarray(self.pos[:, a]) for a in range(3))


@dataclass(frozen=True)
class _FrameView:
    """One checked frame as the steps of :meth:`EventExtractor.process` read it."""

    step: int
    time: float
    where: str
    ids: np.ndarray
    pos: np.ndarray
    rad: np.ndarray
    vel: tuple[np.ndarray, np.ndarray, np.ndarray]
    first: bool
    gap: bool
    gap_flag: np.int8
    same_set: bool

def _isin_sorted(values: np.ndarray, sorted_ref: np.ndarray) -> np.ndarray:
    """``np.isin(values, sorted_ref)`` for a sorted reference, shape of ``values``."""
    if sorted_ref.size == 0:
        return np.zeros(values.shape, dtype=bool)
    loc = np.minimum(np.searchsorted(sorted_ref, values), sorted_ref.shape[0] - 1)
    return sorted_ref[loc] == values
