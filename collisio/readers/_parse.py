"""Parse one frame's bytes into a column-major float64 table (the driver of the kernels)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collisio.readers import _kernels as K
from collisio.readers._header import FrameHeader, count_error

__all__ = [
    "BodyError",
    "ParsedTable",
    "digits_of",
    "min_bytes",
    "new_buffers",
    "parse_body",
    "raise_body",
    "resolve_fallbacks",
    "text_mask",
]


class BodyError(Exception):
    """Internal: a problem in the data lines, at a byte offset of the frame.

    ``truncated`` is True when the bytes simply ran out (a cut file).
    """

    def __init__(self, pos: int, message: str, truncated: bool = False) -> None:
        super().__init__(message)
        self.pos = pos
        self.message = message
        self.truncated = truncated


@dataclass(frozen=True, slots=True)
class ParsedTable:
    """Numbers of a frame, in file order.

    Attributes
    ----------
    values : ndarray, shape (ncols * nrows,), float64
        Column-major: ``values[c * nrows + r]`` is column ``c`` of data line
        ``r`` (``values.reshape(ncols, nrows)`` is the table, by column).
    nrows, ncols : int
        Its shape.
    digits : ndarray, shape (ncols,), int64
        Largest count of significant digits printed in each column (``%g``
        gives 6; 0 for a column of zeros).
    n_fallback : int
        Tokens converted by the general (slow) path.
    """

    values: np.ndarray
    nrows: int
    ncols: int
    digits: np.ndarray
    n_fallback: int


def _token(data: bytes, pos: int) -> bytes:
    end = pos
    while end < len(data) and data[end] not in b" \t\r\n":
        end += 1
    return data[pos:end][:40]


def _significant(token: bytes) -> int:
    mant = token.lstrip(b"+-").split(b"e")[0].split(b"E")[0].replace(b".", b"")
    return len(mant.lstrip(b"0"))


def parse_body(data: bytes | memoryview, header: FrameHeader, skip: tuple[int, ...] = ()
               ) -> ParsedTable:
    """Parse the ``header.count`` data lines of a frame.

    Parameters
    ----------
    data : bytes
        The frame's bytes (from ``ITEM: TIMESTEP`` to the next frame); must end
        with a newline (a frame that does not is truncated).
    header : FrameHeader
        Its parsed header.
    skip : tuple of int
        Columns read past as text (not converted; their values are 0).

    Returns
    -------
    ParsedTable

    Raises
    ------
    BodyError
        With the byte offset in `data` of the problem.
    """
    nrows = header.count
    ncols = len(header.columns)
    if len(data) == 0 or data[-1] != 10:  # bytes or memoryview: an int either way
        raise BodyError(len(data), "the frame does not end with a newline", truncated=True)
    if min_bytes(header) > len(data) - header.body:
        raise BodyError(header.count_pos, count_error(header))
    buf = np.frombuffer(data, dtype=np.uint8)
    buf.flags.writeable = False  # one compiled signature, bytes or bytearray
    out, maxmant, fb_start, fb_end, fb_flat = new_buffers(nrows, ncols)
    status, rows, pos, nfb = K.parse_table(
        buf, header.body, 0, nrows, ncols, out, maxmant, fb_start, fb_end, fb_flat, 0,
        text_mask(header, skip),
    )
    if status != K.OK:
        raise_body(status, rows, pos, data, header)
    rest = bytes(data[pos:])
    if rest.strip():
        raise BodyError(
            pos,
            f"more data lines than the {nrows} of NUMBER OF {header.kind} "
            f"(line starts {rest.lstrip()[:40]!r})",
        )
    digits = digits_of(maxmant)
    resolve_fallbacks(data, 0, out, digits, nrows, fb_start[:nfb], fb_end[:nfb], fb_flat[:nfb])
    return ParsedTable(out, nrows, ncols, digits, int(nfb))


_POW10_U64 = np.array([10**k for k in range(20)], dtype=np.uint64)


def digits_of(maxmant: np.ndarray) -> np.ndarray:
    """Significant digits, shape (ncols,), int64, of the largest significands, shape (ncols,).

    The number of decimal digits of ``m`` is the count of powers of ten ``<= m``.
    """
    return np.searchsorted(_POW10_U64, maxmant, side="right").astype(np.int64)


def resolve_fallbacks(
    data: bytes,
    base: int,
    out: np.ndarray,
    digits: np.ndarray,
    nrows: int,
    fb_start: np.ndarray,
    fb_end: np.ndarray,
    fb_flat: np.ndarray,
) -> None:
    """Convert the tokens the kernel left over with Python's correctly rounded ``float``.

    Updates `out` (flat, column-major with `nrows` lines) and `digits` in
    place.  `base` is added to byte offsets reported in errors.
    """
    for s, e, k in zip(fb_start.tolist(), fb_end.tolist(), fb_flat.tolist(), strict=True):
        tok = bytes(data[s:e])
        v = float(tok)
        if not np.isfinite(v):
            raise BodyError(
                base + s,
                f"value {tok.decode('ascii', 'replace')!r} overflows binary64 (inf): the "
                "dump is damaged",
            )
        out[k] = v
        c = k // nrows
        digits[c] = max(digits[c], _significant(tok))


def min_bytes(header: FrameHeader) -> int:
    """Fewest bytes that can hold the data lines of `header` (a token and a
    separator per column): a count the file cannot hold is refused before any
    allocation."""
    return 2 * header.count * len(header.columns)


def text_mask(header: FrameHeader, skip: tuple[int, ...] = ()) -> np.ndarray:
    """The ``text`` argument of :func:`~collisio.readers._kernels.parse_table`: the text
    columns of `header` and the columns `skip` lists (read past, not converted)."""
    mask = np.zeros(len(header.columns), dtype=np.uint8)
    mask[list(header.text)] = 1
    mask[list(skip)] = 1
    return mask


def new_buffers(nrows: int, ncols: int) -> tuple[np.ndarray, ...]:
    """Output and scratch arrays of :func:`~collisio.readers._kernels.parse_table`."""
    cap = nrows * ncols
    # np.empty does not touch the pages: only the fallbacks actually used cost memory.
    return (
        np.empty(cap, dtype=np.float64),
        np.zeros(ncols, dtype=np.uint64),
        np.empty(cap, dtype=np.int64),
        np.empty(cap, dtype=np.int64),
        np.empty(cap, dtype=np.int64),
    )


def raise_body(status: int, rows: int, pos: int, data: bytes, header: FrameHeader) -> None:
    """Raise the :class:`BodyError` of a kernel status (offsets relative to `data`)."""
    data = bytes(data)
    ncols = len(header.columns)
    if status == K.ERR_EOF:
        raise BodyError(
            pos,
            f"the frame at step {header.step} ends after {rows} of its {header.count} "
            f"{header.kind.lower()} lines",
            truncated=True,
        )
    if status == K.ERR_FEW_COLUMNS:
        raise BodyError(pos, f"a data line has fewer than the {ncols} columns of the header")
    if status == K.ERR_MANY_COLUMNS:
        raise BodyError(pos, f"a data line has more than the {ncols} columns of the header")
    tok = _token(data, pos if status == K.ERR_BAD_NUMBER else _start_of_token(data, pos))
    if status == K.ERR_BAD_NUMBER and tok.startswith(b"ITEM:"):
        raise BodyError(
            pos,
            f"the frame at step {header.step} ends after {rows} of its {header.count} "
            f"{header.kind.lower()} lines and the next frame starts: the frame is cut short",
        )
    low = tok.lower().lstrip(b"+-")
    if low.startswith(b"nan") or low.startswith(b"inf"):
        raise BodyError(
            pos,
            f"value {tok.decode('ascii', 'replace')!r} is NaN or inf: the simulation "
            "diverged or the dump is damaged; collisio refuses non-finite values",
        )
    raise BodyError(pos, f"{tok.decode('ascii', 'replace')!r} is not a decimal number")


def _start_of_token(data: bytes, pos: int) -> int:
    while pos > 0 and data[pos - 1] not in b" \t\r\n":
        pos -= 1
    return pos
