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
    # a first pass does not count the frames beforehand (that would read the dump twice);
    # small frames go in blocks: told at the ends of the segments of 16 frames
    assert r1["frames"] == 50 and calls == [(d, None) for d in (16, 32, 48, 50)]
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
    assert r["frames"] == 40 and EventStore.open(tmp_path / "s").attrs["correction"] == "kinematic"


def test_second_writer_refused_through_run(tmp_path, frames):
    dump = tmp_path / "traj.dump"
    _write(dump, frames[:10])
    with EventStore.open(tmp_path / "s", "a"):
        with pytest.raises(StoreError, match="being written by another process"):
            run([dump], tmp_path / "s", sidecar=D6_FLOW_SIDECAR)


@pytest.mark.parametrize("shift", [0, 3])
def test_interval_from_the_pass_equals_the_trajectorys_step_interval(tmp_path, frames, shift):
    """Without a sidecar interval the pass starts from the first step difference and
    checks it against the most common one of the steps it saw (a second pass when
    they differ): the store equals one made with ``dump_interval=step_interval``."""
    import dataclasses

    from collisio.readers import open_dump

    sub = list(frames[:40])
    sub[0] = dataclasses.replace(sub[0], step=sub[0].step - shift * (sub[1].step - sub[0].step))
    sub = sub[:20] + sub[22:]  # and a gap in the middle
    dump = tmp_path / "traj.dump"
    _write(dump, sub)
    traj = open_dump(dump)
    interval = traj.step_interval
    assert (int(sub[1].step - sub[0].step) != interval) == bool(shift)
    import json

    side = json.loads(D6_FLOW_SIDECAR.read_text())
    side["dumps"]["trajectory"].pop("interval", None)
    opts = {"sidecar": side, "segment_frames": 16, "sample_every": 10}
    run([dump], tmp_path / "a", **opts)
    run([dump], tmp_path / "b", dump_interval=interval, **opts)
    a, b = _tables(tmp_path / "a"), _tables(tmp_path / "b")
    for t in TABLES:
        pd.testing.assert_frame_equal(a[t], b[t], check_exact=True, obj=t)
    assert a["frames"]["gap"].sum() == (2 if shift else 1)  # the first difference, the cut
    assert EventStore.open(tmp_path / "a").attrs == EventStore.open(tmp_path / "b").attrs


@pytest.mark.filterwarnings("ignore::collisio.events.guards.DataQualityWarning")
def test_a_cut_short_pass_resumes_with_the_trajectorys_step_interval(tmp_path, frames):
    """A first pass interrupted before its interval check (or made while the dump had one
    frame) stored the first step difference: resuming takes the trajectory's most common
    difference instead and equals a pass from scratch (flags of the gaps included)."""
    import dataclasses
    import json

    sub = list(frames[:40])
    sub[0] = dataclasses.replace(sub[0], step=sub[0].step - 3 * (sub[1].step - sub[0].step))
    sub = sub[:20] + sub[22:]
    dump = tmp_path / "traj.dump"
    _write(dump, sub)
    side = json.loads(D6_FLOW_SIDECAR.read_text())
    side["dumps"]["trajectory"].pop("interval", None)
    opts = {"sidecar": side, "segment_frames": 16, "sample_every": 10}

    class Stop(Exception):
        pass

    def stop(done, total):
        if done >= 20:  # 32: small frames are told at the ends of the segments
            raise Stop

    with pytest.raises(Stop):
        run([dump], tmp_path / "cut", progress=stop, **opts)
    assert EventStore.open(tmp_path / "cut").attrs["dump_interval"] == 4  # the first difference
    run([dump], tmp_path / "cut", **opts)
    _write(tmp_path / "one.dump", sub[:1])  # a dump of one frame that grows afterwards
    run([tmp_path / "one.dump"], tmp_path / "grown", **opts)
    _write(tmp_path / "one.dump", sub)
    run([tmp_path / "one.dump"], tmp_path / "grown", **opts)
    run([dump], tmp_path / "ref", **opts)
    ref = _tables(tmp_path / "ref")
    assert ref["frames"]["gap"].sum() == 2
    for name in ("cut", "grown"):
        got = _tables(tmp_path / name)
        for t in TABLES:
            pd.testing.assert_frame_equal(got[t], ref[t], check_exact=True, obj=f"{name} {t}")
        assert EventStore.open(tmp_path / name).attrs["dump_interval"] == 1


def test_resolved_paths_are_pathlib_resolve(tmp_path, monkeypatch):
    """Folders resolved once: the same paths as ``Path.resolve`` through folder and file
    links, ``..``, relative and missing paths."""
    import os
    from pathlib import Path

    from collisio.workflows.extraction import resolved_paths

    (tmp_path / "real").mkdir()
    (tmp_path / "real" / "a.dump").write_text("x")
    os.symlink(tmp_path / "real", tmp_path / "lnk")
    os.symlink(tmp_path / "real" / "a.dump", tmp_path / "real" / "b.dump")
    monkeypatch.chdir(tmp_path / "lnk")
    (tmp_path / "real" / "sub").mkdir()
    (tmp_path / "real" / "sub" / "c.dump").write_text("x")
    cases = ["a.dump", "b.dump", "./a.dump", "../lnk/a.dump", str(tmp_path / "lnk" / "a.dump"),
             "missing.dump", tmp_path / "lnk" / "b.dump", "sub/c.dump", "sub//c.dump",
             "./sub/./c.dump", "sub/", "sub/.", ".", str(tmp_path) + "//lnk/./sub/c.dump"]
    assert resolved_paths(cases) == [str(Path(c).resolve()) for c in cases]
    real = tmp_path.resolve() / "real"
    assert set(resolved_paths(cases)) == {str(real), *(str(real / n) for n in (
        "a.dump", "missing.dump", "sub", "sub/c.dump"))}


@pytest.mark.parametrize("crowded", [False, True])
def test_resolved_paths_of_many_files_in_one_folder(tmp_path, monkeypatch, crowded):
    """From SCAN_FROM files in a folder its links come from one listing (no lstat a file),
    or from an lstat each when the folder holds many more entries: Path.resolve either way."""
    import os
    from pathlib import Path

    import collisio.workflows.extraction as ex

    d = tmp_path / "many"
    d.mkdir()
    (tmp_path / "elsewhere.dump").write_text("x")
    names = [f"dump{k}.liggghts" for k in range(ex.SCAN_FROM + 8)]
    for k, n in enumerate(names):
        if k % 7 == 3:
            os.symlink(tmp_path / "elsewhere.dump", d / n)
        else:
            (d / n).write_text("x")
    if crowded:
        monkeypatch.setattr(ex, "SCAN_FROM", 4)
        for k in range(16 * 4 + 1100):
            (d / f"other{k}").touch()
    given = [str(d / n) for n in names[:ex.SCAN_FROM + 5]] + ["missing.dump"]
    lstats = []
    real_islink = os.path.islink
    monkeypatch.setattr(os.path, "islink", lambda p: lstats.append(p) or real_islink(p))
    got = ex.resolved_paths(given)
    assert got == [str(Path(p).resolve()) for p in given]
    assert sum("elsewhere" in g for g in got) == sum(k % 7 == 3 for k in range(len(given) - 1))
    assert len(lstats) == (len(given) if crowded else 1)  # "missing.dump" is alone in its folder


def test_resolve_dumps_errors_are_unchanged(tmp_path):
    from collisio.errors import DumpFormatError
    from collisio.workflows.parameters import resolve_dumps

    (tmp_path / "run").mkdir()
    a = tmp_path / "a.dump"
    a.write_text("x")
    assert resolve_dumps([str(a), str(a)]) == [str(a), str(a)]
    with pytest.raises(DumpFormatError, match="a run folder is one run"):
        resolve_dumps([str(tmp_path / "gone.dump"), str(a), str(tmp_path / "run")])
    with pytest.raises(DumpFormatError, match=r"gone.dump: no such file"):
        resolve_dumps([str(a), str(tmp_path / "gone.dump")])
    with pytest.raises(DumpFormatError, match="no dump file given"):
        resolve_dumps([])
