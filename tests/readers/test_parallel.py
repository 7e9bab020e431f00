"""The multi-thread plumbing of ``_parallel``: frame starts across chunks, decompressed
blocks, and the in-order error of decompression."""

from __future__ import annotations

import gzip
import re
import threading

import numpy as np
import pytest

from collisio.readers import _parallel, open_dump, write_dump
from collisio.readers._parallel import _Blocks, _last_frame_start, _split

from ._data import COLS, reference_frames

NL_MARKER = b"\nITEM: TIMESTEP"


@pytest.mark.parametrize(
    ("prev", "more", "cut"),
    [
        (b"", b"ITEM: TIMESTEP\n0\n", None),  # the stream's first frame follows no newline
        (b"1 2\n", b"ITEM: TIMESTEP\n0\n", 0),  # the newline ends the previous chunk
        (b"1 2\nITEM: TIM", b"ESTEP\n0\n", -9),  # the frame starts 9 bytes before `more`
        (b"1 2\nI", b"TEM: TIMESTEP\n0\n", -1),
        (b"abc", b"\nITEM: TIMESTEP\n1\n", 1),
        (b"", b"1\nITEM: TIMESTEP\n1\n2\nITEM: TIMESTEP\n", 21),  # the last one
        (b"", b"1 2 3\n4 5 6\n", None),
        (b"ITEM: TIMES", b"TEP\n0\n", None),  # not at a line start
    ],
)
def test_last_frame_start(prev, more, cut):
    assert _last_frame_start(prev, more) == cut


def test_last_frame_start_across_every_split():
    """Every split of a stream into (prev, more) gives the last line-start marker
    after ``split - len(prev)``, as a brute-force search of the joined bytes does."""
    text = b"ITEM: TIMESTEP\n0\n1 2\nITEM: TIMESTEP\n5\n3 4\nITEM: TIMESTEP\n9\n"
    starts = [m.start() + 1 for m in re.finditer(re.escape(NL_MARKER), text)]
    assert starts == [21, 42]
    for split in range(1, len(text)):
        lo = max(0, split - len(NL_MARKER))
        prev, more = text[lo:split], text[split:]
        found = [s - split for s in starts if s > lo]
        want = found[-1] if found else None
        assert _last_frame_start(prev, more) == want, split


@pytest.mark.parametrize(
    ("at", "left", "right"),
    [
        (0, [], [(b"abc", 0, 3), (b"defg", 1, 4)]),
        (2, [(b"abc", 0, 2)], [(b"abc", 2, 3), (b"defg", 1, 4)]),
        (3, [(b"abc", 0, 3)], [(b"defg", 1, 4)]),
        (4, [(b"abc", 0, 3), (b"defg", 1, 2)], [(b"defg", 2, 4)]),
        (6, [(b"abc", 0, 3), (b"defg", 1, 4)], []),
    ],
)
def test_split_spans(at, left, right):
    assert _split([(b"abc", 0, 3), (b"defg", 1, 4)], at) == (left, right)


def _dump_bytes(tmp_path) -> bytes:
    path = tmp_path / "d.dump"
    write_dump(path, reference_frames(n_frames=5, seed=3), fmt="%.17g", columns=COLS)
    return path.read_bytes()


@pytest.mark.parametrize("chunk", [1, 7, 64, 300, 1 << 20])
def test_blocks_cut_the_stream_at_frame_starts(tmp_path, chunk):
    text = _dump_bytes(tmp_path)
    gz = tmp_path / "d.dump.gz"
    gz.write_bytes(gzip.compress(text))
    starts = {0} | {m.start() + 1 for m in re.finditer(re.escape(NL_MARKER), text)}
    blocks = _Blocks(str(gz), chunk)
    try:
        got = []
        while (block := blocks.block(len(got))) is not None:
            got.append(block)
        assert blocks.block(len(got) + 3) is None  # past the end, for any later block
    finally:
        blocks.close()
    datas = [b"".join(bytes(b[lo:hi]) for b, lo, hi in pieces) for _, pieces, _ in got]
    assert b"".join(datas) == text  # nothing lost, nothing repeated
    bases = [base for base, _, _ in got]
    assert bases == list(np.cumsum([0] + [len(d) for d in datas[:-1]]))
    assert set(bases) <= starts  # every block starts a frame
    assert [final for _, _, final in got] == [False] * (len(got) - 1) + [True]
    if chunk == 1 << 20:  # one chunk holds the file: cut once, at its last frame
        assert bases == [0, max(starts)]
    else:
        assert len(got) > 2


def _nominal_cuts(starts: list[int], size: int, range_bytes: int, lead: int) -> list[int]:
    """Brute force: the first frame start at or after each nominal offset (a quarter range
    apart for the first `lead`, a range after), a frame at least past the previous cut."""
    cuts, nominal, k = [0], 0, 0
    while cuts[-1] < size:
        nominal += range_bytes // 4 if k < lead else range_bytes
        k += 1
        after = [s for s in starts if s >= max(nominal, cuts[-1] + 1)]
        cuts.append(after[0] if after and nominal < size else size)
    return cuts


@pytest.mark.parametrize("range_bytes", [4, 97, 400, 1500, 1 << 20])
@pytest.mark.parametrize("lead", [0, 2])
def test_frame_ranges_tile_the_file_at_frame_starts(tmp_path, range_bytes, lead):
    text = _dump_bytes(tmp_path)
    path = tmp_path / "d.dump"
    starts = sorted({0} | {m.start() + 1 for m in re.finditer(re.escape(NL_MARKER), text)})
    got = list(_parallel.frame_ranges(str(path), range_bytes, lead=lead))
    cuts = _nominal_cuts(starts, len(text), range_bytes, lead)
    assert got == list(zip(cuts, cuts[1:], strict=False))
    assert got[0][0] == 0 and got[-1][1] == len(text)
    assert all(e == s2 for (_, e), (s2, _) in zip(got, got[1:], strict=False))
    assert {s for s, _ in got} <= set(starts)  # every range starts a frame
    if range_bytes == 1 << 20:
        assert got == [(0, len(text))]
    if range_bytes == 4:  # shorter than any frame: one range a frame
        assert [s for s, _ in got] == starts


def test_decompression_error_comes_after_the_good_frames(tmp_path, monkeypatch):
    """An error of decompression is raised in stream order: the frames of the blocks
    before it are yielded first."""
    text = _dump_bytes(tmp_path)
    gz = tmp_path / "d.dump.gz"
    gz.write_bytes(gzip.compress(text))
    second = text.index(NL_MARKER) + 1

    real = _parallel._read_into
    served = [0]

    def failing_read(f, n):  # the stream breaks once the first frame has been read
        if served[0] > second:
            raise OSError("disk on fire")
        b = real(f, n)
        served[0] += len(b)
        return b

    monkeypatch.setattr(_parallel, "_read_into", failing_read)
    monkeypatch.setattr(_parallel, "RANGE_BYTES", 64)
    before = threading.active_count()
    steps = []
    with pytest.raises(OSError, match="disk on fire"):
        for frame in open_dump(str(gz)).iter_frames(threads=2):
            steps.append(frame.step)
    assert steps == [0]  # the first frame, then the error
    assert threading.active_count() == before  # no worker left behind


def test_a_reader_that_keeps_its_buffers_does_not_break_the_last_read(tmp_path) -> None:
    """A frame kept alive after its call (dask's sampling profiler holds frames of worker
    threads) keeps the views it was given: the end-of-stream shrink must still work."""
    import io

    from collisio.readers._stream import _fill, stream_parsed

    kept = []

    class Keeper(io.RawIOBase):
        def __init__(self, data: bytes) -> None:
            self._b = io.BytesIO(data)

        def readable(self) -> bool:
            return True

        def readinto(self, buf) -> int:
            kept.append(buf)  # as a surviving frame's local would
            return self._b.readinto(buf)

    assert bytes(_fill(Keeper(b"x" * 100), b"", 0, 1000)) == b"x" * 100
    assert bytes(_fill(Keeper(b"yz"), b"abc", 1, 10)) == b"bcyz"
    path = tmp_path / "d.liggghts"
    write_dump(path, reference_frames()[:3])
    got = list(stream_parsed(Keeper(path.read_bytes()), chunk=1 << 12))
    assert len(got) == 3 and all(p.table is not None for p in got)
