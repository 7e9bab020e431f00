"""Kinematic ``%g`` correction kernels (:mod:`collisio.events.precision`).

Arrays in, arrays out; brute-force NumPy twins live in ``tests/events/precision_twins.py``.

* :func:`kinematic_bounds` keeps, for every particle and axis, an interval that
  certainly holds its true coordinate: the printed value +- half a rounding
  quantum, intersected with the previous frame's interval carried forward by
  the exact velocity-Verlet step ``dt v + dt**2 f / (2 m)`` of the dumped
  velocities and forces.  The interval's midpoint is the position used for the
  contacts, its half-width the rounding bound left.
* :func:`kinematic_tolerance` turns the half-widths into each pair's bound of
  the overlap error, and decides the pairs the bound leaves open by the most
  probable state when the motion agrees (threshold 0), by the bound otherwise.
* :func:`begin_backdate` gives each begin the step at which its gap most
  probably closed: the estimated separation carried one step back by the
  dumped motion tells whether the pair already overlapped there.

The extractor runs the last two, with the pair keys and the merge with the open
contacts, as one pass: :func:`~collisio.events.kernels.kinmerge.kinematic_update_contacts`,
which shares their per-pair formulas (``_pair_threshold``, ``_backdate_one``).
"""

from __future__ import annotations

import functools

import numpy as np

from collisio.events.kernels.sorted_search import search_left
from collisio.events.kernels.tolerances import _POW10, _quantum
from collisio.jit import njit

__all__ = ["A", "HI", "LO", "STATE_COLUMNS", "V", "begin_backdate", "kinematic_bounds",
           "kinematic_tolerance"]

#: Relative widening of half a rounding quantum: the printed decimal parsed to
#: the nearest double is off by at most 1 ulp (~1e-16 relative).
_HALF = 0.5 * (1.0 + 1e-9)

def _decade_table(pow10: np.ndarray) -> np.ndarray:
    """``k0[eb]``: largest ``k`` with ``10**k <= 2**(eb - 1023)``, by ``pow10`` (index k + 330).

    A double with biased exponent ``eb`` lies in ``[2**e2, 2**(e2 + 1))``, whose
    decimal exponent is ``k0`` or ``k0 + 1``: one comparison decides.
    """
    eb = np.arange(2048)
    low = np.ldexp(1.0, np.clip(eb, 1, 2046) - 1023)  # 2**e2
    k = np.floor((np.clip(eb, 1, 2046) - 1023) * 0.30102999566398120).astype(np.int64)
    for _ in range(2):  # the product's rounding is off by one at most
        k = np.where(pow10[np.minimum(k + 331, pow10.shape[0] - 1)] <= low, k + 1, k)
        k = np.where(pow10[np.maximum(k + 330, 0)] > low, k - 1, k)
    k[0] = k[2047] = 0
    return k


_DECADE = _decade_table(_POW10)


@functools.lru_cache(maxsize=32)
def _quantum_table(digits: int) -> np.ndarray:
    """Rounding quantum at ``digits`` significant digits by the exponent bits of a double.

    Row ``eb`` (the biased exponent, 1..2046; rows 0 and 2047 unused) holds the
    decade threshold ``t = 10**(k0 + 1)`` of the doubles ``[2**e2, 2**(e2 + 1))`` and
    their quantum below and at or above it: ``quantum(v) = row[1] if |v| < row[0]
    else row[2]``, equal to :func:`~collisio.events.kernels.tolerances._quantum` for
    every normal double (the same ``pow10`` entries, chosen by the same comparison).
    Read-only, shape (2048, 3), float64.
    """
    k = _DECADE + 331  # index in _POW10 of 10**(k0 + 1)
    last = _POW10.shape[0] - 1

    def q(kk: np.ndarray) -> np.ndarray:
        kk = kk - (int(digits) - 1)
        return np.where(kk >= 0, _POW10[np.clip(kk, 0, last)], 0.0)

    t = np.empty((2048, 3))
    t[:, 0] = _POW10[np.clip(k, 0, last)]
    t[:, 1] = q(k - 1)
    t[:, 2] = q(k)
    t.flags.writeable = False
    return t


#: Columns of a kinematic state row (shape (N, 12)): the interval's lower and upper
#: bounds (m), the velocity (m/s) and the acceleration ``f / m`` (m/s^2, NaN: unknown).
LO, HI, V, A = 0, 3, 6, 9
STATE_COLUMNS = 12


@njit(cache=True, nogil=True)
def _bounds_kernel(prev_ids, prev, ids, pos, bits, vx, vy, vz, fx, fy, fz, mass, dt, carry,
                   digits, pow10, qt, st, est, half):  # pragma: no cover - compiled
    """Fill the state ``st`` (N, 12), ``est`` and ``half`` (N, 3).

    Returns the number of particles carried and the largest half-width (m).
    """
    n = ids.shape[0]
    m = prev_ids.shape[0]
    forces = fx.shape[0] == n and mass.shape[0] == n
    rel = 10.0 ** (1 - digits)  # bound of the relative rounding error of v and a
    k = 0
    carried = 0
    hmax = 0.0
    for r in range(n):
        st[r, V] = vx[r]
        st[r, V + 1] = vy[r]
        st[r, V + 2] = vz[r]
        if forces:
            inv = 1.0 / mass[r]
            st[r, A] = fx[r] * inv
            st[r, A + 1] = fy[r] * inv
            st[r, A + 2] = fz[r] * inv
        else:
            st[r, A] = st[r, A + 1] = st[r, A + 2] = np.nan
        lo0 = lo1 = lo2 = hi0 = hi1 = hi2 = 0.0
        for ax in range(3):
            x = pos[r, ax]
            # the quantum by the exponent bits (_quantum_table; written out here: as an
            # inline function it ran 2x slower); zero, subnormal, inf, nan: _quantum
            eb = (bits[r, ax] >> 52) & 0x7FF
            if eb == 0 or eb == 0x7FF:
                h = _HALF * _quantum(x, digits, pow10)
            else:
                h = _HALF * (qt[eb, 1] if abs(x) < qt[eb, 0] else qt[eb, 2])
            if ax == 0:
                lo0, hi0 = x - h, x + h
            elif ax == 1:
                lo1, hi1 = x - h, x + h
            else:
                lo2, hi2 = x - h, x + h
        if carry:
            idr = ids[r]
            while k < m and prev_ids[k] < idr:
                k += 1
            if k < m and prev_ids[k] == idr:
                ok = True
                c0 = c1 = c2 = d0 = d1 = d2 = 0.0
                for ax in range(3):
                    pv = prev[k, V + ax]
                    pa = prev[k, A + ax]
                    if np.isfinite(pa):  # exact velocity-Verlet drift
                        inc = dt * pv + 0.5 * dt * dt * pa
                        slack = rel * (abs(dt * pv) + abs(0.5 * dt * dt * pa))
                    else:  # no forces: trapezoid, its error bounded by the velocity change
                        vr = st[r, V + ax]
                        inc = 0.5 * dt * (pv + vr)
                        slack = rel * 0.5 * dt * (abs(pv) + abs(vr)) + 0.5 * dt * abs(vr - pv)
                    if not np.isfinite(inc):
                        ok = False
                        break
                    slack += 4e-16 * abs(pos[r, ax])
                    plo = prev[k, LO + ax] + inc - slack
                    phi = prev[k, HI + ax] + inc + slack
                    if ax == 0:
                        c0, d0 = max(lo0, plo), min(hi0, phi)
                        ok = c0 <= d0
                    elif ax == 1:
                        c1, d1 = max(lo1, plo), min(hi1, phi)
                        ok = c1 <= d1
                    else:
                        c2, d2 = max(lo2, plo), min(hi2, phi)
                        ok = c2 <= d2
                    if not ok:  # the motion does not fit the dump (moved by hand, wrapped)
                        break
                if ok:
                    lo0, lo1, lo2, hi0, hi1, hi2 = c0, c1, c2, d0, d1, d2
                    carried += 1
        st[r, LO] = lo0
        st[r, LO + 1] = lo1
        st[r, LO + 2] = lo2
        st[r, HI] = hi0
        st[r, HI + 1] = hi1
        st[r, HI + 2] = hi2
        est[r, 0] = 0.5 * (lo0 + hi0)
        est[r, 1] = 0.5 * (lo1 + hi1)
        est[r, 2] = 0.5 * (lo2 + hi2)
        half[r, 0] = 0.5 * (hi0 - lo0)
        half[r, 1] = 0.5 * (hi1 - lo1)
        half[r, 2] = 0.5 * (hi2 - lo2)
        hmax = max(hmax, half[r, 0], half[r, 1], half[r, 2])
    return carried, hmax


def kinematic_bounds(prev_ids: np.ndarray, prev_state: np.ndarray, ids: np.ndarray,
                     positions: np.ndarray, velocities, forces, mass: np.ndarray | None,
                     dt: float, carry: bool, digits: int, out=None):
    """Interval of each true coordinate from the printed ones and the motion.

    Parameters
    ----------
    prev_ids : ndarray, shape (M,), int64
        Ids of the previous frame, strictly increasing.
    prev_state : ndarray, shape (M, 12), float64
        Its state rows: columns :data:`LO`, :data:`HI` (interval, m), :data:`V`
        (velocity, m/s; NaN restarts the particle) and :data:`A` (acceleration
        ``f / m``, m/s^2; NaN: the trapezoid rule of the two frames' velocities is
        used, with its error bound), three each.
    ids : ndarray, shape (N,), int64
        Ids of this frame, strictly increasing.
    positions : ndarray, shape (N, 3), float64
        Printed positions, m.
    velocities : tuple of 3 ndarray, shape (N,), float64
        ``(vx, vy, vz)``, m/s.
    forces : tuple of 3 ndarray, shape (N,), float64, or None
        ``(fx, fy, fz)``, N (None: unknown).
    mass : ndarray, shape (N,), float64, or None
        Masses, kg (None: unknown).
    dt : float
        Time from the previous frame, s (one integration step).
    carry : bool
        False: no previous frame to carry from (first frame, gap, interval of more
        than one step); every interval is the printed value +- half a quantum.
    digits : int
        Significant digits of the printed positions.
    out : tuple of 3 ndarray, optional
        Buffers ``(state, est, half)`` of shapes ``(>= N, 12)``, ``(>= N, 3)``,
        ``(>= N, 3)`` (fresh arrays cost page faults on large frames); the results
        are their first N rows.  ``state`` must not be ``prev_state``'s buffer.

    Returns
    -------
    state : ndarray, shape (N, 12), float64
        This frame's state rows (the next frame's ``prev_state``).
    est, half : ndarray, shape (N, 3), float64
        Midpoint (the estimated position) and half-width of each interval, m.
    carried : int
        Particles whose interval was narrowed by the previous frame's.
    hmax : float
        Largest half-width, m (0 for no particles).
    """
    f64 = np.ascontiguousarray
    d = np.float64
    pos = f64(positions, dtype=d)
    n = pos.shape[0]
    if out is not None and out[0].shape[0] >= n and out[1].shape[0] >= n \
            and out[2].shape[0] >= n:
        st, est, half = out[0][:n], out[1][:n], out[2][:n]
    else:
        st = np.empty((n, STATE_COLUMNS))
        est = np.empty((n, 3))
        half = np.empty((n, 3))
    vx, vy, vz = velocities
    if forces is None or mass is None:
        fx = fy = fz = m = _NONE
    else:
        fx, fy, fz = forces
        fx, fy, fz, m = f64(fx, dtype=d), f64(fy, dtype=d), f64(fz, dtype=d), f64(mass, dtype=d)
    carried, hmax = _bounds_kernel(
        f64(prev_ids, dtype=np.int64), f64(prev_state, dtype=d).reshape(-1, STATE_COLUMNS),
        f64(ids, dtype=np.int64), pos, pos.view(np.int64), f64(vx, dtype=d), f64(vy, dtype=d),
        f64(vz, dtype=d), fx, fy, fz, m, float(dt), bool(carry), int(digits), _POW10,
        _quantum_table(int(digits)), st, est, half)
    return st, est, half, int(carried), float(hmax)


_NONE = np.empty(0)


@njit(cache=True, nogil=True, inline="always")
def _pair_threshold(h0, h1, h2, est, st, length, periodic, i, j, was_open,
                    width):  # pragma: no cover - compiled
    """Threshold of the pair of rows ``(i, j)`` within the margin (:func:`kinematic_tolerance`);
    ``h0, h1, h2``: the sums of the pair's half-widths per axis, m."""
    # approach speed (v_i - v_j) . (x_j - x_i), up to the positive |x_j - x_i|
    vn = 0.0
    for ax in range(3):
        d = est[j, ax] - est[i, ax]
        if periodic[ax]:
            d -= length[ax] * np.floor(d / length[ax] + 0.5)
        vn += (st[i, V + ax] - st[j, V + ax]) * d
    # undecided pairs (|ov| <= bound) follow the sign of the overlap when the motion
    # agrees (approaching: begin at ov > 0; receding: end at ov <= 0), else keep
    # their state (hysteresis: begin at ov > bound, end at ov <= -bound)
    if (was_open and vn > 0.0) or (not was_open and vn < 0.0) or vn == 0.0 \
            or not np.isfinite(vn):
        return width * np.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
    return 0.0


@njit(cache=True, nogil=True, inline="always")
def _state_half_sum(st, i, j, ax):  # pragma: no cover - compiled
    """``half[i, ax] + half[j, ax]`` from the state rows, as :func:`_bounds_kernel` forms
    ``half`` (``(HI - LO) / 2``), m."""
    return 0.5 * (st[i, HI + ax] - st[i, LO + ax]) + 0.5 * (st[j, HI + ax] - st[j, LO + ax])


@njit(cache=True, nogil=True)
def _kin_tol_kernel(half, est, st, lo, length, periodic, ii, jj, keys, ov, open_keys, margin,
                    width, out):  # pragma: no cover - compiled
    n = open_keys.shape[0]
    for p in range(ii.shape[0]):
        if abs(ov[p]) > margin:
            out[p] = 0.0
            continue
        kp = keys[p]  # few pairs are within the margin: a binary search each
        a = search_left(open_keys, kp)
        was_open = a < n and open_keys[a] == kp
        i = ii[p]
        j = jj[p]
        out[p] = _pair_threshold(half[i, 0] + half[j, 0], half[i, 1] + half[j, 1],
                                 half[i, 2] + half[j, 2], est, st, length, periodic, i, j,
                                 was_open, width)


def kinematic_tolerance(half: np.ndarray, est: np.ndarray, state: np.ndarray,
                        box: np.ndarray, periodic, ii: np.ndarray, jj: np.ndarray,
                        keys: np.ndarray, overlap: np.ndarray, open_keys: np.ndarray,
                        margin: float, width: float, out: np.ndarray | None = None) -> np.ndarray:
    """Threshold of each pair for :func:`~collisio.events.kernels.update_contacts`.

    The pair's bound of the overlap error is ``B = width * sqrt(sum_a (half[i, a] +
    half[j, a])**2)``.  A pair farther than ``margin`` from contact is decided by
    its sign (0).  Within it, a pair is decided by the most probable state, the
    sign of the estimated overlap, when its motion agrees with the change (a new
    pair approaching may begin at ``overlap > 0``, an open pair receding ends at
    ``overlap <= 0``): threshold 0.  Otherwise (a new pair receding or at rest, an
    open pair approaching or at rest) only a certain change counts: threshold
    ``B`` (begin above ``+B``, end at or below ``-B``).

    Parameters
    ----------
    half : ndarray, shape (N, 3), float64
        Half-widths of the coordinate intervals, m.
    est : ndarray, shape (N, 3), float64
        Estimated positions, m.
    state : ndarray, shape (N, 12), float64
        State rows of :func:`kinematic_bounds` (the velocities, m/s; NaN: the pair
        keeps its state within ``B``).
    box : ndarray, shape (3, 2)
        Box bounds, m.
    periodic : sequence of 3 bool
        Periodic axes.
    ii, jj : ndarray, shape (M,), int64
        Row indices of the pairs.
    keys : ndarray, shape (M,), int64
        Their keys, strictly increasing.
    overlap : ndarray, shape (M,), float64
        Overlaps from the estimated positions, m.
    open_keys : ndarray, shape (K,), int64
        Keys of the contacts open after the previous frame, strictly increasing.
    margin : float
        Search margin, m (at least the largest ``B``).
    width : float
        Half-width in bounds.
    out : ndarray, shape (>= M,), optional
        Buffer for the result.

    Returns
    -------
    ndarray, shape (M,), float64
        Thresholds, m.
    """
    m = ii.shape[0]
    res = np.empty(m) if out is None or out.shape[0] < m else out[:m]
    b = np.asarray(box, dtype=np.float64)
    lo = np.ascontiguousarray(b[:, 0])
    _kin_tol_kernel(np.ascontiguousarray(half, dtype=np.float64),
                    np.ascontiguousarray(est, dtype=np.float64),
                    np.ascontiguousarray(state, dtype=np.float64).reshape(-1, STATE_COLUMNS),
                    lo, np.ascontiguousarray(b[:, 1]) - lo,
                    np.ascontiguousarray(np.asarray(periodic, dtype=np.bool_)),
                    np.ascontiguousarray(ii, dtype=np.int64),
                    np.ascontiguousarray(jj, dtype=np.int64),
                    np.ascontiguousarray(keys, dtype=np.int64),
                    np.ascontiguousarray(overlap, dtype=np.float64),
                    np.ascontiguousarray(open_keys, dtype=np.int64), float(margin),
                    float(width), res)
    return res


@njit(cache=True, nogil=True, inline="always")
def _backdate_one(est, radius, ids, i, j, key, prev_ids, prev, st, length, periodic, dt,
                  ended_prev):  # pragma: no cover - compiled
    """1 when the begin of the pair of rows ``(i, j)`` moves one step back; see
    :func:`begin_backdate`."""
    m = prev_ids.shape[0]
    ne = ended_prev.shape[0]
    pi = search_left(prev_ids, ids[i])
    pj = search_left(prev_ids, ids[j])
    if pi >= m or pj >= m or prev_ids[pi] != ids[i] or prev_ids[pj] != ids[j]:
        return 0  # a particle was not dumped at the previous frame
    e = search_left(ended_prev, key)
    if e < ne and ended_prev[e] == key:
        return 0  # its previous contact ended there: the pair was apart
    d2 = 0.0
    ok = True
    for ax in range(3):
        dx = est[j, ax] - est[i, ax]
        if periodic[ax]:
            dx -= length[ax] * np.floor(dx / length[ax] + 0.5)
        # the step back: x(t - dt) = x(t) - dt v(t - dt) - dt**2 a(t - dt) / 2
        ai = prev[pi, A + ax]
        aj = prev[pj, A + ax]
        if np.isfinite(ai) and np.isfinite(aj):
            dv = prev[pj, V + ax] - prev[pi, V + ax]
            dx -= dt * dv + 0.5 * dt * dt * (aj - ai)
        else:
            dx -= 0.5 * dt * ((prev[pj, V + ax] + st[j, V + ax])
                              - (prev[pi, V + ax] + st[i, V + ax]))
        if not np.isfinite(dx):
            ok = False
        d2 += dx * dx
    if ok and radius[i] + radius[j] - np.sqrt(d2) > 0.0:
        return 1
    return 0


@njit(cache=True, nogil=True)
def _backdate_kernel(est, radius, ids, ci, cj, keys, prev_ids, prev, st, lo, length,
                     periodic, dt, ended_prev, out):  # pragma: no cover - compiled
    for t in range(ci.shape[0]):
        out[t] = _backdate_one(est, radius, ids, ci[t], cj[t], keys[t], prev_ids, prev, st,
                               length, periodic, dt, ended_prev)


def begin_backdate(est: np.ndarray, radius: np.ndarray, ids: np.ndarray, i: np.ndarray,
                   j: np.ndarray, keys: np.ndarray, prev_ids: np.ndarray,
                   prev_state: np.ndarray, state: np.ndarray, box: np.ndarray, periodic,
                   dt: float, ended_prev: np.ndarray) -> np.ndarray:
    """Whether each begin most probably began one step earlier.

    The pair's separation is carried one step back by the previous frame's
    velocity-Verlet step (the trapezoid of the two frames' velocities without
    accelerations); when the overlap there is positive, the gap had most
    probably closed already, and the begin moves to the previous frame.  Not for
    a pair with a particle absent from the previous frame, nor for one whose
    previous contact ended at the previous frame (it was apart there).

    Parameters
    ----------
    est : ndarray, shape (N, 3), float64
        Estimated positions of this frame, m.
    radius : ndarray, shape (N,), float64
        Radii, m.
    ids : ndarray, shape (N,), int64
        Ids of this frame.
    i, j : ndarray, shape (B,), int64
        Rows of the begins' particles.
    keys : ndarray, shape (B,), int64
        Their pair keys.
    prev_ids : ndarray, shape (M,), int64
        Ids of the previous frame (one step earlier), strictly increasing.
    prev_state : ndarray, shape (M, 12), float64
        Its state rows (:func:`kinematic_bounds`: velocities and accelerations).
    state : ndarray, shape (N, 12), float64
        This frame's state rows (its velocities).
    box : ndarray, shape (3, 2)
        Box bounds, m.
    periodic : sequence of 3 bool
        Periodic axes.
    dt : float
        The step, s.
    ended_prev : ndarray, shape (E,), int64
        Sorted keys of the contacts that ended at the previous frame.

    Returns
    -------
    ndarray, shape (B,), int64
        1: begin one step earlier, 0: at this frame.
    """
    b = np.asarray(box, dtype=np.float64)
    lo = np.ascontiguousarray(b[:, 0])
    out = np.empty(np.asarray(i).shape[0], dtype=np.int64)
    _backdate_kernel(np.ascontiguousarray(est, dtype=np.float64),
                     np.ascontiguousarray(radius, dtype=np.float64),
                     np.ascontiguousarray(ids, dtype=np.int64),
                     np.ascontiguousarray(i, dtype=np.int64),
                     np.ascontiguousarray(j, dtype=np.int64),
                     np.ascontiguousarray(keys, dtype=np.int64),
                     np.ascontiguousarray(prev_ids, dtype=np.int64),
                     np.ascontiguousarray(prev_state, dtype=np.float64).reshape(-1, STATE_COLUMNS),
                     np.ascontiguousarray(state, dtype=np.float64).reshape(-1, STATE_COLUMNS),
                     lo, np.ascontiguousarray(b[:, 1]) - lo,
                     np.ascontiguousarray(np.asarray(periodic, dtype=np.bool_)), float(dt),
                     np.ascontiguousarray(ended_prev, dtype=np.int64), out)
    return out
