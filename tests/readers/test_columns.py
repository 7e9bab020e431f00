"""``open_dump(columns=...)``: only the columns asked for are parsed, the others read past.

The frames keep ``id``, the coordinate columns the positions come from, the ``diameter``
a ``radius`` comes from, and the columns named; each of them equals the full read's, on
every path (frame by frame, in blocks, threaded over byte ranges and over gz blocks, a
series of one-frame files, random access), and a skipped column is counted, not checked.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from collisio.errors import DumpFormatError
from collisio.events import FRAME_COLUMNS
from collisio.readers import open_dump
from tests.datafiles import D6_FLOW_TRAJ

FEATURES = Path(__file__).resolve().parents[2] / "fixtures" / "lammps_features"
POSITIONS = frozenset({"x", "y", "z", "radius"})

# (dump, columns asked for, the frame columns expected): written out by hand
CASES = [
    ("real.dump", FRAME_COLUMNS,
     {"id", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz", "mass"}),  # no type
    ("scaled.dump", POSITIONS,
     {"id", "radius", "xs", "ys", "zs", "x", "y", "z"}),  # no type, xsu.., ix..
    ("unwrapped.dump", POSITIONS, {"id", "radius", "xu", "yu", "zu", "x", "y", "z"}),
    ("triclinic.dump", POSITIONS, {"id", "radius", "x", "y", "z"}),  # no xs ys zs
    ("element.dump", POSITIONS, {"id", "radius", "x", "y", "z"}),  # element is text
    ("si_units_time.dump", {"vx"}, {"id", "x", "y", "z", "vx"}),
    ("lj.dump", frozenset(), {"id", "x", "y", "z"}),
]


def _same_kept(kept, full, want: set[str]) -> None:
    assert (kept.step, kept.natoms, kept.precision) == (full.step, full.natoms, full.precision)
    assert np.array_equal(kept.ids, full.ids)
    assert np.array_equal(kept.box, full.box)
    assert set(kept.columns) == want
    for c in want:
        a, b = kept.columns[c], full.columns[c]
        assert a.dtype == b.dtype and np.array_equal(a, b), c


@pytest.mark.filterwarnings("ignore::collisio.readers.DumpWarning")
@pytest.mark.parametrize(("name", "keep", "want"), CASES)
def test_frames_hold_the_columns_asked_for_and_equal_the_full_read(name, keep, want):
    path = str(FEATURES / name)
    full = list(open_dump(path, to_si=False))
    kept_dump = open_dump(path, columns=keep, to_si=False)
    frames = list(kept_dump)
    assert len(frames) == len(full) > 0
    for k, f in zip(frames, full, strict=True):
        _same_kept(k, f, want)
    # random access and blocks read the same columns
    _same_kept(kept_dump[len(full) - 1], full[-1], want)
    blocked = [b.frame(i) for b in kept_dump.iter_blocks() for i in range(b.n_frames)]
    assert len(blocked) == len(full)
    for k, f in zip(blocked, full, strict=True):
        _same_kept(k, f, want)


SILO = {"id", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz", "radius"}  # no type, omega


@pytest.fixture(scope="module")
def silo_full():
    return list(open_dump(str(D6_FLOW_TRAJ)))


@pytest.mark.parametrize("threads", [1, 2])
def test_gz_and_plain_in_threads(tmp_path, silo_full, threads, monkeypatch):
    from collisio.readers import _parallel

    monkeypatch.setattr(_parallel, "RANGE_BYTES", 64 << 10)  # many ranges and blocks
    plain = tmp_path / "traj.dump"
    plain.write_bytes(gzip.decompress(D6_FLOW_TRAJ.read_bytes()))
    for path in (D6_FLOW_TRAJ, plain):
        frames = list(open_dump(str(path), columns=FRAME_COLUMNS, threads=threads))
        assert len(frames) == len(silo_full) == 1501
        for k, f in zip(frames, silo_full, strict=True):
            _same_kept(k, f, SILO)


def test_a_series_of_one_frame_files_in_blocks(tmp_path, silo_full):
    text = gzip.decompress(D6_FLOW_TRAJ.read_bytes())
    starts = [i for i in range(len(text)) if text.startswith(b"ITEM: TIMESTEP", i)
              and (i == 0 or text[i - 1] == 10)][:40]
    paths = []
    for k, (a, b) in enumerate(zip(starts, [*starts[1:], None], strict=True)):
        p = tmp_path / f"dump{k:03d}.liggghts"
        p.write_bytes(text[a:b] if b is not None else text[a:text.find(b"\nITEM: TIMESTEP",
                                                                        a + 1) + 1])
        paths.append(str(p))
    series = open_dump(paths, columns=FRAME_COLUMNS)
    blocked = [b.frame(i) for b in series.iter_blocks() for i in range(b.n_frames)]
    assert len(blocked) == 40
    for k, f in zip(blocked, silo_full[:40], strict=True):
        _same_kept(k, f, SILO)


def _first_row(lines: list[bytes]) -> int:
    return next(i for i, ln in enumerate(lines) if ln.startswith(b"ITEM: ATOMS")) + 1


def _damaged(tmp_path: Path, column: int, token: bytes) -> Path:
    lines = (FEATURES / "real.dump").read_bytes().split(b"\n")
    r = _first_row(lines)
    row = lines[r].split(b" ")
    row[column] = token
    lines[r] = b" ".join(row)
    out = tmp_path / "damaged.dump"
    out.write_bytes(b"\n".join(lines))
    return out


def test_a_skipped_column_is_counted_not_checked(tmp_path):
    """``type`` (column 1) is read past: a bad token there is no error; in a column read
    it is, and so is a line with a token missing, skipped column or not."""
    bad_type = _damaged(tmp_path, 1, b"1.5x")
    frames = list(open_dump(str(bad_type), columns=FRAME_COLUMNS, to_si=False))
    full = list(open_dump(str(FEATURES / "real.dump"), to_si=False))
    for k, f in zip(frames, full, strict=True):
        _same_kept(k, f, {"id", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz", "mass"})
    with pytest.raises(DumpFormatError, match="damaged.dump:14"):
        list(open_dump(str(bad_type), to_si=False))
    with pytest.raises(DumpFormatError, match="damaged.dump:14"):
        list(open_dump(str(_damaged(tmp_path, 2, b"0.1x")), columns=FRAME_COLUMNS,
                       to_si=False))
    lines = (FEATURES / "real.dump").read_bytes().split(b"\n")
    r = _first_row(lines)
    lines[r] = b" ".join(lines[r].split(b" ")[:-1])  # one token short
    short = tmp_path / "short.dump"
    short.write_bytes(b"\n".join(lines))
    with pytest.raises(DumpFormatError, match="fewer than the 12 columns"):
        list(open_dump(str(short), columns=FRAME_COLUMNS, to_si=False))
