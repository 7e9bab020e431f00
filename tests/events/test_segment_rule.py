"""Where the extraction cuts a store into segments, and what a resumed store keeps.

By default a segment closes once its frames hold DEFAULT_SEGMENT_GRAINS grains
in all; ``segment_frames`` cuts at multiples of the frame count (the only rule
of stores made before ``segment_grains``, which resume with it).  The tables do
not depend on the cut.
"""

from __future__ import annotations

import json

import pytest

from collisio.errors import StoreError
from collisio.store import EventStore
from collisio.workflows.extraction import DEFAULT_SEGMENT_GRAINS, extract

from .gas import gas_frames

FRAMES = gas_frames(30, n=500, seed=4)  # 500 grains a frame
OPTS = {"dt": 1e-5, "geometry": {}, "material": {}, "dump_interval": 1, "prefetch": 0,
        "background_commits": False}
TABLES = ("contact_begin", "contact_end", "frames")


def _store(path, frames, **kw):
    extract(frames, path, **OPTS, **kw)
    return EventStore.open(path)


def _tables(st):
    return {t: st.table(t) for t in TABLES}


def _same_tables(a, b):
    ta, tb = _tables(a), _tables(b)
    for t in TABLES:
        assert ta[t].equals(tb[t]), t


def _cut(st):
    return [s["n_frames"] for s in st.segments]


def test_default_rule_is_by_grains(tmp_path):
    st = _store(tmp_path / "d", FRAMES)
    assert st.attrs["segment_grains"] == DEFAULT_SEGMENT_GRAINS
    assert st.attrs["segment_frames"] is None
    assert _cut(st) == [30]  # 15,000 grain-frames: one segment


def test_grains_close_a_segment_once_reached(tmp_path):
    # 1700 grains are reached at the 4th frame of 500: segments of 4 frames
    st = _store(tmp_path / "g", FRAMES, segment_grains=1700)
    assert _cut(st) == [4] * 7 + [2]
    assert st.attrs["segment_grains"] == 1700 and st.attrs["segment_frames"] is None
    _same_tables(st, _store(tmp_path / "d", FRAMES))
    _same_tables(st, _store(tmp_path / "f", FRAMES, segment_frames=7))


def test_frames_rule_cuts_at_multiples(tmp_path):
    st = _store(tmp_path / "f", FRAMES, segment_frames=7)
    assert _cut(st) == [7, 7, 7, 7, 2]
    assert st.attrs["segment_frames"] == 7 and st.attrs["segment_grains"] is None


def test_resume_keeps_the_store_rule(tmp_path):
    path = tmp_path / "r"
    _store(path, FRAMES[:13], segment_grains=1700)
    st = _store(path, FRAMES)  # no rule given: the store's
    assert st.attrs["segment_grains"] == 1700
    assert _cut(st) == [4, 4, 4, 1, 4, 4, 4, 4, 1]
    _same_tables(st, _store(tmp_path / "one", FRAMES))


def test_store_from_before_segment_grains_resumes_every_n_frames(tmp_path):
    path = tmp_path / "old"
    _store(path, FRAMES[:13], segment_frames=5)
    manifest = path / "manifest.json"
    m = json.loads(manifest.read_text())
    del m["attrs"]["segment_grains"]  # as such a store has it
    manifest.write_text(json.dumps(m))
    st = _store(path, FRAMES)
    assert st.attrs["segment_frames"] == 5
    assert _cut(st) == [5, 5, 3, 2, 5, 5, 5]  # at multiples of 5 of the store's frames
    _same_tables(st, _store(tmp_path / "one", FRAMES))


@pytest.mark.parametrize("kw", [{"segment_frames": 5}, {"segment_grains": 2000},
                                {"segment_frames": 4, "segment_grains": 1700}])
def test_resume_with_another_rule_is_refused(tmp_path, kw):
    path = tmp_path / "x"
    _store(path, FRAMES[:13], segment_grains=1700)
    with pytest.raises(StoreError, match="resume with the same values"):
        _store(path, FRAMES, **kw)


@pytest.mark.parametrize("kw", [{"segment_frames": 0}, {"segment_grains": -1}])
def test_rule_values_are_checked(tmp_path, kw):
    from collisio.errors import ParameterError

    with pytest.raises(ParameterError, match="must be >= 1"):
        _store(tmp_path / "v", FRAMES[:3], **kw)
