"""Two ways to use more than one core, both around the single-pass parser of ``_stream``.

- **Plain files: byte ranges.** The file is cut into ranges of about
  ``RANGE_BYTES`` that start at ``ITEM: TIMESTEP`` lines (finding each start
  scans only to the next frame; a cut is found when its range is handed out,
  and the first ranges, one per worker, are a quarter as long, so the pass
  starts before the file is cut and its first frames come back sooner).  Each
  worker parses whole ranges with the single-pass parser and builds their
  frames; the kernels release the GIL.
  Results come back in file order, at most ``2 * threads`` ranges in flight,
  so memory stays bounded whatever the file length.
- **Compressed files: decompression shared by the workers.** The stream is
  cut into blocks of whole frames at ``ITEM: TIMESTEP`` lines; the worker
  that takes block ``k`` decompresses it (one at a time, under a lock: isal,
  bz2 and lzma release the GIL) and then parses it, so one worker
  decompresses while the others parse.  The wall time approaches
  ``max(decompress, (decompress + parse) / workers)`` rather than their sum,
  and no core runs more threads than there are workers.
"""

from __future__ import annotations

import itertools
import os
import threading
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import BinaryIO

from collisio.readers._io import (
    CHUNK,
    MARKER,
    _read_into,
    compression_of,
    frame_start,
    open_bytes,
)
from collisio.readers._stream import Parsed, stream_parsed

__all__ = ["RANGE_BYTES", "frame_ranges", "parallel_items", "worth_splitting"]

RANGE_BYTES = 4 << 20
_NL_MARKER = b"\n" + MARKER


def _next_frame_start(f: BinaryIO, pos: int, size: int) -> int:
    """Offset of the first ``ITEM: TIMESTEP`` line starting at or after `pos` (or `size`)."""
    if pos <= 0:
        return 0
    f.seek(pos - 1)
    base = pos - 1
    tail = b""
    while base < size:
        block = f.read(1 << 16)
        if not block:
            break
        data = tail + block
        k = data.find(_NL_MARKER)
        if k >= 0:
            at = base - len(tail) + k + 1
            lo = max(0, at - 1024)  # back over the ITEM: TIME/UNITS written before it
            f.seek(lo)
            start, certain = frame_start(f.read(at - lo), at - lo, 0)
            return lo + start if certain or lo == 0 else at
        tail = data[-(len(_NL_MARKER) - 1) :]
        base += len(block)
    return size


def frame_ranges(path: str, range_bytes: int | None = None, lead: int = 0
                 ) -> Iterator[tuple[int, int]]:
    """Cut a plain dump file into ``[start, end)`` byte ranges at frame starts, lazily.

    Parameters
    ----------
    path : str
        A plain (uncompressed) dump file.
    range_bytes : int, optional
        Nominal bytes per range (default :data:`RANGE_BYTES`); each range ends at the
        first frame start at or after its nominal end.
    lead : int
        The first `lead` ranges are a quarter as long, so that the first frames of a
        pass come back from the workers sooner; the later ones are `range_bytes` apart.

    Yields
    ------
    tuple of int
        ``(start, end)``; they tile the file.  Each cut reads only from its nominal
        offset to the next frame, when the range before it is asked for.
    """
    range_bytes = RANGE_BYTES if range_bytes is None else range_bytes
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        start = 0
        nominal = 0
        k = 0
        while start < size:
            nominal += max(1, range_bytes // 4) if k < lead else range_bytes
            k += 1
            # (a frame longer than a range: the grid point is behind, the range is the frame)
            end = size if nominal >= size else _next_frame_start(f, max(nominal, start + 1),
                                                                   size)
            yield start, end
            start = end


class _Limited:
    """A read-only view of bytes ``[start, end)`` of a file (``read`` only)."""

    def __init__(self, path: str, start: int, end: int) -> None:
        self._f = open(path, "rb", buffering=0)  # noqa: SIM115  closed by close()
        self._f.seek(start)
        self._left = end - start

    def read(self, n: int) -> bytes:
        if self._left <= 0:
            return b""
        b = self._f.read(min(n, self._left))
        self._left -= len(b)
        return b

    def close(self) -> None:
        self._f.close()


def _parse_range(
    path: str, start: int, end: int, build: Callable[[Parsed], object],
    keep: frozenset[str] | None = None,
) -> tuple[list[tuple], BaseException | None]:
    """Parse and build the frames of bytes ``[start, end)`` of a plain file."""
    f = _Limited(path, start, end)
    try:
        # one read of the whole range (no readinto: a plain read allocates the
        # bytes without zeroing them, and a single read means no tail copies)
        final = end >= os.path.getsize(path)
        return _parse_stream(f, start, end, final, build, max(end - start, 1), keep)
    finally:
        f.close()


def _parse_block(
    base: int, pieces: list[tuple[bytes, int, int]], final: bool,
    build: Callable[[Parsed], object], keep: frozenset[str] | None = None,
) -> tuple[list[tuple], BaseException | None]:
    """Parse and build the frames of a decompressed block (runs in a worker).

    `pieces` are ``(chunk, lo, hi)`` spans of decompressed chunks that together
    make the block's bytes; they are joined here, in the worker, so that the
    decompressing thread copies nothing.
    """
    if len(pieces) == 1:
        b, lo, hi = pieces[0]
        data = b[lo:hi]  # the chunk itself (no copy) when the span is all of it
    else:
        data = b"".join(memoryview(b)[lo:hi] for b, lo, hi in pieces)
    return _parse_stream(_Once(data), base, base + len(data), final, build, max(len(data), 1),
                         keep)


def _parse_stream(
    f: BinaryIO,
    start: int,
    end: int,
    final: bool,
    build: Callable[[Parsed], object],
    chunk: int = CHUNK,
    keep: frozenset[str] | None = None,
) -> tuple[list[tuple], BaseException | None]:
    """Parse and build the frames of the bytes ``[start, end)`` read from `f`.

    Parameters
    ----------
    f : binary file
        Yields exactly the bytes of the range.
    start, end : int
        Offsets of the range in the (decompressed) stream of the file.
    final : bool
        Whether the range ends the stream: a frame cut short at the end of a
        range that is not final is followed by another frame (an error), at the
        end of the final one the file is truncated (a warning, later).
    build : callable
        Turns a :class:`Parsed` (absolute offset) into the payload.
    chunk : int
        Bytes per read of `f`.
    keep : frozenset of str or None
        The frame columns wanted (see :func:`~collisio.readers._stream.stream_parsed`).

    Returns
    -------
    items : list of tuple
        ``(offset, header, payload, truncated)`` of the good frames, in order.
    error : exception or None
        The error that stopped the range (absolute offsets), raised by the
        consumer after `items`.
    """
    from collisio.readers._header import count_error
    from collisio.readers._parse import BodyError, min_bytes

    items: list[tuple] = []
    try:
        for item in stream_parsed(f, chunk=chunk, size=end - start, keep=keep):
            off = start + item.offset
            if item.truncated and not final:  # cut short by the next range's first frame
                h = item.header
                if h is not None and min_bytes(h) > end - off:
                    return items, BodyError(off + h.count_pos, count_error(h))
                if h is None:
                    msg = "the frame's header is cut short by the next ITEM: TIMESTEP"
                else:
                    msg = (
                        f"the frame at step {h.step} ends after {item.rows} of its {h.count} "
                        f"{h.kind.lower()} lines and the next frame starts: the frame is cut "
                        f"short (frame at step {h.step})"
                    )
                return items, BodyError(end, msg)
            shifted = Parsed(off, item.header, item.table, item.truncated)
            payload = None if item.table is None else build(shifted)
            items.append((off, item.header, payload, item.truncated))
    except BaseException as e:  # re-raised by the consumer, in order
        return items, _shift(e, start)
    return items, None


class _Once:
    """A read-only file over bytes already in memory (reads return slices, no copy
    when one read takes everything)."""

    def __init__(self, data: bytes) -> None:
        self._data = data
        self._pos = 0

    def read(self, n: int) -> bytes:
        p = self._pos
        self._pos = min(p + n, len(self._data))
        return self._data[p : self._pos]


def _shift(e: BaseException, start: int) -> BaseException:
    """Make the byte offsets of an internal parse error absolute."""
    from collisio.readers._parse import BodyError
    from collisio.readers._stream import HeaderAt

    if isinstance(e, BodyError):
        return BodyError(e.pos + start, e.message, e.truncated)
    if isinstance(e, HeaderAt):
        return HeaderAt(e.offset + start, e.error)
    return e


class _Blocks:
    """Decompress a file on demand into numbered blocks of whole frames.

    There is no decompressing thread: the worker that needs block ``k``
    decompresses it (under a lock, the stream being serial) and then parses
    it, so one worker decompresses while the others parse and no core is
    shared by more threads than there are workers (a dedicated thread would
    get only its fair share of a core while the workers wait for it).  isal,
    bz2 and lzma release the GIL while they decompress.

    Each read of `chunk` bytes is cut at its last ``ITEM: TIMESTEP`` line.  A
    block is a list of ``(chunk, lo, hi)`` spans: decompression copies no
    bytes.  Blocks are made in order as workers ask for them, so at most one
    is waiting per worker and memory is bounded whatever the file length.
    """

    def __init__(self, path: str, chunk: int) -> None:
        self._f = open_bytes(path)
        self._chunk = chunk
        self._lock = threading.Lock()
        self._ready: dict[int, tuple[int, list[tuple[bytes, int, int]], bool]] = {}
        self._made = 0  # blocks made so far
        self._done = False  # the stream ended (or failed)
        self._pend: list[tuple[bytes, int, int]] = []  # spans of the block being made
        self._base = 0  # offset of its first byte
        self._size = 0  # its bytes so far
        self._prev = b""  # the stream's last bytes (a marker may straddle chunks)
        self._seen = 0  # bytes of the stream read so far

    def block(self, k: int) -> tuple[int, list[tuple[bytes, int, int]], bool] | None:
        """Block `k` as ``(base, spans, final)``: its offset in the decompressed
        stream, its spans, and whether it ends the stream; None past the end.

        Raises what decompression raises (then every later block is None).
        """
        with self._lock:
            while k not in self._ready and not self._done:
                try:
                    self._step()
                except BaseException:
                    self._done = True
                    raise
            return self._ready.pop(k, None)

    def _emit(self, spans: list[tuple[bytes, int, int]], final: bool) -> None:
        self._ready[self._made] = (self._base, spans, final)
        self._made += 1

    def _step(self) -> None:
        """Decompress one chunk; make the block it completes, if any."""
        more = _read_into(self._f, self._chunk)
        if not more:
            if self._size:
                self._emit(self._pend, True)
            self._done = True
            return
        cut = _block_cut(self._prev, more, self._seen <= _LOOK_BACK)
        self._pend.append((more, 0, len(more)))
        if cut is not None and self._size + cut > 0:  # a frame starts inside the block
            block, self._pend = _split(self._pend, self._size + cut)
            self._emit(block, False)
            self._base += self._size + cut
            self._size = len(more) - cut
        else:
            self._size += len(more)
        w = _LOOK_BACK
        self._prev = more[-w:] if len(more) >= w else (self._prev + more)[-w:]
        self._seen += len(more)

    def close(self) -> None:
        """Close the file (call once no worker uses it)."""
        self._f.close()


def _decompress_and_parse(
    blocks: _Blocks, k: int, build: Callable[[Parsed], object],
    keep: frozenset[str] | None = None,
) -> tuple[list[tuple] | None, BaseException | None]:
    """Make block `k` and parse it (one worker's job); items None past the end."""
    try:
        got = blocks.block(k)
    except BaseException as e:  # raised by the consumer after the blocks before it
        return [], e
    if got is None:
        return None, None
    return _parse_block(*got, build, keep)


def _split(pieces: list[tuple[bytes, int, int]], at: int) -> tuple[list, list]:
    """Split ``(chunk, lo, hi)`` spans at byte `at` of the bytes they make up."""
    left: list[tuple[bytes, int, int]] = []
    for k, (b, lo, hi) in enumerate(pieces):
        if at >= hi - lo:
            left.append((b, lo, hi))
            at -= hi - lo
            continue
        if at > 0:
            left.append((b, lo, lo + at))
        return left, [(b, lo + at, hi), *pieces[k + 1 :]]
    return left, []


_LOOK_BACK = 2048


def _block_cut(prev: bytes, more: bytes, whole: bool = False) -> int | None:
    """Where to end a block: the start of the last frame that begins in `more`,
    relative to `more` (see :func:`_last_frame_start`), backed over the ``ITEM:
    TIME``/``UNITS`` lines LAMMPS writes before ``ITEM: TIMESTEP``; None when
    there is none or `prev` (the stream's last bytes before `more`, all of them
    when `whole`) is too short to tell (the block then grows).
    """
    k = _last_frame_start(prev[-len(_NL_MARKER) :], more)
    if k is None:
        return None
    if k > 0:
        head = (prev + more[max(0, k - _LOOK_BACK) : k])[-_LOOK_BACK:]
    else:
        head = prev[: len(prev) + k][-_LOOK_BACK:]
    start, certain = frame_start(head, len(head), 0)
    if not certain and not (whole and len(head) == len(prev) + k):
        return None
    return k - (len(head) - start)


def _last_frame_start(prev: bytes, more: bytes) -> int | None:
    """Offset, relative to the start of `more`, of the last ``ITEM: TIMESTEP``
    that starts a line; None when there is none.

    `prev` holds the bytes just before `more` (up to ``len(MARKER) + 1`` of
    them), so that a marker split between two chunks is found too: its offset
    is then negative (``-len(prev) < offset < 0``, the frame starts in `prev`),
    or 0 when the newline ends `prev`.
    """
    k = more.rfind(_NL_MARKER)
    if k >= 0:
        return k + 1
    window = prev + more[: len(_NL_MARKER)]
    k = window.rfind(_NL_MARKER)
    if k >= 0:
        return k + 1 - len(prev)
    return None


def worth_splitting(path: str) -> bool:
    """Whether a file is long enough for :func:`parallel_items`: more than one range
    of a plain file, or a compressed one of more than an eighth of a range (a
    short file, say one frame of a series, parses faster in the calling thread
    than through a pool of its own)."""
    size = os.path.getsize(path)
    if size <= RANGE_BYTES // 8 or size > RANGE_BYTES:  # the same for plain or compressed:
        return size > RANGE_BYTES  # no open to read the magic (a series has a file a frame)
    return compression_of(path) is not None


def parallel_items(
    path: str, threads: int, build: Callable[[Parsed], object], range_bytes: int | None = None,
    keep: frozenset[str] | None = None,
) -> Iterator[tuple]:
    """(offset, header, built payload, truncated) of a file, parsed by `threads` workers.

    A plain file is cut into byte ranges that the workers read themselves; a
    compressed one into blocks of about `range_bytes` (default
    :data:`RANGE_BYTES`) decompressed on demand by the workers themselves
    (:class:`_Blocks`), so that decompression overlaps parsing.  `build`
    turns a :class:`Parsed` into the payload (e.g. a Frame) inside the worker;
    it may return an exception instance to be raised in order.  Results come
    in file order, with at most ``2 * threads`` jobs in flight.  `keep`: the frame
    columns wanted (the others are read past, as in
    :func:`~collisio.readers._stream.stream_parsed`).
    """
    range_bytes = RANGE_BYTES if range_bytes is None else range_bytes
    blocks: _Blocks | None = None
    if compression_of(path) is None:
        jobs: Iterator[tuple] = (
            (_parse_range, path, s, e, build, keep)
            for s, e in frame_ranges(path, range_bytes, lead=threads)
        )
    else:
        blocks = _Blocks(path, range_bytes)
        jobs = ((_decompress_and_parse, blocks, k, build, keep) for k in itertools.count())
    try:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            pending: deque = deque()
            try:
                for job in itertools.islice(jobs, 2 * threads):
                    pending.append(pool.submit(*job))
                ended = False
                while pending:
                    items, err = pending.popleft().result()
                    if items is None:  # past the end of a compressed stream
                        ended = True
                        continue
                    if not ended and (job := next(jobs, None)) is not None:
                        pending.append(pool.submit(*job))
                    yield from items
                    if err is not None:
                        raise err
            finally:  # an error, or the caller stopped early: drop the work not started
                for fut in pending:
                    fut.cancel()
    finally:
        close = getattr(jobs, "close", None)
        if close is not None:
            close()  # the file the plain ranges are cut from
        if blocks is not None:
            blocks.close()
