"""Contact search: a cell list and a half-stencil search, and the contact geometry.

See :mod:`collisio.events.kernels` for the algorithm.  :func:`find_contacts`
validates its input and carries the documentation; the ``_*`` functions are
the compiled tier.
"""

from __future__ import annotations

import numpy as np

from collisio.errors import ParameterError
from collisio.jit import njit

__all__ = ["ContactWorkspace", "begin_columns", "contact_geometry", "find_contacts"]


@njit(cache=True, nogil=True)
def _wrap(v, per, lo_a, hi_a, la, inv_l):  # pragma: no cover - compiled
    """``v`` wrapped into ``[lo_a, hi_a)`` on a periodic axis (``hi_a = lo_a + la``)."""
    if per and (v < lo_a or v >= hi_a):
        v = v - np.floor((v - lo_a) * inv_l) * la
        if v >= hi_a:  # rounding of a value just below lo
            v = lo_a
    return v


@njit(cache=True, nogil=True)
def _axes(lo, length, periodic, perm):  # pragma: no cover - compiled
    """Per grid axis ``q`` (axis ``perm[q]``): ``(lo, lo + L, L, 1 / L or 0)`` and periodicity."""
    g = np.empty((3, 4))
    per = np.empty(3, dtype=np.bool_)
    for q in range(3):
        a = perm[q]
        per[q] = periodic[a]
        g[q, 0] = lo[a]
        g[q, 1] = lo[a] + length[a]
        g[q, 2] = length[a]
        g[q, 3] = 1.0 / length[a] if periodic[a] else 0.0
    return g, per


@njit(cache=True, nogil=True)
def _bin(pos, g, per, origin, csize, ncell, perm, cell, kk, start,
         all_axes):  # pragma: no cover - compiled
    """Bin the particles (positions wrapped into the box on periodic axes).

    ``g`` and ``per`` come from :func:`_axes`.  ``cell`` gets the flat cell
    index and ``start[c + 1]`` (zeroed by the caller) the particle count of
    cell ``c``; ``kk`` (3N, axis-major in the grid order) the cell index along
    each grid axis, the first two only when ``all_axes`` (so that no integer
    division is needed later).
    """
    n = pos.shape[0]
    a0 = perm[0]
    a1 = perm[1]
    a2 = perm[2]
    n1 = ncell[a1]
    n2 = ncell[a2]
    t0 = ncell[a0] - 1
    t1 = n1 - 1
    t2 = n2 - 1
    o0 = origin[a0]
    o1 = origin[a1]
    o2 = origin[a2]
    i0 = 1.0 / csize[a0]
    i1 = 1.0 / csize[a1]
    i2 = 1.0 / csize[a2]
    for i in range(n):
        v0 = _wrap(pos[i, a0], per[0], g[0, 0], g[0, 1], g[0, 2], g[0, 3])
        v1 = _wrap(pos[i, a1], per[1], g[1, 0], g[1, 1], g[1, 2], g[1, 3])
        v2 = _wrap(pos[i, a2], per[2], g[2, 0], g[2, 1], g[2, 2], g[2, 3])
        k0 = min(max(int((v0 - o0) * i0), 0), t0)
        k1 = min(max(int((v1 - o1) * i1), 0), t1)
        k2 = min(max(int((v2 - o2) * i2), 0), t2)
        c = (k0 * n1 + k1) * n2 + k2
        cell[i] = c
        start[np.uint64(c + 1)] += 1
        kk[2 * n + i] = k2
        if all_axes:
            kk[i] = k0
            kk[n + i] = k1


@njit(cache=True, nogil=True)
def _gather(pos, g, per, perm, cell, kk, start, radius, half_margin, order, sc, c0a, c1a, c2a,
            fill, all_axes):  # pragma: no cover - compiled
    """Counting sort by cell (stable): ``order`` and the cell-sorted coordinates, search
    radii and cells, scattered in one pass over the particles.

    ``start`` holds the cell offsets, ``cell`` and ``kk`` come from :func:`_bin`.
    ``sc`` (4N) gets, at ``4 t .. 4 t + 3`` for the particle at cell-sorted
    position ``t``, its wrapped coordinates in grid-axis order (wrapped again,
    by the same operations as in :func:`_bin`, which is cheaper than a stored
    copy) and its search radius (radius + margin / 2).  ``c0a`` and ``c1a`` are
    written only when ``all_axes`` (:func:`_layer_search` reads ``c2a`` alone).
    """
    n = cell.shape[0]
    a0 = perm[0]
    a1 = perm[1]
    a2 = perm[2]
    fill = fill[: start.shape[0] - 1]
    fill[:] = start[:-1]
    for i in range(n):
        c = np.uint64(cell[i])  # unsigned: no negative-index wrap-around code
        t = np.uint64(fill[c])
        fill[c] = np.int64(t) + 1
        order[t] = i
        sc[4 * t] = _wrap(pos[i, a0], per[0], g[0, 0], g[0, 1], g[0, 2], g[0, 3])
        sc[4 * t + 1] = _wrap(pos[i, a1], per[1], g[1, 0], g[1, 1], g[1, 2], g[1, 3])
        sc[4 * t + 2] = _wrap(pos[i, a2], per[2], g[2, 0], g[2, 1], g[2, 2], g[2, 3])
        sc[4 * t + 3] = radius[i] + half_margin
        c2a[t] = kk[2 * n + i]
        if all_axes:
            c0a[t] = kk[i]
            c1a[t] = kk[n + i]


@njit(cache=True, nogil=True, inline="always")
def _candidates(sc, order, tb0, tb1, xs, ys, zs, ra, oa, pk, pd, k):  # pragma: no cover
    """Test the particles ``tb0 .. tb1 - 1`` (cell order) against one at ``(xs, ys, zs)``
    with search radius ``ra`` and input row ``oa``; return the new pair count.

    Every candidate is written at ``k`` and ``k`` moves on for a pair only (no
    unpredictable branch); the caller guarantees room for all of them.  The
    indices are unsigned: numba then emits no negative-index wrap-around per
    access (a third of the loop's instructions).
    """
    ku = np.uint64(k)
    for tb in range(np.uint64(tb0), np.uint64(tb1)):
        dx = sc[4 * tb] - xs
        dy = sc[4 * tb + 1] - ys
        dz = sc[4 * tb + 2] - zs
        cut = ra + sc[4 * tb + 3]
        d2 = dx * dx + dy * dy + dz * dz
        ob = order[tb]
        pk[ku] = (min(oa, ob) << 32) | max(oa, ob)
        pd[ku] = d2
        ku += np.uint64(d2 < cut * cut)
    return np.int64(ku)


@njit(cache=True, nogil=True, inline="always")
def _candidates_image(sc, order, tb0, tb1, xs, ys, zs, ra, oa, m0, m1, m2, L0, L1, L2, pk, pd,
                      k):  # pragma: no cover - compiled
    """:func:`_candidates` with the minimum image per pair (``m = 1/L`` on the
    periodic axes that are shorter than two cells, else 0)."""
    ku = np.uint64(k)
    for tb in range(np.uint64(tb0), np.uint64(tb1)):
        dx = sc[4 * tb] - xs
        dy = sc[4 * tb + 1] - ys
        dz = sc[4 * tb + 2] - zs
        dx -= np.rint(dx * m0) * L0
        dy -= np.rint(dy * m1) * L1
        dz -= np.rint(dz * m2) * L2
        cut = ra + sc[4 * tb + 3]
        d2 = dx * dx + dy * dy + dz * dz
        ob = order[tb]
        pk[ku] = (min(oa, ob) << 32) | max(oa, ob)
        pd[ku] = d2
        ku += np.uint64(d2 < cut * cut)
    return np.int64(ku)


@njit(cache=True, nogil=True, inline="always")
def _candidates_checked(sc, order, tb0, tb1, xs, ys, zs, ra, oa, m0, m1, m2, L0, L1, L2, pk,
                        pd, k):  # pragma: no cover - compiled
    """:func:`_candidates_image` near the end of the buffers: the pairs are written
    while they fit, then only counted (``m = 0`` leaves the distances exact)."""
    cap = pk.shape[0]
    for tb in range(tb0, tb1):
        dx = sc[4 * tb] - xs
        dy = sc[4 * tb + 1] - ys
        dz = sc[4 * tb + 2] - zs
        dx -= np.rint(dx * m0) * L0
        dy -= np.rint(dy * m1) * L1
        dz -= np.rint(dz * m2) * L2
        cut = ra + sc[4 * tb + 3]
        d2 = dx * dx + dy * dy + dz * dz
        if d2 < cut * cut:
            if k < cap:
                ob = order[tb]
                pk[k] = (min(oa, ob) << 32) | max(oa, ob)
                pd[k] = d2
            k += 1
    return k


@njit(cache=True, nogil=True)
def _strip_search(sc, order, start, c0a, c1a, c2a, n0, n1, n2, L0, L1, L2, w0, w1, w2, m0, m1,
                  m2, pk, pd):  # pragma: no cover - compiled
    """Pairs closer than the sum of their search radii, as rows ``a < b`` of the input order.

    ``sc`` (4N) holds, for each particle in cell order, its three coordinates
    in grid-axis order and its search radius (one cache line for two
    particles; one array instead of four keeps the loop's pointers in
    registers).

    Cells are sorted with the last axis fastest, so the neighbour cells of a
    particle along that axis form a contiguous *strip* of particles.  The half
    shell is the forward part of the particle's own strip plus the strips at
    (d0, d1) in (0, 1), (1, -1), (1, 0), (1, 1).  Writes at most ``len(pk)``
    pairs into ``pk`` as ``min(a, b) << 32 | max(a, b)`` (squared distances
    into ``pd``; the radius sums are formed in :func:`_sort_pairs`) and
    returns the number found (larger when
    the buffers were too short: call again with longer ones).  The output
    buffers come from the caller: allocating them here makes numba's loop 3x
    slower.
    """
    n = order.shape[0]
    sd0 = np.array([0, 0, 1, 1, 1])
    sd1 = np.array([0, 1, -1, 0, 1])
    st0 = np.empty(5, dtype=np.int64)
    st1 = np.empty(5, dtype=np.int64)
    ns = 0
    for q in range(5):
        if (n0 == 1 and sd0[q] != 0) or (n1 == 1 and sd1[q] != 0):
            continue
        st0[ns] = sd0[q]
        st1[ns] = sd1[q]
        ns += 1
    cap = pk.shape[0]
    mimg = m0 != 0.0 or m1 != 0.0 or m2 != 0.0  # else the rint terms vanish
    k = 0
    for ta in range(n):
        c0 = c0a[ta]
        c1 = c1a[ta]
        c2 = c2a[ta]
        xa = sc[4 * ta]
        ya = sc[4 * ta + 1]
        za = sc[4 * ta + 2]
        ra = sc[4 * ta + 3]
        oa = order[ta]
        for q in range(ns):
            e0 = c0 + st0[q]
            e1 = c1 + st1[q]
            h0 = 0.0
            h1 = 0.0
            if e0 >= n0:
                if not w0:
                    continue
                e0 -= n0
                h0 = -L0
            if e1 < 0:
                if not w1:
                    continue
                e1 += n1
                h1 = L1
            elif e1 >= n1:
                if not w1:
                    continue
                e1 -= n1
                h1 = -L1
            base = (e0 * n1 + e1) * n2
            g0 = c2 if q == 0 else c2 - 1
            g1 = c2 + 1
            xs = xa + h0
            ys = ya + h1
            for part in range(3):
                # part 0: the cells inside the grid; parts 1, 2: wrapped ends (w2 only)
                zs = za
                if part == 0:
                    tb0 = start[base + max(g0, 0)]
                    tb1 = start[base + min(g1, n2 - 1) + 1]
                    if q == 0 and tb0 <= ta:
                        tb0 = ta + 1
                elif part == 1:
                    if not (w2 and g0 < 0):
                        continue
                    tb0 = start[base + n2 - 1]
                    tb1 = start[base + n2]
                    zs = za + L2
                else:
                    if not (w2 and g1 >= n2):
                        continue
                    tb0 = start[base]
                    tb1 = start[base + 1]
                    zs = za - L2
                if k + (tb1 - tb0) <= cap and not mimg:
                    k = _candidates(sc, order, tb0, tb1, xs, ys, zs, ra, oa, pk, pd, k)
                elif k + (tb1 - tb0) <= cap:  # minimum image per pair
                    k = _candidates_image(sc, order, tb0, tb1, xs, ys, zs, ra, oa, m0, m1, m2,
                                          L0, L1, L2, pk, pd, k)
                else:  # near the end of the buffers: checked writes, then only counts
                    k = _candidates_checked(sc, order, tb0, tb1, xs, ys, zs, ra, oa, m0, m1,
                                            m2, L0, L1, L2, pk, pd, k)
    return k


@njit(cache=True, nogil=True)
def _layer_search(sc, order, start, c2a, n1, n2, L1, w1, pk, pd):  # pragma: no cover - compiled
    """:func:`_strip_search` for a grid of one layer along the first axis (quasi-2D).

    The contract is :func:`_strip_search`'s, for ``n0 == 1``, a last axis that
    does not wrap and no per-pair minimum image.  The half stencil is then two
    strips: the forward part of the particle's own strip and the strip of
    cells ``c2 - 1 .. c2 + 1`` in the next row (``d1 = +1``, wrapped when
    ``w1``).  Rows are the outer loop, so the next row's base and image shift
    are computed once per row, not once per particle and strip.
    """
    cap = pk.shape[0]
    k = 0
    for r in range(n1):
        e1 = r + 1
        h1 = 0.0
        has_next = True
        if e1 >= n1:
            if w1 and n1 > 1:
                e1 -= n1
                h1 = L1
            else:
                has_next = False
        base_own = r * n2
        base_nx = e1 * n2
        for ta in range(start[base_own], start[base_own + n2]):
            c2 = c2a[ta]
            xa = sc[4 * ta]
            ya = sc[4 * ta + 1]
            za = sc[4 * ta + 2]
            ra = sc[4 * ta + 3]
            oa = order[ta]
            ya_nx = ya - h1
            lo_c = max(c2 - 1, 0)
            hi_c = min(c2 + 1, n2 - 1) + 1
            own1 = start[base_own + hi_c]
            nx0 = start[base_nx + lo_c] if has_next else 0
            nx1 = start[base_nx + hi_c] if has_next else 0
            if k + (own1 - ta - 1) + (nx1 - nx0) <= cap:
                k = _candidates(sc, order, ta + 1, own1, xa, ya, za, ra, oa, pk, pd, k)
                k = _candidates(sc, order, nx0, nx1, xa, ya_nx, za, ra, oa, pk, pd, k)
            else:  # near the end of the buffers: checked writes, then only counts
                k = _candidates_checked(sc, order, ta + 1, own1, xa, ya, za, ra, oa, 0.0, 0.0,
                                        0.0, 0.0, 0.0, 0.0, pk, pd, k)
                k = _candidates_checked(sc, order, nx0, nx1, xa, ya_nx, za, ra, oa, 0.0, 0.0,
                                        0.0, 0.0, 0.0, 0.0, pk, pd, k)
    return k


@njit(cache=True, nogil=True)
def _contacts_kernel(pos, radius, lo, hi, periodic, margin, rmax, ext, fws, iws, pws, dws, outi,
                     outf):  # pragma: no cover - compiled
    """Cell-list contact search; see :func:`find_contacts` for the contract.

    ``rmax`` (the largest radius, m, >= 0) and ``ext`` (2, 3: per-axis minimum
    and maximum of the positions, m) come from :func:`_scan`.

    ``fws`` (>= 4N float64), ``iws`` (>= 13N + 131 int64), ``pws`` (pair
    buffer, 2 * capacity int64) and ``dws`` (2 * capacity float64) are caller-owned
    work arrays reused across frames (fresh allocations cost page faults);
    ``outi`` (2 * capacity int64) and ``outf`` (capacity float64) receive the
    result.  Returns ``(i, j, overlap, k)``, views into ``outi`` and ``outf``;
    when ``k`` exceeds the pair capacity the arrays are empty and the caller
    must call again with buffers for ``k`` pairs.
    """
    n = pos.shape[0]
    cutmax = 2.0 * rmax + margin
    if cutmax <= 0.0:
        cutmax = 1.0
    # Cell grid: periodic axes use the box, the others the extent of the particles.
    origin = np.zeros(3)
    length = np.zeros(3)
    ncell = np.ones(3, dtype=np.int64)
    wrap = np.zeros(3, dtype=np.bool_)  # periodic and >= 3 cells: neighbour cells wrap
    for a in range(3):
        if periodic[a]:
            origin[a] = lo[a]
            length[a] = hi[a] - lo[a]
        elif n > 0:
            origin[a] = ext[0, a]
            length[a] = ext[1, a] - ext[0, a]
        ncell[a] = max(int(np.floor(length[a] / cutmax)), 1)
    while ncell[0] * ncell[1] * ncell[2] > 2 * n + 64:  # keep memory O(N)
        for a in range(3):
            ncell[a] = max(ncell[a] // 2, 1)
    for a in range(3):
        if periodic[a]:
            if ncell[a] >= 3:
                wrap[a] = True
            else:
                ncell[a] = 1
    csize = np.ones(3)
    for a in range(3):
        if length[a] > 0.0:
            csize[a] = length[a] / ncell[a]
    # Axis order of the grid: the last (contiguous) axis is the one with the most
    # cells, preferring one that does not wrap, so neighbour cells form strips.
    last = -1
    for a in range(3):
        if not wrap[a] and ncell[a] > 1 and (last < 0 or ncell[a] > ncell[last]):
            last = a
    if last < 0:
        last = 0
        for a in range(3):
            if ncell[a] > ncell[last]:
                last = a
    perm = np.empty(3, dtype=np.int64)
    q = 0
    for a in range(3):
        if a != last:
            perm[q] = a
            q += 1
    perm[2] = last
    if ncell[perm[1]] == 1 and ncell[perm[0]] > 1:
        # a single layer goes first, so that a quasi-2D grid (one layer along any
        # axis) takes the two-strip search
        t = perm[0]
        perm[0] = perm[1]
        perm[1] = t
    # Cell of each particle (positions wrapped on periodic axes), counting sort by cell.
    cell = iws[:n]
    b = 3 * n + 65  # iws: cell n, start <= 2n + 65, then the arrays below
    kk = iws[b + 7 * n + 66: b + 10 * n + 66]
    n0 = ncell[perm[0]]
    n1 = ncell[perm[1]]
    n2 = ncell[perm[2]]
    L0 = length[perm[0]]
    L1 = length[perm[1]]
    L2 = length[perm[2]]
    w0 = wrap[perm[0]]
    w1 = wrap[perm[1]]
    w2 = wrap[perm[2]]
    # 1/L on periodic axes with a single cell: minimum image per pair.
    m0 = 1.0 / L0 if (periodic[perm[0]] and not w0) else 0.0
    m1 = 1.0 / L1 if (periodic[perm[1]] and not w1) else 0.0
    m2 = 1.0 / L2 if (periodic[perm[2]] and not w2) else 0.0
    # one layer along the first axis (a quasi-2D system): two strips per particle
    layer = n0 == 1 and not w2 and m0 == 0.0 and m1 == 0.0 and m2 == 0.0
    nc = n0 * n1 * n2
    start = iws[n: n + nc + 1]
    start[:] = 0
    g, gper = _axes(lo, length, periodic, perm)
    _bin(pos, g, gper, origin, csize, ncell, perm, cell, kk, start, not layer)
    for c in range(nc):
        start[c + 1] += start[c]
    order = iws[b: b + n]
    c0a = iws[b + n: b + 2 * n]
    c1a = iws[b + 2 * n: b + 3 * n]
    c2a = iws[b + 3 * n: b + 4 * n]
    fill = iws[b + 4 * n: b + 6 * n + 65]  # nc <= 2n + 64 entries (also >= n for the sort)
    rs = iws[b + 6 * n + 65: b + 7 * n + 66]
    sc = fws[: 4 * n]
    _gather(pos, g, gper, perm, cell, kk, start, radius, 0.5 * margin, order, sc, c0a, c1a, c2a,
            fill, not layer)
    cap = pws.shape[0] // 2
    pk = pws[:cap]
    pd = dws[:cap]
    if layer:
        k = _layer_search(sc, order, start, c2a, n1, n2, L1, w1, pk, pd)
    else:
        k = _strip_search(sc, order, start, c0a, c1a, c2a, n0, n1, n2, L0, L1, L2, w0, w1, w2,
                          m0, m1, m2, pk, pd)
    if k > cap:
        e = np.empty(0, dtype=np.int64)
        return e, e.copy(), np.empty(0), k
    ii = outi[:k]
    jj = outi[cap: cap + k]
    ov = outf[:k]
    _sort_pairs(pk, pd, radius, k, n, ii, jj, ov, rs, fill)
    return ii, jj, ov, k


@njit(cache=True, nogil=True)
def _sort_pairs(pk, pd, radius, k, n, ii, jj, dd, rs, fill):  # pragma: no cover - compiled
    """Sort pairs (rows ``a < b`` packed as ``pk = a << 32 | b``) by ``(a, b)``: a
    counting sort by ``a`` that insertion-sorts each pair into its row's bucket as it
    is placed (the order of ``pk`` itself).

    The overlap ``radius[a] + radius[b] - sqrt(pd)`` (radius sum minus
    distance, from the squared distance ``pd``) travels with the pairs into
    ``dd``.  ``rs`` (n + 1) and
    ``fill`` (>= n) are work arrays.  One pass over the pairs after the
    counts: a row's bucket ``rs[a] .. fill[a]`` is kept sorted, so no pass over
    the rows follows (a ``b`` is unique within a row).
    """
    rs[:] = 0
    for p in range(k):
        rs[(pk[p] >> 32) + 1] += 1
    for i in range(n):
        rs[i + 1] += rs[i]
    fill[:n] = rs[:-1]
    for p in range(k):
        oa = pk[p] >> 32
        tj = pk[p] & 0xFFFFFFFF
        td = (radius[oa] + radius[tj]) - np.sqrt(pd[p])
        t = fill[oa]
        fill[oa] = t + 1
        ii[t] = oa
        b0 = rs[oa]
        while t > b0 and jj[t - 1] > tj:
            jj[t] = jj[t - 1]
            dd[t] = dd[t - 1]
            t -= 1
        jj[t] = tj
        dd[t] = td


@njit(cache=True, nogil=True)
def _pair_geometry(w, radius, ii, jj, lo, length, periodic, ov, cp, nv):  # pragma: no cover
    """Overlap, contact point (midpoint between the surfaces) and unit normal of each pair.

    ``ov`` may be empty (shape (0,)): the overlaps are then not written.
    """
    want_ov = ov.shape[0] > 0
    px = periodic[0]
    py = periodic[1]
    pz = periodic[2]
    lx = length[0]
    ly = length[1]
    lz = length[2]
    ix = 1.0 / lx if px else 0.0
    iy = 1.0 / ly if py else 0.0
    iz = 1.0 / lz if pz else 0.0
    for p in range(ii.shape[0]):
        i = np.uint64(ii[p])  # unsigned: no negative-index wrap-around code per access
        j = np.uint64(jj[p])
        dx = w[j, 0] - w[i, 0]
        dy = w[j, 1] - w[i, 1]
        dz = w[j, 2] - w[i, 2]
        if px:
            dx -= np.rint(dx * ix) * lx
        if py:
            dy -= np.rint(dy * iy) * ly
        if pz:
            dz -= np.rint(dz * iz) * lz
        dist = np.sqrt(dx * dx + dy * dy + dz * dz)
        if want_ov:
            ov[p] = radius[i] + radius[j] - dist
        inv = 1.0 / dist if dist > 0.0 else 0.0
        s = 0.5 * (radius[i] - radius[j] + dist)
        nx = dx * inv
        ny = dy * inv
        nz = dz * inv
        nv[p, 0] = nx
        nv[p, 1] = ny
        nv[p, 2] = nz
        cx = w[i, 0] + s * nx
        cy = w[i, 1] + s * ny
        cz = w[i, 2] + s * nz
        if px and (cx < lo[0] or cx >= lo[0] + lx):
            cx -= np.floor((cx - lo[0]) * ix) * lx
        if py and (cy < lo[1] or cy >= lo[1] + ly):
            cy -= np.floor((cy - lo[1]) * iy) * ly
        if pz and (cz < lo[2] or cz >= lo[2] + lz):
            cz -= np.floor((cz - lo[2]) * iz) * lz
        cp[p, 0] = cx
        cp[p, 1] = cy
        cp[p, 2] = cz


@njit(cache=True, nogil=True)
def _begin_kernel(w, radius, lo, length, periodic, ids, ci, cj, ov, b, vx, vy, vz, entered,
                  extra_flags, member_flag, oi, oj, cp, oov, vn, fl):  # pragma: no cover
    """Columns of the contact begins ``b`` (indices into the pairs ``ci, cj, ov``).

    The geometry is :func:`_pair_geometry`'s, operation for operation.
    """
    nb = b.shape[0]
    bi = np.empty(nb, dtype=np.int64)
    bj = np.empty(nb, dtype=np.int64)
    for t in range(nb):
        bi[t] = ci[b[t]]
        bj[t] = cj[b[t]]
    dummy = np.empty(0)
    nv = np.empty((nb, 3))
    _pair_geometry(w, radius, bi, bj, lo, length, periodic, dummy, cp, nv)
    for t in range(nb):
        i = bi[t]
        j = bj[t]
        oi[t] = ids[i]
        oj[t] = ids[j]
        oov[t] = ov[b[t]]
        vn[t] = ((vx[i] - vx[j]) * nv[t, 0] + (vy[i] - vy[j]) * nv[t, 1]
                 + (vz[i] - vz[j]) * nv[t, 2])
        f = member_flag if (entered[i] or entered[j]) else 0
        fl[t] = f | extra_flags


def begin_columns(positions: np.ndarray, radius: np.ndarray, box: np.ndarray,
                  periodic: tuple[bool, bool, bool] | np.ndarray, ids: np.ndarray,
                  i: np.ndarray, j: np.ndarray, overlap: np.ndarray, begins: np.ndarray,
                  velocities: tuple[np.ndarray, np.ndarray, np.ndarray], entered: np.ndarray,
                  extra_flags: int, member_flag: int) -> dict[str, np.ndarray]:
    """The ``contact_begin`` columns of selected pairs, in one compiled pass.

    Parameters
    ----------
    positions : ndarray, shape (N, 3), float64
        Centres, m.
    radius : ndarray, shape (N,), float64
        Radii, m.
    box : ndarray, shape (3, 2)
        Box bounds, m.
    periodic : sequence of 3 bool
        Periodic axes.
    ids : ndarray, shape (N,), int64
        Particle ids of the rows.
    i, j : ndarray, shape (M,), int64
        Row indices of the pairs, ``i < j``.
    overlap : ndarray, shape (M,), float64
        Their overlaps, m.
    begins : ndarray, shape (B,), int64
        Indices into the pairs of the contacts that begin.
    velocities : tuple of 3 ndarray, shape (N,), float64
        ``(vx, vy, vz)``, m/s (NaN gives NaN ``vn``).
    entered : ndarray, shape (N,), bool
        Rows that were not dumped at the previous frame.
    extra_flags : int
        Flags of every begin (e.g. the gap flag).
    member_flag : int
        Flag of a begin with an ``entered`` particle.

    Returns
    -------
    dict
        ``i``, ``j`` (ids), ``cx``, ``cy``, ``cz`` (contact point, m), ``overlap``
        (m), ``vn`` (normal approach speed ``(v_i - v_j) . n``, m/s), ``flags``
        (int8), each shape (B,).
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    b = np.asarray(box, dtype=np.float64)
    lo = np.ascontiguousarray(b[:, 0])
    nb = begins.shape[0]
    oi = np.empty(nb, dtype=np.int64)
    oj = np.empty(nb, dtype=np.int64)
    cp = np.empty((nb, 3))
    oov = np.empty(nb)
    vn = np.empty(nb)
    fl = np.empty(nb, dtype=np.int8)
    vx, vy, vz = (np.ascontiguousarray(v, dtype=np.float64) for v in velocities)
    _begin_kernel(pos, np.ascontiguousarray(radius, dtype=np.float64), lo,
                  np.ascontiguousarray(b[:, 1]) - lo,
                  np.ascontiguousarray(np.asarray(periodic, dtype=bool)),
                  np.ascontiguousarray(ids, dtype=np.int64),
                  np.ascontiguousarray(i, dtype=np.int64), np.ascontiguousarray(j, dtype=np.int64),
                  np.ascontiguousarray(overlap, dtype=np.float64),
                  np.ascontiguousarray(begins, dtype=np.int64), vx, vy, vz,
                  np.ascontiguousarray(entered, dtype=np.bool_), np.int8(extra_flags),
                  np.int8(member_flag), oi, oj, cp, oov, vn, fl)
    return {"i": oi, "j": oj, "cx": cp[:, 0], "cy": cp[:, 1], "cz": cp[:, 2], "overlap": oov,
            "vn": vn, "flags": fl}


@njit(cache=True, nogil=True)
def _scan(pos, rad, ext):  # pragma: no cover - compiled
    """One pass: (all finite, min radius, max radius); ``ext`` (2, 3) gets the
    per-axis minimum and maximum of the positions (unchanged when N = 0).

    Scalar accumulators and no branch in the loop, so that it vectorizes; a
    NaN makes the finiteness test fail (``v - v`` is NaN for NaN and inf).
    """
    n = pos.shape[0]
    if n == 0:
        return True, np.inf, 0.0
    x0 = x1 = pos[0, 0]
    y0 = y1 = pos[0, 1]
    z0 = z1 = pos[0, 2]
    bad = 0.0
    rmin = np.inf
    rmax = 0.0
    for i in range(n):
        x = pos[i, 0]
        y = pos[i, 1]
        z = pos[i, 2]
        r = rad[i]
        bad += (x - x) + (y - y) + (z - z) + (r - r)
        x0 = min(x0, x)
        x1 = max(x1, x)
        y0 = min(y0, y)
        y1 = max(y1, y)
        z0 = min(z0, z)
        z1 = max(z1, z)
        rmin = min(rmin, r)
        rmax = max(rmax, r)
    ext[0, 0] = x0
    ext[0, 1] = y0
    ext[0, 2] = z0
    ext[1, 0] = x1
    ext[1, 1] = y1
    ext[1, 2] = z1
    return bad == 0.0, rmin, rmax


def _as3(a: np.ndarray | tuple, name: str, dtype) -> np.ndarray:
    arr = np.ascontiguousarray(a, dtype=dtype)
    if arr.shape != (3,):
        raise ParameterError(f"{name} must have 3 entries (x, y, z), got shape {arr.shape}")
    return arr


class ContactWorkspace:
    """Work arrays of :func:`find_contacts`, grown on demand and reused across frames.

    Parameters
    ----------
    views : bool, optional
        If True, :func:`find_contacts` returns views into this workspace, valid
        until its next use (no fresh arrays: they cost page faults, about a
        tenth of the search at 10^4 particles); if False (default), fresh arrays.
    """

    def __init__(self, views: bool = False) -> None:
        self.views = bool(views)
        self.out_i8 = np.empty(0, dtype=np.int64)
        self.out_f8 = np.empty(0)
        self.fws = np.empty(0)
        self.iws = np.empty(0, dtype=np.int64)
        self.pairs = np.empty(0, dtype=np.int64)
        self.dist2 = np.empty(0)
        self.upd = np.empty(0, dtype=np.int64)
        self.take_i8 = np.empty(0, dtype=np.int64)
        self.take_f8 = np.empty(0)
        self.merge_i8 = np.empty(0, dtype=np.int64)
        self.geo = np.empty(0)

    def update_buffers(self, m: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``sel`` (m), ``begins`` (m) and ``ends`` (n) buffers of :func:`update_contacts`."""
        if self.upd.shape[0] < 2 * m + n:
            self.upd = np.empty(int((2 * m + n) * 1.25) + 16, dtype=np.int64)
        return self.upd[:m], self.upd[m: 2 * m], self.upd[2 * m: 2 * m + n]

    def merge_buffer(self, k: int) -> np.ndarray:
        """Int64 buffer of >= k entries for
        :func:`~collisio.events.kernels.kinmerge.kinematic_update_contacts`."""
        if self.merge_i8.shape[0] < k:
            self.merge_i8 = np.empty(int(k * 1.25) + 16, dtype=np.int64)
        return self.merge_i8

    def take_buffers(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row-index (two) and overlap buffers of :func:`take_pairs`, k entries each."""
        if self.take_f8.shape[0] < k:
            cap = int(k * 1.25) + 16
            self.take_i8 = np.empty(2 * cap, dtype=np.int64)
            self.take_f8 = np.empty(cap)
        cap = self.take_f8.shape[0]
        return self.take_i8[:k], self.take_i8[cap: cap + k], self.take_f8[:k]

    def buffers(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Float and int work arrays for ``n`` particles (and a pair buffer of >= 4n pairs)."""
        if self.fws.shape[0] < 4 * n:
            self.fws = np.empty(int(4 * n * 1.25) + 16)
        if self.iws.shape[0] < 13 * n + 140:
            self.iws = np.empty(int((13 * n + 140) * 1.25), dtype=np.int64)
        if self.pairs.shape[0] < 2 * (4 * n + 16):
            self.grow_pairs(4 * n + 16)
        return self.fws, self.iws

    def geometry_buffers(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        """Contact-point and normal buffers of :func:`find_contacts`, (m, 3) each."""
        if self.geo.shape[0] < 6 * m:
            self.geo = np.empty(6 * (int(m * 1.25) + 16))
        cap = self.geo.shape[0] // 2
        return (self.geo[: 3 * m].reshape((m, 3)), self.geo[cap: cap + 3 * m].reshape((m, 3)))

    def grow_pairs(self, k: int) -> None:
        """Make room for ``k`` pairs."""
        cap = int(k * 1.25 + 16)
        self.pairs = np.empty(2 * cap, dtype=np.int64)
        self.dist2 = np.empty(2 * cap)
        self.out_i8 = np.empty(2 * cap, dtype=np.int64)
        self.out_f8 = np.empty(cap)


def find_contacts(
    positions: np.ndarray,
    radius: np.ndarray,
    box: np.ndarray,
    periodic: tuple[bool, bool, bool] | np.ndarray = (False, False, False),
    margin: float = 0.0,
    geometry: bool = True,
    workspace: ContactWorkspace | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Find every pair of spheres closer than ``r_i + r_j + margin``.

    Parameters
    ----------
    positions : ndarray, shape (N, 3), float64
        Centres, m.  Along periodic axes they may lie outside the box (they
        are wrapped); along other axes the grid covers the particles' extent.
    radius : ndarray, shape (N,), float64
        Radii, m.
    box : ndarray, shape (3, 2), float64
        Box bounds ``[[xlo, xhi], [ylo, yhi], [zlo, zhi]]``, m.  Only the
        periodic axes use them.
    periodic : sequence of 3 bool
        Periodic axes; displacements along them are minimum images.
    margin : float, optional
        Extra distance added to the radius sum, m (>= 0).  0 gives exactly the
        contacts ``|x_i - x_j| < r_i + r_j``.
    geometry : bool, optional
        Also return the contact points and normals (else None, None; see
        :func:`contact_geometry` to get them for a subset of the pairs).
    workspace : ContactWorkspace, optional
        Work arrays reused across calls (one per stream of frames); saves the
        page faults of fresh allocations, about a quarter of the time at 10^4
        particles.  Not thread-safe: one workspace per thread.  With
        ``ContactWorkspace(views=True)`` ``i``, ``j``, ``overlap`` and (with
        ``geometry``) ``contact_point`` and ``normal`` are views into it, valid
        until its next use.

    Returns
    -------
    i, j : ndarray, shape (M,), int64
        Row indices of the pairs, ``i < j``, sorted by ``(i, j)``.  Rows sorted
        by id (as in :class:`~collisio.readers.frame.Frame`) make this the
        order of the pair keys.
    overlap : ndarray, shape (M,), float64
        ``r_i + r_j - |x_j - x_i|``, m (>= -margin).
    contact_point : ndarray, shape (M, 3), float64
        Midpoint between the two surfaces on the line of centres, m, wrapped
        into the box along periodic axes.
    normal : ndarray, shape (M, 3), float64
        Unit vector from i to j (minimum image).

    Raises
    ------
    ParameterError
        On inconsistent shapes, a negative margin or radius, or a periodic box
        shorter than two cut-offs (a pair would touch through two images).
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    rad = np.ascontiguousarray(radius, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ParameterError(f"positions must have shape (N, 3), got {pos.shape}")
    if rad.shape != (pos.shape[0],):
        raise ParameterError(f"radius must have shape ({pos.shape[0]},), got {rad.shape}")
    if margin < 0 or not np.isfinite(margin):
        raise ParameterError(f"margin must be finite and >= 0, got {margin}")
    ext = np.zeros((2, 3))
    finite, rmin, rmax = _scan(pos, rad, ext)
    if not finite:
        raise ParameterError("positions or radii contain NaN or inf")
    if rad.size and rmin < 0:
        raise ParameterError(f"radius must be >= 0, got {rmin}")
    b = np.asarray(box, dtype=np.float64)
    if b.shape != (3, 2):
        raise ParameterError(f"box must have shape (3, 2), got {b.shape}")
    per = _as3(np.asarray(periodic, dtype=bool), "periodic", np.bool_)
    lo = np.ascontiguousarray(b[:, 0])
    hi = np.ascontiguousarray(b[:, 1])
    cut = 2.0 * (float(rmax) if rad.size else 0.0) + margin
    for a in range(3):
        if per[a] and (hi[a] - lo[a]) < 2.0 * cut:
            raise ParameterError(
                f"periodic axis {'xyz'[a]} is {hi[a] - lo[a]:.6g} m long, less than twice the "
                f"contact cut-off {cut:.6g} m; a pair could touch through two images"
            )
    ws = workspace if workspace is not None else ContactWorkspace()
    fws, iws = ws.buffers(pos.shape[0])
    while True:
        i, j, ov, k = _contacts_kernel(pos, rad, lo, hi, per, float(margin), float(rmax), ext,
                                       fws, iws, ws.pairs, ws.dist2, ws.out_i8, ws.out_f8)
        if k <= ws.pairs.shape[0] // 2:
            break
        ws.grow_pairs(k)
    if not ws.views:
        i, j, ov = i.copy(), j.copy(), ov.copy()
    if not geometry:
        return i, j, ov, None, None
    out = ws.geometry_buffers(k) if ws.views else None
    cp, nv = _geometry(pos, rad, lo, hi, per, i, j, out)
    return i, j, ov, cp, nv


def _geometry(pos, rad, lo, hi, per, i, j, out=None):
    """Contact points and normals of the pairs (i, j), into ``out`` (two (M, 3) arrays)
    or fresh arrays."""
    m = i.shape[0]
    if out is None:
        # one block for both, each half C-contiguous: glibc's malloc keeps a block of
        # this size on its heap across frames rather than returning two to the system
        # (measured: 71 -> 25 page faults per 10k-particle frame)
        cp, nv = np.empty((2, m, 3))
    else:
        cp, nv = out
    ov = np.empty(0)  # the overlaps are known: not written again
    # minimum images and the wrap of the contact point into the box are done per pair,
    # so unwrapped positions need no copy
    _pair_geometry(pos, rad, i, j, lo, hi - lo, per, ov, cp, nv)
    return cp, nv


def contact_geometry(
    positions: np.ndarray,
    radius: np.ndarray,
    box: np.ndarray,
    periodic: tuple[bool, bool, bool] | np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Contact point and unit normal of selected pairs (e.g. only the new contacts).

    Parameters
    ----------
    positions : ndarray, shape (N, 3), float64
        Centres, m.
    radius : ndarray, shape (N,), float64
        Radii, m.
    box : ndarray, shape (3, 2)
        Box bounds, m.
    periodic : sequence of 3 bool
        Periodic axes.
    i, j : ndarray, shape (M,), int64
        Row indices of the pairs.

    Returns
    -------
    contact_point : ndarray, shape (M, 3), float64
        As in :func:`find_contacts`, m.
    normal : ndarray, shape (M, 3), float64
        Unit vector from i to j (minimum image).

    Raises
    ------
    ParameterError
        On inconsistent shapes or a row index outside ``0 .. N - 1``.
    """
    pos = np.ascontiguousarray(positions, dtype=np.float64)
    rad = np.ascontiguousarray(radius, dtype=np.float64)
    b = np.asarray(box, dtype=np.float64)
    per = _as3(np.asarray(periodic, dtype=bool), "periodic", np.bool_)
    ii = np.ascontiguousarray(i, dtype=np.int64)
    jj = np.ascontiguousarray(j, dtype=np.int64)
    n = pos.shape[0]
    if pos.ndim != 2 or pos.shape[1] != 3 or rad.shape != (n,) or b.shape != (3, 2):
        raise ParameterError(f"positions (N, 3), radius (N,) and box (3, 2) expected, got "
                             f"{pos.shape}, {rad.shape} and {b.shape}")
    if ii.ndim != 1 or ii.shape != jj.shape:
        raise ParameterError(f"i and j must be 1-D of one length, got {ii.shape} and {jj.shape}")
    if ii.size and (min(ii.min(), jj.min()) < 0 or max(ii.max(), jj.max()) >= n):
        # the kernel reads rows unchecked
        raise ParameterError(f"row indices must lie in 0..{n - 1}")
    return _geometry(pos, rad, np.ascontiguousarray(b[:, 0]), np.ascontiguousarray(b[:, 1]),
                     per, ii, jj)
