"""Single-pass streaming parse: the kernel reads the frames straight out of the read chunks.

The frame ends where its ``NUMBER OF ATOMS`` lines end, so no separate pass
looks for the next ``ITEM: TIMESTEP`` and no frame is copied: a chunk is read,
cut after its last newline, and the kernel parses as many lines as it holds,
then resumes on the next chunk.  Memory is one chunk plus one frame's arrays,
whatever the length of the file or the size of the frame.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np

from collisio.readers import _kernels as K
from collisio.readers._blocks import END, BlockSink
from collisio.readers._build import skipped_columns
from collisio.readers._header import FrameHeader, HeaderError, count_error, parse_header
from collisio.readers._io import _NL_MARKER, CHUNK, FRAME_STARTS, MARKER, _read_into
from collisio.readers._parse import (
    BodyError,
    ParsedTable,
    digits_of,
    min_bytes,
    new_buffers,
    raise_body,
    resolve_fallbacks,
    text_mask,
)

__all__ = ["HEADER_WINDOW", "Parsed", "Taken", "stream_parsed"]

_HEADER_WINDOW = 1 << 16
_MIN_READ = 1 << 16
_CONFIRM_READ = 1 << 12
#: Bytes read beyond twice the estimate of a frame's size, for the kernel of a sink (a read of
#: two frames when they are longer than a chunk; the last line may be cut by the read).
_LINE_ROOM = 1 << 16
#: The bytes a header is first parsed from (more only for a longer header).
HEADER_WINDOW = 2048
_WS = b" \t\r\n"


@dataclass(frozen=True, slots=True)
class Parsed:
    """One frame out of :func:`stream_parsed`.

    ``table`` is None when the stream ended inside the frame (``truncated``);
    ``header`` is then None too if the header itself was cut.
    """

    offset: int
    header: FrameHeader | None
    table: ParsedTable | None
    truncated: bool = False
    rows: int = 0  # lines read of a truncated frame


@dataclass(frozen=True, slots=True)
class Taken:
    """Frames out of :func:`stream_parsed` that its `sink` (a
    :class:`~collisio.readers._blocks.BlockSink`) parsed into its block arrays.

    ``offset`` is the first one's; ``last_step`` the last one's step.
    """

    offset: int
    frames: int
    last_step: int


def _marker_ahead(f: BinaryIO, data: bytes | bytearray) -> bool:
    """Whether an ``ITEM: TIMESTEP`` line follows in the unread rest of `f`
    (reads it without keeping it: the caller stops after this)."""
    tail = bytes(data[-len(_NL_MARKER) :])
    while True:
        block = _read_into(f, CHUNK)
        if not block:
            return False
        if _NL_MARKER in tail + block:
            return True
        tail = block[-len(_NL_MARKER) :]


class HeaderAt(Exception):
    """Internal: a :class:`HeaderError` at an absolute frame offset."""

    def __init__(self, offset: int, error: HeaderError) -> None:
        super().__init__(error.message)
        self.offset = offset
        self.error = error


def _fill(f: BinaryIO, data: bytes | bytearray, keep: int, chunk: int) -> bytes | bytearray:
    """``data[keep:]`` followed by up to `chunk` more bytes of `f` (fewer only at its end).

    With a ``readinto`` file the bytes are read straight into a new buffer
    after the kept tail: the tail is the only copy (no ``tail + chunk``
    concatenation).  Other readers (in-memory blocks) are read and joined.
    """
    readinto = getattr(f, "readinto", None)
    if readinto is None:
        more = _read_into(f, chunk)
        return data[keep:] + more if keep < len(data) else more
    tail = len(data) - keep
    out = bytearray(tail + chunk)
    filled = tail
    # Every view of `out` is released explicitly, not left to reference counting: a
    # frame that outlives its call (a sampling profiler such as dask's holds frames)
    # would keep its views alive, and the in-place shrink below would then fail.
    with memoryview(out) as view:
        if tail:
            with memoryview(data) as old:
                view[:tail] = old[keep:]
        while filled < len(out):
            with view[filled:] as part:
                n = readinto(part)
            if not n:
                break
            filled += n
    if filled < len(out):
        del out[filled:]  # the end of the stream: shrink in place
    return out


#: Frames whose data lines need more bytes than this are checked against the
#: stream before their arrays are allocated, even when its length is unknown.
READ_AHEAD = 1 << 24


def stream_parsed(
    f: BinaryIO, *, chunk: int = CHUNK, size: int | None = None,
    first: tuple[bytes, FrameHeader] | None = None, sink: BlockSink | None = None,
    keep: frozenset[str] | None = None,
) -> Iterator[Parsed | Taken]:
    """Parse every frame of a byte stream in one pass.

    A frame's ``NUMBER OF ATOMS`` is checked against the bytes the stream can
    still hold (its length `size` when known, else by reading ahead when the
    frame would need more than :data:`READ_AHEAD` bytes) before its arrays
    are allocated: a damaged count is an error, never a giant allocation.

    ``first = (raw, header)``: the header of the stream's first frame, parsed from
    ``raw`` (at most :data:`HEADER_WINDOW` bytes: its lines and its first data line).
    When the stream starts with exactly those bytes the header is taken from it (with
    its own box arrays) instead of being parsed again: the bytes a header depends on
    are the same, so is the header.

    ``sink``: a :class:`~collisio.readers._blocks.BlockSink` whose kernel reads the frames
    it can at each frame start (yielded as :class:`Taken`); the frames it leaves are parsed
    here as without it (and shown to it: they give it its template).

    ``keep``: the frame columns wanted (:func:`~collisio.readers._build.skipped_columns`);
    the other columns are read past as text, not converted (their values are 0: the
    builder leaves them out).  None converts every column.

    Raises
    ------
    BodyError
        With an *absolute* byte offset of the stream.
    HeaderAt
        For a malformed header, with the frame's absolute offset.
    """
    def want(end: int) -> int:
        """Bytes to ask for once `end` bytes were read: a chunk, or what a plain file of
        known `size` still holds: a one-frame file of a series then costs no 4 MiB buffer
        to allocate and clear, and one read (a read that returns nothing then ends it,
        as before; a file grown since is read on)."""
        if size is None:
            return chunk
        left = size - end
        if left > 0:
            return min(chunk, left)
        # at the end `size` told, a page to confirm it (no 64 KiB buffer to clear for each
        # one-frame file of a series); past it (the file grew since), reads of _MIN_READ
        return _CONFIRM_READ if left == 0 else _MIN_READ

    data: bytes | bytearray = _fill(f, b"", 0, want(0))
    eof = not data
    base = 0  # absolute offset of data[0]
    pos = 0
    ended = -1  # absolute offset of the last line when the stream lacked its final newline
    refilled_at = -1  # the frame start the sink's kernel last read more bytes for

    def refill(drop: int, at_least: int = 0) -> None:
        nonlocal data, base, pos, eof, ended
        kept = len(data) - drop
        data = _fill(f, data, drop, max(want(base + len(data)), at_least - kept))
        if len(data) == kept:
            eof = True
            if data and data[-1] != 10:  # a last line without its newline: end it
                ended = base + drop + bytes(data).rfind(b"\n") + 1  # data[0] was data[drop]
                data = bytes(data) + b"\n"
        base += drop
        pos -= drop

    while True:
        # ---- skip blank space between frames
        while True:
            n = len(data)
            while pos < n and data[pos] in _WS:
                pos += 1
            if pos < n or eof:
                break
            refill(pos)
        if pos >= len(data):
            return
        # ---- the sink's kernel: as many frames of its template as the complete lines hold
        if sink is not None and sink.active:
            status, p2, took = sink.take(data, pos, data.rfind(b"\n") + 1, eof)
            if took:
                yield Taken(base + pos, took, sink.last_step)
                pos = p2
                if status == END and not eof:  # the next frame goes on in the next bytes
                    refilled_at = base + pos
                    refill(pos, 2 * sink.need + _LINE_ROOM)
                continue
            if status == END and not eof and refilled_at != base + pos:
                # once, with the bytes the frame should need (from the frames before): a
                # frame that still does not fit is read below
                refilled_at = base + pos
                refill(pos, 2 * sink.need + _LINE_ROOM)
                continue
        # ---- header
        window = HEADER_WINDOW
        while True:
            if len(data) - pos < len(MARKER) and not eof:
                refill(pos)
                continue
            if not data.startswith(FRAME_STARTS, pos):
                rest = bytes(data[pos:]).rstrip(b"\r\n")
                if eof and ended == base + pos and rest and any(
                    s.startswith(rest) for s in FRAME_STARTS
                ):  # the file ends inside the next frame's first line
                    yield Parsed(base + pos, None, None, truncated=True)
                    return
                line = bytes(data[pos : data.find(b"\n", pos)][:60]) if b"\n" in data[pos:] else b""
                raise BodyError(
                    base + pos,
                    f"expected 'ITEM: TIMESTEP', found {line!r}: more data lines than NUMBER "
                    "OF ATOMS in the frame before, or a damaged file",
                )
            if first is not None and base + pos == 0 and data.startswith(first[0]):
                header = first[1].with_own_arrays()
                break
            try:
                header = parse_header(data[pos : pos + window])
                break
            except HeaderError as e:
                if not e.truncated:
                    raise HeaderAt(base + pos, e) from None
                if pos + window < len(data) and window < _HEADER_WINDOW:
                    window *= 8  # a long header: look further before reading more
                    continue
                if eof:
                    yield Parsed(base + pos, None, None, truncated=True)
                    return
                refill(pos)
        frame_offset = base + pos
        # (a refill below moves `pos` off the header: its bytes are taken now)
        header_raw = bytes(data[pos : pos + header.body]) if sink is not None else b""
        need = min_bytes(header)
        have = len(data) - pos - header.body
        if need > have and size is not None and need > size - (base + pos + header.body):
            have = -1  # the stream cannot hold the frame
        elif need > have and size is None and need > READ_AHEAD:
            while have < need and not eof:
                refill(pos)
                have = len(data) - pos - header.body
        if have < need and (have < 0 or eof):
            if _NL_MARKER in data[pos + header.body :] or _marker_ahead(f, data):
                raise BodyError(frame_offset + header.count_pos, count_error(header))
            yield Parsed(frame_offset, header, None, truncated=True)
            return
        nrows, ncols = header.count, len(header.columns)
        out, maxmant, fb_start, fb_end, fb_flat = new_buffers(nrows, ncols)
        digits = np.zeros(ncols, dtype=np.int64)
        text = text_mask(header, skipped_columns(header.columns, keep))
        row = 0
        nfb = 0
        p = pos + header.body
        while True:
            end = data.rfind(b"\n") + 1
            if row >= nrows:  # a frame with no lines (or nothing left to parse)
                status = K.OK
            elif end > p:
                buf = np.frombuffer(data, dtype=np.uint8, count=end)
                buf.flags.writeable = False  # one compiled signature, bytes or bytearray
                status, row, p, nfb2 = K.parse_table(
                    buf, p, row, nrows, ncols, out, maxmant, fb_start, fb_end, fb_flat, nfb, text
                )
                if nfb2 > nfb:
                    try:
                        resolve_fallbacks(
                            data, base, out, digits, nrows,
                            fb_start[nfb:nfb2], fb_end[nfb:nfb2], fb_flat[nfb:nfb2],
                        )  # fmt: skip
                    except BodyError as e:
                        msg = f"{e.message} (frame at step {header.step})"
                        raise BodyError(e.pos, msg) from None
                    nfb = nfb2
            else:
                status = K.ERR_EOF
            if status == K.OK:
                break
            if status != K.ERR_EOF and 0 <= ended <= base + p:
                # the unterminated last line is cut short: the file is truncated
                yield Parsed(frame_offset, header, None, truncated=True, rows=row)
                return
            if status != K.ERR_EOF:
                try:
                    raise_body(status, row, p, data, header)
                except BodyError as e:
                    msg = f"{e.message} (frame at step {header.step})"
                    raise BodyError(base + e.pos, msg) from None
            if eof:
                yield Parsed(frame_offset, header, None, truncated=True, rows=row)
                return
            done = p  # the start of the first line not parsed yet
            refill(done)
            p -= done
        digits = np.maximum(digits, digits_of(maxmant))
        if sink is not None:
            sink.learn(header_raw, header, base + p - frame_offset - header.body)
        yield Parsed(frame_offset, header, ParsedTable(out, nrows, ncols, digits, int(nfb)))
        pos = p
