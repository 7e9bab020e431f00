"""Obviously correct NumPy twins of the numba kernels (O(N^2), for tests only)."""

from __future__ import annotations

import numpy as np


def contacts(pos, radius, box, periodic, margin=0.0):
    """All pairs with |x_i - x_j| < r_i + r_j + margin (minimum image on periodic axes).

    Returns (i, j, overlap, contact_point, normal) sorted by (i, j).
    """
    pos = np.asarray(pos, float)
    n = pos.shape[0]
    box = np.asarray(box, float)
    length = box[:, 1] - box[:, 0]
    d = pos[None, :, :] - pos[:, None, :]  # d[i, j] = x_j - x_i
    for a in range(3):
        if periodic[a]:
            d[..., a] -= np.rint(d[..., a] / length[a]) * length[a]
    dist = np.sqrt((d**2).sum(-1))
    cut = radius[:, None] + radius[None, :] + margin
    i, j = np.nonzero(np.triu(dist < cut, 1))
    dist_ij = dist[i, j]
    overlap = radius[i] + radius[j] - dist_ij
    normal = d[i, j] / dist_ij[:, None]
    s = 0.5 * (radius[i] - radius[j] + dist_ij)
    cp = pos[i] + s[:, None] * normal
    for a in range(3):
        if periodic[a]:
            cp[:, a] = box[a, 0] + np.mod(cp[:, a] - box[a, 0], length[a])
    assert n == 0 or np.all(i < j)
    return i.astype(np.int64), j.astype(np.int64), overlap, cp, normal


def match(prev, cur):
    """(cur_to_prev, prev_kept) with a dict: the index of each current key in prev or -1."""
    where = {int(k): t for t, k in enumerate(prev)}
    cur_to_prev = np.array([where.get(int(k), -1) for k in cur], dtype=np.int64)
    curset = {int(k) for k in cur}
    prev_kept = np.array([int(k) in curset for k in prev], dtype=bool)
    return cur_to_prev, prev_kept


def update(prev_keys, prev_begin, prev_peak, prev_flags, keys, ov, tol, step, first, open_flag=4):
    """Dictionary twin of ``update_contacts``: same return values."""
    prev = {int(k): t for t, k in enumerate(prev_keys)}
    sel, beg, peak, flags, begins = [], [], [], [], []
    kept = set()
    for b, k in enumerate(keys):
        a = prev.get(int(k))
        if a is not None and ov[b] > -tol[b]:
            kept.add(a)
            sel.append(b)
            beg.append(prev_begin[a])
            peak.append(max(prev_peak[a], ov[b]))
            flags.append(prev_flags[a])
        elif a is None and ov[b] > tol[b]:
            if not first:
                begins.append(len(sel))
            sel.append(b)
            beg.append(-1 if first else step)
            peak.append(ov[b])
            flags.append(open_flag if first else 0)
    ends = [a for a in range(len(prev_keys)) if a not in kept]
    return (np.array(sel, dtype=np.int64), np.array(beg, dtype=np.int64), np.array(peak),
            np.array(flags, dtype=np.int8), np.array(begins, dtype=np.int64),
            np.array(ends, dtype=np.int64))
