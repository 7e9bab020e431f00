"""The threaded extraction (parse workers, read-ahead, background commits) equals the serial one.

The events are computed by one thread in step order whatever the threads, so
the store must be the same, row for row and segment for segment; these tests
fail on any divergence of the pipeline (a reordered frame, a buffer reused
under a pending commit, a lost or reordered segment, an error swallowed).
"""

from __future__ import annotations

import json
import threading
from unittest import mock

import numpy as np
import pytest

from collisio.errors import DumpFormatError, ParameterError
from collisio.readers import _parallel, write_dump
from collisio.readers.frame import Frame
from collisio.schema import TABLES
from collisio.store import EventStore
from collisio.workflows import pipeline
from collisio.workflows.extraction import extract, run
from collisio.workflows.pipeline import BackgroundCommits, available_cores

from .gas import BOX

pytestmark = pytest.mark.filterwarnings("ignore::collisio.events.guards.DataQualityWarning")

SERIAL = {"threads": 1, "prefetch": 0, "background_commits": False}
THREADED = {"threads": 3, "prefetch": 2, "background_commits": True}
OPTS = {"dt": 1e-5, "geometry": {"base_z": 0.01, "outlet_center_x": 0.01,
                                 "outlet_width": 0.004},
        "material": {"density": 2500.0}, "sample_every": 7, "segment_frames": 4}


def _membership_frames(n_frames: int = 60) -> list[Frame]:
    """A fast gas at every step (the kinematic correction carries its intervals from
    frame to frame) with one gap, some grains leaving the dump and coming back.

    Not physics: ballistic motion, reflected on the x and y walls, wrapped along z.
    """
    rng = np.random.default_rng(5)
    n, dt = 500, 1e-5
    x0 = rng.random((n, 3)) * 0.018 + 0.001
    v = rng.normal(0.0, 4.0, (n, 3))
    ids = np.arange(1, n + 1, dtype=np.int64)
    out = []
    for k in range(n_frames):
        step = k + (3 if k >= n_frames // 2 else 0)  # one gap of 4 steps
        x = x0 + v * step * dt
        for a in (0, 1):
            u = np.mod(x[:, a], 0.04)
            x[:, a] = np.where(u > 0.02, 0.04 - u, u)
        x[:, 2] = np.mod(x[:, 2], 0.02)
        x = np.array([[float(f"{c:g}") for c in row] for row in x])  # as dumped at %g
        keep = rng.random(n) >= 0.03
        out.append(Frame(step=step, box=BOX, periodic=(False, False, True), ids=ids[keep],
                         columns={"x": x[keep, 0], "y": x[keep, 1], "z": x[keep, 2],
                                  "vx": v[keep, 0], "vy": v[keep, 1], "vz": v[keep, 2],
                                  "radius": np.full(int(keep.sum()), 0.0005)},
                         source="gas", precision=6))
    return out


@pytest.fixture(scope="module")
def dumps(tmp_path_factory):
    d = tmp_path_factory.mktemp("dumps")
    frames = _membership_frames()
    paths = {}
    for suffix in ("dump", "dump.gz"):
        paths[suffix] = d / f"gas.{suffix}"
        write_dump(paths[suffix], frames, "%g")
    return paths


def _store(path):
    with EventStore.open(path) as st:
        tables = st.tables(*TABLES)
        manifest = [{k: s[k] for k in ("first_step", "last_step", "n_frames", "rows")}
                    for s in st.segments]
        return tables, manifest, st.checkpoint()


def _assert_same_store(a, b, segments=True):
    ta, ma, ca = _store(a)
    tb, mb, cb = _store(b)
    if segments:
        assert ma == mb  # the same segments, cut at the same frames
    for name in TABLES:
        assert list(ta[name]) == list(tb[name])
        for col in ta[name]:
            x, y = np.asarray(ta[name][col]), np.asarray(tb[name][col])
            assert x.dtype == y.dtype, (name, col)
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (name, col)
    assert ca.keys() == cb.keys()
    for key in ca:
        assert np.array_equal(np.asarray(ca[key]), np.asarray(cb[key]),
                              equal_nan=np.asarray(ca[key]).dtype.kind == "f"), key
    return ta


@pytest.mark.parametrize("suffix", ["dump", "dump.gz"])
def test_threaded_extraction_equals_serial(dumps, tmp_path, suffix):
    """Many byte ranges (or decompressed blocks), many segments: the same store."""
    with mock.patch.object(_parallel, "RANGE_BYTES", 4096):
        run([dumps[suffix]], tmp_path / "serial", **OPTS, **SERIAL)
        run([dumps[suffix]], tmp_path / "threads", **OPTS, **THREADED)
    tables = _assert_same_store(tmp_path / "serial", tmp_path / "threads")
    # the run exercises what the pipeline must keep in order
    assert len(tables["contact_begin"]) > 100 and len(tables["contact_end"]) > 100
    assert (tables["contact_begin"]["flags"] & 2).any()  # membership changes
    assert len(tables["exit"]) > 0 and len(tables["samples"]) > 0
    assert len(_store(tmp_path / "threads")[1]) >= 10


def test_segments_cut_by_bytes_equal_serial(dumps, tmp_path):
    """Segments closed by their buffered bytes: every commit in the background."""
    # frame by frame (blocks check the bytes every BLOCK_CHECK_FRAMES frames)
    opts = {**OPTS, "segment_frames": 500, "segment_bytes": 2000, "blocks": False}
    run([dumps["dump"]], tmp_path / "serial", **opts, **SERIAL)
    run([dumps["dump"]], tmp_path / "threads", **opts, **THREADED)
    _assert_same_store(tmp_path / "serial", tmp_path / "threads")
    assert len(_store(tmp_path / "threads")[1]) > 5


def test_threaded_resume_equals_serial(tmp_path):
    """A run cut short and resumed: the same store threaded or not, the same tables as
    one uninterrupted run."""
    frames = _membership_frames()
    for name, kw in (("serial", {"prefetch": 0, "background_commits": False}),
                     ("threads", {"prefetch": 2, "background_commits": True})):
        extract(frames[:27], tmp_path / name, dump_interval=1, **OPTS, **kw)
        extract(frames, tmp_path / name, **OPTS, **kw)
    _assert_same_store(tmp_path / "serial", tmp_path / "threads")
    extract(frames, tmp_path / "whole", **OPTS, prefetch=0, background_commits=False)
    _assert_same_store(tmp_path / "whole", tmp_path / "threads", segments=False)


def test_a_failing_commit_is_raised_and_nothing_follows_it(tmp_path):
    """The first failed commit is raised in the caller; later segments are never written."""
    done = []

    def commit(tables, state, *, first_step, last_step, n_frames):
        if first_step == 2:
            raise OSError("disk full")
        done.append(first_step)

    bg = BackgroundCommits(commit, lambda raw: raw)
    bg.submit({}, {}, first_step=0, last_step=1, n_frames=2)
    bg.submit({}, {}, first_step=2, last_step=3, n_frames=2)
    with pytest.raises(OSError, match="disk full"):
        for k in range(4, 40, 2):
            bg.submit({}, {}, first_step=k, last_step=k + 1, n_frames=2)
        bg.close()
    bg.close()
    assert done == [0]
    assert not [t for t in threading.enumerate() if t.name == "collisio-commit"]


def test_a_failing_commit_stops_the_extraction(tmp_path):
    frames = _membership_frames(20)
    calls = []
    real = EventStore.commit

    def failing(self, tables, checkpoint, **kw):
        calls.append(kw["first_step"])
        if len(calls) == 2:
            raise OSError("disk full")
        real(self, tables, checkpoint, **kw)

    with mock.patch.object(EventStore, "commit", failing), \
            pytest.raises(OSError, match="disk full"):
        extract(frames, tmp_path / "s", **OPTS, prefetch=2, background_commits=True)
    with EventStore.open(tmp_path / "s") as st:
        assert len(st.segments) == 1  # the one committed before the failure, and no later
    assert len(calls) == 2
    assert not [t for t in threading.enumerate() if t.name == "collisio-commit"]


def test_a_reader_error_leaves_the_segments_before_it(tmp_path):
    """An error of the frame stream: the pending commits finish, then the error is raised;
    the store holds what the serial run holds, and resumes to the same answer."""
    frames = _membership_frames(50)

    def broken():
        yield from frames[:37]
        raise DumpFormatError("broken.dump", 7, "truncated frame")

    for name, kw in (("serial", {"prefetch": 0, "background_commits": False}),
                     ("threads", {"prefetch": 2, "background_commits": True})):
        with pytest.raises(DumpFormatError, match="truncated frame"):
            extract(broken(), tmp_path / name, dump_interval=1, **OPTS, **kw)
    _assert_same_store(tmp_path / "serial", tmp_path / "threads")
    for name in ("serial", "threads"):
        extract(frames, tmp_path / name, dump_interval=1, **OPTS, prefetch=2,
                background_commits=name == "threads")
    _assert_same_store(tmp_path / "serial", tmp_path / "threads")


def test_checkpoints_are_copied_at_submit():
    """The extractor reuses its buffers: a pending commit must not see them change."""
    seen = []
    gate = threading.Event()

    def commit(tables, state, **kw):
        gate.wait(5)
        seen.append(state["open_keys"].tolist())

    bg = BackgroundCommits(commit, lambda raw: raw)
    keys = np.arange(4)
    bg.submit({}, {"open_keys": keys, "n_frames": 1}, first_step=0, last_step=0, n_frames=1)
    keys[:] = -1  # the next frame writes into the same buffer
    gate.set()
    bg.close()
    assert seen == [[0, 1, 2, 3]]


def test_available_cores_is_the_affinity(monkeypatch):
    monkeypatch.setattr(pipeline.os, "sched_getaffinity", lambda pid: {3}, raising=False)
    assert available_cores() == 1
    monkeypatch.setattr(pipeline.os, "sched_getaffinity", lambda pid: {0, 1, 5}, raising=False)
    assert available_cores() == 3


def test_threads_must_be_positive(dumps, tmp_path):
    with pytest.raises(ParameterError, match="threads must be >= 1"):
        run([dumps["dump"]], tmp_path / "s", **OPTS, threads=0)
    assert not (tmp_path / "s").exists()


def test_cli_threads_give_the_same_json(dumps, tmp_path):
    from click.testing import CliRunner

    from collisio.cli.main import cli

    flags = ["--dt", "1e-5", "--outlet-width", "0.004", "--outlet-center", "0.01",
             "--base-z", "0.01", "--density", "2500", "--diameter", "0.001"]
    outs = []
    for t in ("1", "2"):
        res = CliRunner().invoke(cli, ["analyze", str(dumps["dump"]), *flags, "--threads", t,
                                       "-o", str(tmp_path / t), "--json"])
        assert res.exit_code == 0, res.output
        outs.append(json.loads(res.output.strip().splitlines()[-1]))
    assert outs[0] == outs[1]
    _assert_same_store(tmp_path / "1" / "events", tmp_path / "2" / "events")
    res = CliRunner().invoke(cli, ["analyze", str(dumps["dump"]), *flags, "--threads", "0",
                                   "-o", str(tmp_path / "0")])
    assert res.exit_code == 2 and "--threads" in res.output


def test_threads_for_small_and_large_frames(monkeypatch):
    from collisio.workflows import pipeline

    monkeypatch.setattr(pipeline, "available_cores", lambda: 2)
    small = pipeline.THREADED_MIN_GRAINS - 1
    assert pipeline.threads_for(small) == 1
    assert pipeline.threads_for(0) == 1
    assert pipeline.threads_for(pipeline.THREADED_MIN_GRAINS) == 2
    assert pipeline.threads_for(None) == 2
    assert pipeline.threads_for(small, 3) == 3  # asked for: kept
    assert pipeline.threads_for(10**6, 1) == 1
    assert pipeline.small_frames(small) and not pipeline.small_frames(None)
    assert not pipeline.small_frames(pipeline.THREADED_MIN_GRAINS)


@pytest.mark.parametrize("threads", [None, 1])
def test_small_frames_run_in_one_thread_by_default(dumps, tmp_path, monkeypatch, threads):
    """Frames under THREADED_MIN_GRAINS grains: no parse, read-ahead or commit thread,
    even with two cores (and one parse thread asked for); the store is the serial one."""
    from collisio.readers import open_dump
    from collisio.workflows import extraction

    traj = open_dump([str(dumps["dump.gz"])])
    assert 0 < traj.first_natoms == traj.first().natoms < pipeline.THREADED_MIN_GRAINS
    assert traj[3:].first_natoms == traj.natoms[3]

    def no_thread(*args, **kwargs):
        raise AssertionError("a thread was started for small frames")

    monkeypatch.setattr(pipeline, "available_cores", lambda: 2)
    monkeypatch.setattr(extraction, "prefetched", no_thread)
    monkeypatch.setattr(pipeline, "BackgroundCommits", no_thread)
    monkeypatch.setattr("collisio.readers.dump.parallel_items", no_thread)
    run([dumps["dump.gz"]], tmp_path / "default", **OPTS, threads=threads)
    monkeypatch.undo()
    run([dumps["dump.gz"]], tmp_path / "serial", **OPTS, **SERIAL)
    _assert_same_store(tmp_path / "serial", tmp_path / "default")
