"""Byte streams of dump files: compression by magic number, marker-based framing.

A dump is cut into frames at the ``ITEM: TIMESTEP`` lines (the framing of
lammpsio): the particle count may change from frame to frame, and a damaged
frame does not shift the ones after it.  Reading is chunked, so memory holds
one chunk plus one frame whatever the file length.
"""

from __future__ import annotations

import bz2
import io
import lzma
import os
from collections.abc import Callable, Iterator
from typing import BinaryIO

from collisio.errors import DumpFormatError

__all__ = [
    "CHUNK",
    "DumpWarning",
    "FRAME_STARTS",
    "MARKER",
    "compression_of",
    "frame_start",
    "iter_raw_frames",
    "line_of",
    "open_bytes",
    "plain_size",
    "read_span",
]


class DumpWarning(UserWarning):
    """A dump was damaged but could be read (restart duplicates, truncated last frame)."""


MARKER = b"ITEM: TIMESTEP"
_NL_MARKER = b"\n" + MARKER
#: A frame starts with ITEM: TIMESTEP, or with the ITEM: UNITS (once per file)
#: and ITEM: TIME (each frame) that LAMMPS writes before it with ``dump_modify
#: units yes`` / ``time yes``.
FRAME_STARTS = (MARKER, b"ITEM: TIME\n", b"ITEM: TIME\r\n", b"ITEM: UNITS")
CHUNK = 1 << 22  # 4 MiB

_MAGIC = {
    b"\x1f\x8b": "gz",
    b"BZh": "bz2",
    b"\xfd7zXZ\x00": "xz",
}


def _kind(head: bytes) -> str | None:
    for magic, kind in _MAGIC.items():
        if head.startswith(magic):
            return kind
    return None


def compression_of(path: str | os.PathLike[str]) -> str | None:
    """Compression of a file from its first bytes: ``"gz"``, ``"bz2"``, ``"xz"`` or None."""
    with open(path, "rb") as f:
        return _kind(f.read(6))


def open_bytes(path: str | os.PathLike[str]) -> BinaryIO:
    """Open a dump for binary reading, decompressing gz (with isal), bz2 or xz.

    The compression is recognised by the file's magic number, not its suffix.  A plain
    file is opened once (its magic read with ``pread``): an unbuffered ``FileIO``, which
    tells a plain file from a decompressing stream (see :func:`plain_size`).
    """
    f = open(path, "rb", buffering=0)
    try:
        kind = _kind(os.pread(f.fileno(), 6, 0))  # leaves the position at 0
        if kind is None:
            return f
    except BaseException:
        f.close()
        raise
    f.close()
    if kind == "gz":
        from isal import igzip

        return _EndsEarlyIsEOF(lambda: igzip.open(path, "rb"), str(path))
    if kind == "bz2":
        return _EndsEarlyIsEOF(lambda: bz2.open(path, "rb"), str(path))
    return _EndsEarlyIsEOF(lambda: lzma.open(path, "rb"), str(path))  # xz


def plain_size(f: BinaryIO) -> int | None:
    """The length of `f` in bytes if :func:`open_bytes` opened it as a plain file, else None
    (a decompressing stream, whose length is not known before it is read)."""
    if isinstance(f, io.FileIO):
        return os.fstat(f.fileno()).st_size
    return None


class _EndsEarlyIsEOF:
    """A decompressing file whose cut-off stream reads as end of file, with one warning.

    A run killed while its dump was being compressed leaves a stream without
    its end marker; the decompressors raise ``EOFError`` there, and the read
    that hit it returns nothing, not even the data decoded before the cut.  On
    that error this wrapper decompresses the stream again up to the last byte
    it delivered and salvages the rest in small reads, then reports the end of
    the data, so the reader's truncated-last-frame policy applies: the complete
    frames are kept, with a ``DumpWarning`` that names the file.

    Parameters
    ----------
    opener : callable
        Opens the decompressed stream afresh (used again only on a cut stream).
    path : str
        For the warning.
    """

    SALVAGE_READ = 1 << 14

    def __init__(self, opener: Callable[[], BinaryIO], path: str) -> None:
        self._opener = opener
        self._f = opener()
        self._path = path
        self._pos = 0
        self._tail = b""
        self._ended = False

    def _salvage(self) -> None:
        """Re-decompress to the delivered position and keep what lies before the cut."""
        import warnings
        parts = []
        with self._opener() as g:
            g.seek(self._pos)
            while True:
                try:
                    b = g.read(self.SALVAGE_READ)
                except EOFError:
                    break
                if not b:
                    break
                parts.append(b)
        self._tail = b"".join(parts)
        self._ended = True
        warnings.warn(f"{self._path}: the compressed stream ends early (the file was cut off, "
                      "e.g. by a killed run); the frames before the cut are kept",
                      DumpWarning, stacklevel=3)

    def read(self, n: int = -1) -> bytes:
        if not self._ended:
            try:
                b = self._f.read(n)
                self._pos += len(b)
                return b
            except EOFError:
                self._salvage()
        k = len(self._tail) if n is None or n < 0 else min(n, len(self._tail))
        b, self._tail = self._tail[:k], self._tail[k:]
        self._pos += len(b)
        return b

    def readinto(self, buffer: memoryview | bytearray) -> int:
        if not self._ended:
            try:
                n = self._f.readinto(buffer)
                self._pos += n
                return n
            except EOFError:
                self._salvage()
        b = self.read(len(buffer))
        buffer[: len(b)] = b
        return len(b)

    def seek(self, offset: int, whence: int = 0) -> int:
        self._ended, self._tail = False, b""
        self._pos = self._f.seek(offset, whence)
        return self._pos

    def tell(self) -> int:
        return self._pos

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> _EndsEarlyIsEOF:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __getattr__(self, name: str) -> object:
        return getattr(self._f, name)


def _read_into(f: BinaryIO, n: int) -> bytes:
    """Read up to `n` bytes, fewer only at the end of the stream."""
    parts = []
    while n > 0:
        b = f.read(n)
        if not b:
            break
        parts.append(b)
        n -= len(b)
    return b"".join(parts) if len(parts) != 1 else parts[0]


_PRE_ITEMS = (b"ITEM: TIME", b"ITEM: UNITS")


def frame_start(buf: bytes | memoryview, at: int, floor: int = 0) -> tuple[int, bool]:
    """Where the frame whose ``ITEM: TIMESTEP`` line starts at `at` begins.

    LAMMPS writes ``ITEM: UNITS`` (once) and ``ITEM: TIME`` (each frame), each
    with its value line, *before* ``ITEM: TIMESTEP`` (``dump_modify units yes
    time yes``); the frame begins at the first of them.

    Parameters
    ----------
    buf : bytes
        Text holding the line at `at`.
    at : int
        Offset of an ``ITEM: TIMESTEP`` line.
    floor : int
        Offset of a line start in `buf` before which nothing is looked at.

    Returns
    -------
    start : int
        Offset of the frame's first line.
    certain : bool
        False when the search reached `floor` (the lines before it are not in `buf`).
    """
    while at > floor:
        lo = max(floor, at - 512)
        lines = bytes(buf[lo:at]).split(b"\n")  # `at` starts a line: the last piece is b""
        if len(lines) < 3 or (len(lines) == 3 and lo > floor):
            return at, lo > floor  # no item line before, or a long one (not an item)
        item, value = lines[-3], lines[-2]
        if item.rstrip(b"\r") not in _PRE_ITEMS:
            return at, True
        at -= len(item) + len(value) + 2
    return at, False


def iter_raw_frames(
    f: BinaryIO, path: str, *, base: int = 0, chunk: int = CHUNK
) -> Iterator[tuple[int, memoryview, bool]]:
    """Cut a byte stream into frames at ``ITEM: TIMESTEP`` lines.

    Parameters
    ----------
    f : binary file
        Positioned at the start of a frame (or of the file).
    path : str
        For error messages.
    base : int
        Offset of the current position of `f` in the (decompressed) stream.
    chunk : int
        Bytes per read.

    Yields
    ------
    offset : int
        Offset of the frame's first byte in the decompressed stream.
    data : memoryview
        The frame, from its ``ITEM: TIMESTEP`` line to just before the next one:
        a zero-copy view of the (immutable) read buffer.
    last : bool
        True for the final frame of the stream.
    """
    buf = _read_into(f, chunk)
    if not buf:
        return
    if not buf.startswith(FRAME_STARTS):
        lead = buf.lstrip()
        if not lead.startswith(FRAME_STARTS):
            first = buf.split(b"\n", 1)[0][:80].decode("utf-8", "replace")
            raise DumpFormatError(
                path,
                None if base else 1,
                f"expected 'ITEM: TIMESTEP', found {first!r}: this is not a LAMMPS/LIGGGHTS "
                "text dump (dump custom/atom/local)",
            )
        skip = len(buf) - len(lead)
        buf = lead
        base += skip
    start = 0
    search = 1
    eof = False
    view = memoryview(buf)
    while True:
        m = buf.find(_NL_MARKER, search)
        if m >= 0:
            nxt, _ = frame_start(buf, m + 1, start)
            search = m + 1
            if nxt <= start:  # the frame's own TIMESTEP, after its ITEM: TIME
                continue
            yield base + start, view[start:nxt], False
            start = nxt
            continue
        if eof:
            if start < len(buf):
                yield base + start, view[start:], True
            return
        more = _read_into(f, chunk)
        if not more:
            eof = True
            continue
        tail = buf[start:]
        base += start
        search = max(len(tail) - len(_NL_MARKER) + 1, 1)
        buf = tail + more
        view = memoryview(buf)
        start = 0


def line_of(path: str, offset: int) -> int:
    """1-based line number of byte `offset` of the decompressed stream of `path`."""
    count = 0
    with open_bytes(path) as f:
        remaining = offset
        while remaining > 0:
            b = f.read(min(remaining, CHUNK))
            if not b:
                break
            count += b.count(b"\n")
            remaining -= len(b)
    return count + 1


def read_span(path: str, offset: int, length: int, handle: BinaryIO | None = None) -> bytes:
    """Bytes ``[offset, offset + length)`` of the decompressed stream of `path`."""
    f = handle if handle is not None else open_bytes(path)
    try:
        f.seek(offset)
        return _read_into(f, length)
    finally:
        if handle is None:
            f.close()
