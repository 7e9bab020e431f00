"""The fused kinematic contact step (kernels.kinmerge) and the table quantum of the bounds.

``kinematic_update_contacts`` skips the threshold of the pairs whose outcome it
cannot change, so the adversarial inputs here sit exactly on the edges where a
short cut could diverge: overlaps of exactly 0, -0, +-margin and +-threshold and
their neighbouring doubles, pairs at rest (vn = 0), NaN velocities, open and new
pairs, the first frame (width 0), back-dating on and off, periodic axes.  The
reference is twofold: the separate kernels it replaces, and the brute-force
NumPy twins (tests/events/precision_twins.py, tests/events/naive.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from collisio.errors import ParameterError
from collisio.events.kernels import (
    ContactWorkspace,
    pair_keys,
    row_pair_keys,
    take_pairs,
    update_contacts,
)
from collisio.events.kernels.kinematic import (
    HI,
    LO,
    A,
    V,
    begin_backdate,
    kinematic_bounds,
    kinematic_tolerance,
)
from collisio.events.kernels.kinmerge import kinematic_update_contacts
from collisio.events.kernels.tolerances import _POW10, _quantum

from . import naive
from .precision_twins import backdate, quantum, tolerance

R = 0.0005
DT = 1e-5


def _separate(prev, ids, i, j, ov, est, state, box, per, margin, width, step, first, back,
              rad, prev_ids, prev_state, ended, workspace=None):
    """The five calls the fused kernel replaces (the extractor's former path)."""
    half = 0.5 * (state[:, HI:HI + 3] - state[:, LO:LO + 3])
    keys = row_pair_keys(ids, i, j)
    tol = kinematic_tolerance(half, est, state, box, per, i, j, keys, ov, prev[0], margin, width)
    sel, nb, npk, nfl, b, e = update_contacts(*prev, keys, ov, tol, step, first, 4,
                                              workspace=workspace)
    sel, b, e = sel.copy(), b.copy(), e.copy()
    i, j, ov, keys = take_pairs(sel, i, j, ov, keys)
    nb = nb.copy()
    if back and not first:
        nb[b] = step - begin_backdate(est, rad, ids, i[b], j[b], keys[b], prev_ids, prev_state,
                                      state, box, per, DT, ended)
    return keys, nb, npk, nfl, b, sel[b], e


def _twins(prev, ids, i, j, ov, est, state, box, per, margin, width, step, first, back, rad,
           prev_ids, prev_state, ended):
    """The same from the NumPy twins alone."""
    half = 0.5 * (state[:, HI:HI + 3] - state[:, LO:LO + 3])
    keys = pair_keys(ids[i], ids[j])
    tol = tolerance(half, est, state[:, V:V + 3], box, per, i, j, keys, ov, prev[0], margin,
                    width)
    sel, nb, npk, nfl, b, e = naive.update(*prev, keys, ov, tol, step, first, 4)
    sel = np.asarray(sel, dtype=np.int64)
    nb = np.asarray(nb, dtype=np.int64).copy()
    b = np.asarray(b, dtype=np.int64)
    if back and not first and b.size:
        s = sel[b]
        nb[b] = step - backdate(est, rad, ids, i[s], j[s], keys[s], prev_ids,
                                prev_state[:, V:V + 3], prev_state[:, A:A + 3],
                                state[:, V:V + 3], box, per, DT, ended)
    return keys[sel], nb, npk, nfl, b, sel[b] if b.size else b, e


def _system(seed, n=28):
    rng = np.random.default_rng(seed)
    ids = np.sort(rng.choice(np.arange(1, 200), n, replace=False)).astype(np.int64)
    est = rng.uniform(0.01, 0.012, (n, 3))
    h = rng.uniform(1e-9, 5e-8, (n, 3))
    vel = rng.normal(0, 0.5, (n, 3))
    vel[:4] = 0.0  # pairs at rest: vn == 0
    vel[4] = np.nan  # unknown motion
    acc = rng.normal(0, 50, (n, 3))
    acc[::5] = np.nan
    state = np.hstack([est - h, est + h, vel, acc])
    i, j = np.triu_indices(n, 1)
    keys = pair_keys(ids[i], ids[j])
    half = 0.5 * (state[:, HI:HI + 3] - state[:, LO:LO + 3])
    return rng, ids, est, state, half, i.astype(np.int64), j.astype(np.int64), keys


def _edge_overlaps(rng, half, est, state, box, per, i, j, keys, open_keys, margin, width):
    """Overlaps at the band edges of each pair: 0, -0, +-margin, +-B and their neighbours."""
    big = np.full(i.shape[0], 10 * margin)
    b_pair = tolerance(half, est, state[:, V:V + 3], box, per, i, j, keys, big * 0,
                       open_keys, np.inf, width)  # each pair's threshold within the margin
    pick = rng.integers(0, 12, i.shape[0])
    choices = np.stack([
        b_pair, -b_pair, np.nextafter(b_pair, np.inf), np.nextafter(b_pair, -np.inf),
        np.nextafter(-b_pair, np.inf), np.nextafter(-b_pair, -np.inf),
        np.zeros_like(b_pair), -np.zeros_like(b_pair),
        np.full_like(b_pair, margin), np.full_like(b_pair, -margin),
        np.full_like(b_pair, np.nextafter(margin, np.inf)),
        rng.uniform(-2 * margin, 2 * margin, b_pair.shape[0])])
    return choices[pick, np.arange(i.shape[0])]


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("first", [False, True])
@pytest.mark.parametrize("back", [False, True])
def test_fused_step_equals_the_separate_kernels_and_the_twins(seed, first, back):
    rng, ids, est, state, half, i, j, keys = _system(seed)
    box = np.array([[0.0, 0.013], [0.0, 0.001], [0.0, 0.013]])
    per = (False, False, True) if seed % 2 else (False, False, False)
    open_keys = np.sort(rng.choice(keys, keys.shape[0] // 3, replace=False))
    width = 0.0 if first else float(rng.choice([1.0, 1.7]))
    # margins below, at and above the largest threshold
    bmax = width * np.sqrt(((half[i] + half[j]) ** 2).sum(axis=1)).max()
    margin = float([bmax, 0.5 * bmax, 3.5 * half.max() * max(width, 1.0), 1e-8][seed % 4])
    ov = _edge_overlaps(rng, half, est, state, box, per, i, j, keys, open_keys, margin,
                        max(width, 1.0))
    prev = (open_keys, rng.integers(-1, 50, open_keys.size),
            rng.uniform(0, 1e-7, open_keys.size), rng.integers(0, 5, open_keys.size)
            .astype(np.int8))
    prev_ids = ids[rng.random(ids.size) < 0.85]
    prev_state = np.hstack([np.zeros((prev_ids.size, 6)), rng.normal(0, 0.5, (prev_ids.size, 3)),
                            rng.normal(0, 50, (prev_ids.size, 3))])
    prev_state[::3, A:A + 3] = np.nan
    ended = np.sort(rng.choice(keys, 15, replace=False))
    rad = np.full(ids.size, R) + rng.uniform(-1e-7, 1e-7, ids.size)
    args = (prev, ids, i, j, ov, est, state, box, per, margin, width, 100, first, back, rad,
            prev_ids, prev_state, ended)
    ws = ContactWorkspace(views=True)
    got = kinematic_update_contacts(*prev, ids, i, j, ov, est, state, box, per, margin, width,
                                    100, first, 4, back, rad, prev_ids, prev_state, DT, ended,
                                    workspace=ws)
    fresh = kinematic_update_contacts(*prev, ids, i, j, ov, est, state, box, per, margin,
                                      width, 100, first, 4, back, rad, prev_ids, prev_state,
                                      DT, ended)
    sep = _separate(*args)
    twin = _twins(*args)
    names = ("keys", "begin", "peak", "flags", "begins", "begin_pairs", "ends")
    for name, g, f, s, t in zip(names, got, fresh, sep, twin, strict=True):
        np.testing.assert_array_equal(g, s, err_msg=f"{name}: fused vs separate kernels")
        np.testing.assert_array_equal(f, s, err_msg=f"{name}: without a workspace")
        np.testing.assert_array_equal(g, t, err_msg=f"{name}: fused vs NumPy twins")
    # the inputs exercise every branch: begins, ends, kept, and (not first) back-dated
    keys, begin, begins, ends = got[0], got[1], got[4], got[6]
    assert ends.size and keys.size > begins.size
    assert bool(begins.size) != first
    if back and not first:
        assert (begin[begins] == 99).any() and (begin[begins] == 100).any()


def test_fused_step_rejects_bad_rows_and_ids_like_row_pair_keys():
    ids = np.array([1, 2, 3], dtype=np.int64)
    st = np.zeros((3, 12))
    est = np.zeros((3, 3))
    box = np.array([[0, 1.0]] * 3)
    e = np.empty(0, dtype=np.int64)

    def call(ids, i, j):
        return kinematic_update_contacts(e, e, np.empty(0), np.empty(0, np.int8), ids, i, j,
                                         np.zeros(len(i)), est, st, box, (False,) * 3, 0.0, 1.0,
                                         5, False, 4, False, np.full(3, R), e, st[:0], DT, e)

    with pytest.raises(ParameterError, match="row indices"):
        call(ids, np.array([0]), np.array([3]))
    with pytest.raises(ParameterError, match="particle ids"):
        call(np.array([1, 2, 2**31], dtype=np.int64), np.array([0, 1]), np.array([1, 2]))
    with pytest.raises(ParameterError, match="1-D"):
        call(ids, np.array([0, 1]), np.array([1]))


# ------------------------------------------------------------------ the table quantum
def _decade_edges() -> np.ndarray:
    p10 = _POW10[20:-20]  # 1e-310 .. 1e288
    rng = np.random.default_rng(11)
    return np.concatenate([
        p10, np.nextafter(p10, 0), np.nextafter(p10, np.inf), -p10, -np.nextafter(p10, 0),
        np.ldexp(1.0, np.arange(-1070, 1020)), np.nextafter(np.ldexp(1.0, np.arange(-1070, 1020)),
                                                            0),
        [0.0, -0.0, 5e-324, 2.2e-308, np.finfo(float).max, np.inf, -np.inf, np.nan],
        rng.uniform(-1, 1, 6000) * 10.0 ** rng.integers(-300, 300, 6000)])


@pytest.mark.parametrize("digits", [1, 3, 6, 8, 12, 15, 17])
def test_bounds_quantum_is_the_scalar_quantum_bit_for_bit(digits):
    """The table of the bounds kernel against tolerances._quantum at every decade edge."""
    vals = _decade_edges()
    vals = vals[vals.size % 3:]  # whole rows, the random values last
    pos = vals.reshape(-1, 3)
    n = pos.shape[0]
    zero = (np.zeros(n),) * 3
    with np.errstate(invalid="ignore", over="ignore"):
        st, est, half, _, _ = kinematic_bounds(np.empty(0, np.int64), np.empty((0, 12)),
                                               np.arange(n), pos, zero, None, None, DT, False,
                                               digits)
        q = np.array([_quantum(v, digits, _POW10) for v in vals]).reshape(-1, 3)
        h = 0.5 * (1.0 + 1e-9) * q
        np.testing.assert_array_equal(st[:, LO:LO + 3], pos - h)
        np.testing.assert_array_equal(st[:, HI:HI + 3], pos + h)
    # and the scalar quantum against decimal formatting (the twin) off the decade edges,
    # where a power of ten that is not a double makes the decade a matter of convention
    rand = np.zeros(vals.size, dtype=bool)
    rand[-6000:] = True
    rand &= (np.abs(vals) < 1e300) & (np.abs(vals) > 1e-290)
    np.testing.assert_allclose(q.ravel()[rand], quantum(vals[rand], digits), rtol=1e-14)
