"""The contact, diff and exit steps of many small frames in one compiled call.

:func:`block_contacts` runs, frame after frame of a
:class:`~collisio.readers.block.FrameBlock`, what
:meth:`~collisio.events.extractor.EventExtractor.process` does per frame with
``correction="none"`` or ``"hysteresis"``: the frame checks (steps increasing,
ids strictly increasing, finite positions, radii >= 0, periodic axes long
enough), the contact search, the pair keys, the hysteresis half-widths (given
each frame's margin), the merge with the open contacts, the columns of the
begins, the ends with their flags, and the exits.  It calls the very kernels
the per-frame wrappers call (:func:`~.search._scan`,
:func:`~.search._contacts_kernel`, :func:`~.keys._row_keys_kernel`,
:func:`~.tolerances._near_tolerance_kernel`, :func:`~.diff._update_kernel`,
:func:`~.diff._take_kernel`, :func:`~.search._begin_kernel`) with the same
arguments, so its rows are the per-frame rows bit for bit; only the Python
around them (argument checks, workspaces, ``np.where``, ``np.searchsorted``, here
:func:`~.sorted_search.search_left`) is written again in the loop.

A frame that fails a check is not processed: the call stops before it and
says which check failed, so that the caller can let the per-frame path raise
its own error for it (and continue after it, if it does not).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from collisio.events.kernels.diff import _take_kernel, _update_kernel
from collisio.events.kernels.keys import _row_keys_kernel
from collisio.events.kernels.search import _begin_kernel, _contacts_kernel, _scan
from collisio.events.kernels.sorted_search import search_left
from collisio.events.kernels.tolerances import _POW10, _near_tolerance_kernel
from collisio.jit import njit

__all__ = ["BlockContacts", "block_contacts"]

#: ``BlockContacts.status``: every frame done; or the frame ``stop`` failed a check
STATUS_DONE, STATUS_STEP, STATUS_IDS, STATUS_VALUES, STATUS_KEYS = range(5)


@njit(cache=True, nogil=True)
def _room(a, need):  # pragma: no cover - compiled
    """``a`` (columns, capacity) with capacity >= ``need`` (a grown copy when short)."""
    cap = a.shape[1]
    if need <= cap:
        return a
    b = np.empty((a.shape[0], max(need, 2 * cap)), dtype=a.dtype)
    b[:, :cap] = a
    return b


@njit(cache=True, nogil=True)
def _isin_sorted(v, ref):  # pragma: no cover - compiled
    """``v in ref`` for a sorted ``ref``, as the extractor's ``_isin_sorted`` (searchsorted)."""
    n = ref.shape[0]
    if n == 0:
        return False
    loc = min(search_left(ref, v), n - 1)
    return ref[loc] == v


@njit(cache=True, nogil=True)
def _block_kernel(steps, offsets, boxes, periodic, ids, pos, z, rad, vx, vy, vz, k0, k_end,
                  has_last, last_step, dump_interval, dt, has_base, base_z, prev_ids0, prev_z0,
                  open_keys0, open_begin0, open_peak0, open_flags0, gap_flag, member_flag,
                  open_flag, hyst, margins, width, digits, pow10):  # pragma: no cover - compiled
    """See :func:`block_contacts`."""
    nf = k_end
    nmax = 0
    for k in range(k0, nf):
        nmax = max(nmax, offsets[k + 1] - offsets[k])
    # the workspaces of ContactWorkspace.buffers / grow_pairs, for the largest frame
    fws = np.empty(4 * nmax + 16)
    iws = np.empty(13 * nmax + 140, dtype=np.int64)
    pcap = 4 * nmax + 16
    pws = np.empty(2 * pcap, dtype=np.int64)
    dws = np.empty(2 * pcap)
    outi = np.empty(2 * pcap, dtype=np.int64)
    outf = np.empty(pcap)
    tol = np.zeros(pcap)  # the hysteresis half-widths; all zeros for correction "none"
    ext = np.zeros((2, 3))
    lo = np.empty(3)
    hi = np.empty(3)
    length = np.empty(3)
    # rows of the tables: contact_begin (step i j flags | cx cy cz overlap vn), contact_end
    # (step i j begin_step flags | duration peak_overlap), exit (step id | x y z vx vy vz)
    bi = np.empty((4, 64), dtype=np.int64)
    bf = np.empty((5, 64))
    ei = np.empty((5, 64), dtype=np.int64)
    ef = np.empty((2, 64))
    xi = np.empty((2, 16), dtype=np.int64)
    xf = np.empty((6, 16))
    nb_rows = 0
    ne_rows = 0
    nx_rows = 0
    n_exits = np.zeros(nf, dtype=np.int64)
    n_open = np.zeros(nf, dtype=np.int64)
    gaps = np.zeros(nf, dtype=np.bool_)
    same = np.zeros(nf, dtype=np.bool_)
    prev_ids = prev_ids0.copy()
    prev_z = prev_z0.copy()
    open_keys = open_keys0.copy()
    open_begin = open_begin0.copy()
    open_peak = open_peak0.copy()
    open_flags = open_flags0.copy()
    status = 0
    k = k0
    while k < nf:
        a = offsets[k]
        b = offsets[k + 1]
        n = b - a
        step = steps[k]
        if has_last and step <= last_step:
            status = 1
            break
        fids = ids[a:b]
        ok = True
        for t in range(1, n):
            if fids[t] <= fids[t - 1]:
                ok = False
                break
        if not ok:
            status = 2
            break
        margin = margins[k] if hyst else 0.0
        if not (margin >= 0.0 and margin < np.inf):  # find_contacts: finite and >= 0
            status = 3
            break
        fpos = pos[a:b]
        frad = rad[a:b]
        ext[:] = 0.0
        finite, rmin, rmax = _scan(fpos, frad, ext)
        if not finite or (n > 0 and rmin < 0):
            status = 3
            break
        cut = 2.0 * (rmax if n > 0 else 0.0) + margin
        for q in range(3):
            lo[q] = boxes[k, q, 0]
            hi[q] = boxes[k, q, 1]
            if periodic[q] and (hi[q] - lo[q]) < 2.0 * cut:
                ok = False
        if not ok:
            status = 3
            break
        while True:
            ci, cj, ov, m = _contacts_kernel(fpos, frad, lo, hi, periodic, margin, rmax, ext,
                                             fws, iws, pws, dws, outi, outf)
            if m <= pws.shape[0] // 2:
                break
            pcap = int(m * 1.25 + 16)
            pws = np.empty(2 * pcap, dtype=np.int64)
            dws = np.empty(2 * pcap)
            outi = np.empty(2 * pcap, dtype=np.int64)
            outf = np.empty(pcap)
        keys = np.empty(m, dtype=np.int64)
        if _row_keys_kernel(fids, ci, cj, keys) != 0:
            status = 4
            break
        first = not has_last
        gap = has_last and (step - last_step) > dump_interval
        gflag = np.int8(gap_flag if gap else 0)
        nprev = open_keys.shape[0]
        if tol.shape[0] < m:
            tol = np.zeros(int(m * 1.25) + 16)
        if hyst:  # near_tolerance (else tol stays all zeros)
            _near_tolerance_kernel(fpos, ci, cj, ov, margin, width, digits, pow10, tol[:m])
        sel = np.empty(m, dtype=np.int64)
        begins = np.empty(m, dtype=np.int64)
        ends = np.empty(nprev, dtype=np.int64)
        nbeg = np.empty(m, dtype=np.int64)
        npk = np.empty(m)
        nfl = np.empty(m, dtype=np.int8)
        mk, nb, ne = _update_kernel(open_keys, open_begin, open_peak, open_flags, keys, ov,
                                    tol[:m], step, first, open_flag, sel, nbeg, npk, nfl,
                                    begins, ends)
        if mk != m:
            oi = np.empty(mk, dtype=np.int64)
            oj = np.empty(mk, dtype=np.int64)
            oo = np.empty(mk)
            okeys = np.empty(mk, dtype=np.int64)
            _take_kernel(sel[:mk], ci, cj, ov, keys, oi, oj, oo, okeys)
            ci = oi
            cj = oj
            ov = oo
            keys = okeys
        np_ = prev_ids.shape[0]
        same_set = n == np_
        if same_set:
            for t in range(n):
                if fids[t] != prev_ids[t]:
                    same_set = False
                    break
        # -- begins
        if not first and nb > 0:
            entered = np.zeros(n, dtype=np.bool_)
            if not same_set:
                for t in range(n):
                    entered[t] = not _isin_sorted(fids[t], prev_ids)
            for q in range(3):
                length[q] = hi[q] - lo[q]
            boi = np.empty(nb, dtype=np.int64)
            boj = np.empty(nb, dtype=np.int64)
            bcp = np.empty((nb, 3))
            bov = np.empty(nb)
            bvn = np.empty(nb)
            bfl = np.empty(nb, dtype=np.int8)
            _begin_kernel(fpos, frad, lo, length, periodic, fids, ci, cj, ov, begins[:nb],
                          vx[a:b], vy[a:b], vz[a:b], entered, gflag, member_flag, boi, boj,
                          bcp, bov, bvn, bfl)
            bi = _room(bi, nb_rows + nb)
            bf = _room(bf, nb_rows + nb)
            for t in range(nb):
                r = nb_rows + t
                bi[0, r] = step
                bi[1, r] = boi[t]
                bi[2, r] = boj[t]
                bi[3, r] = bfl[t]
                bf[0, r] = bcp[t, 0]
                bf[1, r] = bcp[t, 1]
                bf[2, r] = bcp[t, 2]
                bf[3, r] = bov[t]
                bf[4, r] = bvn[t]
            nb_rows += nb
        # -- ends
        if ne > 0:
            ei = _room(ei, ne_rows + ne)
            ef = _room(ef, ne_rows + ne)
            for t in range(ne):
                e = ends[t]
                r = ne_rows + t
                ek = open_keys[e]
                pi = ek >> 32
                pj = ek & 0xFFFFFFFF
                left = False
                if not same_set:
                    left = not (_isin_sorted(pi, fids) and _isin_sorted(pj, fids))
                fl = open_flags[e] | gflag
                if left:
                    fl = fl | member_flag
                eb = open_begin[e]
                ei[0, r] = step
                ei[1, r] = pi
                ei[2, r] = pj
                ei[3, r] = eb
                ei[4, r] = fl
                ef[0, r] = (step - eb) * dt if eb >= 0 else np.nan
                ef[1, r] = open_peak[e]
            ne_rows += ne
        # -- exits
        nx = 0
        if has_base and not first and n > 0 and np_ > 0:
            for t in range(n):
                zt = z[a + t]
                if same_set:
                    crossed = prev_z[t] >= base_z and zt < base_z
                else:
                    loc = min(search_left(prev_ids, fids[t]), np_ - 1)
                    crossed = (prev_ids[loc] == fids[t] and prev_z[loc] >= base_z
                               and zt < base_z)
                if crossed:
                    xi = _room(xi, nx_rows + 1)
                    xf = _room(xf, nx_rows + 1)
                    r = nx_rows
                    xi[0, r] = step
                    xi[1, r] = fids[t]
                    xf[0, r] = fpos[t, 0]
                    xf[1, r] = fpos[t, 1]
                    xf[2, r] = fpos[t, 2]
                    xf[3, r] = vx[a + t]
                    xf[4, r] = vy[a + t]
                    xf[5, r] = vz[a + t]
                    nx_rows += 1
                    nx += 1
        # -- the open contacts and the previous frame for the next one
        open_keys = keys
        open_begin = nbeg[:mk]
        open_peak = npk[:mk]
        open_flags = nfl[:mk]
        prev_ids = fids
        prev_z = z[a:b]
        n_exits[k] = nx
        n_open[k] = mk
        gaps[k] = gap
        same[k] = same_set
        has_last = True
        last_step = step
        k += 1
    return (k, status, bi[:, :nb_rows], bf[:, :nb_rows], ei[:, :ne_rows], ef[:, :ne_rows],
            xi[:, :nx_rows], xf[:, :nx_rows], n_exits, n_open, gaps, same,
            open_keys.copy(), open_begin.copy(), open_peak.copy(), open_flags.copy())


class BlockContacts(NamedTuple):
    """What :func:`block_contacts` found in frames ``start .. stop - 1`` of a block.

    Attributes
    ----------
    stop : int
        First frame not processed (the block's frame count when all were).
    status : int
        ``STATUS_DONE``, or why frame ``stop`` was not processed:
        ``STATUS_STEP`` (its step is not above the previous one), ``STATUS_IDS``
        (its ids are not strictly increasing), ``STATUS_VALUES`` (NaN or inf
        positions or radii, a negative radius, or a periodic axis shorter than
        two contact cut-offs, a margin not finite or negative), ``STATUS_KEYS`` (a
        paired id outside ``0 .. 2**31 - 1``).
    begin_int : ndarray, shape (4, B), int64
        ``contact_begin`` rows: ``step``, ``i``, ``j``, ``flags``.
    begin_float : ndarray, shape (5, B), float64
        ``cx``, ``cy``, ``cz`` (m), ``overlap`` (m), ``vn`` (m/s).
    end_int : ndarray, shape (5, E), int64
        ``contact_end`` rows: ``step``, ``i``, ``j``, ``begin_step``, ``flags``.
    end_float : ndarray, shape (2, E), float64
        ``duration`` (s, NaN for a contact open at the first frame), ``peak_overlap`` (m).
    exit_int : ndarray, shape (2, X), int64
        ``exit`` rows: ``step``, ``id``.
    exit_float : ndarray, shape (6, X), float64
        ``x``, ``y``, ``z`` (m), ``vx``, ``vy``, ``vz`` (m/s).
    n_exits, n_open : ndarray, shape (F,), int64
        Exits and open contacts after each frame (0 for frames not processed).
    gap, same_set : ndarray, shape (F,), bool
        Whether each frame follows a gap in steps, and has the ids of the previous frame.
    open_keys, open_begin, open_peak, open_flags : ndarray, shape (K,)
        The open contacts after frame ``stop - 1`` (int64 keys, int64 begin steps,
        float64 peak overlaps in m, int8 flags).
    """

    stop: int
    status: int
    begin_int: np.ndarray
    begin_float: np.ndarray
    end_int: np.ndarray
    end_float: np.ndarray
    exit_int: np.ndarray
    exit_float: np.ndarray
    n_exits: np.ndarray
    n_open: np.ndarray
    gap: np.ndarray
    same_set: np.ndarray
    open_keys: np.ndarray
    open_begin: np.ndarray
    open_peak: np.ndarray
    open_flags: np.ndarray


def block_contacts(steps: np.ndarray, offsets: np.ndarray, boxes: np.ndarray,
                   periodic: tuple[bool, bool, bool] | np.ndarray, ids: np.ndarray,
                   positions: np.ndarray, radius: np.ndarray,
                   velocities: tuple[np.ndarray, np.ndarray, np.ndarray], *, start: int,
                   end: int | None = None, last_step: int | None, dump_interval: int,
                   dt: float, base_z: float | None,
                   prev_ids: np.ndarray, prev_z: np.ndarray, open_keys: np.ndarray,
                   open_begin: np.ndarray, open_peak: np.ndarray, open_flags: np.ndarray,
                   gap_flag: int, member_flag: int, open_flag: int,
                   margins: np.ndarray | None = None, width: float = 1.0,
                   digits: int = 0) -> BlockContacts:
    """Contacts (begins, ends), open contacts and exits of frames ``start .. end - 1``.

    The rows are those of :meth:`~collisio.events.extractor.EventExtractor.process`
    for each frame in turn, bit for bit, with ``correction="none"`` or (given
    ``margins``) ``correction="hysteresis"``.

    Parameters
    ----------
    steps : ndarray, shape (F,), int64
        Step of each frame.
    offsets : ndarray, shape (F + 1,), int64
        Row offsets of the frames.
    boxes : ndarray, shape (F, 3, 2), float64
        Box bounds of each frame, m.
    periodic : sequence of 3 bool
        Periodic axes.
    ids : ndarray, shape (R,), int64
        Particle ids.
    positions : ndarray, shape (R, 3), float64
        Centres, m.
    radius : ndarray, shape (R,), float64
        Radii, m.
    velocities : tuple of 3 ndarray, shape (R,), float64
        ``(vx, vy, vz)``, m/s (NaN when the dump has none).
    start : int
        First frame to process.
    end : int, optional
        Frame to stop before (default: the end of the block).
    last_step : int or None
        Step of the frame before ``start`` (None: ``start`` is the first frame of the run).
    dump_interval : int
        Steps between frames; a larger difference is a gap.
    dt : float
        Time step, s.
    base_z : float or None
        Outlet plane, m (None: no exits).
    prev_ids : ndarray, shape (P,), int64
        Ids of the frame before ``start``, strictly increasing.
    prev_z : ndarray, shape (P,), float64
        Their heights, m.
    open_keys, open_begin, open_peak, open_flags : ndarray, shape (K,)
        Open contacts after the frame before ``start`` (int64, int64, float64 m, int8).
    gap_flag, member_flag, open_flag : int
        The flag bits of a gap, a membership change and a contact open at the first frame.
    margins : ndarray, shape (F,), float64, optional
        ``correction="hysteresis"``: each frame's search margin, m (``width * 2 *
        max_quantum`` of its positions and box); None: ``correction="none"``.
    width : float
        Hysteresis half-width in rounding bounds (with ``margins``).
    digits : int
        Significant digits of the printed positions (with ``margins``).

    Returns
    -------
    BlockContacts
        The rows, per-frame counts and the open contacts after the last frame processed.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    vx, vy, vz = (np.ascontiguousarray(v, dtype=np.float64) for v in velocities)
    res = _block_kernel(
        np.ascontiguousarray(steps, dtype=np.int64), np.ascontiguousarray(offsets, dtype=np.int64),
        np.ascontiguousarray(boxes, dtype=np.float64),
        np.ascontiguousarray(np.asarray(periodic, dtype=np.bool_)),
        np.ascontiguousarray(ids, dtype=np.int64), pos, np.ascontiguousarray(pos[:, 2]),
        np.ascontiguousarray(radius, dtype=np.float64), vx, vy, vz, int(start),
        int(steps.shape[0] if end is None else end), last_step is not None,
        -1 if last_step is None else int(last_step), int(dump_interval),
        float(dt), base_z is not None, 0.0 if base_z is None else float(base_z),
        np.ascontiguousarray(prev_ids, dtype=np.int64),
        np.ascontiguousarray(prev_z, dtype=np.float64),
        np.ascontiguousarray(open_keys, dtype=np.int64),
        np.ascontiguousarray(open_begin, dtype=np.int64),
        np.ascontiguousarray(open_peak, dtype=np.float64),
        np.ascontiguousarray(open_flags, dtype=np.int8), np.int8(gap_flag), np.int8(member_flag),
        np.int8(open_flag), margins is not None,
        np.zeros(0) if margins is None else np.ascontiguousarray(margins, dtype=np.float64),
        float(width), int(digits), _POW10)
    return BlockContacts(int(res[0]), int(res[1]), *res[2:])
