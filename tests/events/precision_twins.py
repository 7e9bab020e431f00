"""Obviously correct NumPy twins of the kinematic %g kernels (collisio.events.kernels.kinematic)."""

from __future__ import annotations

import numpy as np


def quantum(v, digits):
    """``10**(floor(log10|v|) - digits + 1)`` by decimal formatting (0 for v = 0)."""
    out = np.zeros(np.shape(v))
    for idx, x in np.ndenumerate(np.asarray(v, float)):
        if x != 0 and np.isfinite(x):
            e = int(f"{abs(x):.{digits - 1}e}".split("e")[1])
            # %e rounds 9.9999996e-3 up to 1.00000e-2; the quantum is that of |x| itself
            if abs(x) < 10.0**e:
                e -= 1
            out[idx] = 10.0 ** (e - digits + 1)
    return out


def bounds(prev_ids, prev_lo, prev_hi, prev_v, prev_a, ids, pos, vel, dt, carry, digits):
    """Per particle: the printed interval, intersected with the carried one when it fits."""
    pos = np.asarray(pos, float)
    h = 0.5 * (1 + 1e-9) * quantum(pos, digits)
    lo, hi = pos - h, pos + h
    rel = 10.0 ** (1 - digits)
    for r, pid in enumerate(ids):
        if not carry or pid not in set(prev_ids.tolist()):
            continue
        k = int(np.flatnonzero(prev_ids == pid)[0])
        pv, pa, v = prev_v[k], prev_a[k], vel[r]
        if np.all(np.isfinite(pa)):
            inc = dt * pv + 0.5 * dt * dt * pa
            slack = rel * (np.abs(dt * pv) + np.abs(0.5 * dt * dt * pa))
        else:
            inc = 0.5 * dt * (pv + v)
            slack = rel * 0.5 * dt * (np.abs(pv) + np.abs(v)) + 0.5 * dt * np.abs(v - pv)
        slack = slack + 4e-16 * np.abs(pos[r])
        cl = np.maximum(lo[r], prev_lo[k] + inc - slack)
        ch = np.minimum(hi[r], prev_hi[k] + inc + slack)
        if np.all(np.isfinite(inc)) and np.all(cl <= ch):
            lo[r], hi[r] = cl, ch
    return lo, hi, 0.5 * (lo + hi), 0.5 * (hi - lo)


def tolerance(half, est, vel, box, periodic, i, j, keys, overlap, open_keys, margin, width):
    """The bound where a change against the motion would be needed, 0 elsewhere."""
    box = np.asarray(box, float)
    length = box[:, 1] - box[:, 0]
    d = est[j] - est[i]
    for ax in range(3):
        if periodic[ax]:
            d[:, ax] -= length[ax] * np.floor(d[:, ax] / length[ax] + 0.5)
    vn = ((vel[i] - vel[j]) * d).sum(axis=1)
    was_open = np.isin(keys, open_keys)
    keep = (was_open & (vn > 0)) | (~was_open & (vn < 0)) | (vn == 0) | ~np.isfinite(vn)
    t = width * np.sqrt(((half[i] + half[j]) ** 2).sum(axis=1))
    return np.where((np.abs(overlap) <= margin) & keep, t, 0.0)


def backdate(est, radius, ids, i, j, keys, prev_ids, prev_v, prev_a, vel, box, periodic, dt,
             ended_prev):
    """1 where the pair, carried one step back by its motion, already overlapped."""
    box = np.asarray(box, float)
    length = box[:, 1] - box[:, 0]
    out = np.zeros(len(i), dtype=np.int64)
    for t in range(len(i)):
        a, b = i[t], j[t]
        if ids[a] not in prev_ids or ids[b] not in prev_ids or keys[t] in ended_prev:
            continue
        pa = int(np.flatnonzero(prev_ids == ids[a])[0])
        pb = int(np.flatnonzero(prev_ids == ids[b])[0])
        d = est[b] - est[a]
        for ax in range(3):
            if periodic[ax]:
                d[ax] -= length[ax] * np.floor(d[ax] / length[ax] + 0.5)
        if np.all(np.isfinite(prev_a[pa])) and np.all(np.isfinite(prev_a[pb])):
            d = d - (dt * (prev_v[pb] - prev_v[pa]) + 0.5 * dt * dt * (prev_a[pb] - prev_a[pa]))
        else:
            d = d - 0.5 * dt * ((prev_v[pb] + vel[b]) - (prev_v[pa] + vel[a]))
        out[t] = int(radius[a] + radius[b] - np.sqrt((d * d).sum()) > 0)
    return out
