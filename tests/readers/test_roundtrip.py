"""write_dump -> open_dump round trips (hypothesis): shuffled ids, changing N, precisions,
compression, scaled/unwrapped coordinates and triclinic boxes."""

from __future__ import annotations

import tempfile
from pathlib import Path
from unittest import mock

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from collisio.readers import _parallel, open_dump, write_dump
from collisio.readers.frame import Frame

finite = st.floats(
    min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False, allow_subnormal=False
)


@st.composite
def trajectories(draw):
    n_frames = draw(st.integers(1, 4))
    step = draw(st.integers(0, 10**6))
    frames = []
    for _ in range(n_frames):
        n = draw(st.integers(0, 12))  # changing N, empty frames included
        ids = np.array(
            draw(st.lists(st.integers(1, 10**6), min_size=n, max_size=n, unique=True)),
            dtype=np.int64,
        )
        cols = {
            "id": ids,
            "type": np.array(
                draw(st.lists(st.integers(1, 4), min_size=n, max_size=n)), dtype=np.int64
            ),
        }
        for c in ("x", "y", "z", "vx"):
            cols[c] = np.array(draw(st.lists(finite, min_size=n, max_size=n)), dtype=np.float64)
        box = np.array([[-1.0, 2.0], [0.0, 0.5], [-3.0, 7.25]])
        frames.append(Frame(step, box, (True, False, True), ids, cols))
        step += draw(st.integers(1, 1000))
    return frames


def _sorted(f: Frame) -> Frame:
    order = np.argsort(f.ids)
    cols = {k: v[order] for k, v in f.columns.items()}
    return Frame(f.step, f.box, f.periodic, cols["id"], cols)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    trajectories(),
    st.sampled_from(["%.17g", "%g", "%.10g", "%.15g", "%.6e"]),
    st.sampled_from(["", ".gz", ".bz2", ".xz"]),
    st.integers(1, 2),
    st.sampled_from([97, 4096, _parallel.RANGE_BYTES]),
)
def test_roundtrip(frames, fmt, suffix, threads, range_bytes):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"d.dump{suffix}"
        write_dump(path, frames, fmt=fmt)  # rows in the drawn (unsorted) id order
        traj = open_dump(str(path), threads=threads)
        # threads=2: byte ranges (plain) or decompressed blocks (compressed) of this size
        with mock.patch.object(_parallel, "RANGE_BYTES", range_bytes):
            got = list(traj)
        assert [f.step for f in got] == [f.step for f in frames]
        assert len(traj) == len(frames)
        for g, f in zip(got, frames, strict=True):
            ref = _sorted(f)
            np.testing.assert_array_equal(g.ids, ref.ids)
            for c in ("type", "x", "y", "z", "vx"):
                want = ref.columns[c]
                if want.dtype.kind == "f":
                    want = np.array([float(fmt % v) for v in want])  # what the text says
                assert np.array_equal(g.columns[c], want), c
            np.testing.assert_array_equal(g.box, f.box)
            assert g.periodic == (True, False, True)


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.floats(0, 1, allow_nan=False), min_size=3, max_size=30),
    st.booleans(),
)
def test_scaled_and_unwrapped_coordinates(vals, triclinic):
    n = len(vals) // 3
    v = np.array(vals[: 3 * n]).reshape(3, n)
    ids = np.arange(1, n + 1, dtype=np.int64)
    box = np.array([[-1.0, 2.0], [0.5, 1.5], [0.0, 4.0]])
    tilt = np.array([0.25, -0.5, 0.125]) if triclinic else None
    cols = {"id": ids, "xs": v[0], "ys": v[1], "zs": v[2], "xu": v[0] * 7 - 3}
    frame = Frame(10, box, (True, True, False), ids, cols, tilt)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.dump"
        write_dump(path, frame, fmt="%.17g")
        g = open_dump(str(path))[0]
    lx, ly, lz = box[:, 1] - box[:, 0]
    xy, xz, yz = tilt if triclinic else (0.0, 0.0, 0.0)
    # x comes from xu (unwrapped, absolute) which has priority over xs
    np.testing.assert_array_equal(g.columns["x"], v[0] * 7 - 3)
    np.testing.assert_allclose(
        g.columns["y"], box[1, 0] + v[1] * ly + v[2] * yz, rtol=0, atol=1e-15
    )
    np.testing.assert_allclose(g.columns["z"], box[2, 0] + v[2] * lz, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(g.box, box)
    if triclinic:
        np.testing.assert_array_equal(g.tilt, tilt)
    else:
        assert g.tilt is None


def test_scaled_x_uses_the_triclinic_formula(tmp_path):
    ids = np.array([1, 2], dtype=np.int64)
    cols = {
        "id": ids,
        "xs": np.array([0.5, 1.0]),
        "ys": np.array([0.5, 0.0]),
        "zs": np.array([1.0, 0.5]),
    }
    box = np.array([[0.0, 2.0], [0.0, 1.0], [0.0, 4.0]])
    frame = Frame(1, box, (True, True, True), ids, cols, np.array([0.5, 1.0, 0.25]))
    write_dump(tmp_path / "t.dump", frame, fmt="%.17g")
    text = (tmp_path / "t.dump").read_text()
    # LAMMPS writes the bounding box: xlo + min(0, xy, xz, xy+xz) .. xhi + max(...)
    assert "ITEM: BOX BOUNDS xy xz yz pp pp pp\n0 3.5 0.5\n0 1.25 1\n0 4 0.25\n" in text
    g = open_dump(str(tmp_path / "t.dump"))[0]
    # x = xlo + xs*lx + ys*xy + zs*xz ; y = ylo + ys*ly + zs*yz ; z = zlo + zs*lz
    np.testing.assert_array_equal(g.columns["x"], [0 + 1.0 + 0.25 + 1.0, 2.0 + 0.0 + 0.5])
    np.testing.assert_array_equal(g.columns["y"], [0.5 + 0.25, 0.0 + 0.125])
    np.testing.assert_array_equal(g.columns["z"], [4.0, 2.0])
