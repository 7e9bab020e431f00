"""The numba kernels against their brute-force NumPy twins (tests/events/naive.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from collisio.errors import ParameterError
from collisio.events.kernels import (
    find_contacts,
    match_sorted,
    pair_keys,
    row_pair_keys,
    split_keys,
)

from . import naive


def _random_system(seed, n, periodic, poly):
    rng = np.random.default_rng(seed)
    length = np.array([0.012, 0.004, 0.02]) * rng.uniform(0.8, 1.2, 3)
    box = np.column_stack([-0.003 * np.ones(3), -0.003 + length])
    pos = box[:, 0] + rng.random((n, 3)) * length
    # along periodic axes, also put some positions outside the box (wrapped by the kernel)
    for a in range(3):
        if periodic[a]:
            pos[: n // 5, a] += length[a] * rng.choice([-1, 1], n // 5)
    r = 0.0005 * (rng.uniform(0.6, 1.4, n) if poly else np.ones(n))
    return pos, r, box


@pytest.mark.parametrize("periodic", [(False, False, False), (False, False, True),
                                      (True, True, True), (True, False, False)])
@pytest.mark.parametrize("poly", [False, True])
@pytest.mark.parametrize("margin", [0.0, 2e-5])
def test_contacts_equal_brute_force(periodic, poly, margin):
    for seed in range(3):
        pos, r, box = _random_system(seed, 600, periodic, poly)
        got = find_contacts(pos, r, box, periodic, margin)
        want = naive.contacts(pos, r, box, periodic, margin)
        assert len(want[0]) > 50  # the case has contacts to compare
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_allclose(got[2], want[2], rtol=0, atol=1e-15)
        np.testing.assert_allclose(got[3], want[3], rtol=0, atol=1e-15)
        np.testing.assert_allclose(got[4], want[4], rtol=0, atol=1e-12)


def test_thin_periodic_axis_single_cell():
    # a periodic axis shorter than 3 cells falls back to a per-pair minimum image
    rng = np.random.default_rng(5)
    box = np.array([[0.0, 0.03], [0.0, 0.0023], [0.0, 0.03]])
    pos = box[:, 0] + rng.random((800, 3)) * (box[:, 1] - box[:, 0])
    r = np.full(800, 0.0005)
    per = (False, True, False)
    got = find_contacts(pos, r, box, per)
    want = naive.contacts(pos, r, box, per)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])
    np.testing.assert_allclose(got[2], want[2], atol=1e-15)


def test_two_spheres_exact_values():
    pos = np.array([[0.0, 0.0, 0.0], [0.0009, 0.0, 0.0]])
    r = np.array([0.0005, 0.0005])
    i, j, ov, cp, nv = find_contacts(pos, r, np.zeros((3, 2)) + [0, 1])
    assert i.tolist() == [0] and j.tolist() == [1]
    assert ov[0] == pytest.approx(1e-4, abs=1e-18)
    # surfaces at 0.0005 (of 0) and 0.0004 (of 1): midpoint 0.00045
    assert cp[0].tolist() == pytest.approx([0.00045, 0.0, 0.0], abs=1e-18)
    assert nv[0].tolist() == [1.0, 0.0, 0.0]


def test_touching_exactly_is_not_contact():
    pos = np.array([[0.0, 0.0, 0.0], [0.001, 0.0, 0.0]])
    out = find_contacts(pos, np.full(2, 0.0005), np.array([[0, 1], [0, 1], [0, 1.0]]))
    assert out[0].size == 0


def test_contact_across_periodic_wrap():
    box = np.array([[0.0, 0.01], [0.0, 0.01], [0.0, 0.01]])
    pos = np.array([[0.005, 0.005, 0.0002], [0.005, 0.005, 0.0094]])  # 0.0008 apart via z
    r = np.full(2, 0.0005)
    i, j, ov, cp, nv = find_contacts(pos, r, box, (False, False, True))
    assert (i.tolist(), j.tolist()) == ([0], [1])
    assert ov[0] == pytest.approx(0.0002, abs=1e-15)
    assert nv[0, 2] == -1.0  # from 0 to 1 through the bottom face
    assert cp[0, 2] == pytest.approx(0.01 - 0.0002, abs=1e-15)  # wrapped into the box
    assert find_contacts(pos, r, box, (False, False, False))[0].size == 0


def test_contacts_bad_input():
    with pytest.raises(ParameterError, match="shape"):
        find_contacts(np.zeros((3, 2)), np.zeros(3), np.zeros((3, 2)))
    with pytest.raises(ParameterError, match="twice the contact cut-off"):
        find_contacts(np.zeros((2, 3)), np.full(2, 0.0005),
                      np.array([[0, 0.0015], [0, 1], [0, 1]]), (True, False, False))
    with pytest.raises(ParameterError, match="NaN or inf"):
        find_contacts(np.full((2, 3), np.nan), np.full(2, 0.0005), np.zeros((3, 2)))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_scan_equals_numpy_and_flags_every_non_finite_value(bad):
    from collisio.events.kernels.search import _scan

    rng = np.random.default_rng(2)
    pos = rng.normal(0.0, 0.01, (1001, 3))
    r = rng.uniform(0.0004, 0.0006, 1001)
    ext = np.zeros((2, 3))
    ok, rmin, rmax = _scan(pos, r, ext)
    assert ok and rmin == r.min() and rmax == r.max()
    np.testing.assert_array_equal(ext, np.stack([pos.min(0), pos.max(0)]))
    for row, col in [(0, 0), (500, 1), (1000, 2)]:
        p = pos.copy()
        p[row, col] = bad
        assert not _scan(p, r, np.zeros((2, 3)))[0]
    q = r.copy()
    q[999] = bad
    assert not _scan(pos, q, np.zeros((2, 3)))[0]
    empty = np.full((2, 3), 7.0)
    assert _scan(pos[:0], r[:0], empty) == (True, np.inf, 0.0)
    assert np.all(empty == 7.0)  # unchanged when N = 0


def test_empty_and_single():
    for n in (0, 1):
        out = find_contacts(np.zeros((n, 3)), np.full(n, 0.0005), np.zeros((3, 2)))
        assert all(a.shape[0] == 0 for a in out)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 200), max_size=60, unique=True),
       st.lists(st.integers(0, 200), max_size=60, unique=True))
def test_match_equals_naive(a, b):
    prev = np.array(sorted(a), dtype=np.int64)
    cur = np.array(sorted(b), dtype=np.int64)
    got = match_sorted(prev, cur)
    want = naive.match(prev, cur)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[1], want[1])


def test_pair_keys_roundtrip_and_order():
    i = np.array([1, 1, 2, 7, 2**31 - 2])
    j = np.array([2, 9, 3, 8, 2**31 - 1])
    k = pair_keys(i, j)
    assert np.all(np.diff(k) > 0)
    ii, jj = split_keys(k)
    assert ii.tolist() == i.tolist() and jj.tolist() == j.tolist()
    with pytest.raises(ParameterError):
        pair_keys(np.array([2**31]), np.array([2**31 + 1]))


def test_row_pair_keys_equals_numpy_twin():
    ids = np.array([3, 5, 11, 2**31 - 1], dtype=np.int64)
    i = np.array([0, 0, 1, 2], dtype=np.int64)
    j = np.array([1, 3, 2, 3], dtype=np.int64)
    got = row_pair_keys(ids, i, j)
    want = ids[i] * 2**32 + ids[j]  # the twin: plain NumPy arithmetic
    assert got.tolist() == want.tolist()
    assert got.tolist() == [3 * 2**32 + 5, 3 * 2**32 + 2**31 - 1, 5 * 2**32 + 11,
                            11 * 2**32 + 2**31 - 1]
    assert row_pair_keys(ids, i[:0], j[:0]).shape == (0,)
    with pytest.raises(ParameterError, match="row indices"):
        row_pair_keys(ids, np.array([0]), np.array([4]))
    with pytest.raises(ParameterError, match="row indices"):
        row_pair_keys(ids, np.array([-1]), np.array([1]))
    with pytest.raises(ParameterError, match="pair keys"):
        row_pair_keys(np.array([1, 2**31]), np.array([0]), np.array([1]))


def test_near_tolerance_equals_the_masked_numpy_twin():
    from collisio.events.kernels import near_tolerance
    from collisio.events.precision import coordinate_quantum

    rng = np.random.default_rng(5)
    pos = rng.uniform(-0.05, 0.12, (40, 3))
    ii = rng.integers(0, 40, 300)
    jj = rng.integers(0, 40, 300)
    ov = rng.uniform(-3e-7, 3e-7, 300)
    margin, width = 1.5e-7, 1.7
    # twin: the quanta of the printed coordinates, averaged per axis, only within the margin
    h = 0.5 * (coordinate_quantum(pos[ii], 6) + coordinate_quantum(pos[jj], 6))
    want = np.where(np.abs(ov) <= margin, width * np.sqrt((h * h).sum(axis=1)), 0.0)
    got = near_tolerance(pos, ii, jj, ov, margin, width, 6)
    assert 0 < np.count_nonzero(got) < 300
    np.testing.assert_allclose(got, want, rtol=1e-15, atol=0)
    buf = np.full(400, 9.0)
    again = near_tolerance(pos, ii, jj, ov, margin, width, 6, out=buf)
    assert np.shares_memory(again, buf) and again.tolist() == got.tolist()


def test_pair_tolerance_equals_numpy_formula():
    from collisio.events.precision import coordinate_quantum, pair_tolerance

    rng = np.random.default_rng(2)
    pos = rng.uniform(-0.2, 0.2, (300, 3)) * 10.0 ** rng.integers(-3, 1, (300, 3))
    i = rng.integers(0, 300, 500)
    j = rng.integers(0, 300, 500)
    for digits in (6, 8):
        q = coordinate_quantum(pos, digits)
        want = np.sqrt((((q[i] + q[j]) / 2) ** 2).sum(axis=1))
        np.testing.assert_allclose(pair_tolerance(pos, i, j, digits), want, rtol=1e-12)
    # %g of 0.025 m: quantum 1e-7 m per coordinate
    assert coordinate_quantum(np.array([0.025]), 6)[0] == pytest.approx(1e-7, rel=1e-12)


def test_import_compiles_nothing():
    import subprocess
    import sys

    code = ("import collisio.events, collisio.store\n"
            "from collisio.events.kernels import diff, keys, search, tolerances\n"
            "mods = (diff, keys, search, tolerances)\n"
            "ds = [getattr(m, n) for m in mods for n in dir(m)\n"
            "      if hasattr(getattr(m, n), 'signatures')]\n"
            "assert len(ds) > 10, 'no numba dispatchers found'\n"
            "print(sum(len(d.signatures) for d in ds))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "0"


def test_geometry_off_and_subset_geometry():
    from collisio.events.kernels import contact_geometry

    per = (False, True, True)
    pos, r, box = _random_system(3, 600, per, True)
    full = find_contacts(pos, r, box, per)
    i, j, ov, cp, nv = find_contacts(pos, r, box, per, geometry=False)
    assert cp is None and nv is None
    np.testing.assert_array_equal(i, full[0])
    np.testing.assert_array_equal(ov, full[2])
    sub = np.arange(0, i.size, 3)
    want = naive.contacts(pos, r, box, per)
    cps, nvs = contact_geometry(pos, r, box, per, i[sub], j[sub])
    np.testing.assert_allclose(cps, want[3][sub], atol=1e-15)
    np.testing.assert_allclose(nvs, want[4][sub], atol=1e-12)


def test_contact_geometry_rejects_rows_out_of_range():
    from collisio.events.kernels import contact_geometry

    pos = np.zeros((4, 3))
    pos[:, 0] = [0.0, 0.0009, 0.0018, 0.0027]
    r = np.full(4, 0.0005)
    box = np.array([[0.0, 0.01]] * 3)
    cp, nv = contact_geometry(pos, r, box, (False, False, False), [0, 2], [1, 3])
    assert cp[:, 0].tolist() == pytest.approx([0.00045, 0.00225], abs=1e-18)
    assert nv.tolist() == [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
    for i, j in (([0], [4]), ([-1], [1]), ([0, 1], [2])):
        with pytest.raises(ParameterError, match="row indices|one length"):
            contact_geometry(pos, r, box, (False, False, False), i, j)


def test_workspace_reuse_and_pair_buffer_growth():
    from collisio.events.kernels import ContactWorkspace

    ws = ContactWorkspace()
    rng = np.random.default_rng(8)
    for n, span in ((50, 0.0004), (700, 0.02), (30, 0.0003), (900, 0.012)):
        # span 0.4 mm: every pair of 50 spheres overlaps, 1225 pairs > the 4n + 16 buffer
        pos = rng.random((n, 3)) * span
        r = np.full(n, 0.0005)
        box = np.array([[0, 0.03]] * 3)
        got = find_contacts(pos, r, box, (False, False, False), workspace=ws)
        want = naive.contacts(pos, r, box, (False, False, False))
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
        np.testing.assert_allclose(got[2], want[2], atol=1e-15)
    assert ws.pairs.shape[0] >= 2 * 1225


@settings(max_examples=80, deadline=None)
@given(st.lists(st.integers(0, 60), max_size=40, unique=True),
       st.lists(st.integers(0, 60), max_size=40, unique=True),
       st.integers(0, 2**31), st.booleans(), st.booleans())
def test_update_contacts_equals_naive(prev, cur, seed, first, hyst):
    from collisio.events.kernels import update_contacts

    rng = np.random.default_rng(seed)
    pk = np.array(sorted(prev), dtype=np.int64)
    ck = np.array(sorted(cur), dtype=np.int64)
    pb = rng.integers(-1, 50, pk.size)
    pp = rng.uniform(0, 1e-5, pk.size)
    pf = rng.integers(0, 5, pk.size).astype(np.int8)
    ov = rng.uniform(-2e-7, 2e-7, ck.size)
    tol = rng.uniform(0, 1e-7, ck.size) if hyst else np.zeros(ck.size)
    got = update_contacts(pk, pb, pp, pf, ck, ov, tol, 77, first)
    want = naive.update(pk, pb, pp, pf, ck, ov, tol, 77, first)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)


def test_take_pairs_equals_fancy_indexing_and_reuses_the_workspace():
    from collisio.events.kernels import ContactWorkspace, take_pairs

    rng = np.random.default_rng(11)
    ci = rng.integers(0, 100, 50)
    cj = rng.integers(0, 100, 50)
    ov = rng.normal(0, 1e-7, 50)
    keys = rng.integers(0, 2**40, 50)
    sel = np.flatnonzero(ov > 0)
    ws = ContactWorkspace()
    for w in (None, ws, ws):
        got = take_pairs(sel, ci, cj, ov, keys, workspace=w)
        for g, full in zip(got, (ci, cj, ov, keys), strict=True):
            assert g.tolist() == full[sel].tolist()
    assert np.shares_memory(got[2], ws.take_f8) and not np.shares_memory(got[3], ws.take_i8)


def test_update_contacts_with_a_workspace_equals_without():
    from collisio.events.kernels import ContactWorkspace, update_contacts

    rng = np.random.default_rng(12)
    ws = ContactWorkspace()
    for m in (30, 5, 80):
        pk = np.unique(rng.integers(0, 200, m))
        ck = np.unique(rng.integers(0, 200, m))
        args = (pk, rng.integers(-1, 9, pk.size), rng.uniform(0, 1e-5, pk.size),
                rng.integers(0, 5, pk.size).astype(np.int8), ck,
                rng.uniform(-2e-7, 2e-7, ck.size), rng.uniform(0, 1e-7, ck.size), 5, False)
        want = update_contacts(*args)
        got = update_contacts(*args, workspace=ws)
        for g, w in zip(got, want, strict=True):
            assert g.tolist() == w.tolist()


def test_workspace_views_equal_fresh_arrays():
    from collisio.events.kernels import ContactWorkspace

    rng = np.random.default_rng(13)
    pos = rng.random((400, 3)) * 0.01
    r = np.full(400, 0.0005)
    box = np.array([[0, 0.01]] * 3)
    per = (True, False, True)
    fresh_ws, view_ws = ContactWorkspace(), ContactWorkspace(views=True)
    fresh = find_contacts(pos, r, box, per, geometry=False, workspace=fresh_ws)
    view = find_contacts(pos, r, box, per, geometry=False, workspace=view_ws)
    want = naive.contacts(pos, r, box, per)
    assert len(want[0]) > 100
    for a, b, w in zip(fresh[:3], view[:3], want[:3], strict=True):
        assert a.tolist() == b.tolist()
        np.testing.assert_allclose(a, w, rtol=0, atol=1e-15)
    assert np.shares_memory(view[0], view_ws.out_i8) and np.shares_memory(view[2], view_ws.out_f8)
    assert not np.shares_memory(fresh[0], fresh_ws.out_i8)
    # with geometry: the contact points and normals are workspace views too, bit for bit
    # the fresh ones, and they survive a larger frame (the buffer grows)
    for n in (400, 900):
        pos = rng.random((n, 3)) * 0.01
        r = np.full(n, 0.0005)
        fresh = find_contacts(pos, r, box, per, workspace=fresh_ws)
        view = find_contacts(pos, r, box, per, workspace=view_ws)
        for a, b in zip(fresh, view, strict=True):
            assert a.shape == b.shape and a.tobytes() == b.tobytes()
        assert np.shares_memory(view[3], view_ws.geo) and np.shares_memory(view[4], view_ws.geo)
        assert not np.shares_memory(view[3], view[4])
        assert view[3].flags.c_contiguous and view[4].flags.c_contiguous
        assert not np.shares_memory(fresh[3], fresh_ws.geo)


def test_begin_columns_equal_the_numpy_twin():
    from collisio.events.kernels import begin_columns, contact_geometry

    rng = np.random.default_rng(14)
    pos = rng.random((300, 3)) * 0.008
    r = rng.uniform(0.0004, 0.0006, 300)
    box = np.array([[0, 0.008]] * 3)
    per = (False, True, True)
    ids = np.arange(300, dtype=np.int64) * 3 + 1
    ci, cj, ov, *_ = find_contacts(pos, r, box, per, geometry=False)
    b = np.flatnonzero(rng.random(ci.size) < 0.3)
    vel = tuple(rng.normal(0, 0.1, 300) for _ in range(3))
    entered = rng.random(300) < 0.1
    got = begin_columns(pos, r, box, per, ids, ci, cj, ov, b, vel, entered, 1, 2)
    # twin: the array expressions of the extractor
    bi, bj = ci[b], cj[b]
    cp, nv = contact_geometry(pos, r, box, per, bi, bj)
    vn = ((vel[0][bi] - vel[0][bj]) * nv[:, 0] + (vel[1][bi] - vel[1][bj]) * nv[:, 1]
          + (vel[2][bi] - vel[2][bj]) * nv[:, 2])
    flags = np.where(entered[bi] | entered[bj], 2, 0) | 1
    assert b.size > 20 and set(flags.tolist()) == {1, 3}
    assert got["i"].tolist() == ids[bi].tolist() and got["j"].tolist() == ids[bj].tolist()
    for k, a in (("cx", cp[:, 0]), ("cy", cp[:, 1]), ("cz", cp[:, 2]), ("overlap", ov[b]),
                 ("vn", vn)):
        assert got[k].tolist() == a.tolist(), k
    assert got["flags"].dtype == np.int8 and got["flags"].tolist() == flags.tolist()
