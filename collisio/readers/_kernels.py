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

import math

import numpy as np

from collisio.jit import njit

__all__ = [
    "eisel_lemire",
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


# ---------------------------------------------------------------- Eisel-Lemire
_EL_MIN_Q = -348
_EL_MAX_Q = 347


def _power_table() -> tuple[np.ndarray, np.ndarray]:
    """128-bit significands of 10**q, q in [-348, 347], truncated, top bit set.

    ``10**q = (hi * 2**64 + lo) * 2**(e - 127)`` with ``2**127 <= hi:lo < 2**128``;
    for q < 0 the value is ``floor(2**(127 + b) / 5**-q)`` with ``b`` the bit
    length of ``5**-q`` (the powers of two in 10**q only move the exponent).
    """
    hi = np.empty(_EL_MAX_Q - _EL_MIN_Q + 1, dtype=np.uint64)
    lo = np.empty_like(hi)
    for k, q in enumerate(range(_EL_MIN_Q, _EL_MAX_Q + 1)):
        if q >= 0:
            m = 5**q
            b = m.bit_length()
            m = m << (128 - b) if b <= 128 else m >> (b - 128)
        else:
            d = 5**-q
            m = (1 << (127 + d.bit_length())) // d
        assert 1 << 127 <= m < 1 << 128
        hi[k] = m >> 64
        lo[k] = m & ((1 << 64) - 1)
    return hi, lo


_EL_HI, _EL_LO = _power_table()


@njit(cache=True, nogil=True)
def _mul64(a, b):
    """Full 128-bit product of two uint64: (high, low) words."""
    m32 = np.uint64(0xFFFFFFFF)
    s32 = np.uint64(32)
    a0 = a & m32
    a1 = a >> s32
    b0 = b & m32
    b1 = b >> s32
    p00 = a0 * b0
    p01 = a0 * b1
    p10 = a1 * b0
    p11 = a1 * b1
    mid = (p00 >> s32) + (p01 & m32) + (p10 & m32)
    lo = (p00 & m32) | (mid << s32)
    hi = p11 + (p01 >> s32) + (p10 >> s32) + (mid >> s32)
    return hi, lo


@njit(cache=True, nogil=True)
def _clz64(x):
    n = 0
    if x <= np.uint64(0x00000000FFFFFFFF):
        n += 32
        x = x << np.uint64(32)
    if x <= np.uint64(0x0000FFFFFFFFFFFF):
        n += 16
        x = x << np.uint64(16)
    if x <= np.uint64(0x00FFFFFFFFFFFFFF):
        n += 8
        x = x << np.uint64(8)
    if x <= np.uint64(0x0FFFFFFFFFFFFFFF):
        n += 4
        x = x << np.uint64(4)
    if x <= np.uint64(0x3FFFFFFFFFFFFFFF):
        n += 2
        x = x << np.uint64(2)
    if x <= np.uint64(0x7FFFFFFFFFFFFFFF):
        n += 1
    return n


@njit(cache=True, nogil=True)
def eisel_lemire(mant, q):
    """Correctly rounded ``mant * 10**q`` (Eisel & Lemire 2021), or NaN when undecided.

    Parameters
    ----------
    mant : uint64
        Decimal significand, non-zero, exact (at most 19 digits).
    q : int
        Decimal exponent.

    Returns
    -------
    float
        The binary64 nearest to ``mant * 10**q`` (ties to even), or NaN when the
        128-bit approximation cannot decide the rounding, or the result would be
        subnormal, zero or infinite: the caller then uses a general algorithm.
    """
    if q < _EL_MIN_Q or q > _EL_MAX_Q:
        return np.nan
    one = np.uint64(1)
    low9 = np.uint64(0x1FF)
    clz = _clz64(mant)
    man = mant << np.uint64(clz)
    exp2 = ((217706 * q) >> 16) + 64 + 1023 - clz  # floor(q log2 10) + ...
    idx = q - _EL_MIN_Q
    x_hi, x_lo = _mul64(man, _EL_HI[idx])
    if (x_hi & low9) == low9 and x_lo + man < man:
        y_hi, y_lo = _mul64(man, _EL_LO[idx])
        m_hi = x_hi
        m_lo = x_lo + y_hi
        if m_lo < x_lo:
            m_hi += one
        if (m_hi & low9) == low9 and m_lo + one == np.uint64(0) and y_lo + man < man:
            return np.nan
        x_hi = m_hi
        x_lo = m_lo
    msb = x_hi >> np.uint64(63)
    ret = x_hi >> (msb + np.uint64(9))
    exp2 -= 1 - int(msb)
    if x_lo == np.uint64(0) and (x_hi & low9) == np.uint64(0) and (ret & np.uint64(3)) == one:
        return np.nan  # exactly half-way: ties need the exact value
    ret += ret & one
    ret = ret >> one
    if ret >> np.uint64(53) > np.uint64(0):
        ret = ret >> one
        exp2 += 1
    if exp2 <= 0 or exp2 >= 0x7FF:
        return np.nan  # subnormal, zero or infinite
    return math.ldexp(float(ret), exp2 - 1023 - 52)


@njit(cache=True, nogil=True)
def _digits(buf, p, mant):
    """Accumulate the decimal digits from `p` into `mant`, two per step (a shorter
    dependency chain of multiplications); return the end and the new `mant`."""
    ten = np.uint64(10)
    hundred = np.uint64(100)
    while True:
        a = np.int64(buf[p]) - 48
        if a < 0 or a > 9:
            return p, mant
        b = np.int64(buf[p + 1]) - 48  # safe: a digit is never the buffer's last byte
        if b < 0 or b > 9:
            return p + 1, mant * ten + np.uint64(a)
        mant = mant * hundred + np.uint64(a * 10 + b)
        p += 2


@njit(cache=True, nogil=True)
def _is_sep(ch):
    return ch == 32 or ch == 9 or ch == 13  # space, tab, CR


@njit(cache=True, nogil=True)
def _is_digit(ch):
    return ch >= 48 and ch <= 57


@njit(cache=True, nogil=True)
def parse_table(
    buf, start, row0, nrows, ncols, out, maxmant, fb_start, fb_end, fb_flat, nfb0, text
):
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
    out : ndarray, shape (ncols * nrows,), float64
        Output, column-major: ``out[c * nrows + r]`` is the number in column
        ``c`` of line ``r`` (so ``out.reshape(ncols, nrows)[c]`` is column
        ``c``, contiguous, with no transpose after parsing).  Entries listed in
        ``fb_flat`` are left at 0 and must be filled by the caller.
    maxmant : ndarray, shape (ncols,), uint64
        On return, the largest decimal significand (the printed digits as an
        integer, e.g. 554255 for ``0.000554255``) of each column among the
        tokens of at most 19 significant digits: its number of digits is the column's
        largest count of significant digits.  Must be zero on entry.
    fb_start, fb_end, fb_flat : ndarray, shape (>= nrows * ncols,), int64
        On return, the first ``n_fallback`` entries give, for every token the
        fast path cannot convert exactly, its byte span ``[start, end)`` in
        `buf` and its flat index into `out`, from entry `nfb0` on.
    nfb0 : int
        Fallback entries already used by earlier calls.
    text : ndarray, shape (ncols,), uint8
        1 for a column of text tokens (skipped: any run of non-separator
        bytes; its entries of `out` are set to 0), 0 for a column of numbers.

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
    still at most ``2**53``.  Other tokens of at most 19 significant digits
    go through :func:`eisel_lemire`; what it cannot decide (and tokens of
    more than 19 significant digits) goes to the caller's fallback.
    """
    n = buf.shape[0]
    p = start
    nfb = nfb0
    two53 = np.uint64(9007199254740992)
    for r in range(row0, nrows):
        if p >= n:
            return ERR_EOF, r, p, nfb
        k = r  # column-major: column c of line r is out[c * nrows + r]
        for c in range(ncols):
            ch = buf[p]
            while ch == 32 or ch == 9 or ch == 13:
                p += 1
                ch = buf[p]
            if ch == 10:
                return ERR_FEW_COLUMNS, r, p, nfb
            if text[c]:
                while not (ch == 32 or ch == 10 or ch == 9 or ch == 13):
                    p += 1
                    ch = buf[p]
                out[k] = 0.0
                k += nrows
                continue
            tok = p
            neg = ch == 45
            if neg or ch == 43:
                p += 1
            mant = np.uint64(0)
            q = 0
            d0 = p
            while buf[p] == 48:  # leading zeros: no significant digit yet
                p += 1
            s0 = p
            p, mant = _digits(buf, p, mant)
            nsig = p - s0  # significant digits (trailing zeros included)
            if buf[p] == 46:  # '.'
                p += 1
                if nsig == 0:  # "0.000123": zeros after the point are not significant
                    s0 = p
                    while buf[p] == 48:
                        p += 1
                    q -= p - s0
                s1 = p
                p, mant = _digits(buf, p, mant)
                q -= p - s1
                nsig += p - s1
                ndig = p - d0 - 1  # digit characters (without the point)
            else:
                ndig = p - d0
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
            if nsig <= 19:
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
                        v = eisel_lemire(mant, q)
                else:
                    v = eisel_lemire(mant, q)
            else:
                v = np.nan
            if v != v:
                fb_start[nfb] = tok
                fb_end[nfb] = p
                fb_flat[nfb] = k
                nfb += 1
                v = 0.0
            out[k] = -v if neg else v
            k += nrows
        ch = buf[p]
        while ch == 32 or ch == 9 or ch == 13:
            p += 1
            ch = buf[p]
        if ch != 10:
            return ERR_MANY_COLUMNS, r, p, nfb
        p += 1
    return OK, nrows, p, nfb


@njit(cache=True, nogil=True)
def id_permutation(ids, perm):  # pragma: no cover - compiled
    """The rows of `ids` in increasing id order (stable), into `perm`.

    Parameters
    ----------
    ids : ndarray, shape (N,), float64
        Integral ids (N >= 1).
    perm : ndarray, shape (N,), int64
        Output: ``ids[perm]`` increases.

    Returns
    -------
    int
        -1, or the row of an id that appears twice (`perm` is then incomplete).

    Notes
    -----
    Ids of a dump are dense integers, so when their span is at most 8 times
    their count they are ordered by direct addressing in O(N); otherwise by a
    stable argsort.
    """
    n = ids.shape[0]
    lo = ids[0]
    hi = ids[0]
    for i in range(1, n):  # (not ids.min(): its module would load with the cache)
        lo = min(lo, ids[i])
        hi = max(hi, ids[i])
    span = hi - lo
    if span <= 8.0 * n:
        m = int(span) + 1
        slot = np.full(m, -1, dtype=np.int64)
        for i in range(n):
            s = int(ids[i] - lo)
            if slot[s] >= 0:
                return i
            slot[s] = i
        j = 0
        for s in range(m):
            if slot[s] >= 0:
                perm[j] = slot[s]
                j += 1
    else:
        perm[:] = np.argsort(ids, kind="mergesort")
        for i in range(1, n):
            if ids[perm[i]] == ids[perm[i - 1]]:
                return perm[i]
    return -1


@njit(cache=True, nogil=True)
def sort_columns_by_id(values, nrows, ncols, id_col):
    """Order the lines of a column-major table by increasing id.

    Parameters
    ----------
    values : ndarray, shape (ncols * nrows,), float64
        Output of :func:`parse_table` (column-major).
    nrows, ncols : int
        Its shape.
    id_col : int
        Column that holds the (integral) ids.

    Returns
    -------
    table : ndarray, shape (ncols, nrows), float64
        ``table[c]`` is column ``c``, ordered by id: a view of `values` when
        the ids are already increasing, else a new array.
    has_duplicate : bool
        True when an id appears twice (`table` is then incomplete).
    duplicate : float
        The repeated id (meaningful when `has_duplicate`).

    Notes
    -----
    The order is :func:`id_permutation`'s; each column is then gathered through it.
    """
    table = values[: ncols * nrows].reshape((ncols, nrows))
    if nrows == 0:
        return table, False, 0.0
    ids = table[id_col]
    ordered = True
    for i in range(1, nrows):
        if ids[i] <= ids[i - 1]:
            ordered = False
            break
    if ordered:
        return table, False, 0.0
    perm = np.empty(nrows, dtype=np.int64)
    dup = id_permutation(ids, perm)
    if dup >= 0:
        return table, True, ids[dup]
    out = np.empty((ncols, nrows), dtype=np.float64)
    for c in range(ncols):
        src = table[c]
        dst = out[c]
        for i in range(nrows):
            dst[i] = src[perm[i]]
    return out, False, 0.0
