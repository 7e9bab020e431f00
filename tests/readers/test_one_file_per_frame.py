"""A series of one-frame files (LIGGGHTS's default ``dump*.liggghts``) reads as the one file.

The per-file work is kept small: the stream takes each file's first header from the bytes
it was parsed from at ``open_dump`` (no second parse), every frame still gets its own box
arrays, and the unterminated-last-line warning is still given (and only then).  A file is
opened once by ``extraction.run``: at ``open_dump``, whose one read gives its first header,
its input fingerprint (the same records as ``fingerprint``) and, kept, the bytes the stream
parses (``KEEP_BYTES`` at most in all; a later pass reads the files again).
"""

from __future__ import annotations

import contextlib
import gzip
import hashlib
import os
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import collisio.readers._stream as stream_module
from collisio.errors import DumpFormatError, StoreError
from collisio.readers import DumpWarning, open_dump
from collisio.store import EventStore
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


# ----------------------------------------------------------- one open a file at open_dump
_OPENS: list[str] | None = None


def _audit(event: str, args: tuple) -> None:
    if _OPENS is not None and event == "open" and isinstance(args[0], str):
        _OPENS.append(args[0])


sys.addaudithook(_audit)  # a process-wide hook: it records only inside _opens()


@contextlib.contextmanager
def _opens():
    """The paths opened (``open``/``os.open``) inside the block."""
    global _OPENS
    _OPENS = seen = []
    try:
        yield seen
    finally:
        _OPENS = None


def test_heads_are_the_fingerprint_of_each_file(series, tmp_path):
    files, single = series
    gz = tmp_path / "dump9.liggghts.gz"
    gz.write_bytes(gzip.compress(Path(files[0]).read_bytes()))
    given = [single, *files[:3], str(gz)]
    heads = open_dump(given, fingerprint_bytes=HEAD_BYTES).heads
    assert Path(single).stat().st_size > HEAD_BYTES  # the head of a longer file, too
    assert [h.path for h in heads] == given  # in the order given, not by step
    want = fingerprint(given)
    assert [{"path": w["path"], "size": h.size, "head_bytes": h.head_bytes,
             "head_sha256": h.head_sha256} for h, w in zip(heads, want, strict=True)] == want
    few = open_dump(files[:1], fingerprint_bytes=100).heads[0]
    raw = Path(files[0]).read_bytes()
    assert (few.size, few.head_bytes) == (len(raw), 100)
    assert few.head_sha256 == hashlib.sha256(raw[:100]).hexdigest()
    assert open_dump(files).heads == ()


@pytest.mark.parametrize("threads", [1, 2])
def test_run_opens_each_file_of_a_series_once(series, tmp_path, threads):
    """At open_dump (fingerprint, first header, and the bytes the stream parses): no open
    for the fingerprint, none in the stream, none, with threads, to tell whether a
    one-frame file is compressed (there were 3 and 4)."""
    files, _ = series
    with _opens() as seen:
        run(files, tmp_path / "s", sidecar=D6_FLOW_SIDECAR, threads=threads)
    counts = {f: seen.count(f) for f in files}
    assert set(counts.values()) == {1}, counts
    with EventStore.open(tmp_path / "s") as st:
        assert st.attrs["inputs"] == fingerprint(files)  # the old definition, record by record
    # unchanged inputs: recognised without hashing any file again, nothing to extract; a
    # resume opens each file at open_dump and in the header-only pass that gives the steps
    # (was 5: the fingerprint, the store's check of each head, and the end-of-file check)
    with _opens() as seen:
        res = run(files, tmp_path / "s", sidecar=D6_FLOW_SIDECAR, threads=threads)
    assert res["frames"] == 0 and res["skipped"] == N_FRAMES
    counts = sorted(seen.count(f) for f in files)
    assert counts[:-1] == [2] * (N_FRAMES - 1) and counts[-1] <= 3, counts  # +1: 1st frame


def test_appended_files_resume_and_a_rewritten_one_is_refused(series, tmp_path):
    files, _ = series
    ordered = sorted(files, key=lambda f: int(Path(f).stem[4:]))
    run(ordered[:25], tmp_path / "grown", sidecar=D6_FLOW_SIDECAR, sample_every=5)
    res = run(ordered, tmp_path / "grown", sidecar=D6_FLOW_SIDECAR, sample_every=5)
    assert (res["skipped"], res["frames"]) == (25, N_FRAMES - 25)
    run(ordered, tmp_path / "scratch", sidecar=D6_FLOW_SIDECAR, sample_every=5)
    from collisio.schema import TABLE_NAMES

    with EventStore.open(tmp_path / "grown") as a, EventStore.open(tmp_path / "scratch") as b:
        assert a.attrs["inputs"] == b.attrs["inputs"] == fingerprint(ordered)
        for name in TABLE_NAMES:
            assert a.table(name).equals(b.table(name)), name
    # a file rewritten in place (same size, other bytes) is a changed input
    copies = tmp_path / "copies"
    copies.mkdir()
    mine = [str(copies / Path(f).name) for f in ordered]
    for src, dst in zip(ordered, mine, strict=True):
        Path(dst).write_bytes(Path(src).read_bytes())
    run(mine, tmp_path / "mine", sidecar=D6_FLOW_SIDECAR)
    raw = bytearray(Path(mine[3]).read_bytes())
    at = raw.index(b"\n", raw.index(b"ITEM: ATOMS")) + 1
    raw[at:at + 1] = b"9" if raw[at:at + 1] != b"9" else b"8"
    Path(mine[3]).write_bytes(bytes(raw))
    with pytest.raises(StoreError, match=f"{Path(mine[3]).name} changed since the store was"):
        run(mine, tmp_path / "mine", sidecar=D6_FLOW_SIDECAR)
    with pytest.raises(StoreError, match="built from 40 file"):
        run(mine[:-1], tmp_path / "mine", sidecar=D6_FLOW_SIDECAR)


def test_a_bad_file_of_a_series_names_its_file_and_line(series, tmp_path):
    files, _ = series
    ordered = sorted(files, key=lambda f: int(Path(f).stem[4:]))
    bad = tmp_path / Path(ordered[5]).name
    lines = Path(ordered[5]).read_bytes().split(b"\n")
    lines[3] = b"fifty"  # the NUMBER OF ATOMS value
    bad.write_bytes(b"\n".join(lines))
    given = [*ordered[:5], str(bad), *ordered[6:]]
    with pytest.raises(DumpFormatError, match=rf"{bad.name}:4: NUMBER OF ATOMS must be an int"):
        run(given, tmp_path / "s", sidecar=D6_FLOW_SIDECAR)
    with pytest.raises(DumpFormatError, match="no such file"):
        run([*ordered[:3], str(tmp_path / "gone.liggghts")], tmp_path / "t",
            sidecar=D6_FLOW_SIDECAR)


def test_worth_splitting_opens_no_short_file(tmp_path, monkeypatch):
    """The same answer as reading every file's magic, which only sizes between an eighth
    of a range and a range need."""
    import collisio.readers._parallel as par

    monkeypatch.setattr(par, "RANGE_BYTES", 800)
    body = (b"ITEM: TIMESTEP\n1\n" * 200)
    for n in (50, 100, 101, 400, 800, 801, 3000):
        for kind in ("plain", "gz"):
            p = tmp_path / f"{kind}{n}"
            if kind == "gz":  # a gz file of exactly n bytes (stored, incompressible tail)
                data = gzip.compress(os.urandom(n), compresslevel=0)[:n]
            else:
                data = body[:n]
            p.write_bytes(data)
            old = n > (800 if par.compression_of(str(p)) is None else 100)
            with _opens() as seen:
                assert par.worth_splitting(str(p)) is old, (kind, n)
            assert (str(p) in seen) is (100 < n <= 800), (kind, n)


@pytest.mark.parametrize("told", ["zero", "first", "mid", "all"])
def test_a_file_grown_past_its_told_size_is_read_on(tmp_path, told):
    """The stream reads what a plain file holds beyond the size it was told (the file grew
    since its fstat): the confirming read at that size, then reads on, frame by frame."""
    frames = _frames_bytes(3)
    p = tmp_path / "grown.liggghts"
    p.write_bytes(b"".join(frames))
    size = {"zero": 0, "first": len(frames[0]), "mid": len(frames[0]) + 7,
            "all": p.stat().st_size}[told]

    def parse(size):
        with open(p, "rb", buffering=0) as f:
            return [(it.offset, it.header.step, it.table.values.tobytes())
                    for it in stream_module.stream_parsed(f, size=size)]

    got, want = parse(size), parse(None)
    assert len(want) == 3 and got == want


def test_kept_bytes_are_taken_once_and_bounded(series, monkeypatch):
    """The stream takes each kept file once (a second pass reads the files, the same
    frames); past KEEP_BYTES the files are read again as before."""
    import collisio.readers.dump as dump_module

    files, single = series
    want = list(open_dump(single).iter_frames())
    traj = open_dump(files)
    assert traj._kept == sum(Path(f).stat().st_size for f in files)
    for _ in range(2):
        with _opens() as seen:
            got = list(traj.iter_frames())
        for a, b in zip(got, want, strict=True):
            _same(a, b)
        assert traj._kept == 0 and traj._whole == {}
    assert len(seen) == len(files)  # the second pass opened each file
    monkeypatch.setattr(dump_module, "KEEP_BYTES", 3 * Path(files[0]).stat().st_size)
    small = open_dump(files)
    kept = len(small._whole)
    assert 1 <= kept <= 3 and small._kept <= dump_module.KEEP_BYTES
    with _opens() as seen:
        got = list(small.iter_frames())
    assert len(seen) == len(files) - kept
    for a, b in zip(got, want, strict=True):
        _same(a, b)
