"""The :class:`FrameBlock`: consecutive frames in flat arrays (CSR), for small frames.

A dump of a few dozen grains per frame (an every-step region dump) costs far more
in per-frame Python than in arithmetic.  A block holds many consecutive frames of
one file as flat columns with row offsets per frame, so that a reader parses them
and the events kernels process them in one compiled call each.  :meth:`FrameBlock.frame`
gives back the :class:`~collisio.readers.frame.Frame` of any of its frames (views),
and :meth:`FrameBlock.from_frames` builds a block from frames, so that every consumer
of blocks can be checked against the frame-by-frame path.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from collisio.readers.frame import Frame

__all__ = ["FrameBlock"]


@dataclass(frozen=True, slots=True)
class FrameBlock:
    """Consecutive frames of one source, flat by rows.

    Frame ``k`` is rows ``offsets[k]:offsets[k + 1]`` of ``ids`` and of every column.

    Attributes
    ----------
    steps : ndarray, shape (F,), int64
        Timestep of each frame, in file order.
    offsets : ndarray, shape (F + 1,), int64
        Row offsets: ``offsets[0] == 0``, ``offsets[-1] == R`` (rows in all).
    boxes : ndarray, shape (F, 3, 2), float64
        Box bounds of each frame, m (as :attr:`Frame.box`).
    periodic : tuple of bool, length 3
        Periodicity per axis, the same for every frame of the block.
    ids : ndarray, shape (R,), int64
        Particle ids, strictly increasing within each frame.
    columns : dict of str to ndarray, each shape (R,)
        Every per-atom column as in :attr:`Frame.columns` (same names, dtypes, units).
    precisions : ndarray, shape (F,), int64
        :attr:`Frame.precision` of each frame, -1 for None.
    source : str
        File the (first) frame was read from.
    tilts : ndarray, shape (F, 3), float64, or None
        :attr:`Frame.tilt` of each frame (m), or None when every box is orthogonal.
    times : ndarray, shape (F,), float64, or None
        :attr:`Frame.time` of each frame (s), or None when the dump writes no ``ITEM: TIME``.
    frame_sources : tuple of str, length F, or None
        The file of each frame when they differ (a series of one-frame files), else None
        (every frame is from `source`).
    """

    steps: np.ndarray
    offsets: np.ndarray
    boxes: np.ndarray
    periodic: tuple[bool, bool, bool]
    ids: np.ndarray
    columns: dict[str, np.ndarray]
    precisions: np.ndarray
    source: str = ""
    tilts: np.ndarray | None = None
    times: np.ndarray | None = None
    frame_sources: tuple[str, ...] | None = None

    @property
    def n_frames(self) -> int:
        """Number of frames in the block."""
        return int(self.steps.shape[0])

    @property
    def natoms(self) -> np.ndarray:
        """Particles of each frame, shape (F,), int64."""
        return np.diff(self.offsets)

    def frame(self, k: int) -> Frame:
        """The :class:`Frame` of frame `k` (its arrays are views of the block's)."""
        a, b = int(self.offsets[k]), int(self.offsets[k + 1])
        p = int(self.precisions[k])
        return Frame(step=int(self.steps[k]), box=self.boxes[k], periodic=self.periodic,
                     ids=self.ids[a:b], columns={c: v[a:b] for c, v in self.columns.items()},
                     tilt=None if self.tilts is None else self.tilts[k],
                     source=self.source if self.frame_sources is None else self.frame_sources[k],
                     precision=None if p < 0 else p,
                     time=None if self.times is None else float(self.times[k]))

    def joins(self, other: FrameBlock) -> bool:
        """Whether `other` may join this block in one (:meth:`concat`): the same
        periodicity, column names and dtypes, and tilts and times alike present or absent
        (whatever their files)."""
        return (self.periodic == other.periodic
                and [(c, v.dtype) for c, v in self.columns.items()]
                == [(c, v.dtype) for c, v in other.columns.items()]
                and (self.tilts is None) == (other.tilts is None)
                and (self.times is None) == (other.times is None))

    def sub(self, k0: int, k1: int) -> FrameBlock:
        """The block of frames ``k0:k1`` (views; ``0 <= k0 < k1 <= n_frames``)."""
        if not 0 <= k0 < k1 <= self.n_frames:
            raise ValueError(f"frames {k0}:{k1} of a block of {self.n_frames}")
        a, b = int(self.offsets[k0]), int(self.offsets[k1])
        fs = None if self.frame_sources is None else self.frame_sources[k0:k1]
        return FrameBlock(steps=self.steps[k0:k1], offsets=self.offsets[k0:k1 + 1] - a,
                          boxes=self.boxes[k0:k1], periodic=self.periodic, ids=self.ids[a:b],
                          columns={c: v[a:b] for c, v in self.columns.items()},
                          precisions=self.precisions[k0:k1],
                          source=self.source if fs is None else fs[0], frame_sources=fs,
                          tilts=None if self.tilts is None else self.tilts[k0:k1],
                          times=None if self.times is None else self.times[k0:k1])

    def frames(self):
        """The frames of the block in order (:meth:`frame` of each)."""
        return (self.frame(k) for k in range(self.n_frames))

    @classmethod
    def concat(cls, blocks: Sequence[FrameBlock]) -> FrameBlock:
        """One block of the frames of `blocks`, in order (copies; a series of one-frame
        files read file by file becomes one block).

        Raises
        ------
        ValueError
            If there is no block, or they differ in periodicity, columns (names or
            dtypes), or in having tilts or times (:meth:`joins`).
        """
        if not blocks:
            raise ValueError("a block needs at least one frame")
        b0 = blocks[0]
        if len(blocks) == 1:
            return b0
        names = list(b0.columns)
        for b in blocks:
            if not b0.joins(b):
                raise ValueError(f"block at step {int(b.steps[0])} differs from step "
                                 f"{int(b0.steps[0])} in its periodicity, columns, tilts "
                                 "or times")
        offsets = np.zeros(sum(b.n_frames for b in blocks) + 1, dtype=np.int64)
        np.cumsum(np.concatenate([b.natoms for b in blocks]), out=offsets[1:])
        sources = tuple(s for b in blocks for s in (
            b.frame_sources if b.frame_sources is not None else (b.source,) * b.n_frames))
        return cls(
            steps=np.concatenate([b.steps for b in blocks]), offsets=offsets,
            boxes=np.concatenate([b.boxes for b in blocks]), periodic=b0.periodic,
            ids=np.concatenate([b.ids for b in blocks]),
            columns={c: np.concatenate([b.columns[c] for b in blocks]) for c in names},
            precisions=np.concatenate([b.precisions for b in blocks]), source=b0.source,
            tilts=None if b0.tilts is None else np.concatenate([b.tilts for b in blocks]),
            times=None if b0.times is None else np.concatenate([b.times for b in blocks]),
            frame_sources=None if len(set(sources)) == 1 else sources,
        )

    @classmethod
    def from_frames(cls, frames: Sequence[Frame]) -> FrameBlock:
        """A block of `frames` (copies), which must share their periodicity and
        columns, and all have a tilt (or none) and a time (or none).

        Raises
        ------
        ValueError
            If the frames cannot form one block (none, or they differ as above).
        """
        if not frames:
            raise ValueError("a block needs at least one frame")
        f0 = frames[0]
        names = list(f0.columns)
        for f in frames:
            if (f.periodic != f0.periodic or list(f.columns) != names
                    or (f.tilt is None) != (f0.tilt is None)
                    or (f.time is None) != (f0.time is None)):
                raise ValueError(f"frame at step {f.step} differs from step {f0.step} in its "
                                 "periodicity, columns, tilt or time")
        sources = tuple(f.source for f in frames)
        offsets = np.zeros(len(frames) + 1, dtype=np.int64)
        np.cumsum([f.natoms for f in frames], out=offsets[1:])
        return cls(
            steps=np.array([f.step for f in frames], dtype=np.int64),
            offsets=offsets,
            boxes=np.array([np.asarray(f.box, dtype=np.float64) for f in frames]
                           ).reshape(len(frames), 3, 2),
            periodic=tuple(bool(p) for p in f0.periodic),
            ids=np.concatenate([np.asarray(f.ids, dtype=np.int64) for f in frames]),
            columns={c: np.concatenate([f.columns[c] for f in frames]) for c in names},
            precisions=np.array([-1 if f.precision is None else f.precision for f in frames],
                                dtype=np.int64),
            source=f0.source,
            tilts=None if f0.tilt is None else np.array(
                [np.asarray(f.tilt, dtype=np.float64) for f in frames]).reshape(len(frames), 3),
            times=None if f0.time is None else np.array([f.time for f in frames],
                                                         dtype=np.float64),
            frame_sources=None if len(set(sources)) == 1 else sources,
        )
