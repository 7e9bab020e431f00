"""One conformance suite, run on every reader path (file layout x compression x access)."""

from __future__ import annotations

import threading
from unittest import mock

import numpy as np
import pytest

from collisio.readers import _parallel, open_dump, write_dump

from ._data import COLS, reference_frames, shuffled

REF = reference_frames()

LAYOUTS = ["text", "gz", "bz2", "xz", "multi", "series", "series_gz"]
ACCESS = [
    "iter",
    "iter_threads",
    "iter_threads_one_range",
    "index",
    "negative_index",
    "slice",
    "fancy",
]


def _write(layout: str, tmp) -> str | list[str]:
    frames = [shuffled(f, k) for k, f in enumerate(REF)]
    if layout in ("text", "gz", "bz2", "xz"):
        suffix = "" if layout == "text" else "." + layout
        path = tmp / f"dump.liggghts{suffix}"
        write_dump(path, frames, fmt="%.17g", columns=COLS)
        return str(path)
    if layout == "multi":
        # name order (a, b, c) differs from step order (c, a, b)
        parts = {"b": frames[3:5], "c": frames[:3], "a": frames[5:]}
        for name, part in parts.items():
            write_dump(tmp / f"run_{name}.dump", part, fmt="%.17g", columns=COLS)
        return [str(tmp / "run_a.dump"), str(tmp / "run_b.dump"), str(tmp / "run_c.dump")]
    suffix = ".gz" if layout == "series_gz" else ""
    for f in frames:  # dump.0, dump.100, ..., dump.800: letters order != step order
        write_dump(tmp / f"dump.{f.step}.liggghts{suffix}", f, fmt="%.17g", columns=COLS)
    return str(tmp / f"dump.*.liggghts{suffix}")


@pytest.fixture(scope="module", params=LAYOUTS)
def opened(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(request.param)
    return open_dump(_write(request.param, tmp))


def _frames(traj, access: str):
    n = len(REF)
    if access == "iter":
        return list(traj.iter_frames(threads=1)), list(range(n))
    if access == "iter_threads":
        with mock.patch.object(_parallel, "RANGE_BYTES", 500):  # many byte ranges
            return list(traj.iter_frames(threads=2)), list(range(n))
    if access == "iter_threads_one_range":
        return list(traj.iter_frames(threads=2)), list(range(n))
    if access == "index":
        return [traj[i] for i in (3, 0, 6, 1)], [3, 0, 6, 1]
    if access == "negative_index":
        return [traj[-1], traj[-n]], [n - 1, 0]
    if access == "slice":
        sub = traj[1::2]
        assert len(sub) == len(range(1, n, 2))
        np.testing.assert_array_equal(sub.steps, [REF[i].step for i in range(1, n, 2)])
        return list(sub), list(range(1, n, 2))
    sub = traj[[5, 2]]
    return list(sub), [5, 2]


class TestConformance:
    def test_trajectory_metadata(self, opened):
        assert len(opened) == len(REF)
        np.testing.assert_array_equal(opened.steps, [f.step for f in REF])
        assert opened.steps.dtype == np.int64
        assert opened.step_interval == 100  # one gap of 300 is not the interval
        assert opened.columns == COLS
        assert opened.precision == 17
        np.testing.assert_array_equal(opened.natoms, [f.natoms for f in REF])

    @pytest.mark.parametrize("access", ACCESS)
    def test_frames_exact(self, opened, access):
        got, which = _frames(opened, access)
        assert len(got) == len(which)
        for frame, k in zip(got, which, strict=True):
            ref = REF[k]
            assert frame.step == ref.step
            assert frame.ids.dtype == np.int64
            np.testing.assert_array_equal(frame.ids, ref.ids)
            assert np.all(np.diff(frame.ids) > 0)
            assert set(frame.columns) == set(COLS)
            for name in COLS:
                a, b = frame.columns[name], ref.columns[name]
                assert a.dtype == (np.int64 if name in ("id", "type") else np.float64), name
                assert np.array_equal(a.view(np.int64), b.view(np.int64)), name  # bit for bit
            np.testing.assert_array_equal(frame.box, ref.box)
            assert frame.periodic == (False, False, True)
            assert frame.tilt is None
            assert frame.precision == 17
            assert frame.source in opened.files
            np.testing.assert_array_equal(
                frame.positions, np.column_stack([ref.columns[c] for c in "xyz"])
            )
            np.testing.assert_array_equal(frame.radius, ref.columns["radius"])

    def test_out_of_range_index(self, opened):
        with pytest.raises(IndexError, match="out of range"):
            opened[len(REF)]

    def test_iterates_twice_identically(self, opened):
        a = [f.step for f in opened]
        b = [f.step for f in opened]
        assert a == b == [f.step for f in REF]

    def test_early_stop_leaves_no_threads(self, opened):
        before = threading.active_count()
        it = opened.iter_frames(threads=2)
        assert next(it).step == REF[0].step
        it.close()
        assert threading.active_count() == before


def test_multi_file_order_is_by_first_step(tmp_path):
    paths = _write("multi", tmp_path)
    traj = open_dump(list(reversed(paths)))
    assert [p.rsplit("/", 1)[1] for p in traj.files] == ["run_c.dump", "run_b.dump", "run_a.dump"]
