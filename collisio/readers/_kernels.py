"""numba kernels of the dump parser: bytes in, arrays out.

Each kernel takes arrays and returns arrays (or writes into arrays it is
given), holds no state, is compiled lazily on its first call
(``cache=True``) and releases the GIL (``nogil=True``) so that a thread pool
can parse several frames at once.  Their brute-force NumPy/Python twins live
in ``tests/readers/naive.py``.

Number parsing is exact: a token with at most 15 significant digits whose
decimal exponent ``q`` (value = digits * 10**q) satisfies ``|q| <= 22`` is
converted with one correctly rounded IEEE multiplication or division by an
exactly representable power of ten (Clinger 1990), which equals Python's
``float()`` of the token.  Every other token is *not* converted here: its
byte span and its place in the output are returned so that the caller
converts it with a correctly rounded general algorithm (``float``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "ERR_BAD_CHAR",
    "ERR_BAD_NUMBER",
    "ERR_EOF",
    "ERR_FEW_COLUMNS",
    "ERR_MANY_COLUMNS",
    "OK",
    "parse_table",
    "sort_columns_by_id",
]

OK = 0
ERR_EOF = 1  # the buffer ended before `nrows` rows were read
ERR_FEW_COLUMNS = 2  # a line ended before `ncols` tokens
ERR_MANY_COLUMNS = 3  # a line has more than `ncols` tokens
ERR_BAD_NUMBER = 4  # a token that is not a decimal number (includes nan, inf)
ERR_BAD_CHAR = 5  # a number followed by a character that is not a separator

_POW10 = np.array([10.0**k for k in range(23)], dtype=np.float64)  # all exact in binary64


@njit(cache=True, nogil=True)
def _is_sep(ch):
    return ch == 32 or ch == 9 or ch == 13  # space, tab, CR


@njit(cache=True, nogil=True)
def _is_digit(ch):
    return ch >= 48 and ch <= 57


@njit(cache=True, nogil=True)
def parse_table(buf, start, row0, nrows, ncols, out, maxmant, fb_start, fb_end, fb_flat, nfb0):
    """Parse ``nrows`` lines of ``ncols`` whitespace-separated decimal numbers.

    Parameters
    ----------
    buf : ndarray, shape (nbytes,), uint8
        Bytes of the text (e.g. ``np.frombuffer`` of one frame).  Its last byte
        must be a newline (it stops every scan, so the loops need no bounds
        checks); the caller guarantees it.
    start : int
        Offset in `buf` of the first byte of line `row0`.
    row0 : int
        First line to parse (lines ``0 .. row0 - 1`` were parsed by earlier
        calls on earlier buffers: a frame can be fed in pieces).
    nrows, ncols : int
        Lines (in total) and numbers per line expected.
    out : ndarray, shape (nrows * ncols,), float64
        Output, row-major: ``out[r * ncols + c]`` is the number in column ``c``
        of line ``r``.  Entries listed in ``fb_flat`` are left at 0 and must be
        filled by the caller.
    maxmant : ndarray, shape (ncols,), uint64
        On return, the largest decimal significand (the printed digits as an
        integer, e.g. 554255 for ``0.000554255``) of each column among the
        tokens of at most 19 digits (leading zeros included): its number of digits is the column's
        largest count of significant digits.  Must be zero on entry.
    fb_start, fb_end, fb_flat : ndarray, shape (>= nrows * ncols,), int64
        On return, the first ``n_fallback`` entries give, for every token the
        fast path cannot convert exactly, its byte span ``[start, end)`` in
        `buf` and its flat index into `out`, from entry `nfb0` on.
    nfb0 : int
        Fallback entries already used by earlier calls.

    Returns
    -------
    status : int
        ``OK`` or one of the ``ERR_*`` codes.
    rows : int
        Lines parsed so far (``row0`` included); on ``ERR_EOF`` the call can be
        resumed with ``row0=rows`` on the next bytes.
    pos : int
        On ``OK``, the offset after the last line; on ``ERR_EOF`` the end of
        the last complete line; else the offset of the error.
    n_fallback : int
        Fallback entries used in total.

    Notes
    -----
    A token ``digits * 10**q`` converts exactly with one IEEE operation when
    ``digits <= 2**53`` and ``|q| <= 22`` (both operands exact, one correctly
    rounded operation), or when ``22 < q`` and ``digits * 10**(q - 22)`` is
    still at most ``2**53``.  Leading zeros add nothing to ``digits``, so they
    are simply accumulated; a token of more than 19 digits (leading zeros
    included) could overflow and goes to the fallback.
    """
    n = buf.shape[0]
    p = start
    nfb = nfb0
    k = row0 * ncols
    two53 = np.uint64(9007199254740992)
    ten = np.uint64(10)
    for r in range(row0, nrows):
        if p >= n:
            return ERR_EOF, r, p, nfb
        for c in range(ncols):
            ch = buf[p]
            while ch == 32 or ch == 9 or ch == 13:
                p += 1
                ch = buf[p]
            if ch == 10:
                return ERR_FEW_COLUMNS, r, p, nfb
            tok = p
            neg = ch == 45
            if neg or ch == 43:
                p += 1
            mant = np.uint64(0)
            ndig = 0  # digits accumulated, leading zeros included
            q = 0
            d = np.int64(buf[p]) - 48
            while d >= 0 and d <= 9:
                mant = mant * ten + np.uint64(d)
                ndig += 1
                p += 1
                d = np.int64(buf[p]) - 48
            if d == -2:  # '.'
                p += 1
                d = np.int64(buf[p]) - 48
                while d >= 0 and d <= 9:
                    mant = mant * ten + np.uint64(d)
                    ndig += 1
                    q -= 1
                    p += 1
                    d = np.int64(buf[p]) - 48
            if ndig == 0:
                return ERR_BAD_NUMBER, r, tok, nfb
            ch = buf[p]
            if ch == 101 or ch == 69:  # 'e' / 'E'
                p += 1
                ch = buf[p]
                eneg = ch == 45
                if eneg or ch == 43:
                    p += 1
                    ch = buf[p]
                if ch < 48 or ch > 57:
                    return ERR_BAD_NUMBER, r, tok, nfb
                e = 0
                while ch >= 48 and ch <= 57:
                    if e < 100000:
                        e = e * 10 + (ch - 48)
                    p += 1
                    ch = buf[p]
                q += -e if eneg else e
            if not (ch == 32 or ch == 10 or ch == 9 or ch == 13):
                return ERR_BAD_CHAR, r, p, nfb
            if ndig <= 19:
                if mant > maxmant[c]:
                    maxmant[c] = mant
                if mant == 0:
                    v = 0.0
                elif mant <= two53 and q >= -22 and q <= 22:
                    v = float(mant)
                    if q >= 0:
                        v = v * _POW10[q]
                    else:
                        v = v / _POW10[-q]
                elif mant <= two53 and q > 22 and q <= 22 + 15:
                    m2 = mant * np.uint64(_POW10[q - 22])
                    if m2 <= two53 and m2 // np.uint64(_POW10[q - 22]) == mant:
                        v = float(m2) * _POW10[22]
                    else:
                        v = np.nan
                else:
                    v = np.nan
            else:
                v = np.nan
            if v != v:
                fb_start[nfb] = tok
                fb_end[nfb] = p
                fb_flat[nfb] = k
                nfb += 1
                v = 0.0
            out[k] = -v if neg else v
            k += 1
        ch = buf[p]
        while ch == 32 or ch == 9 or ch == 13:
            p += 1
            ch = buf[p]
        if ch != 10:
            return ERR_MANY_COLUMNS, r, p, nfb
        p += 1
    return OK, nrows, p, nfb


@njit(cache=True, nogil=True)
def sort_columns_by_id(rows, nrows, ncols, id_col):
    """Transpose a row-major table to column-major, rows ordered by increasing id.

    Parameters
    ----------
    rows : ndarray, shape (nrows * ncols,), float64
        Output of :func:`parse_table`.
    nrows, ncols : int
        Its shape.
    id_col : int
        Column that holds the (integral) ids.

    Returns
    -------
    table : ndarray, shape (ncols, nrows), float64
        ``table[c]`` is column ``c``, ordered by id.
    has_duplicate : bool
        True when an id appears twice (`table` is then incomplete).
    duplicate : float
        The repeated id (meaningful when `has_duplicate`).

    Notes
    -----
    Ids of a dump are dense integers, so when their span is at most 8 times
    their count they are ordered by direct addressing in O(N); otherwise by a
    stable argsort.
    """
    table = np.empty((ncols, nrows), dtype=np.float64)
    if nrows == 0:
        return table, False, 0.0
    lo = rows[id_col]
    hi = rows[id_col]
    ordered = True
    prev = rows[id_col]
    for i in range(1, nrows):
        v = rows[i * ncols + id_col]
        if v <= prev:
            ordered = False
        prev = v
        if v < lo:
            lo = v
        if v > hi:
            hi = v
    if ordered:
        for i in range(nrows):
            for c in range(ncols):
                table[c, i] = rows[i * ncols + c]
        return table, False, 0.0
    span = hi - lo
    perm = np.empty(nrows, dtype=np.int64)
    if span <= 8.0 * nrows:
        m = int(span) + 1
        slot = np.full(m, -1, dtype=np.int64)
        for i in range(nrows):
            s = int(rows[i * ncols + id_col] - lo)
            if slot[s] >= 0:
                return table, True, rows[i * ncols + id_col]
            slot[s] = i
        j = 0
        for s in range(m):
            if slot[s] >= 0:
                perm[j] = slot[s]
                j += 1
    else:
        ids = np.empty(nrows, dtype=np.float64)
        for i in range(nrows):
            ids[i] = rows[i * ncols + id_col]
        perm[:] = np.argsort(ids, kind="mergesort")
        for i in range(1, nrows):
            if ids[perm[i]] == ids[perm[i - 1]]:
                return table, True, ids[perm[i]]
    for i in range(nrows):
        base = perm[i] * ncols
        for c in range(ncols):
            table[c, i] = rows[base + c]
    return table, False, 0.0
