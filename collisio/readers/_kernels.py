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
def parse_table(buf, start, nrows, ncols, out, maxdig, fb_start, fb_end, fb_flat):
    """Parse ``nrows`` lines of ``ncols`` whitespace-separated decimal numbers.

    Parameters
    ----------
    buf : ndarray, shape (nbytes,), uint8
        Bytes of the text (e.g. ``np.frombuffer`` of one frame).
    start : int
        Offset in `buf` of the first byte of the first line.
    nrows, ncols : int
        Lines and numbers per line expected.
    out : ndarray, shape (ncols, nrows), float64
        Output, column-major: ``out[c, r]`` is the number in column ``c`` of
        line ``r``.  Entries listed in ``fb_flat`` are left at 0 and must be
        filled by the caller.
    maxdig : ndarray, shape (ncols,), int64
        On return, the largest count of significant digits of any token of
        each column (``%g`` gives 6).  Must be zero on entry.
    fb_start, fb_end, fb_flat : ndarray, shape (>= nrows * ncols,), int64
        On return, the first ``n_fallback`` entries give, for every token the
        fast path cannot convert exactly, its byte span ``[start, end)`` in
        `buf` and its flat index ``c * nrows + r`` into `out`.

    Returns
    -------
    status : int
        ``OK`` or one of the ``ERR_*`` codes.
    rows : int
        Complete lines parsed.
    pos : int
        On ``OK``, the offset after the last line; else the offset of the error.
    n_fallback : int
        Number of tokens left for the caller.
    """
    n = buf.shape[0]
    p = start
    nfb = 0
    for r in range(nrows):
        for c in range(ncols):
            while p < n and _is_sep(buf[p]):
                p += 1
            if p >= n:
                return ERR_EOF, r, p, nfb
            if buf[p] == 10:
                return ERR_FEW_COLUMNS, r, p, nfb
            tok = p
            neg = False
            if buf[p] == 45:
                neg = True
                p += 1
            elif buf[p] == 43:
                p += 1
            mant = np.uint64(0)
            nd = 0  # significant digits seen
            q = 0  # decimal exponent of the kept digits
            seen = False
            while p < n and _is_digit(buf[p]):
                d = buf[p] - 48
                seen = True
                if nd == 0 and d == 0:
                    pass  # leading zero
                elif nd < 19:
                    mant = mant * np.uint64(10) + np.uint64(d)
                    nd += 1
                else:
                    nd += 1
                    q += 1
                p += 1
            if p < n and buf[p] == 46:  # '.'
                p += 1
                while p < n and _is_digit(buf[p]):
                    d = buf[p] - 48
                    seen = True
                    if nd == 0 and d == 0:
                        q -= 1
                    elif nd < 19:
                        mant = mant * np.uint64(10) + np.uint64(d)
                        nd += 1
                        q -= 1
                    else:
                        nd += 1
                    p += 1
            if not seen:
                return ERR_BAD_NUMBER, r, tok, nfb
            if p < n and (buf[p] == 101 or buf[p] == 69):  # 'e' / 'E'
                p += 1
                eneg = False
                if p < n and buf[p] == 45:
                    eneg = True
                    p += 1
                elif p < n and buf[p] == 43:
                    p += 1
                if p >= n or not _is_digit(buf[p]):
                    return ERR_BAD_NUMBER, r, tok, nfb
                e = 0
                while p < n and _is_digit(buf[p]):
                    if e < 100000:
                        e = e * 10 + (buf[p] - 48)
                    p += 1
                q += -e if eneg else e
            if p < n and not (_is_sep(buf[p]) or buf[p] == 10):
                return ERR_BAD_CHAR, r, p, nfb
            if nd > maxdig[c]:
                maxdig[c] = nd
            if nd == 0:
                v = 0.0
            elif nd <= 15 and -22 <= q <= 22:
                v = float(mant)
                if q >= 0:
                    v = v * _POW10[q]
                else:
                    v = v / _POW10[-q]
            elif nd <= 15 and 22 < q <= 22 + 15 - nd:
                # mant * 10**(q - 22) is an integer below 1e15, exact in binary64
                v = float(mant) * _POW10[q - 22]
                v = v * _POW10[22]
            else:
                fb_start[nfb] = tok
                fb_end[nfb] = p
                fb_flat[nfb] = c * nrows + r
                nfb += 1
                v = 0.0
            out[c, r] = -v if neg else v
        while p < n and _is_sep(buf[p]):
            p += 1
        if p < n:
            if buf[p] != 10:
                return ERR_MANY_COLUMNS, r, p, nfb
            p += 1
    return OK, nrows, p, nfb


@njit(cache=True, nogil=True)
def sort_columns_by_id(table, id_row):
    """Reorder the columns of a column-major table by increasing id.

    Parameters
    ----------
    table : ndarray, shape (ncols, nrows), float64
        Output of :func:`parse_table`.
    id_row : int
        Row of `table` that holds the ids.

    Returns
    -------
    sorted_table : ndarray, shape (ncols, nrows), float64
        `table` itself when the ids were already increasing, else a sorted copy.
    duplicate : int
        Position (in sorted order) of the first repeated id, or -1.
    """
    ids = table[id_row]
    n = ids.shape[0]
    ordered = True
    for i in range(1, n):
        if ids[i] <= ids[i - 1]:
            ordered = False
            break
    if ordered:
        return table, -1
    perm = np.argsort(ids, kind="mergesort")
    out = np.empty_like(table)
    for c in range(table.shape[0]):
        src = table[c]
        dst = out[c]
        for i in range(n):
            dst[i] = src[perm[i]]
    sid = out[id_row]
    for i in range(1, n):
        if sid[i] == sid[i - 1]:
            return out, i
    return out, -1
