"""The block reader's fast path: many frames of one header layout parsed in one kernel call.

:func:`take_frames` reads, from a buffer of complete lines, every consecutive frame whose
header has exactly the layout of a *template* frame (the one the per-frame parser read last):
the same ``ITEM:`` lines in LAMMPS's order (``TIMESTEP``, ``NUMBER OF ATOMS``, ``BOX BOUNDS``
with the same flags text, ``ATOMS`` with the same column line, no ``UNITS``/``TIME``), plain
digits for the step and the count, two numbers per box line.  Each frame's table is parsed by
:func:`~collisio.readers._kernels.parse_table` itself (so the numbers and the digit counts of
the precision are those of the per-frame path), sorted by id and written after the frames
before it into flat arrays.  Whatever it does not take (another layout, a number the fast
conversion cannot decide, a repeated id, a step out of order or past a restart's cut, a cut
file, a damaged line) it leaves to the per-frame path, which then reads or refuses that frame
exactly as :meth:`~collisio.readers.dump.DumpTrajectory.iter_frames` does.

:class:`BlockSink` holds the arrays of the block being filled, the template, and the blocks
completed; :func:`~collisio.readers._stream.stream_parsed` calls it at every frame start.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace

import numpy as np

from collisio.jit import njit
from collisio.readers import _kernels as K
from collisio.readers._build import _plan, skipped_columns
from collisio.readers._header import TEXT, FrameHeader
from collisio.readers._parse import digits_of, text_mask
from collisio.readers.block import FrameBlock
from collisio.readers.frame import Frame
from collisio.readers.units import DIMENSIONS, UnitStyle

__all__ = ["END", "FULL", "OTHER", "BlockSink", "take_frames"]

END = 0  #: the complete lines ran out (more bytes may hold the next frame)
FULL = 1  #: the next frame does not fit in the rows or frames left
OTHER = 2  #: the next frame is not one the kernel takes: the per-frame path reads it

_TWO63 = 9.223372036854775808e18
_MAX_DIGITS = 18  # a step or count of at most 18 digits fits LAMMPS's bigint


@njit(cache=True, nogil=True)
def _literal(buf, p, lit):
    """``p`` after the bytes `lit` at `p`, ``-1 - END`` when `buf` ends first, ``-1 - OTHER``
    when they differ."""
    n = buf.shape[0]
    m = lit.shape[0]
    for i in range(m):
        if p + i >= n:
            return -1 - END
        if buf[p + i] != lit[i]:
            return -1 - OTHER
    return p + m


@njit(cache=True, nogil=True)
def _count_line(buf, p):
    """``(value, end)`` of a line of 1..18 plain digits at `p`; ``end < 0`` as in
    :func:`_literal` otherwise."""
    n = buf.shape[0]
    if p >= n:
        return 0, -1 - END
    v = 0
    q = p
    while q < n and buf[q] >= 48 and buf[q] <= 57:
        v = v * 10 + (buf[q] - 48)
        q += 1
        if q - p > _MAX_DIGITS:
            return 0, -1 - OTHER
    if q == p or q >= n or buf[q] != 10:
        return 0, -1 - OTHER
    return v, q + 1


@njit(cache=True, nogil=True)
def take_frames(buf, pos, final, row_bytes, lit_step, lit_count, lit_box, lit_atoms, ncols,
                text, intcol, id_col, prev_step, cut, frames_left, rows_left, f0, r0, steps,
                offsets, boxes, cols, maxmant, scratch, fb_start, fb_end, fb_flat):
    """Parse consecutive frames of the template's layout into flat arrays.

    Parameters
    ----------
    buf : ndarray, shape (nbytes,), uint8
        Complete lines (its last byte is a newline).
    pos : int
        Offset in `buf` where a frame (or blank space before one) starts.
    final : bool
        Whether `buf` ends where the stream does (else a frame whose table is unlikely to
        fit in the bytes left is not parsed: it is :data:`END` at once, and the caller
        reads more rather than parse most of the frame twice).
    row_bytes : float
        Bytes per data line of the frames before (0 when unknown): the estimate.
    lit_step, lit_count, lit_box, lit_atoms : ndarray of uint8
        The template's ``ITEM: TIMESTEP``, ``ITEM: NUMBER OF ATOMS``, ``ITEM: BOX BOUNDS ...``
        and ``ITEM: ATOMS ...`` lines, each with its newline.
    ncols : int
        Columns of the ``ITEM: ATOMS`` line.
    text : ndarray, shape (ncols,), uint8
        1 for a text column (skipped), as :func:`~collisio.readers._kernels.parse_table`.
    intcol : ndarray, shape (ncols,), uint8
        1 for a column that must hold integers (an int64 column of the frame).
    id_col : int
        Column of the ids.
    prev_step : int
        Step of the frame before, or -1: a step not above it is left to the per-frame path.
    cut : int
        A step from which frames are left to the per-frame path (a restart's cut), or -1.
    frames_left, rows_left : int
        Frames and rows the arrays may still take.
    f0, r0 : int
        Frames and rows already in the arrays (the first frame goes to index `f0`).
    steps : ndarray, shape (F,), int64
        Out: each frame's step.
    offsets : ndarray, shape (F + 1,), int64
        Out: ``offsets[f + 1]`` is the row after frame ``f`` (``offsets[f0] == r0`` given).
    boxes : ndarray, shape (F, 3, 2), float64
        Out: each frame's box bounds, in the dump's length unit.
    cols : ndarray, shape (ncols, R), float64
        Out: column ``c`` of the frame's rows, sorted by id, at ``cols[c, r:r + n]``.
    maxmant : ndarray, shape (F, ncols), uint64
        Out: the largest decimal significand of each column of each frame (as
        ``parse_table``'s ``maxmant``).
    scratch : ndarray, shape (>= rows_left * ncols,), float64
        Work space: one frame's table in file order.
    fb_start, fb_end, fb_flat : ndarray, shape (>= max(rows_left * ncols, 2),), int64
        Work space of ``parse_table`` (a frame that needs them is left to the per-frame path).

    Returns
    -------
    status : int
        Why it stopped: :data:`END`, :data:`FULL` or :data:`OTHER`.
    frames : int
        Frames in the arrays now (``f0`` plus those taken).
    rows : int
        Rows in the arrays now.
    pos : int
        Offset after the last frame taken (`pos` when none was).
    last_step : int
        Step of the last frame taken (`prev_step` when none was).
    row_bytes : float
        Bytes per data line of the last frame taken (`row_bytes` when none was).
    need : int
        On :data:`END` for a frame not parsed (the estimate), the bytes from `pos` (the
        offset returned) that should hold it; else 0.
    """
    n = buf.shape[0]
    p = pos
    done = pos
    f = f0
    r = r0
    box2 = np.empty(2, dtype=np.float64)
    mm2 = np.zeros(2, dtype=np.uint64)
    text2 = np.zeros(2, dtype=np.uint8)
    while True:
        while p < n and (buf[p] == 32 or buf[p] == 9 or buf[p] == 13 or buf[p] == 10):
            p += 1
        if p >= n:
            return END, f, r, done, prev_step, row_bytes, 0
        if frames_left <= 0:
            return FULL, f, r, done, prev_step, row_bytes, 0
        q = _literal(buf, p, lit_step)
        if q < 0:
            return -1 - q, f, r, done, prev_step, row_bytes, 0
        step, q = _count_line(buf, q)
        if q < 0:
            return -1 - q, f, r, done, prev_step, row_bytes, 0
        if step <= prev_step or (cut >= 0 and step >= cut):
            return OTHER, f, r, done, prev_step, row_bytes, 0
        q = _literal(buf, q, lit_count)
        if q < 0:
            return -1 - q, f, r, done, prev_step, row_bytes, 0
        count, q = _count_line(buf, q)
        if q < 0:
            return -1 - q, f, r, done, prev_step, row_bytes, 0
        q = _literal(buf, q, lit_box)
        if q < 0:
            return -1 - q, f, r, done, prev_step, row_bytes, 0
        for k in range(3):
            st, _, q2, nfb = K.parse_table(buf, q, 0, 1, 2, box2, mm2, fb_start, fb_end,
                                           fb_flat, 0, text2)
            if st == K.ERR_EOF:
                return END, f, r, done, prev_step, row_bytes, 0
            if st != K.OK or nfb > 0:
                return OTHER, f, r, done, prev_step, row_bytes, 0
            lo = box2[0]
            hi = box2[1]
            if not (math.isfinite(lo) and math.isfinite(hi) and math.isfinite(hi - lo)
                    and hi >= lo):
                return OTHER, f, r, done, prev_step, row_bytes, 0
            boxes[f, k, 0] = lo
            boxes[f, k, 1] = hi
            q = q2
        q = _literal(buf, q, lit_atoms)
        if q < 0:
            return -1 - q, f, r, done, prev_step, row_bytes, 0
        if count > rows_left:
            return FULL, f, r, done, prev_step, row_bytes, 0
        need = 1.05 * row_bytes * count
        if not final and n - q < need:
            return END, f, r, done, prev_step, row_bytes, int(need) + 1 + q - done
        mm = maxmant[f]
        for c in range(ncols):
            mm[c] = 0
        st, _, q2, nfb = K.parse_table(buf, q, 0, count, ncols, scratch, mm, fb_start, fb_end,
                                       fb_flat, 0, text)
        if st == K.ERR_EOF:
            return END, f, r, done, prev_step, row_bytes, 0
        if st != K.OK or nfb > 0:
            return OTHER, f, r, done, prev_step, row_bytes, 0
        # integer columns: what build_frame would refuse is left to it
        for c in range(ncols):
            if intcol[c]:
                b = c * count
                bad = False
                for i in range(count):  # (no early exit: the loop vectorizes)
                    v = scratch[b + i]
                    bad |= not (v == math.floor(v) and v >= -_TWO63 and v < _TWO63)
                if bad:
                    return OTHER, f, r, done, prev_step, row_bytes, 0
        # order by id (distinct integers: one order, however found)
        ib = id_col * count
        ordered = True
        for i in range(1, count):
            if scratch[ib + i] <= scratch[ib + i - 1]:
                ordered = False
                break
        if ordered:
            for c in range(ncols):
                b = c * count
                cols[c, r:r + count] = scratch[b:b + count]
        else:
            perm = np.empty(count, dtype=np.int64)
            if K.id_permutation(scratch[ib:ib + count], perm) >= 0:  # a repeated id
                return OTHER, f, r, done, prev_step, row_bytes, 0
            for c in range(ncols):
                b = c * count
                dst = cols[c]
                for i in range(count):
                    dst[r + i] = scratch[b + perm[i]]
        steps[f] = step
        r += count
        offsets[f + 1] = r
        f += 1
        frames_left -= 1
        rows_left -= count
        prev_step = step
        if count > 0:
            row_bytes = (q2 - q) / count
        p = q2
        done = q2


def _lit(b: bytes) -> np.ndarray:
    return np.frombuffer(b, dtype=np.uint8).copy()


_LIT_STEP = b"ITEM: TIMESTEP\n"
_LIT_COUNT = b"ITEM: NUMBER OF ATOMS\n"


@dataclass(frozen=True, slots=True)
class _Template:
    """The layout the kernel takes: from a frame the per-frame path read."""

    header: FrameHeader
    box_line: np.ndarray
    atoms_line: np.ndarray
    text: np.ndarray
    intcol: np.ndarray
    id_col: int
    skip: tuple[int, ...] = ()


def template_of(raw: bytes, header: FrameHeader, keep: frozenset[str] | None = None
                ) -> _Template | None:
    """The template of a frame whose header lines are `raw`, or None when the kernel does
    not read frames like it (not the plain LIGGGHTS/LAMMPS header order, CRLF, ``ITEM:
    UNITS``/``TIME``, a triclinic box, type labels or other text columns found from the data).

    With `keep` (frame column names), the columns
    :func:`~collisio.readers._build.skipped_columns` gives are read past as text."""
    if (header.kind != "ATOMS" or header.tilt is not None or header.time is not None
            or header.units is not None or b"\r" in raw):
        return None
    if any(header.columns[k] not in TEXT for k in header.text):
        return None
    lines = raw.split(b"\n")
    if (len(lines) != 10 or lines[9] or lines[0] != _LIT_STEP[:-1]
            or lines[2] != _LIT_COUNT[:-1] or not lines[4].startswith(b"ITEM: BOX BOUNDS")
            or not lines[8].startswith(b"ITEM: ATOMS")):
        return None
    plan = _plan(header.columns)
    ncols = len(header.columns)
    skip = skipped_columns(header.columns, keep)
    text = text_mask(header, skip)  # the per-frame parse's mask: the same columns read past
    intcol = np.zeros(ncols, dtype=np.uint8)
    intcol[[k for k in plan.int_cols if not text[k]]] = 1
    return _Template(header, _lit(lines[4] + b"\n"), _lit(lines[8] + b"\n"), text, intcol,
                     plan.id_col, skip)


def build_block(header: FrameHeader, steps: np.ndarray, offsets: np.ndarray, boxes: np.ndarray,
                raw: np.ndarray, maxmant: np.ndarray, periodic: tuple[bool, bool, bool],
                source: str, scale: UnitStyle | None, skip: tuple[int, ...] = ()
                ) -> FrameBlock:
    """The :class:`FrameBlock` of frames the kernel parsed, built as
    :func:`~collisio.readers._build.build_frame` builds each of them.

    Parameters
    ----------
    header : FrameHeader
        The template's header (columns and text columns).
    steps : ndarray, shape (F,), int64
    offsets : ndarray, shape (F + 1,), int64
        Row offsets, from 0.
    boxes : ndarray, shape (F, 3, 2), float64
        In the dump's length unit.
    raw : ndarray, shape (ncols, R), float64
        The columns, sorted by id within each frame (rows of it become the block's columns).
    maxmant : ndarray, shape (F, ncols), uint64
        Largest significand of each column of each frame.
    periodic : tuple of 3 bool
    source : str
    scale : UnitStyle or None
        A non-SI style to convert to SI.
    skip : tuple of int
        Columns read past (left out, as ``build_frame`` leaves them out).

    Returns
    -------
    FrameBlock
        Every operation is elementwise the one ``build_frame`` does on each frame.
    """
    names = header.columns
    plan = _plan(names)
    cols: dict[str, np.ndarray] = dict(zip(names, raw, strict=True))
    for k in plan.int_cols:
        if k not in header.text and k not in skip:
            cols[names[k]] = raw[k].astype(np.int64)
    for k in {*header.text, *skip}:  # (a text column may be one to skip too)
        del cols[names[k]]
    if scale is not None:
        boxes = boxes * scale.length
        for name in list(cols):
            dim = DIMENSIONS.get(name, "1")
            if dim != "1":
                cols[name] = cols[name] * scale.factor(dim)
    natoms = np.diff(offsets)
    axes = ("x", "y", "z")
    for a, s in plan.sources.items():
        if s is None or a in cols:
            continue
        if a in plan.scaled:
            k = axes.index(a)
            lo = boxes[:, k, 0]
            ext = boxes[:, k, 1] - lo
            cols[a] = np.repeat(lo, natoms) + cols[s] * np.repeat(ext, natoms)
        else:
            cols[a] = cols[s]
    if "radius" not in cols and "diameter" in cols:
        cols["radius"] = 0.5 * cols["diameter"]
    used = list(plan.position_cols)
    if used:
        precisions = digits_of(maxmant[:, used].max(axis=1))
    else:
        precisions = np.full(steps.shape[0], -1, dtype=np.int64)
    return FrameBlock(steps=steps, offsets=offsets, boxes=boxes, periodic=periodic,
                      ids=cols["id"], columns=cols, precisions=precisions, source=source)


def _copy(block: FrameBlock) -> FrameBlock:
    """`block` with arrays of its own (a column that is another's, ``x`` of ``xu`` or
    ``ids`` of ``id``, stays that column)."""
    memo: dict[int, np.ndarray] = {}

    def own(a: np.ndarray) -> np.ndarray:
        if id(a) not in memo:
            memo[id(a)] = a.copy()
        return memo[id(a)]

    columns = {c: own(v) for c, v in block.columns.items()}
    return FrameBlock(steps=block.steps.copy(), offsets=block.offsets.copy(),
                      boxes=block.boxes.copy(), periodic=block.periodic, ids=own(block.ids),
                      columns=columns, precisions=block.precisions.copy(), source=block.source,
                      tilts=None if block.tilts is None else block.tilts.copy(),
                      times=None if block.times is None else block.times.copy(),
                      frame_sources=block.frame_sources)


class BlockSink:
    """The block being filled from the files of a series (:meth:`next_file`), by the
    kernel and by the per-frame path.

    :func:`~collisio.readers._stream.stream_parsed` calls :meth:`learn` with each frame it
    parsed itself and :meth:`take` at each frame start; the consumer passes the frames
    it built (those the trajectory keeps) to :meth:`add` and collects the completed blocks
    with :meth:`pop`, then :meth:`finish` at the end of the file.

    Parameters
    ----------
    max_rows, max_frames : int
        Bounds of a block (a frame of more than `max_rows` rows is a block of its own).
    source : str
        The file.
    scale : UnitStyle or None
        A non-SI style to convert to SI.
    cut : int or None
        The step from which the file's frames are dropped (a restart's next file).
    keep : frozenset of str or None
        The frame columns wanted (the others are read past: see :func:`template_of`).
    """

    def __init__(self, max_rows: int, max_frames: int, source: str,
                 scale: UnitStyle | None, cut: int | None,
                 keep: frozenset[str] | None = None) -> None:
        self.keep = keep
        self.max_rows = int(max_rows)
        self.max_frames = int(max_frames)
        self.source = source
        self.scale = scale
        self.cut = -1 if cut is None else int(cut)
        self.last_step = -1
        self._row_bytes = 0.0
        #: After :data:`END`: bytes from the stop that should hold the next frame (0: a chunk)
        self.need = 0
        self._tpl: _Template | None = None
        self._key: tuple | None = None
        self._arrays: tuple[np.ndarray, ...] | None = None
        self._work: tuple[np.ndarray, ...] | None = None
        self._af = 0  # frames and rows in the arrays
        self._ar = 0
        self._sf = 0  # where the open segment starts in them
        #: the file of the open segment's first frame, and (frame in the arrays, file) from
        #: which the next files' frames start in it
        self._seg_source = source
        self._marks: list[tuple[int, str]] = []
        self._sr = 0
        self._pieces: list[FrameBlock] = []
        self._frames = 0  # in the block: pieces and open segment
        self._rows = 0
        self._ready: list[FrameBlock] = []
        self._spares: list[tuple[np.ndarray, ...]] = []

    def next_file(self, source: str, cut: int | None) -> None:
        """The next file of the series: the kernel's frames from here on are of `source`
        (the open piece goes on, each frame with its file); so do the template and the
        open block."""
        if self._arrays is None or self._af == self._sf:
            self._seg_source = source  # no frame of the kernel's open
        else:
            self._marks.append((self._af, source))
        self.source = source
        self.cut = -1 if cut is None else int(cut)

    @property
    def active(self) -> bool:
        """Whether the kernel can read the next frames (a template is known)."""
        return self._tpl is not None

    # ------------------------------------------------------------ kernel side
    def learn(self, raw: bytes, header: FrameHeader, body_bytes: int) -> None:
        """The per-frame path read a frame: its header lines `raw` give the template, its
        `body_bytes` (the bytes of its data lines) the size of the frames to come."""
        self.last_step = header.step
        if header.count > 0:
            self._row_bytes = body_bytes / header.count
        lines = raw.split(b"\n", 9)
        key = (len(lines), lines[4] if len(lines) > 8 else None,
               lines[8] if len(lines) > 8 else None, header.text, header.tilt is None,
               header.time, header.units, b"\r" in raw)
        if key == self._key:
            return
        self._close_segment()
        self._key = key
        self._tpl = template_of(raw, header, self.keep)
        self._arrays = None  # another column count: new arrays (pieces keep the old ones)

    def take(self, data: bytes | bytearray, pos: int, end: int, final: bool
             ) -> tuple[int, int, int]:
        """Run the kernel on ``data[:end]`` (complete lines) from `pos`; `final` when
        they end where the stream does.

        Returns
        -------
        status : int
            :data:`END`, :data:`FULL` (only when the frame does not fit an empty block)
            or :data:`OTHER`.
        pos : int
            Offset after the frames taken.
        frames : int
            Frames taken.
        """
        tpl = self._tpl
        assert tpl is not None
        buf = np.frombuffer(data, dtype=np.uint8, count=end)
        taken = 0
        while True:
            if self._arrays is None:
                self._allocate(len(tpl.header.columns))
            steps, offsets, boxes, cols, maxmant = self._arrays  # type: ignore[misc]
            scratch, fb_start, fb_end, fb_flat = self._work  # type: ignore[misc]
            status, f, r, pos2, last, self._row_bytes, self.need = take_frames(
                buf, pos, final, self._row_bytes, _LIT_STEP_A, _LIT_COUNT_A, tpl.box_line,
                tpl.atoms_line, len(tpl.header.columns), tpl.text, tpl.intcol, tpl.id_col,
                self.last_step,
                self.cut, self.max_frames - self._frames, self.max_rows - self._rows,
                self._af, self._ar, steps, offsets, boxes, cols, maxmant, scratch, fb_start,
                fb_end, fb_flat,
            )
            got = f - self._af
            taken += got
            self._frames += got
            self._rows += r - self._ar
            self._af, self._ar = f, r
            self.last_step = last
            pos = pos2
            if status != FULL or self._frames == 0:
                return status, pos, taken
            self._close_block()
            if taken:  # the consumer takes the block before the kernel fills the next
                return status, pos, taken

    def _allocate(self, ncols: int) -> None:
        """Arrays for the next block: those of an earlier block that nothing holds any more
        (the consumer dropped it and every view of it), else new ones."""
        nf, nr = self.max_frames, self.max_rows
        for k, spare in enumerate(self._spares):
            # each array referenced by the tuple and by getrefcount's argument only
            if spare[3].shape[0] == ncols and all(
                    sys.getrefcount(spare[i]) == 2 for i in range(len(spare))):
                del self._spares[k]
                spare[1][0] = 0
                self._arrays = spare
                break
        else:
            offsets = np.zeros(nf + 1, dtype=np.int64)
            self._arrays = (np.empty(nf, dtype=np.int64), offsets, np.empty((nf, 3, 2)),
                            np.empty((ncols, nr)), np.empty((nf, ncols), dtype=np.uint64))
        cap = max(nr * ncols, 2)
        if self._work is None or self._work[0].shape[0] < cap:
            self._work = (np.empty(cap), np.empty(cap, dtype=np.int64),
                          np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64))
        self._af = self._ar = self._sf = self._sr = 0

    def _close_segment(self) -> None:
        """The frames the kernel put in the arrays since the last piece become a piece."""
        if self._arrays is None or self._af == self._sf:
            return
        tpl = self._tpl
        assert tpl is not None
        steps, offsets, boxes, cols, maxmant = self._arrays
        f0, f1, r0, r1 = self._sf, self._af, self._sr, self._ar
        piece = build_block(tpl.header, steps[f0:f1], offsets[f0:f1 + 1] - r0, boxes[f0:f1],
                            cols[:, r0:r1], maxmant[f0:f1], tpl.header.periodic,
                            self._seg_source, self.scale, tpl.skip)
        if self._marks:  # frames of several files: each its own
            sources, at, src = [], f0, self._seg_source
            for start, nxt in self._marks:
                sources += [src] * (start - at)
                at, src = start, nxt
            sources += [src] * (f1 - at)
            if len(set(sources)) > 1:
                piece = replace(piece, frame_sources=tuple(sources))
            self._marks = []
        self._seg_source = self.source
        self._pieces.append(piece)
        self._sf, self._sr = f1, r1
        offsets[f1] = r1

    def _close_block(self) -> None:
        """The block is complete: to :meth:`pop`.  Its arrays are views of the kernel's when
        it fills most of them (new ones are made for the next block), else copies (the
        kernel's arrays are then filled again: a block bounded by its frames, or mostly of
        per-frame pieces, holds no more memory than its own)."""
        self._close_segment()
        pieces, self._pieces = self._pieces, []
        self._frames = self._rows = 0
        keep = self._arrays is not None and 2 * self._ar < self.max_rows
        if keep:
            self._af = self._ar = self._sf = self._sr = 0
        else:
            if self._arrays is not None:  # filled again once nothing holds the block
                self._spares = [*self._spares[-1:], self._arrays]
            self._arrays = None
        i = 0
        while i < len(pieces):  # consecutive pieces of one layout form one block
            j = i + 1
            while j < len(pieces) and pieces[i].joins(pieces[j]):
                j += 1
            block = FrameBlock.concat(pieces[i:j])
            self._ready.append(_copy(block) if keep and j == i + 1 else block)
            i = j

    # ---------------------------------------------------------- consumer side
    def add(self, frame: Frame) -> None:
        """Append a frame the per-frame path built (after the kernel's frames before it)."""
        self._close_segment()
        piece = FrameBlock.from_frames([frame])
        if self._frames and (self._frames >= self.max_frames
                             or self._rows + frame.natoms > self.max_rows
                             or not self._pieces[-1].joins(piece)):
            self._close_block()
        self._pieces.append(piece)
        self._frames += 1
        self._rows += frame.natoms
        if self._frames >= self.max_frames or self._rows >= self.max_rows:
            self._close_block()

    def pop(self) -> list[FrameBlock]:
        """The blocks completed since the last call."""
        out, self._ready = self._ready, []
        return out

    def finish(self) -> list[FrameBlock]:
        """Every block left, the open one included (the end of the file)."""
        if self._frames:
            self._close_block()
        return self.pop()


_LIT_STEP_A = _lit(_LIT_STEP)
_LIT_COUNT_A = _lit(_LIT_COUNT)
