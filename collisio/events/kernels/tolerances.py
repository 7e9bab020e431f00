"""Rounding bounds of printed positions: the hysteresis half-width of each pair."""

from __future__ import annotations

import math

import numpy as np

from collisio.jit import njit

__all__ = ["near_tolerance", "pair_tolerance_kernel"]


@njit(cache=True, nogil=True)
def _quantum(v, digits, pow10):  # pragma: no cover - compiled
    """``10**(floor(log10|v|) - digits + 1)`` by table look-up (``pow10[k] = 10**(k - 330)``)."""
    a = abs(v)
    if a == 0.0 or not np.isfinite(a):
        return 0.0
    e2 = math.frexp(a)[1]  # a = m 2**e2, 0.5 <= m < 1
    e = int(np.floor((e2 - 1) * 0.30102999566398120)) + 330
    e = min(max(e, 1), pow10.shape[0] - 2)
    while e + 1 < pow10.shape[0] and a >= pow10[e + 1]:
        e += 1
    while e > 0 and a < pow10[e]:
        e -= 1
    k = e - (digits - 1)
    return pow10[k] if k >= 0 else 0.0


@njit(cache=True, nogil=True)
def _tolerance_loop(pos, ii, jj, digits, pow10, q, out):  # pragma: no cover - compiled
    for p in range(ii.shape[0]):
        i = ii[p]
        j = jj[p]
        if q[i, 0] < 0.0:
            for a in range(3):
                q[i, a] = _quantum(pos[i, a], digits, pow10)
        if q[j, 0] < 0.0:
            for a in range(3):
                q[j, a] = _quantum(pos[j, a], digits, pow10)
        h0 = 0.5 * (q[i, 0] + q[j, 0])
        h1 = 0.5 * (q[i, 1] + q[j, 1])
        h2 = 0.5 * (q[i, 2] + q[j, 2])
        out[p] = np.sqrt(h0 * h0 + h1 * h1 + h2 * h2)


_POW10 = 10.0 ** (np.arange(639) - 330.0)  # 1e-330 (0 after underflow) .. 1e308


@njit(cache=True, nogil=True)
def _near_tolerance_kernel(pos, ii, jj, ov, margin, width, digits, pow10,
                           out):  # pragma: no cover - compiled
    for p in range(ii.shape[0]):
        if abs(ov[p]) <= margin:
            i = ii[p]
            j = jj[p]
            h0 = 0.5 * (_quantum(pos[i, 0], digits, pow10) + _quantum(pos[j, 0], digits, pow10))
            h1 = 0.5 * (_quantum(pos[i, 1], digits, pow10) + _quantum(pos[j, 1], digits, pow10))
            h2 = 0.5 * (_quantum(pos[i, 2], digits, pow10) + _quantum(pos[j, 2], digits, pow10))
            out[p] = width * np.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        else:
            out[p] = 0.0


def near_tolerance(pos: np.ndarray, ii: np.ndarray, jj: np.ndarray, overlap: np.ndarray,
                   margin: float, width: float, digits: int,
                   out: np.ndarray | None = None) -> np.ndarray:
    """Hysteresis half-width of each pair: ``width * tol`` within the margin, else 0.

    The compiled form of ``tol = zeros; near = |overlap| <= margin;
    tol[near] = width * pair_tolerance(pos, ii[near], jj[near], digits)``
    (bit for bit): a pair farther than ``margin`` from contact is decided by
    its overlap alone, so only the pairs within it need their rounding bound.

    Parameters
    ----------
    pos : ndarray, shape (N, 3), float64
        Printed positions, m.
    ii, jj : ndarray, shape (M,), int64
        Row indices of the pairs.
    overlap : ndarray, shape (M,), float64
        Their overlaps, m.
    margin : float
        Search margin, m.
    width : float
        Hysteresis half-width in rounding bounds.
    digits : int
        Significant digits of the positions.
    out : ndarray, shape (>= M,), float64, optional
        Buffer for the result (its first M entries are used and returned).

    Returns
    -------
    ndarray, shape (M,), float64
        Half-widths, m.
    """
    m = ii.shape[0]
    res = np.empty(m) if out is None or out.shape[0] < m else out[:m]
    _near_tolerance_kernel(np.ascontiguousarray(pos, dtype=np.float64),
                           np.ascontiguousarray(ii, dtype=np.int64),
                           np.ascontiguousarray(jj, dtype=np.int64),
                           np.ascontiguousarray(overlap, dtype=np.float64), float(margin),
                           float(width), int(digits), _POW10, res)
    return res


def pair_tolerance_kernel(pos: np.ndarray, ii: np.ndarray, jj: np.ndarray,
                          digits: int) -> np.ndarray:
    """Rounding bound of each pair's distance; see :func:`collisio.events.precision.pair_tolerance`.

    Quanta are computed once per particle that appears in a pair (numba).
    """
    q = np.full((pos.shape[0], 3), -1.0)
    out = np.empty(ii.shape[0])
    _tolerance_loop(pos, ii, jj, int(digits), _POW10, q, out)
    return out
