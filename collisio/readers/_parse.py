"""Parse one frame's bytes into a column-major float64 table (the driver of the kernels)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collisio.readers import _kernels as K
from collisio.readers._header import FrameHeader

__all__ = ["BodyError", "ParsedTable", "parse_body"]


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
    """Numbers of a frame.

    Attributes
    ----------
    table : ndarray, shape (ncols, N), float64
        ``table[c]`` is column ``c`` of the header, in file row order.
    digits : ndarray, shape (ncols,), int64
        Largest count of significant digits printed in each column.
    n_fallback : int
        Tokens converted by the general (slow) path.
    """

    table: np.ndarray
    digits: np.ndarray
    n_fallback: int


def _token(data: bytes, pos: int) -> bytes:
    end = pos
    while end < len(data) and data[end] not in b" \t\r\n":
        end += 1
    return data[pos:end][:40]


def parse_body(data: bytes, header: FrameHeader) -> ParsedTable:
    """Parse the ``header.count`` data lines of a frame.

    Parameters
    ----------
    data : bytes
        The frame's bytes (from ``ITEM: TIMESTEP`` to the next frame).
    header : FrameHeader
        Its parsed header.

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
    buf = np.frombuffer(data, dtype=np.uint8)
    out = np.empty((ncols, nrows), dtype=np.float64)
    digits = np.zeros(ncols, dtype=np.int64)
    cap = nrows * ncols
    # np.empty does not touch the pages: only the fallbacks actually used cost memory.
    fb_start = np.empty(cap, dtype=np.int64)
    fb_end = np.empty(cap, dtype=np.int64)
    fb_flat = np.empty(cap, dtype=np.int64)
    status, rows, pos, nfb = K.parse_table(
        buf, header.body, nrows, ncols, out, digits, fb_start, fb_end, fb_flat
    )
    if status != K.OK:
        _raise(status, rows, pos, data, header)
    rest = data[pos:]
    if rest.strip():
        raise BodyError(
            pos,
            f"more data lines than {header.kind.lower()} count {nrows} of NUMBER OF "
            f"{header.kind} (line starts {rest.lstrip()[:40]!r})",
        )
    if nfb:
        flat = out.reshape(-1)
        for k in range(nfb):
            v = float(data[fb_start[k] : fb_end[k]])
            if not np.isfinite(v):
                raise BodyError(
                    int(fb_start[k]),
                    f"value {data[fb_start[k] : fb_end[k]].decode('ascii', 'replace')!r} "
                    "overflows binary64 (inf): the dump is damaged",
                )
            flat[fb_flat[k]] = v
    return ParsedTable(out, digits, int(nfb))


def _raise(status: int, rows: int, pos: int, data: bytes, header: FrameHeader) -> None:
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
