"""Open LIGGGHTS/LAMMPS ``dump custom`` text trajectories: :func:`open_dump`.

Policies for damaged input (each is tested):

- **Restart duplicates.** Files are ordered by their first timestep.  When a
  file starts at a step that an earlier file already reached (a restart wrote
  over the same steps), the frames of the earlier file from that step on are
  dropped and the later file's frames are kept.  One :class:`DumpWarning`
  per overlapping pair names both files and the step range.
- **Steps going backwards (or repeating) inside one file** raise a
  :class:`~collisio.errors.DumpFormatError` at the offending ``ITEM:
  TIMESTEP``: collisio does not guess which of two histories is right.  Split
  the file at that line and pass both parts; the restart rule above then keeps
  the later part.
- **A truncated last frame** (the file ends inside it, or without a final
  newline) is dropped with a :class:`DumpWarning`; the complete frames are kept.
  A short frame *followed* by another frame is an error.
- **Malformed lines, missing columns, NaN/inf** raise
  :class:`~collisio.errors.DumpFormatError` with the file and 1-based line.
"""

from __future__ import annotations

import hashlib
import io
import os
import warnings
from collections import deque
from collections.abc import Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, BinaryIO, overload

import numpy as np

from collisio.errors import DumpFormatError
from collisio.readers._blocks import BlockSink
from collisio.readers._build import build_frame, check_columns, skipped_columns
from collisio.readers._header import (
    FrameHeader,
    HeaderError,
    HeaderShape,
    count_error,
    parse_header,
    parse_like,
    shape_of,
)
from collisio.readers._io import (
    _NL_MARKER,
    MARKER,
    DumpWarning,
    _kind,
    _read_into,
    iter_raw_frames,
    line_of,
    open_bytes,
    plain_size,
    read_span,
)
from collisio.readers._parallel import parallel_items, worth_splitting
from collisio.readers._parse import BodyError, ParsedTable, min_bytes, parse_body
from collisio.readers._stream import HEADER_WINDOW, HeaderAt, Taken, stream_parsed
from collisio.readers.block import FrameBlock
from collisio.readers.frame import Frame
from collisio.readers.paths import PathArg, expand_paths
from collisio.readers.units import DIMENSIONS, STYLES, UnitStyle, refusal

__all__ = ["DumpTrajectory", "DumpWarning", "FileHead", "expand_paths", "open_dump"]

#: Bytes read from the head of each file at open: its first header lies in them, and so do
#: the bytes its :class:`FileHead` hashes (at most this many).
_OPEN_READ = 1 << 16
#: Bytes of whole one-frame files (each read whole at open, a series) kept for the first
#: pass over them, which then reads them from memory instead of opening them again.
KEEP_BYTES = 64 << 20


@dataclass(frozen=True, slots=True)
class FileHead:
    """What a file was at :func:`open_dump`: its size and a hash of its first bytes.

    Attributes
    ----------
    path : str
        The file, as given.
    size : int
        Its length in bytes (of the file on disk, compressed or not).
    head_bytes : int
        ``min(size, fingerprint_bytes)``: the bytes hashed.
    head_sha256 : str
        Hex SHA-256 of the file's first ``head_bytes`` bytes (as stored on disk).
    """

    path: str
    size: int
    head_bytes: int
    head_sha256: str


class _Ahead:
    """A plain file whose first bytes were read already: ``head``, then the rest of ``f``
    (nothing when ``f`` is None: the read of ``head`` met the end of the file)."""

    __slots__ = ("_f", "_head")

    def __init__(self, head: bytes, f: BinaryIO | None) -> None:
        self._head = head
        self._f = f  # None: `head` ends at the end of the file

    def read(self, n: int = -1) -> bytes:
        head = self._head
        if not head:
            return b"" if self._f is None else self._f.read(n)
        if n is None or n < 0 or n >= len(head):  # fewer than asked: the caller reads on
            self._head = b""
            return head
        self._head = head[n:]
        return head[:n]



def _with_dump_errors(it: Iterator[Any], path: str) -> Iterator[Any]:
    """Yield from ``it``, turning the parsers' header/body errors into ``DumpFormatError``."""
    while True:
        try:
            item = next(it)
        except StopIteration:
            return
        except HeaderAt as e:
            line = line_of(path, e.offset) + e.error.rel_line
            raise DumpFormatError(path, line, e.error.message) from None
        except BodyError as e:
            raise DumpFormatError(path, line_of(path, e.pos), e.message) from None
        yield item


@dataclass(frozen=True, slots=True)
class _Raw:
    """A frame's bytes and where they came from."""

    file: int
    offset: int
    data: bytes
    header: FrameHeader
    last: bool


class DumpTrajectory(Sequence[Frame]):
    """A lazy, indexable trajectory of dump frames in timestep order.

    Made by :func:`open_dump`.  Iteration streams the files (one pass, memory
    independent of their length).  ``len()``, ``steps``, ``[i]`` and slices use
    a byte-offset index built by one header-only pass on first use.  Random
    access into a compressed file decompresses it up to the frame (forward
    seeks within one slice iteration reuse the open stream).

    Attributes
    ----------
    files : tuple of str
        The files, in timestep order of their first frames.
    threads : int
        Frames parsed concurrently while iterating.
    """

    def __init__(
        self,
        files: Sequence[str],
        *,
        require: Iterable[str] = (),
        threads: int = 1,
        units: str | None = None,
        to_si: bool = True,
        fingerprint_bytes: int = 0,
        columns: Iterable[str] | None = None,
        _parent: DumpTrajectory | None = None,
        _selection: np.ndarray | None = None,
    ) -> None:
        self.require = tuple(require)
        self.threads = max(1, int(threads))
        if _parent is not None:
            self._keep = _parent._keep
            self.files = _parent.files
            self._first = _parent._first
            self._first_raw = _parent._first_raw
            self.units = _parent.units
            self.to_si = _parent.to_si
            self._scale = _parent._scale
            self._index = _parent._index_arrays()
            self._sel = _selection
            self._warned = _parent._warned
            self.heads = _parent.heads
            self._whole, self._kept = {}, 0
            return
        #: The frame columns parsed (None: all); the others are read past (see open_dump).
        self._keep: frozenset[str] | None = (None if columns is None
                                             else frozenset(columns) | set(self.require))
        self._warned: set[tuple[str, object]] = set()  # warnings given once
        # the bytes of one-frame files read whole at open, until the stream takes them
        self._whole: dict[str, bytes] = {}
        self._kept = 0
        firsts = []
        raws: dict[str, bytes | None] = {}
        self._shape: HeaderShape | None = None  # of the last first header parsed in full
        heads: list[FileHead] = []
        for k, p in enumerate(files):
            header, raws[p], head = self._first_header(p, fingerprint_bytes)
            firsts.append((header, k, p))
            if head is not None:
                heads.append(head)
        #: The :class:`FileHead` of each file, in the order given (empty unless
        #: ``fingerprint_bytes``): taken from the bytes its first header was read from.
        self.heads: tuple[FileHead, ...] = tuple(heads)
        firsts.sort(key=lambda t: (t[0].step, t[1]))
        self.files = tuple(p for _, _, p in firsts)
        self._first = tuple(h for h, _, _ in firsts)
        # the bytes each first header was parsed from (when short): the stream takes the
        # header again from them instead of parsing it twice (a series has a file a frame)
        self._first_raw = tuple(raws[p] for p in self.files)
        self._index: dict[str, np.ndarray] | None = None
        self._sel = None
        self._first_frame: Frame | None = None
        self._setup_units(units, to_si)

    # -------------------------------------------------------------------- units
    def _setup_units(self, assumed: str | None, to_si: bool) -> None:
        """Set ``units`` (the LAMMPS style) and the SI factors of the frames.

        Raises
        ------
        DumpFormatError
            When files declare different styles, the declared style differs
            from `assumed`, or the style cannot be converted to SI.
        """
        declared = {h.units: p for h, p in zip(self._first, self.files, strict=True) if h.units}
        if len(declared) > 1:
            (a, pa), (b, pb) = list(declared.items())[:2]
            raise DumpFormatError(
                pb, 1, f"ITEM: UNITS is {b!r} here but {a!r} in {pa}: one run has one style"
            )
        for h, p in zip(self._first, self.files, strict=True):
            if h.text:
                names = ", ".join(repr(h.columns[k]) for k in h.text)
                warnings.warn(
                    f"{p}: column(s) {names} hold text (LAMMPS element or type labels); "
                    "they are skipped",
                    DumpWarning,
                    stacklevel=4,
                )
        style = next(iter(declared), None)
        where = declared.get(style, self.files[0]) if style else self.files[0]
        if style and assumed and assumed != style:
            raise DumpFormatError(
                where, 2, f"the dump says 'units {style}' but 'units {assumed}' was given "
                "(from the log or the caller); the dump's own ITEM: UNITS wins only when "
                "they agree: check which run these files come from"
            )
        style = style or assumed
        self.units: str | None = style
        self.to_si = bool(to_si)
        self._scale: UnitStyle | None = None
        if style is None:
            return
        why = refusal(style)
        if why is not None and to_si:
            raise DumpFormatError(where, 2 if declared else None, why)
        if to_si and not STYLES[style].is_si:
            self._scale = STYLES[style]
            kept = [c for c in self._first[0].columns if c not in DIMENSIONS]
            if kept:
                warnings.warn(
                    f"{where}: 'units {style}' converted to SI for the known columns; "
                    f"{', '.join(kept)} kept in the dump's own units",
                    DumpWarning,
                    stacklevel=4,
                )

    # ------------------------------------------------------------------ headers
    def _first_header(self, path: str, fingerprint_bytes: int = 0
                      ) -> tuple[FrameHeader, bytes | None, FileHead | None]:
        """The header of the file's first frame, the bytes it depends on when the frame
        starts the file and they fit in :data:`~collisio.readers._stream.HEADER_WINDOW`
        (else None): its lines and the first data line (which tells text columns), and
        with `fingerprint_bytes` > 0 the file's :class:`FileHead`.

        A plain file is opened once: its head is read in one piece, hashed, and the
        header parsed from it (read on only when the first frame is longer)."""
        with open(path, "rb", buffering=0) as raw_f:  # a series has a file a frame
            size = os.fstat(raw_f.fileno()).st_size
            want = max(_OPEN_READ, fingerprint_bytes)
            head = raw_f.read(want)
            if len(head) < want and len(head) != size:  # short, not at the end fstat told
                head += _read_into(raw_f, want - len(head))
            fhead = None
            if fingerprint_bytes > 0:
                nb = min(size, fingerprint_bytes)
                fhead = FileHead(path, size, nb, hashlib.sha256(head[:nb]).hexdigest())
            if _kind(head[:6]) is None:
                # a short read met the end of the file: nothing more to read from it
                rest = raw_f if len(head) == want else None
                if rest is None and head.startswith(MARKER) and _NL_MARKER not in head:
                    # the whole file is its one frame (a series): what iter_raw_frames
                    # would cut, without its reads; kept for the stream (within KEEP_BYTES)
                    first = self._first_from(path, 0, head, True)
                    if self._kept + len(head) <= KEEP_BYTES and path not in self._whole:
                        self._whole[path] = head
                        self._kept += len(head)
                    return (*first, fhead)
                return (*self._first_of(path, _Ahead(head, rest)), fhead)
        with open_bytes(path) as f:
            return (*self._first_of(path, f), fhead)

    def _first_of(self, path: str, f: BinaryIO) -> tuple[FrameHeader, bytes | None]:
        """The first header of the stream `f` (see :meth:`_first_header`)."""
        for off, data, last in iter_raw_frames(f, path, chunk=_OPEN_READ):
            return self._first_from(path, off, data, last)
        raise DumpFormatError(path, None, "the file is empty")

    def _first_from(self, path: str, off: int, data: bytes | memoryview, last: bool
                    ) -> tuple[FrameHeader, bytes | None]:
        """The header of the first frame, `data` at `off` (see :meth:`_first_header`).

        A file's header with the lines of the file before's (a series: all but the step,
        the count and the box) is taken from those (:func:`parse_like`), not parsed
        again; it has the columns, so the checks, of the header they were parsed into."""
        shape = self._shape
        header = (parse_like(data, shape) if shape is not None and off == 0
                  and isinstance(data, bytes) else None)
        if header is None:
            header = self._header(path, off, data, last)
            if header is None:
                raise DumpFormatError(
                    path, 1, "the file holds no complete frame (truncated at its first frame)"
                )
            self._shape = shape_of(data, header) if off == 0 else None
        raw = None
        if off == 0:
            head = bytes(data[:HEADER_WINDOW])
            end = header.body if header.count == 0 else head.find(b"\n", header.body) + 1
            raw = head[:end] if 0 < end <= len(head) else None
        return header, raw

    def _header(self, path: str, off: int, data: bytes, last: bool) -> FrameHeader | None:
        """Parse and check a header; None for a truncated last frame (warned)."""
        try:
            header = parse_header(data)
        except HeaderError as e:
            if last and e.truncated:
                self._warn_truncated(path, off, None)
                return None
            raise DumpFormatError(path, line_of(path, off) + e.rel_line, e.message) from None
        try:
            self._check(header)
        except HeaderError as e:
            raise DumpFormatError(path, line_of(path, off) + e.rel_line, e.message) from None
        return header

    def _check(self, header: FrameHeader) -> None:
        """Raise :class:`HeaderError` when the header cannot give the frames asked for."""
        if header.kind != "ATOMS":
            raise HeaderError(
                header.body_line - 1,
                "this is a 'dump local' file (ITEM: ENTRIES); read it with "
                "collisio.readers.open_local_dump",
            )
        check_columns(header, self.require)

    def _make(self, header: FrameHeader, parsed: ParsedTable, path: str) -> Frame:
        return build_frame(header, parsed, path, self._scale,
                           skipped_columns(header.columns, self._keep))

    def _warn_truncated(self, path: str, off: int, step: int | None) -> None:
        key = ("truncated", path)
        if key in self._warned:
            return
        self._warned.add(key)
        at = f"at step {step} " if step is not None else ""
        warnings.warn(
            f"{path}:{line_of(path, off)}: the last frame {at}is truncated (the file ends "
            "inside it); it is skipped and the complete frames before it are kept",
            DumpWarning,
            stacklevel=4,
        )

    def _warn_unterminated(self, path: str) -> None:
        """Warn (once) when a plain file's last line, read, has no newline (LAMMPS
        always writes one; compressed files are not checked)."""
        key = ("unterminated", path)
        if key in self._warned:
            return
        with open(path, "rb", buffering=0) as f:  # one open: a series has a file a frame
            size = os.fstat(f.fileno()).st_size
            if _kind(f.read(6)) is not None:
                return
            self._warned.add(key)
            if size == 0:
                return
            f.seek(max(0, size - 256))
            if f.read().rstrip(b" \t\r").endswith(b"\n"):
                return
        warnings.warn(
            f"{path}: the file does not end with a newline; its last line is read as "
            "complete (had the file been cut inside that line's last number, that number "
            "would be short)",
            DumpWarning,
            stacklevel=4,
        )

    def _warn_superseded(self, k: int, steps: list[int]) -> None:
        if ("superseded", k) in self._warned or not steps:
            return
        self._warned.add(("superseded", k))
        warnings.warn(
            f"{self.files[k]}: its frames at steps {steps[0]}..{steps[-1]} ({len(steps)} "
            f"frames) are repeated by {self.files[k + 1]} (a restart?); keeping the later "
            f"file's frames",
            DumpWarning,
            stacklevel=4,
        )

    # --------------------------------------------------------------- file items
    def _cut(self, k: int) -> int | None:
        return self._first[k + 1].step if k + 1 < len(self.files) else None

    def _raw_items(self, f: BinaryIO, path: str) -> Iterator[tuple]:
        """(offset, header, bytes, truncated) from marker-based splitting."""
        for off, data, last in iter_raw_frames(f, path):
            try:
                header = parse_header(data)
            except HeaderError as e:
                if last and e.truncated:
                    yield off, None, None, True
                    return
                raise DumpFormatError(path, line_of(path, off) + e.rel_line, e.message) from None
            if not last and min_bytes(header) > len(data) - header.body:
                line = line_of(path, off + header.count_pos)
                raise DumpFormatError(path, line, count_error(header))
            cut_next = None
            if last:
                # a run killed as it began the next frame leaves that frame's first
                # lines (ITEM: UNITS/TIME, a partial ITEM: TIMESTEP) after this one's
                # rows: they are the truncated next frame, not rows of this one
                lo = max(header.body, len(data) - 512)
                j = bytes(data[lo - 1 :]).find(b"\nITEM:")
                if j >= 0:
                    cut_next = lo + j
                    data = data[:cut_next]
                # blanks after the final newline are not a truncated line
                tail = bytes(data[-256:])
                blank = len(tail) - len(tail.rstrip(b" \t\r"))
                if cut_next is None and tail.rstrip(b" \t\r").endswith(b"\n"):
                    # the file ends with a newline: nothing for _warn_unterminated to check
                    # (it would open the file again: a series has a file a frame)
                    self._warned.add(("unterminated", path))
                if blank and tail[: len(tail) - blank].endswith(b"\n"):
                    data = data[: len(data) - blank]
                elif not tail.endswith(b"\n"):
                    if len(tail.rsplit(b"\n", 1)[-1].split()) != len(header.columns):
                        yield off, header, None, True  # its last line is cut short
                        return
                    data = bytes(data) + b"\n"  # a last line without its newline
                if not self._complete(data, header):
                    yield off, header, None, True
                    return
            yield off, header, data, False
            if cut_next is not None:
                yield off + cut_next, None, None, True

    def _parsed_items(self, f: BinaryIO, path: str, first: tuple | None = None,
                      whole: bytes | None = None, sink: BlockSink | None = None
                      ) -> Iterator[tuple]:
        """(offset, header, ParsedTable, truncated) from the single-pass parser.

        ``first``: ``(raw bytes, header)`` of the file's first frame, already parsed;
        ``whole``: the file's bytes, which `f` reads from memory (kept from the open)."""
        size = plain_size(f) if whole is None else len(whole)
        items = stream_parsed(f, size=size, first=first, sink=sink, keep=self._keep)
        for item in _with_dump_errors(items, path):
            if isinstance(item, Taken):
                yield item.offset, None, item, False
            else:
                yield item.offset, item.header, item.table, item.truncated
        if size:
            # the file, still open, ends with a newline: nothing for _warn_unterminated to
            # check (it would open the file again: a series has a file a frame)
            tail = (os.pread(f.fileno(), 256, max(0, size - 256)) if whole is None
                    else whole[-256:])
            if tail.rstrip(b" \t\r").endswith(b"\n"):
                self._warned.add(("unterminated", path))

    def _parallel_items(self, k: int, threads: int) -> Iterator[tuple]:
        """(offset, header, Frame | BodyError | None, truncated), built by worker threads."""
        path = self.files[k]

        def build(item):
            try:
                self._check(item.header)
            except HeaderError:
                return None  # the consumer raises it, in order
            try:
                return self._make(item.header, item.table, path)
            except BodyError as e:
                return BodyError(item.offset + e.pos, e.message, e.truncated)

        yield from _with_dump_errors(parallel_items(path, threads, build, keep=self._keep),
                                     path)

    def _items(self, k: int, mode: str, threads: int = 1, sink: BlockSink | None = None
               ) -> Iterator[tuple]:
        path = self.files[k]
        if mode == "raw":
            with open_bytes(path) as f:
                yield from self._raw_items(f, path)
        elif sink is None and threads > 1 and worth_splitting(path):
            yield from self._parallel_items(k, threads)
        else:
            raw = self._first_raw[k]
            first = None if raw is None else (raw, self._first[k])
            whole = self._whole.pop(path, None)  # once: a later pass reads the file again
            if whole is not None:
                self._kept -= len(whole)
                yield from self._parsed_items(io.BytesIO(whole), path, first, whole, sink)
                return
            with open_bytes(path) as f:
                yield from self._parsed_items(f, path, first, sink=sink)

    def _iter_file(
        self, k: int, mode: str, threads: int = 1, sink: BlockSink | None = None
    ) -> Iterator[tuple[int, FrameHeader | None, object]]:
        """Frames of file `k` kept in the trajectory, with the damage policies applied.

        Yields (offset, header, payload): with ``mode="raw"`` the frame's bytes;
        with ``mode="parsed"`` a ParsedTable, or (``threads > 1`` on a plain
        file) the frame already built by a worker, or the BodyError it raised;
        with a `sink`, also :class:`~collisio.readers._stream.Taken` (header None):
        frames its kernel read into its block, which checked their steps (increasing,
        below the cut) and their headers (those of a frame checked here before).
        """
        path = self.files[k]
        cut = self._cut(k)
        prev: int | None = None
        dropped: list[int] = []
        items = self._items(k, mode, threads, sink)
        for off, header, payload, truncated in items:
            if isinstance(payload, Taken):
                prev = payload.last_step
                yield off, None, payload
                continue
            if truncated:
                self._warn_truncated(path, off, header.step if header else None)
                break
            try:
                self._check(header)
            except HeaderError as e:
                line = line_of(path, off) + e.rel_line
                raise DumpFormatError(path, line, e.message) from None
            if header.units is not None and header.units != (self.units or "si"):
                was = f"'units {self.units}'" if self.units else "no ITEM: UNITS (taken as SI)"
                raise DumpFormatError(
                    path,
                    line_of(path, off),
                    f"the frame at step {header.step} says ITEM: UNITS {header.units!r} but the "
                    f"trajectory has {was}: the file joins dumps of different runs; split it "
                    "at this line",
                )
            if prev is not None and header.step <= prev:
                raise DumpFormatError(
                    path,
                    line_of(path, off) + 1,
                    f"step {header.step} follows step {prev}: steps go backwards (or "
                    "repeat) inside one file; split the file at this line and pass both "
                    "parts (the later part is then kept for the repeated steps)",
                )
            prev = header.step
            if cut is not None and header.step >= cut:
                dropped.append(header.step)
                continue
            yield off, header, payload
        else:
            self._warn_unterminated(path)
        self._warn_superseded(k, dropped)

    @staticmethod
    def _complete(data: bytes | memoryview, header: FrameHeader) -> bool:
        data = bytes(data)
        if not data.endswith(b"\n"):
            return False
        return data.count(b"\n", header.body) >= header.count

    def _parse(self, raw: _Raw) -> Frame:
        path = self.files[raw.file]
        try:
            parsed = parse_body(raw.data, raw.header,
                                skipped_columns(raw.header.columns, self._keep))
            return self._make(raw.header, parsed, path)
        except BodyError as e:
            msg = e.message
            if e.truncated:
                msg += " and the next frame starts: the frame is cut short"
            msg += f" (frame at step {raw.header.step})"
            raise DumpFormatError(path, line_of(path, raw.offset + e.pos), msg) from None

    def _build(self, k: int, off: int, header: FrameHeader, parsed: ParsedTable) -> Frame:
        path = self.files[k]
        try:
            return self._make(header, parsed, path)
        except BodyError as e:
            msg = f"{e.message} (frame at step {header.step})"
            raise DumpFormatError(path, line_of(path, off + e.pos), msg) from None

    # -------------------------------------------------------------------- index
    def _index_arrays(self) -> dict[str, np.ndarray]:
        if self._index is None:
            cols: dict[str, list[int]] = {k: [] for k in ("file", "offset", "length", "step", "n")}
            for k in range(len(self.files)):
                for raw in self._iter_raw_with_length(k):
                    cols["file"].append(raw[0])
                    cols["offset"].append(raw[1])
                    cols["length"].append(raw[2])
                    cols["step"].append(raw[3])
                    cols["n"].append(raw[4])
            self._index = {k: np.asarray(v, dtype=np.int64) for k, v in cols.items()}
        return self._index

    def _iter_raw_with_length(self, k: int) -> Iterator[tuple[int, int, int, int, int]]:
        for off, header, data in self._iter_file(k, "raw"):
            yield (k, off, len(data), header.step, header.count)

    def _positions(self) -> np.ndarray:
        idx = self._index_arrays()
        return self._sel if self._sel is not None else np.arange(idx["step"].shape[0])

    # ------------------------------------------------------------ public API
    def __len__(self) -> int:
        return int(self._positions().shape[0])

    @property
    def steps(self) -> np.ndarray:
        """Timesteps of the frames, shape (n_frames,), int64, strictly increasing."""
        return self._index_arrays()["step"][self._positions()]

    @property
    def natoms(self) -> np.ndarray:
        """Particles per frame, shape (n_frames,), int64."""
        return self._index_arrays()["n"][self._positions()]

    @property
    def first_natoms(self) -> int:
        """Particles in the first frame, from its header (nothing more is read)."""
        if self._sel is not None:
            return int(self.natoms[0]) if len(self) else 0
        return int(self._first[0].count)

    @property
    def step_interval(self) -> int | None:
        """The dump interval in steps: the most common step difference (the smallest
        of equally common ones); None for a single frame.  Larger differences are gaps."""
        d = np.diff(self.steps)
        if d.size == 0:
            return None
        vals, counts = np.unique(d, return_counts=True)
        return int(vals[np.argmax(counts)])

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names of the first frame's ``ITEM: ATOMS`` line."""
        return self._first[0].columns

    @property
    def precision(self) -> int | None:
        """Significant digits of the positions: the largest number of digits printed
        for a position of the first frame (6 for LIGGGHTS's default ``%g``)."""
        return self.first().precision

    def first(self) -> Frame:
        """The first frame (parsed once, cached)."""
        if self._sel is not None:
            return self[0]
        if getattr(self, "_first_frame", None) is None:
            frame = next(iter(self._stream(1)), None)
            if frame is None:
                raise DumpFormatError(
                    self.files[0], None, "the dump holds no complete frame (truncated?)"
                )
            self._first_frame = frame
        return self._first_frame

    @overload
    def __getitem__(self, i: int) -> Frame: ...
    @overload
    def __getitem__(self, i: slice) -> DumpTrajectory: ...
    def __getitem__(self, i: int | slice | Sequence[int] | np.ndarray):  # type: ignore[override]
        pos = self._positions()
        if isinstance(i, slice):
            return type(self)(
                self.files,
                require=self.require,
                threads=self.threads,
                _parent=self,
                _selection=pos[i],
            )  # units come from the parent
        if isinstance(i, int | np.integer):
            n = pos.shape[0]
            j = int(i) + n if i < 0 else int(i)
            if not 0 <= j < n:
                raise IndexError(f"frame {i} out of range for a trajectory of {n} frames")
            return next(iter(self._records([pos[j]], threads=1)))
        sel = np.asarray(i)
        if sel.dtype == bool:
            sel = np.flatnonzero(sel)
        return type(self)(
            self.files,
            require=self.require,
            threads=self.threads,
            _parent=self,
            _selection=pos[sel],
        )

    def __iter__(self) -> Iterator[Frame]:
        return self.iter_frames()

    def iter_frames(self, threads: int | None = None) -> Iterator[Frame]:
        """Iterate in timestep order, parsing up to `threads` frames concurrently."""
        t = self.threads if threads is None else max(1, int(threads))
        if self._sel is None:
            return self._stream(t)
        return self._records(self._sel, threads=t)

    def iter_blocks(self, max_rows: int = 65536, max_frames: int = 4096, skip: int = 0
                    ) -> Iterator[FrameBlock]:
        """Iterate in timestep order by blocks of consecutive frames (flat arrays).

        The blocks, one after the other, hold exactly the frames :meth:`iter_frames`
        yields (the same steps, boxes, ids, columns with their dtypes, precisions), but
        the first `skip`; a frame's errors and warnings are those of :meth:`iter_frames`,
        raised after the blocks of the frames before it.  Frames whose header has the
        layout of the frame before (the usual case: one ``dump custom`` command) are
        parsed many at a time by one compiled call, without Python per frame (a file's
        first frame too when its header has the layout of the file before: a series of
        one-frame files); the others (the first frame, a changed header, ``ITEM: UNITS``, CRLF, a
        damaged or cut frame, and every frame with ``ITEM: TIME`` or a triclinic box,
        which its block holds in ``times``/``tilts``) frame by frame.  Reading is one pass
        in the calling thread; memory is a read chunk (or two frames of text, when
        longer) and the arrays of a few blocks: the one being filled, the one the consumer
        holds, and up to two of blocks it dropped (filled again).

        Parameters
        ----------
        max_rows : int
            Rows (particles, all frames together) of a block at most; a frame of more
            rows is a block of its own.
        max_frames : int
            Frames of a block at most.
        skip : int
            Frames left out at the start (still read: their steps and headers are checked).

        Yields
        ------
        FrameBlock
            Frames of consecutive files (``frame_sources`` tells each frame's when they
            are several), of one periodicity and one column layout, sorted by id
            within each frame, in SI units as :meth:`iter_frames` gives them.

        Raises
        ------
        DumpFormatError
            As :meth:`iter_frames`.
        ValueError
            For bounds below 1.
        """
        if max_rows < 1 or max_frames < 1 or skip < 0:
            raise ValueError(f"max_rows={max_rows} and max_frames={max_frames} must be at "
                             f"least 1, skip={skip} at least 0")
        seen = 0
        for block in self._blocks(int(max_rows), int(max_frames)):
            n = block.n_frames
            if seen >= skip:
                yield block
            elif seen + n > skip:
                yield block.sub(skip - seen, n)
            seen += n

    def _blocks(self, max_rows: int, max_frames: int) -> Iterator[FrameBlock]:
        if self._sel is not None:  # a selection: its frames, gathered
            yield from _gather(self._records(self._sel, threads=1), max_rows, max_frames)
            return
        # one sink for the files of a series: a block holds the frames of consecutive
        # files, and a file's first frame is the kernel's when its header has the layout
        # of the file before (a series of one-frame files is parsed many files at a time)
        sink = BlockSink(max_rows, max_frames, self.files[0], self._scale, self._cut(0),
                         self._keep)
        for k in range(len(self.files)):
            if k:
                sink.next_file(self.files[k], self._cut(k))
            try:
                if self._take_whole(k, sink):
                    yield from sink.pop()
                    continue
                for off, header, payload in self._iter_file(k, "parsed", 1, sink):
                    if header is not None:
                        assert isinstance(payload, ParsedTable)
                        frame = self._build(k, off, header, payload)
                        sink.add(frame)
                    yield from sink.pop()
            except Exception:  # (a warning made an error too)
                yield from sink.finish()  # the frames before the error, then the error
                raise
        yield from sink.finish()

    def _take_whole(self, k: int, sink: BlockSink) -> bool:
        """Whether the kernel of `sink` took file `k` whole, from the bytes kept at open:
        a file of one complete frame (its rows and nothing after them) in the layout of
        the frame before.  That is all :meth:`_iter_file` would do with it (a series of
        one-frame files then costs one compiled call a file); else nothing is taken and
        the file goes the usual way."""
        path = self.files[k]
        whole = self._whole.get(path)
        if whole is None or not sink.active or not whole.endswith(b"\n"):
            return False
        header = self._first[k]
        if whole.count(b"\n", header.body) != header.count:
            return False  # blank lines after the rows, or another count of them
        _, pos, took = sink.take(whole, 0, len(whole), True)
        if not took:
            return False
        if pos != len(whole):  # the rows are the count's: the kernel took them all
            raise RuntimeError(f"{path}: the block kernel stopped at byte {pos} of "
                               f"{len(whole)} (a bug: please report it)")
        del self._whole[path]
        self._kept -= len(whole)
        self._warned.add(("unterminated", path))  # it ends with a newline
        return True

    def close(self) -> None:
        """Nothing stays open between reads; kept for API symmetry (and ``with``)."""

    def __enter__(self) -> DumpTrajectory:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        n = len(self) if self._index is not None else "?"
        return (
            f"<{type(self).__name__} {n} frames from {len(self.files)} file(s): {self.files[0]}...>"
        )

    # ------------------------------------------------------------- iteration
    def _stream(self, threads: int) -> Iterator[Frame]:
        for k in range(len(self.files)):
            for off, header, payload in self._iter_file(k, "parsed", threads):
                if isinstance(payload, ParsedTable):
                    yield self._build(k, off, header, payload)
                elif isinstance(payload, BodyError):
                    path = self.files[k]
                    msg = f"{payload.message} (frame at step {header.step})"
                    raise DumpFormatError(path, line_of(path, payload.pos), msg)
                else:
                    yield payload

    def _records(self, positions: Iterable[int], threads: int) -> Iterator[Frame]:
        return self._map(self._raw_records(positions), threads)

    def _raw_records(self, positions: Iterable[int]) -> Iterator[_Raw]:
        idx = self._index_arrays()
        handle: BinaryIO | None = None
        hfile = -1
        hpos = 0
        try:
            for p in positions:
                k = int(idx["file"][p])
                off = int(idx["offset"][p])
                length = int(idx["length"][p])
                if k != hfile or off < hpos:
                    if handle is not None:
                        handle.close()
                    handle = open_bytes(self.files[k])
                    hfile = k
                data = read_span(self.files[k], off, length, handle)
                if not data.endswith(b"\n"):
                    data += b"\n"  # the file's last line, without its newline
                hpos = off + length
                yield _Raw(k, off, data, parse_header(data), False)
        finally:
            if handle is not None:
                handle.close()

    def _map(self, raws: Iterator[_Raw], threads: int) -> Iterator[Frame]:
        if threads <= 1:
            for raw in raws:
                yield self._parse(raw)
            return
        with ThreadPoolExecutor(max_workers=threads) as pool:
            pending: deque = deque()
            for raw in raws:
                pending.append(pool.submit(self._parse, raw))
                if len(pending) >= 2 * threads:
                    yield pending.popleft().result()
            while pending:
                yield pending.popleft().result()


def _gather(frames: Iterable[Frame], max_rows: int, max_frames: int) -> Iterator[FrameBlock]:
    """Blocks of consecutive `frames` of one source and layout, within the bounds."""
    run: list[FrameBlock] = []
    rows = 0
    for f in frames:
        piece = FrameBlock.from_frames([f])
        if run and (len(run) >= max_frames or rows + f.natoms > max_rows
                    or not run[0].joins(piece)):
            yield FrameBlock.concat(run)
            run, rows = [], 0
        run.append(piece)
        rows += f.natoms
    if run:
        yield FrameBlock.concat(run)


def open_dump(
    paths: PathArg,
    *,
    require: Iterable[str] = (),
    threads: int = 1,
    units: str | None = None,
    to_si: bool = True,
    fingerprint_bytes: int = 0,
    columns: Iterable[str] | None = None,
) -> DumpTrajectory:
    """Open one or many LIGGGHTS/LAMMPS ``dump custom`` text files as one trajectory.

    Parameters
    ----------
    paths : path, glob, or list of paths/globs
        Multi-frame files and/or a series with one file per step
        (``dump.*.liggghts``).  Files are ordered by their first timestep, not by
        name.  Plain text, gz (decompressed with isal), bz2 and xz are recognised
        by their magic number.
    require : iterable of str
        Column names every frame must provide (after derivation: ``x`` from
        ``xs``/``xu``, ``radius`` from ``diameter``), e.g. ``("x", "y", "z",
        "radius")``.  ``id`` is always required.
    threads : int
        Worker threads that parse while iterating (the parse kernel releases the
        GIL).  A plain file is cut into byte ranges of whole frames, one per
        worker at a time; a compressed file, with ``threads > 1``, into
        blocks of whole frames that each worker decompresses (one at a time)
        and then parses, so decompression overlaps parsing.  ``threads=1``
        reads and parses in the calling thread only.
    units : str, optional
        The LAMMPS ``units`` style to assume when the dump has no ``ITEM:
        UNITS`` (e.g. read from the run's log); a dump that declares another
        style is an error.  None with no ``ITEM: UNITS``: the numbers are taken
        as they are (SI for LIGGGHTS ``units si``).
    to_si : bool
        Convert a non-SI style to SI (see :mod:`collisio.readers.units`): box,
        tilt, positions, radii, velocities, forces, masses, angular velocities,
        torques and ``ITEM: TIME``.  False keeps the dump's own units.
    fingerprint_bytes : int
        When > 0, record each file's size and the SHA-256 of its first
        ``min(size, fingerprint_bytes)`` bytes (as on disk) in
        :attr:`DumpTrajectory.heads` (:class:`FileHead`, in the order given),
        from the same open and read that take its first header: an input
        fingerprint costs no other open (a series has a file a frame).
    columns : iterable of str, optional
        The frame columns to parse (named as frames have them: ``x``/``y``/``z``
        whatever the dump's coordinate style, ``radius`` also from ``diameter``),
        besides ``id``, the coordinate columns and `require`.  The other columns
        are read past, not converted, and are not in the frames: a reader that needs
        a few of a wide dump's columns parses only those.  Their tokens are counted
        (a line with too few or too many is still an error) but not checked.
        Default: every column.

    Returns
    -------
    DumpTrajectory
        Frames (:class:`~collisio.readers.frame.Frame`, sorted by id, lengths
        and times in the dump's units, SI for LIGGGHTS ``units si``) in
        timestep order.

    Raises
    ------
    DumpFormatError
        For a missing file, a malformed dump, a missing required column, NaN or
        inf, steps going backwards within a file, or units that cannot be
        converted (``lj``, ``electron``) or disagree.
    """
    return DumpTrajectory(
        expand_paths(paths), require=require, threads=threads, units=units, to_si=to_si,
        fingerprint_bytes=fingerprint_bytes, columns=columns,
    )
