"""``parse_like`` (a series' next header from the lines of the one before) against
``parse_header``: the same header on every frame of the real fixtures and on varied and
damaged headers, or None (then parsed in full); and ``open_dump`` of a series gives the
same first headers, errors and warnings with it."""

from __future__ import annotations

import gzip
import warnings
from pathlib import Path

import numpy as np
import pytest

from collisio.errors import DumpFormatError
from collisio.readers import open_dump
from collisio.readers._header import (
    FrameHeader,
    HeaderError,
    parse_header,
    parse_like,
    shape_of,
)

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures"
MARKER = b"ITEM: TIMESTEP"


def _frames(path: Path, limit: int = 60) -> list[bytes]:
    """The first `limit` frames of a dump, each from its ITEM: TIMESTEP on."""
    data = (gzip.open(path, "rb") if path.suffix == ".gz" else open(path, "rb")).read()
    starts = []
    at = data.find(MARKER)
    while at >= 0 and len(starts) <= limit:
        starts.append(at)
        at = data.find(b"\n" + MARKER, at + 1)
        at = at + 1 if at >= 0 else -1
    starts.append(len(data))
    return [data[a:b] for a, b in zip(starts[:-1], starts[1:], strict=False)][:limit]


def _same(a: FrameHeader, b: FrameHeader) -> None:
    for name in FrameHeader.__slots__:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            assert x is not None and y is not None, name
            assert x.dtype == y.dtype and x.shape == y.shape, name
            np.testing.assert_array_equal(x, y, err_msg=name)
        else:
            assert x == y, name


def _full(data: bytes) -> FrameHeader | None:
    try:
        return parse_header(data)
    except HeaderError:
        return None


DUMPS = sorted(p for p in FIXTURES.rglob("*.dump*") if "contacts" not in p.name
               and "walls" not in p.name)


@pytest.mark.parametrize("path", DUMPS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_agrees_with_the_full_parse_on_the_fixtures(path: Path) -> None:
    frames = _frames(path)
    first = _full(frames[0])
    if first is None:  # general.dump: a general triclinic box, refused by the full parse
        assert b"abc origin" in frames[0]
        return
    shape = shape_of(frames[0], first)
    if first.tilt is not None or first.units is not None or first.time is not None:
        assert shape is None
        return
    assert shape is not None
    taken = 0
    for data in frames:
        like = parse_like(data, shape)
        if like is not None:
            taken += 1
            _same(like, parse_header(data))
            assert like.box is not shape.header.box  # its own arrays
    assert taken == len(frames)  # one dump command: every frame's header is like the first


LINES = [b"ITEM: TIMESTEP", b"1000", b"ITEM: NUMBER OF ATOMS", b"2",
         b"ITEM: BOX BOUNDS ff pp ff", b"-0.5 0.5", b"0 1e-3", b"-4e-3 0.04",
         b"ITEM: ATOMS id type x y z radius"]
ROWS = b"1 1 0 0 0 5e-4\n2 1 1e-3 0 0 5e-4\n"


def _make(lines: list[bytes], rows: bytes = ROWS) -> bytes:
    return b"\n".join(lines) + b"\n" + rows


def _with(k: int, value: bytes) -> bytes:
    lines = list(LINES)
    lines[k] = value
    return _make(lines)


VARIANTS = {
    "same": _make(LINES),
    "other step": _with(1, b"2000"),
    "other count": _with(3, b"0"),
    "count and no rows": _make(LINES[:3] + [b"0"] + LINES[4:], b""),
    "other box": _with(6, b"0 2e-3"),
    "box with spaces": _with(5, b"  -0.5   0.5  "),
    "step with spaces": _with(1, b" 1000 "),
    "type labels": _make(LINES, b"1 Ar 0 0 0 5e-4\n2 Ar 1e-3 0 0 5e-4\n"),
    "other columns": _with(8, b"ITEM: ATOMS id x y z radius"),
    "other flags": _with(4, b"ITEM: BOX BOUNDS pp pp pp"),
    "triclinic": _make(LINES[:4] + [b"ITEM: BOX BOUNDS xy xz yz ff pp ff", b"-0.5 0.5 0.1",
                                    b"0 1e-3 0", b"-4e-3 0.04 0"] + LINES[8:]),
    "time": _make([b"ITEM: TIME", b"0.5", *LINES]),
    "crlf step": _with(1, b"2000\r"),
    "crlf": _make(LINES).replace(b"\n", b"\r\n"),
    "bad step": _with(1, b"12x"),
    "negative step": _with(1, b"-5"),
    "huge step": _with(1, str(2**63).encode()),
    "negative count": _with(3, b"-2"),
    "bad box": _with(5, b"-0.5 zz"),
    "box of 3": _with(5, b"-0.5 0.5 0"),
    "inverted box": _with(5, b"0.5 -0.5"),
    "nan box": _with(7, b"nan 0.04"),
    "inf box": _with(7, b"-4e-3 inf"),
    "cut in the header": _make(LINES)[:40],
    "cut after the header": b"\n".join(LINES) + b"\n",
    "cut in the first row": b"\n".join(LINES) + b"\n1 1 0 0",
    "no atoms line": _make(LINES[:8] + [b"ITEM: ENTRIES c_1"]),
    "extra item": _make(LINES[:8] + [b"ITEM: FOO", b"1"] + LINES[8:]),
}


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_agrees_with_the_full_parse_or_declines(name: str) -> None:
    base = _make(LINES)
    shape = shape_of(base, parse_header(base))
    assert shape is not None
    data = VARIANTS[name]
    like = parse_like(data, shape)
    full = _full(data)
    if like is None:
        # declined: what differs is not the step, the count and the box, or a value the
        # full parse refuses (or reads another way)
        assert name not in {"same", "other step", "other count", "other box",
                            "box with spaces", "step with spaces", "type labels",
                            "count and no rows"}
        return
    assert full is not None, name
    _same(like, full)


def test_type_labels_of_the_next_file_are_seen() -> None:
    """The first data line decides a ``type`` column's kind in each file, as it does
    in the full parse."""
    base = _make(LINES)
    shape = shape_of(base, parse_header(base))
    assert shape is not None
    labels = parse_like(VARIANTS["type labels"], shape)
    assert labels is not None and labels.text == (1,)
    assert shape.header.text == ()


def _series(folder: Path, texts: list[bytes]) -> list[str]:
    paths = []
    for k, text in enumerate(texts):
        p = folder / f"dump{k}.liggghts"
        p.write_bytes(text)
        paths.append(str(p))
    return paths


def test_open_dump_of_a_series_keeps_its_headers_errors_and_warnings(tmp_path: Path) -> None:
    frames = _frames(FIXTURES / "silo_D6_flow" / "traj.dump.gz", limit=30)
    paths = _series(tmp_path, frames)
    traj = open_dump(paths)
    for p, h in zip(traj.files, traj._first, strict=True):
        _same(h, parse_header(Path(p).read_bytes()))
    # a damaged step in the 12th file: the error of the full parse, at its file and line
    bad = frames[11].replace(b"\n", b"\nxx", 1)  # the step line is now "xx<step>"
    Path(paths[11]).write_bytes(bad)
    with pytest.raises(DumpFormatError) as err:
        open_dump(paths)
    assert paths[11] in str(err.value) and ":2:" in str(err.value)
    assert "the TIMESTEP must be an integer" in str(err.value)
    # a cut 12th file: the full parse's refusal of a file with no complete frame
    Path(paths[11]).write_bytes(frames[11][:30])
    with pytest.raises(DumpFormatError, match="no complete frame"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        open_dump(paths)
