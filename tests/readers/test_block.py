"""FrameBlock: frames <-> one flat block, exactly (the contract of the block paths)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from collisio.readers import FrameBlock, open_dump

FIXTURE = Path(__file__).resolve().parents[2] / "fixtures" / "silo_D3_clog" / "traj.dump.gz"


def _frames(n: int):
    t = open_dump(str(FIXTURE))
    return [t[k] for k in range(n)]


def test_round_trip_is_exact():
    frames = _frames(5)
    block = FrameBlock.from_frames(frames)
    assert block.n_frames == 5
    np.testing.assert_array_equal(block.natoms, [f.natoms for f in frames])
    assert block.offsets[-1] == sum(f.natoms for f in frames)
    for f, g in zip(frames, block.frames(), strict=True):
        assert g.step == f.step and g.periodic == f.periodic and g.source == f.source
        assert g.precision == f.precision and g.tilt is None and g.time is None
        np.testing.assert_array_equal(g.box, f.box)
        np.testing.assert_array_equal(g.ids, f.ids)
        assert list(g.columns) == list(f.columns)
        for c in f.columns:
            assert g.columns[c].dtype == f.columns[c].dtype
            np.testing.assert_array_equal(g.columns[c], f.columns[c])


def test_sub_block_is_the_block_of_those_frames():
    frames = _frames(6)
    whole = FrameBlock.from_frames(frames)
    part = whole.sub(2, 5)
    ref = FrameBlock.from_frames(frames[2:5])
    np.testing.assert_array_equal(part.offsets, ref.offsets)
    np.testing.assert_array_equal(part.steps, ref.steps)
    np.testing.assert_array_equal(part.boxes, ref.boxes)
    np.testing.assert_array_equal(part.ids, ref.ids)
    for c in ref.columns:
        np.testing.assert_array_equal(part.columns[c], ref.columns[c])
    with pytest.raises(ValueError, match="frames 3:3"):
        whole.sub(3, 3)


def test_frames_that_cannot_share_a_block_are_refused():
    frames = _frames(2)
    with pytest.raises(ValueError, match="at least one"):
        FrameBlock.from_frames([])
    f = frames[1]
    other = type(f)(step=f.step, box=f.box, periodic=(True, True, True), ids=f.ids,
                    columns=f.columns, source=f.source, precision=f.precision)
    with pytest.raises(ValueError, match="periodicity"):
        FrameBlock.from_frames([frames[0], other])
    timed = type(f)(step=f.step, box=f.box, periodic=f.periodic, ids=f.ids,
                    columns=f.columns, source=f.source, precision=f.precision, time=0.5)
    with pytest.raises(ValueError, match="time"):
        FrameBlock.from_frames([frames[0], timed])


def test_frames_of_several_files_keep_their_source():
    frames = _frames(4)
    named = [type(f)(step=f.step, box=f.box, periodic=f.periodic, ids=f.ids,
                     columns=f.columns, source=f"dump{f.step}.liggghts",
                     precision=f.precision) for f in frames]
    block = FrameBlock.from_frames(named)
    assert [g.source for g in block.frames()] == [f.source for f in named]
    assert [g.source for g in block.sub(1, 3).frames()] == [f.source for f in named[1:3]]
    assert block.sub(2, 4).source == named[2].source
    assert FrameBlock.from_frames(frames).frame_sources is None
    joined = FrameBlock.concat([FrameBlock.from_frames([f]) for f in named])
    ref = FrameBlock.from_frames(named)
    assert joined.frame_sources == ref.frame_sources
    for name in ("steps", "offsets", "boxes", "ids", "precisions"):
        np.testing.assert_array_equal(getattr(joined, name), getattr(ref, name))
    for c in ref.columns:
        assert joined.columns[c].dtype == ref.columns[c].dtype
        np.testing.assert_array_equal(joined.columns[c], ref.columns[c])
    with pytest.raises(ValueError, match="at least one"):
        FrameBlock.concat([])
    f = named[0]
    as_float = type(f)(step=f.step, box=f.box, periodic=f.periodic, ids=f.ids,
                       columns={**f.columns, "id": f.columns["id"].astype(np.float64)},
                       source=f.source, precision=f.precision)
    other = FrameBlock.from_frames([as_float])
    assert not ref.joins(other)  # a column of another dtype: no silent upcast
    with pytest.raises(ValueError, match="differs"):
        FrameBlock.concat([ref, other])


def test_tilts_and_times_travel_with_the_frames():
    f = _frames(1)[0]
    made = [type(f)(step=f.step + k, box=f.box, periodic=f.periodic, ids=f.ids,
                    columns=f.columns, source=f.source, precision=None,
                    tilt=np.array([0.001 * k, 0.0, -0.002]), time=1e-5 * k)
            for k in range(3)]
    block = FrameBlock.from_frames(made)
    assert block.times.shape == (3,) and block.tilts.shape == (3, 3)
    for g, m in zip(block.sub(1, 3).frames(), made[1:], strict=True):
        assert g.time == m.time and g.precision is None
        np.testing.assert_array_equal(g.tilt, m.tilt)
