"""Two ways to use more than one core, both around the single-pass parser of ``_stream``.

- **Plain files: byte ranges.** The file is cut into ranges of about
  ``RANGE_BYTES`` that start at ``ITEM: TIMESTEP`` lines (finding each start
  scans only to the next frame).  Each worker parses whole ranges with the
  single-pass parser and builds their frames; the kernels release the GIL.
  Results come back in file order, at most ``2 * threads`` ranges in flight,
  so memory stays bounded whatever the file length.
- **Compressed files: a read-ahead thread.** Decompression (isal, bz2, lzma
  release the GIL) runs in a background thread that fills a bounded queue of
  chunks while the caller parses the previous ones.
"""

from __future__ import annotations

import os
import queue
import threading
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import BinaryIO

from collisio.readers._io import CHUNK, MARKER, _read_into, open_bytes
from collisio.readers._stream import Parsed, stream_parsed

__all__ = ["RANGE_BYTES", "ReadAhead", "frame_ranges", "parallel_items"]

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
            return base - len(tail) + k + 1
        tail = data[-(len(_NL_MARKER) - 1) :]
        base += len(block)
    return size


def frame_ranges(path: str, range_bytes: int | None = None) -> list[tuple[int, int]]:
    """Cut a plain dump file into ``[start, end)`` byte ranges at frame starts
    (about `range_bytes` long, default :data:`RANGE_BYTES`)."""
    range_bytes = RANGE_BYTES if range_bytes is None else range_bytes
    size = os.path.getsize(path)
    starts = [0]
    with open(path, "rb") as f:
        for nominal in range(range_bytes, size, range_bytes):
            s = _next_frame_start(f, nominal, size)
            if s > starts[-1] and s < size:
                starts.append(s)
    return list(zip(starts, starts[1:] + [size], strict=True))


class _Limited:
    """A read-only view of bytes ``[start, end)`` of a file."""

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
    path: str, start: int, end: int, build: Callable[[Parsed], object]
) -> tuple[list[tuple], BaseException | None]:
    """Parse and build the frames of one range; an error is returned after the good frames."""
    from collisio.readers._parse import BodyError

    items: list[tuple] = []
    f = _Limited(path, start, end)
    final = end >= os.path.getsize(path)
    try:
        for item in stream_parsed(f):
            off = start + item.offset
            if item.truncated and not final:  # cut short by the next range's first frame
                h = item.header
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
    finally:
        f.close()
    return items, None


def _shift(e: BaseException, start: int) -> BaseException:
    """Make the byte offsets of an internal parse error absolute."""
    from collisio.readers._parse import BodyError
    from collisio.readers._stream import HeaderAt

    if isinstance(e, BodyError):
        return BodyError(e.pos + start, e.message, e.truncated)
    if isinstance(e, HeaderAt):
        return HeaderAt(e.offset + start, e.error)
    return e


def parallel_items(
    path: str, threads: int, build: Callable[[Parsed], object], range_bytes: int | None = None
) -> Iterator[tuple]:
    """(offset, header, built payload, truncated) of a plain file, parsed by `threads` workers.

    `build` turns a :class:`Parsed` into the payload (e.g. a Frame) inside the
    worker; it may return an exception instance to be raised in order.
    """
    ranges = frame_ranges(path, range_bytes)
    with ThreadPoolExecutor(max_workers=threads) as pool:
        pending: deque = deque()
        it = iter(ranges)
        try:
            for r in it:
                pending.append(pool.submit(_parse_range, path, r[0], r[1], build))
                if len(pending) >= 2 * threads:
                    break
            while pending:
                items, err = pending.popleft().result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.append(pool.submit(_parse_range, path, nxt[0], nxt[1], build))
                yield from items
                if err is not None:
                    raise err
        finally:  # an error, or the caller stopped early: drop the work not started
            for fut in pending:
                fut.cancel()


class ReadAhead:
    """A file-like reader whose chunks are read (decompressed) by a background thread.

    Parameters
    ----------
    path : str
        Opened with :func:`~collisio.readers._io.open_bytes`.
    chunk : int
        Bytes per read.
    depth : int
        Chunks buffered ahead (memory: ``depth * chunk``).
    """

    def __init__(self, path: str, chunk: int = CHUNK, depth: int = 3) -> None:
        self._q: queue.Queue = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._buf = b""
        self._done = False
        self._t = threading.Thread(target=self._run, args=(path, chunk), daemon=True)
        self._t.start()

    def _run(self, path: str, chunk: int) -> None:
        try:
            with open_bytes(path) as f:
                while not self._stop.is_set():
                    b = _read_into(f, chunk)
                    self._put(b)
                    if not b:
                        return
        except BaseException as e:  # delivered to the reader
            self._put(e)

    def _put(self, item) -> None:
        while not self._stop.is_set():
            try:
                self._q.put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    def read(self, n: int) -> bytes:
        """Up to `n` bytes (a whole chunk when available); b"" at the end."""
        if self._buf:
            out, self._buf = self._buf[:n], self._buf[n:]
            return out
        if self._done:
            return b""
        item = self._q.get()
        if isinstance(item, BaseException):
            self._done = True
            raise item
        if not item:
            self._done = True
            return b""
        out, self._buf = item[:n], item[n:]
        return out

    def close(self) -> None:
        """Stop the background thread."""
        self._stop.set()
        self._t.join()

    def __enter__(self) -> ReadAhead:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
