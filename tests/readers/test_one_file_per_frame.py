"""A series of one-frame files (LIGGGHTS's default ``dump*.liggghts``) reads as the one file.

The per-file work is kept small: the stream takes each file's first header from the bytes
it was parsed from at ``open_dump`` (no second parse), every frame still gets its own box
arrays, and the unterminated-last-line warning is still given (and only then).
"""

from __future__ import annotations

import gzip
import warnings

import numpy as np
import pytest

import collisio.readers._stream as stream_module
from collisio.readers import DumpWarning, open_dump
from collisio.workflows.extraction import HEAD_BYTES, fingerprint, run
from tests.datafiles import D6_FLOW_SIDECAR, D6_FLOW_TRAJ

N_FRAMES = 40


def _frames_bytes(n: int) -> list[bytes]:
    """The first `n` frames of the D = 6 d fixture, each as its own bytes."""
    out: list[list[bytes]] = []
    with gzip.open(D6_FLOW_TRAJ, "rb") as f:
        for line in f:
            if line.startswith(b"ITEM: TIMESTEP"):
                if len(out) == n:
                    break
                out.append([])
            out[-1].append(line)
    return [b"".join(lines) for lines in out]


@pytest.fixture(scope="module")
def series(tmp_path_factory):
    d = tmp_path_factory.mktemp("series")
    frames = _frames_bytes(N_FRAMES)
    files = []
    for data in frames:
        step = int(data.split(b"\n")[1])
        p = d / f"dump{step}.liggghts"
        p.write_bytes(data)
        files.append(str(p))
    single = d / "single.liggghts"
    single.write_bytes(b"".join(frames))
    return files[::-1], str(single)  # given in reverse: ordered by their steps


def _same(a, b) -> None:
    assert a.step == b.step and a.time == b.time and a.precision == b.precision
    assert a.periodic == b.periodic
    assert a.box.tobytes() == b.box.tobytes()
    assert a.ids.tobytes() == b.ids.tobytes()
    assert list(a.columns) == list(b.columns)
    for name in a.columns:
        assert a.columns[name].dtype == b.columns[name].dtype
        assert a.columns[name].tobytes() == b.columns[name].tobytes(), name


def test_series_reads_as_the_single_file(series):
    files, single = series
    got = list(open_dump(files).iter_frames())
    want = list(open_dump(single).iter_frames())
    assert len(got) == len(want) == N_FRAMES
    for a, b in zip(got, want, strict=True):
        _same(a, b)


def test_stream_takes_the_first_headers_without_parsing_them_again(series, monkeypatch):
    files, _ = series
    traj = open_dump(files)  # parses each first header once
    calls = []
    real = stream_module.parse_header
    monkeypatch.setattr(stream_module, "parse_header", lambda data: calls.append(1) or real(data))
    frames = list(traj.iter_frames())
    assert len(frames) == N_FRAMES and calls == []
    # each frame has its own box: changing one changes no other, nor a second pass
    frames[0].box[0, 0] = -1.0
    again = next(iter(traj.iter_frames()))
    assert again.box[0, 0] != -1.0 and frames[1].box[0, 0] != -1.0


def test_a_header_longer_than_the_window_is_parsed_again(tmp_path, monkeypatch):
    data = _frames_bytes(1)[0]
    lines = data.split(b"\n")
    # a first data line of more than HEADER_WINDOW bytes: leading blanks (tokens unchanged)
    k = next(i for i, ln in enumerate(lines) if ln.startswith(b"ITEM: ATOMS")) + 1
    lines[k] = b" " * (stream_module.HEADER_WINDOW + 10) + lines[k]
    p = tmp_path / "dump1.liggghts"
    p.write_bytes(b"\n".join(lines))
    calls = []
    real = stream_module.parse_header
    monkeypatch.setattr(stream_module, "parse_header", lambda d: calls.append(1) or real(d))
    (frame,) = open_dump([str(p)]).iter_frames()
    assert calls  # parsed in the stream (a wider window after the first)
    (ref,) = open_dump(str(p), threads=1)[[0]]
    _same(frame, ref)


def test_unterminated_last_line_is_still_warned(tmp_path):
    data = _frames_bytes(2)
    good, cut = tmp_path / "dump1.liggghts", tmp_path / "dump2.liggghts"
    good.write_bytes(data[0])
    cut.write_bytes(data[1].rstrip(b"\n"))
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        frames = list(open_dump([str(good), str(cut)]).iter_frames())
    msgs = [str(w.message) for w in rec if issubclass(w.category, DumpWarning)]
    assert len(frames) == 2
    assert len(msgs) == 1 and str(cut) in msgs[0] and "newline" in msgs[0]


def test_fingerprint_hashes_each_head(series):
    import hashlib
    from pathlib import Path

    files, single = series
    fp = fingerprint([*files[:3], single])
    for rec, p in zip(fp, [*files[:3], single], strict=True):
        raw = Path(p).read_bytes()
        assert rec == {"path": str(Path(p).resolve()), "size": len(raw),
                       "head_bytes": min(len(raw), HEAD_BYTES),
                       "head_sha256": hashlib.sha256(raw[:HEAD_BYTES]).hexdigest()}


def test_series_gives_the_same_events_as_the_single_file(series, tmp_path):
    files, single = series
    run(files, tmp_path / "series", sidecar=D6_FLOW_SIDECAR, sample_every=5)
    run([single], tmp_path / "single", sidecar=D6_FLOW_SIDECAR, sample_every=5)
    from collisio.schema import TABLE_NAMES
    from collisio.store import EventStore

    with EventStore.open(tmp_path / "series") as a, EventStore.open(tmp_path / "single") as b:
        n = 0
        for name in TABLE_NAMES:
            ta, tb = a.table(name), b.table(name)
            assert ta.equals(tb), name
            n += len(ta)
        assert n > N_FRAMES  # frames, samples and contacts, not just empty tables
        assert np.array_equal(a.table("frames")["step"], b.table("frames")["step"])
