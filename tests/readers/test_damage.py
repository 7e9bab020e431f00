"""One test per damage case, each asserting the exact error or warning, on every read path."""

from __future__ import annotations

import gzip
import warnings
from unittest import mock

import numpy as np
import pytest

from collisio.errors import DumpFormatError
from collisio.readers import DumpWarning, _parallel, open_dump, write_dump

from ._data import COLS, reference_frames

#: the read paths: streaming, threads (plain and gz), the index, and the block reader
#: (``iter_blocks``, default and small bounds)
MODES = ["stream", "threads", "threads_gz", "index", "blocks", "blocks_small"]


def _gzip_in_place(paths) -> None:
    """Compress plain dumps in place (the compression is known by its magic number)."""
    for p in [paths] if isinstance(paths, str) else paths:
        with open(p, "rb") as f:
            data = f.read()
        if not data.startswith(b"\x1f\x8b"):
            with open(p, "wb") as f:
                f.write(gzip.compress(data))


def read_all(paths, mode: str, **kw):
    if mode == "threads_gz":
        # decompressed by one thread into blocks of ~300 bytes, parsed by two:
        # most frames straddle blocks, so frame starts are found across chunks
        _gzip_in_place(paths)
        with mock.patch.object(_parallel, "RANGE_BYTES", 300):
            return list(open_dump(paths, **kw).iter_frames(threads=2))
    traj = open_dump(paths, **kw)
    if mode == "stream":
        return list(traj.iter_frames(threads=1))
    if mode.startswith("blocks"):
        # the block reader: its kernel takes frames 1.. (the damage is in a later frame);
        # small blocks: frames and rows bounds met in every block
        bounds = {"max_rows": 40, "max_frames": 3} if mode == "blocks_small" else {}
        return [f for b in traj.iter_blocks(**bounds) for f in b.frames()]
    if mode == "threads":
        # byte ranges of ~300 bytes: most frames start a range of their own
        with mock.patch.object(_parallel, "RANGE_BYTES", 300):
            return list(traj.iter_frames(threads=2))
    return [traj[i] for i in range(len(traj))]


def write_text(path, frames, fmt="%.17g", columns=COLS) -> str:
    write_dump(path, frames, fmt=fmt, columns=columns)
    return path.read_text()


def line_no(text: str, needle: str, nth: int = 1) -> int:
    """1-based line of the nth line that contains `needle`."""
    seen = 0
    for k, line in enumerate(text.splitlines(), 1):
        if needle in line:
            seen += 1
            if seen == nth:
                return k
    raise AssertionError(needle)


@pytest.fixture
def frames():
    return reference_frames(n_frames=6, seed=5, steps=[0, 100, 200, 300, 400, 500])


@pytest.mark.parametrize("mode", MODES)
def test_restart_duplicates_keep_later_file_and_warn_once(tmp_path, frames, mode):
    later = reference_frames(n_frames=6, seed=6, steps=[300, 400, 500, 600, 700, 800])
    a, b = tmp_path / "a.dump", tmp_path / "b.dump"
    write_dump(a, frames, fmt="%.17g", columns=COLS)
    write_dump(b, later, fmt="%.17g", columns=COLS)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        traj = open_dump([str(b), str(a)])  # given out of order on purpose
        got = read_all([str(b), str(a)], mode) if mode != "index" else None
        if mode == "index":
            got = [traj[i] for i in range(len(traj))]
            list(traj)  # iterating again must not warn again
    assert [f.step for f in got] == [0, 100, 200, 300, 400, 500, 600, 700, 800]
    for f, ref in zip(got[3:], later, strict=False):
        np.testing.assert_array_equal(f.columns["x"], ref.columns["x"])  # the later file's
    msgs = [str(w.message) for w in rec if issubclass(w.category, DumpWarning)]
    assert msgs == [
        f"{a}: its frames at steps 300..500 (3 frames) are repeated by {b} (a restart?); "
        "keeping the later file's frames"
    ]


@pytest.mark.parametrize("mode", MODES)
def test_steps_backwards_in_one_file_is_an_error(tmp_path, frames, mode):
    frames[3] = type(frames[3])(
        150, frames[3].box, frames[3].periodic, frames[3].ids, frames[3].columns
    )
    text = write_text(tmp_path / "d.dump", frames)
    line = text.splitlines().index("150") + 1
    with pytest.raises(DumpFormatError) as e:
        read_all(str(tmp_path / "d.dump"), mode)
    assert e.value.path == str(tmp_path / "d.dump")
    assert e.value.line == line
    assert e.value.reason.startswith(
        "step 150 follows step 200: steps go backwards (or repeat) inside one file; split"
    )


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("cut", ["mid_body", "mid_line", "mid_header", "gz"])
def test_truncated_last_frame_warns_and_keeps_complete_frames(tmp_path, frames, mode, cut):
    path = tmp_path / "d.dump"
    text = write_text(path, frames)
    start = text.rindex("ITEM: TIMESTEP")
    if cut == "mid_header":
        keep = start + len("ITEM: TIMESTEP\n500\nITEM: NUMB")
    elif cut == "mid_line":
        keep = text.rindex(" ", 0, len(text) - 1)  # the last line loses its last number
    else:
        keep = start + (len(text) - start) // 2
    data = text[:keep].encode()
    if cut == "gz":
        path = tmp_path / "d.dump.gz"
        path.write_bytes(gzip.compress(data))
    else:
        path.write_bytes(data)
    with pytest.warns(DumpWarning) as rec:
        got = read_all(str(path), mode)
    assert [f.step for f in got] == [0, 100, 200, 300, 400]
    msgs = [str(w.message) for w in rec if issubclass(w.category, DumpWarning)]
    assert len(msgs) == 1
    at = "" if cut == "mid_header" else "at step 500 "
    line = text[:start].count("\n") + 1
    assert msgs[0] == (
        f"{path}:{line}: the last frame {at}is truncated (the file ends inside it); it is "
        "skipped and the complete frames before it are kept"
    )


@pytest.mark.parametrize("mode", MODES)
def test_last_line_without_newline_is_read_with_a_warning(tmp_path, frames, mode):
    path = tmp_path / "d.dump"
    text = write_text(path, frames)
    path.write_bytes(text.rstrip("\n").encode())
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        got = read_all(str(path), mode)
    assert [f.step for f in got] == [0, 100, 200, 300, 400, 500]
    assert np.array_equal(got[-1].positions, frames[-1].positions)
    msgs = [str(w.message) for w in rec if issubclass(w.category, DumpWarning)]
    if mode == "threads_gz":  # compressed files are not checked for it
        assert msgs == []
        return
    assert msgs == [
        f"{path}: the file does not end with a newline; its last line is read as complete "
        "(had the file been cut inside that line's last number, that number would be short)"
    ]


def _corrupt(tmp_path, frames, edit, frame: int = 2):
    """Rewrite the second data line of a frame with ``edit(tokens) -> line``."""
    path = tmp_path / "d.dump"
    text = write_text(path, frames)
    start = [i for i in range(len(text)) if text.startswith("ITEM: TIMESTEP", i)][frame]
    body = text.index("ITEM: ATOMS", start)
    body = text.index("\n", body) + 1
    line_start = text.index("\n", body) + 1  # second data line of that frame
    line_end = text.index("\n", line_start)
    row = text[line_start:line_end].split()
    text = text[:line_start] + edit(row) + text[line_end:]
    path.write_text(text)
    return str(path), text[:line_start].count("\n") + 1


@pytest.mark.parametrize("mode", MODES)
def test_malformed_number(tmp_path, frames, mode):
    path, line = _corrupt(tmp_path, frames, lambda r: " ".join(r[:3] + ["12abc"] + r[4:]))
    with pytest.raises(DumpFormatError) as e:
        read_all(path, mode)
    assert (e.value.path, e.value.line) == (path, line)
    assert e.value.reason == "'12abc' is not a decimal number (frame at step 200)"


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("bad", ["nan", "-nan", "inf", "-inf", "NaN"])
def test_nan_and_inf_are_errors(tmp_path, frames, mode, bad):
    path, line = _corrupt(tmp_path, frames, lambda r: " ".join(r[:4] + [bad] + r[5:]))
    with pytest.raises(DumpFormatError) as e:
        read_all(path, mode)
    assert (e.value.path, e.value.line) == (path, line)
    assert e.value.reason == (
        f"value {bad!r} is NaN or inf: the simulation diverged or the dump is damaged; "
        "collisio refuses non-finite values (frame at step 200)"
    )


@pytest.mark.parametrize("mode", MODES)
def test_overflowing_value_is_an_error(tmp_path, frames, mode):
    path, line = _corrupt(tmp_path, frames, lambda r: " ".join(r[:5] + ["1e999"] + r[6:]))
    with pytest.raises(DumpFormatError) as e:
        read_all(path, mode)
    assert (e.value.path, e.value.line) == (path, line)
    assert e.value.reason.startswith("value '1e999' overflows binary64 (inf)")


@pytest.mark.parametrize("mode", MODES)
def test_line_with_a_missing_column(tmp_path, frames, mode):
    path, line = _corrupt(tmp_path, frames, lambda r: " ".join(r[:-1]))
    with pytest.raises(DumpFormatError) as e:
        read_all(path, mode)
    assert (e.value.path, e.value.line) == (path, line)
    assert e.value.reason == (
        "a data line has fewer than the 10 columns of the header (frame at step 200)"
    )


@pytest.mark.parametrize("mode", MODES)
def test_line_with_an_extra_column(tmp_path, frames, mode):
    path, line = _corrupt(tmp_path, frames, lambda r: " ".join(r + ["7"]))
    with pytest.raises(DumpFormatError) as e:
        read_all(path, mode)
    assert (e.value.path, e.value.line) == (path, line)
    assert e.value.reason == (
        "a data line has more than the 10 columns of the header (frame at step 200)"
    )


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(
    ("require", "columns", "missing"),
    [
        ((), COLS[1:], "id"),
        (("radius",), tuple(c for c in COLS if c != "radius"), "radius"),
        (("x", "y", "z"), tuple(c for c in COLS if c != "y"), "y"),
    ],
)
def test_missing_required_column(tmp_path, frames, mode, require, columns, missing):
    path = tmp_path / "d.dump"
    text = write_text(path, frames, columns=columns)
    with pytest.raises(DumpFormatError) as e:
        read_all(str(path), mode, require=require)
    assert e.value.line == line_no(text, "ITEM: ATOMS")
    assert e.value.reason == (
        f"missing required column(s) {missing}; the ITEM: ATOMS line has {' '.join(columns)}; "
        "add them to the dump custom command"
    )


@pytest.mark.parametrize("mode", MODES)
def test_diameter_satisfies_radius(tmp_path, frames, mode):
    for f in frames:
        f.columns["diameter"] = 2 * f.columns.pop("radius")
    cols = tuple("diameter" if c == "radius" else c for c in COLS)
    write_dump(tmp_path / "d.dump", frames, fmt="%.17g", columns=cols)
    got = read_all(str(tmp_path / "d.dump"), mode, require=("radius",))
    np.testing.assert_array_equal(got[1].radius, frames[1].columns["diameter"] / 2)


@pytest.mark.parametrize("mode", MODES)
def test_more_lines_than_the_atom_count(tmp_path, frames, mode):
    path = tmp_path / "d.dump"
    text = write_text(path, frames)
    n = frames[2].natoms
    text = text.replace(f"NUMBER OF ATOMS\n{n}\n", f"NUMBER OF ATOMS\n{n - 1}\n", 1)
    if text.count(f"NUMBER OF ATOMS\n{n - 1}\n") > 1:
        pytest.skip("ambiguous replacement")
    path.write_text(text)
    first_changed = text.index(f"NUMBER OF ATOMS\n{n - 1}\n")
    with pytest.raises(DumpFormatError) as e:
        read_all(str(path), mode)
    nxt = text.index("ITEM: TIMESTEP", first_changed)
    assert e.value.line == text[:nxt].count("\n")  # the extra (last) data line
    assert "more data lines than" in e.value.reason


@pytest.mark.parametrize("mode", MODES)
def test_short_frame_followed_by_another_is_an_error(tmp_path, frames, mode):
    path = tmp_path / "d.dump"
    text = write_text(path, frames)
    n = frames[2].natoms
    frame_at = [i for i in range(len(text)) if text.startswith("ITEM: TIMESTEP", i)][2]
    head = text.index(f"NUMBER OF ATOMS\n{n}\n", frame_at)
    text = (
        text[:head] + f"NUMBER OF ATOMS\n{n + 1}\n" + text[head + len(f"NUMBER OF ATOMS\n{n}\n") :]
    )
    path.write_text(text)
    with pytest.raises(DumpFormatError) as e:
        read_all(str(path), mode)
    nxt = text.index("ITEM: TIMESTEP", frame_at + 5)
    assert e.value.line == text[:nxt].count("\n") + 1
    assert e.value.reason.startswith(f"the frame at step 200 ends after {n} of its {n + 1}")


@pytest.mark.parametrize("mode", MODES)
def test_repeated_id_in_a_frame(tmp_path, frames, mode):
    ids = frames[2].columns["id"]
    ids[1] = ids[0]
    path = tmp_path / "d.dump"
    text = write_text(path, frames)
    with pytest.raises(DumpFormatError) as e:
        read_all(str(path), mode)
    assert e.value.line == line_no(text, "ITEM: ATOMS", 3) + 1
    assert e.value.reason == (
        f"id {ids[0]} appears twice in the frame at step 200; every particle must be dumped "
        "once per frame (frame at step 200)"
    )


def test_not_a_dump(tmp_path):
    p = tmp_path / "x.txt"
    p.write_text("hello\nworld\n")
    with pytest.raises(DumpFormatError) as e:
        open_dump(str(p))
    assert e.value.line == 1
    assert e.value.reason.startswith("expected 'ITEM: TIMESTEP', found 'hello'")


def test_empty_file(tmp_path):
    p = tmp_path / "x.dump"
    p.write_text("")
    with pytest.raises(DumpFormatError, match="the file is empty"):
        open_dump(str(p))


def test_missing_file_and_empty_glob(tmp_path):
    with pytest.raises(DumpFormatError, match="no such file; check the path"):
        open_dump(str(tmp_path / "nope.dump"))
    with pytest.raises(DumpFormatError, match="the glob matches no file"):
        open_dump(str(tmp_path / "nope.*.dump"))


def test_dump_local_given_to_open_dump(tmp_path):
    p = tmp_path / "c.local"
    p.write_text(
        "ITEM: TIMESTEP\n5\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS ff ff pp\n0 1\n0 1\n0 1\n"
        "ITEM: ENTRIES c_a[1] c_a[2]\n1 2\n"
    )
    with pytest.raises(DumpFormatError) as e:
        open_dump(str(p))
    assert e.value.line == 9
    assert "read it with collisio.readers.open_local_dump" in e.value.reason


@pytest.mark.parametrize("mode", MODES)
def test_crlf_tabs_and_trailing_spaces_read_normally(tmp_path, frames, mode):
    path = tmp_path / "d.dump"
    text = write_text(path, frames)
    mangled = "\r\n".join(
        (line if line.startswith("ITEM") else line.replace(" ", "\t ", 1)) + "  "
        for line in text.split("\n")
    )
    path.write_bytes(mangled.encode())
    got = read_all(str(path), mode)
    assert [f.step for f in got] == [f.step for f in frames]
    for g, f in zip(got, frames, strict=True):
        np.testing.assert_array_equal(g.columns["x"], f.columns["x"])
        np.testing.assert_array_equal(g.ids, f.ids)
