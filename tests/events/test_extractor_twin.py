"""The whole extractor against a brute-force twin built from Python sets.

Frames of the synthetic gas (tests/events/gas.py) with particles removed from
and added back to the dumped set, and a gap in the steps; the twin computes the
contact set of every frame with the O(N^2) NumPy contact search and derives
begins, ends, durations, peaks and flags with plain Python.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from collisio.readers.frame import Frame
from collisio.store import EventStore
from collisio.workflows.extraction import extract

from . import naive
from .gas import gas_frames


def _frames():
    out = []
    base = gas_frames(30, n=500, seed=4, interval=10)
    rng = np.random.default_rng(9)
    for k, f in enumerate(base):
        if k == 17:  # a gap: frame 17 is missing
            continue
        keep = rng.random(f.natoms) > (0.05 if k % 4 == 1 else 0.0)
        cols = {c: v[keep] for c, v in f.columns.items()}
        out.append(Frame(step=f.step, box=f.box, periodic=f.periodic, ids=f.ids[keep],
                         columns=cols, source="gas", precision=17))
    return out


def _twin(frames, dt, interval):
    begins, ends = [], []
    open_: dict[tuple[int, int], list] = {}
    prev_ids = None
    prev_step = None
    for n, f in enumerate(frames):
        i, j, ov, cp, _ = naive.contacts(f.positions, f.radius, f.box, f.periodic)
        cur = {(int(f.ids[a]), int(f.ids[b])): o for a, b, o in zip(i, j, ov, strict=True)}
        ids = set(f.ids.tolist())
        gap = prev_step is not None and f.step - prev_step > interval
        for key in sorted(set(open_) - set(cur)):
            b_step, peak, fl = open_.pop(key)
            left = not (key[0] in ids and key[1] in ids)
            flags = fl | (1 if gap else 0) | (2 if left else 0)
            dur = np.nan if b_step < 0 else (f.step - b_step) * dt
            ends.append((f.step, key[0], key[1], b_step, dur, peak, flags))
        for key in sorted(cur):
            if key in open_:
                open_[key][1] = max(open_[key][1], cur[key])
            elif n == 0:
                open_[key] = [-1, cur[key], 4]
            else:
                entered = key[0] not in prev_ids or key[1] not in prev_ids
                flags = (1 if gap else 0) | (2 if entered else 0)
                begins.append((f.step, key[0], key[1], cur[key], flags))
                open_[key] = [f.step, cur[key], 0]
        prev_ids, prev_step = ids, f.step
    return begins, ends


def test_extractor_equals_set_twin(tmp_path):
    frames = _frames()
    extract(frames, tmp_path / "s", dt=1e-5, geometry={}, material={}, dump_interval=10,
            segment_frames=7)
    st = EventStore.open(tmp_path / "s")
    b, e = st.table("contact_begin"), st.table("contact_end")
    tb, te = _twin(frames, 1e-5, 10)
    assert len(tb) > 100 and len(te) > 100
    assert sum(1 for r in tb if r[4] & 2) > 10 and sum(1 for r in tb if r[4] & 1) > 0
    assert b[["step", "i", "j", "flags"]].values.tolist() == [[r[0], r[1], r[2], r[4]]
                                                              for r in tb]
    np.testing.assert_allclose(b["overlap"].values, [r[3] for r in tb], rtol=0, atol=1e-15)
    assert e[["step", "i", "j", "begin_step", "flags"]].values.tolist() == [
        [r[0], r[1], r[2], r[3], r[6]] for r in te]
    np.testing.assert_allclose(e["duration"].values, [r[4] for r in te], rtol=1e-12)
    np.testing.assert_allclose(e["peak_overlap"].values, [r[5] for r in te], atol=1e-15)
    assert st.table("frames")["gap"].sum() == 1


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), n=st.integers(2, 120), n_frames=st.integers(1, 8),
       drop=st.floats(0.0, 0.3), periodic_z=st.booleans(), steps=st.lists(
           st.integers(1, 3), min_size=8, max_size=8))
def test_extractor_equals_twin_property(tmp_path_factory, seed, n, n_frames, drop, periodic_z,
                                        steps):
    rng = np.random.default_rng(seed)
    box = np.array([[0.0, 0.006], [0.0, 0.006], [0.0, 0.006]])
    per = (False, False, periodic_z)
    pos = rng.random((n, 3)) * 0.006
    vel = rng.normal(0, 0.05, (n, 3))
    frames, step = [], 0
    for k in range(n_frames):
        x = pos + vel * step * 1e-3
        x[:, 2] = np.mod(x[:, 2], 0.006) if periodic_z else x[:, 2]
        keep = rng.random(n) >= drop
        ids = np.arange(1, n + 1)[keep]
        frames.append(Frame(step=step, box=box, periodic=per, ids=ids,
                            columns={"x": x[keep, 0], "y": x[keep, 1], "z": x[keep, 2],
                                     "radius": np.full(keep.sum(), 0.0005)}, source="h"))
        step += steps[k]
    path = tmp_path_factory.mktemp("p") / "s"
    extract(frames, path, dt=1e-5, geometry={}, material={}, dump_interval=1, segment_frames=3,
            prefetch=0)
    stt = EventStore.open(path)
    b, e = stt.table("contact_begin"), stt.table("contact_end")
    tb, te = _twin(frames, 1e-5, 1)
    assert b[["step", "i", "j", "flags"]].values.tolist() == [[r[0], r[1], r[2], r[4]]
                                                              for r in tb]
    assert e[["step", "i", "j", "begin_step", "flags"]].values.tolist() == [
        [r[0], r[1], r[2], r[3], r[6]] for r in te]
    np.testing.assert_allclose(e["peak_overlap"].values, [r[5] for r in te], atol=1e-15)
