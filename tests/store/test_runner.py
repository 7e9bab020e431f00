"""``collisio.workflows.extraction.run`` on a real fixture: resume on a grown dump, changed
inputs refused."""

from __future__ import annotations

import warnings

import pandas as pd
import pytest
from datafiles import D6_FLOW_SIDECAR, D6_FLOW_TRAJ

from collisio.errors import StoreError
from collisio.events import DataQualityWarning
from collisio.schema import TABLES
from collisio.store import EventStore
from collisio.workflows.extraction import run

N = 120  # frames used of the fixture


@pytest.fixture(scope="module")
def frames():
    if not D6_FLOW_TRAJ.exists():
        pytest.skip("fixture silo_D6_flow is not built")
    from collisio.readers import open_dump

    return list(open_dump(D6_FLOW_TRAJ)[:N])


def _write(path, frames, fmt="%.15g"):
    from collisio.readers import write_dump

    write_dump(path, frames, fmt=fmt)


def _tables(path):
    st = EventStore.open(path)
    return {t: st.table(t) for t in TABLES}


def test_grown_dump_resumes_and_equals_from_scratch(tmp_path, frames):
    dump = tmp_path / "traj.dump"
    _write(dump, frames[:50])
    calls = []
    opts = {"sidecar": D6_FLOW_SIDECAR, "segment_frames": 16, "sample_every": 10}
    r1 = run([dump], tmp_path / "s", progress=lambda d, t: calls.append((d, t)), **opts)
    assert r1["frames"] == 50 and calls[-1] == (50, 50) and len(calls) == 50
    _write(dump, frames)  # the dump grew: same head, more frames
    r2 = run([dump], tmp_path / "s", **opts)
    assert (r2["frames"], r2["skipped"]) == (N - 50, 50)
    full = tmp_path / "full.dump"
    _write(full, frames)
    run([full], tmp_path / "ref", **opts)
    a, b = _tables(tmp_path / "s"), _tables(tmp_path / "ref")
    for t in TABLES:
        pd.testing.assert_frame_equal(a[t], b[t], check_exact=True, obj=t)
    assert len(a["contact_begin"]) > 10
    st = EventStore.open(tmp_path / "s")
    assert st.attrs["inputs"][0]["size"] == dump.stat().st_size
    assert st.attrs["dt"] == 1e-5 and st.attrs["geometry"]["outlet_width"] == pytest.approx(6e-3)


def test_changed_inputs_refused_unless_rebuild(tmp_path, frames):
    dump = tmp_path / "traj.dump"
    _write(dump, frames[:40])
    opts = {"sidecar": D6_FLOW_SIDECAR}
    run([dump], tmp_path / "s", **opts)
    other = tmp_path / "other.dump"
    _write(other, frames[:40])
    with pytest.raises(StoreError, match="built from"):
        run([other], tmp_path / "s", **opts)
    _write(dump, frames[:30])  # shrunk
    with pytest.raises(StoreError, match="changed since the store was built"):
        run([dump], tmp_path / "s", **opts)
    with pytest.raises(StoreError, match="sample_every"):
        _write(dump, frames[:40])
        run([dump], tmp_path / "s", sample_every=7, **opts)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        _write(dump, frames[:40], fmt="%g")  # rewritten: other bytes at the head
    with pytest.raises(StoreError, match="changed since"):
        run([dump], tmp_path / "s", **opts)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataQualityWarning)
        r = run([dump], tmp_path / "s", rebuild=True, **opts)
    assert r["frames"] == 40 and EventStore.open(tmp_path / "s").attrs["correction"] == "hysteresis"


def test_second_writer_refused_through_run(tmp_path, frames):
    dump = tmp_path / "traj.dump"
    _write(dump, frames[:10])
    with EventStore.open(tmp_path / "s", "a"):
        with pytest.raises(StoreError, match="being written by another process"):
            run([dump], tmp_path / "s", sidecar=D6_FLOW_SIDECAR)
