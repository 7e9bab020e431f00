"""``DumpTrajectory.iter_blocks``: the blocks, one after the other, are exactly the frames of
``iter_frames`` (array by array, dtypes and precisions included), whatever the bounds.

The damage cases (every error and warning, at its line) run on the block reader too:
``tests/readers/test_damage.py``, modes ``blocks`` and ``blocks_small``.
"""

from __future__ import annotations

import gzip
import warnings
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

from collisio.errors import DumpFormatError
from collisio.readers import FrameBlock, _blocks, open_dump, write_dump
from collisio.readers.dump import DumpTrajectory
from collisio.readers.frame import Frame

from ._data import COLS, reference_frames, shuffled

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "fixtures"
SMALL = Path(__file__).parent / "data" / "liggghts_small"
FEATURES = FIXTURES / "lammps_features"

BOUNDS = [(65536, 4096), (1, 4096), (65536, 1), (37, 5), (101, 7)]


def assert_blocks_equal(blocks: list[FrameBlock], frames: list[Frame], max_rows: int = 65536,
                        max_frames: int = 4096) -> None:
    """`blocks` hold `frames`, in order, exactly; each block within its bounds, each frame
    with its file."""
    assert sum(b.n_frames for b in blocks) == len(frames)
    k = 0
    for b in blocks:
        assert 1 <= b.n_frames <= max_frames
        assert b.n_frames == 1 or b.offsets[-1] <= max_rows
        ref = FrameBlock.from_frames(frames[k : k + b.n_frames])
        k += b.n_frames
        assert b.periodic == ref.periodic and b.source == ref.source
        assert b.frame_sources == ref.frame_sources  # None: one file
        for name in ("steps", "offsets", "boxes", "ids", "precisions", "tilts", "times"):
            got, want = getattr(b, name), getattr(ref, name)
            if want is None:
                assert got is None, name
                continue
            assert got.dtype == want.dtype and got.shape == want.shape, name
            np.testing.assert_array_equal(got, want, err_msg=name, strict=True)
        assert list(b.columns) == list(ref.columns)
        for c, want in ref.columns.items():
            got = b.columns[c]
            assert got.dtype == want.dtype, c
            # bit for bit: the float64 bytes, signed zeros included
            assert got.tobytes() == want.tobytes(), c


def read_both(paths, max_rows: int = 65536, max_frames: int = 4096, skip: int = 0, **kw):
    frames = list(open_dump(paths, **kw).iter_frames())[skip:]
    blocks = list(open_dump(paths, **kw).iter_blocks(max_rows, max_frames, skip))
    return blocks, frames


class Counting:
    """Counts the frames the kernel takes (so a test knows the fast path ran)."""

    def __init__(self) -> None:
        self.taken = 0
        self._take = _blocks.BlockSink.take

    def __enter__(self) -> Counting:
        def take(sink, *a):
            out = self._take(sink, *a)
            self.taken += out[2]
            return out

        self._patch = mock.patch.object(_blocks.BlockSink, "take", take)
        self._patch.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._patch.__exit__(*exc)


# ------------------------------------------------------------------ real dumps
REAL = [
    str(FIXTURES / "silo_D3_clog" / "traj.dump.gz"),
    str(FIXTURES / "silo_D6_flow" / "traj.dump.gz"),
    str(SMALL / "multi_scaled_15g.liggghts"),
    str(SMALL / "dump.*.liggghts"),
    str(FEATURES / "element.dump"),
    str(FEATURES / "logsteps.dump"),
    str(FEATURES / "scaled.dump"),
    str(FEATURES / "unwrapped.dump"),
    str(FEATURES / "one_frame.dump"),
]


@pytest.mark.parametrize("path", REAL, ids=lambda p: Path(p).parent.name + "/" + Path(p).name)
def test_real_dumps(path):
    with Counting() as c, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the element column's warning, as iter_frames
        blocks, frames = read_both(path)
    assert_blocks_equal(blocks, frames)
    # all but the first frame: the kernel's (the first files' of a series of one-frame
    # files too: their headers have the layout of the file before)
    assert c.taken == len(frames) - 1


@pytest.mark.parametrize(("max_rows", "max_frames"), BOUNDS)
@pytest.mark.parametrize("skip", [0, 1, 6, 1000, 1501, 5000])
def test_bounds_and_skip_on_a_fixture(max_rows, max_frames, skip):
    path = str(FIXTURES / "silo_D6_flow" / "traj.dump.gz")  # 1501 frames
    blocks, frames = read_both(path, max_rows, max_frames, skip)
    assert len(frames) == max(0, 1501 - skip)
    assert_blocks_equal(blocks, frames, max_rows, max_frames)
    if max_frames == 1 or max_rows == 1:
        assert all(b.n_frames == 1 for b in blocks)


@pytest.mark.parametrize(("max_rows", "max_frames"), BOUNDS)
def test_bounds_on_the_scaled_series_and_the_small_series(max_rows, max_frames):
    for path in (str(SMALL / "multi_scaled_15g.liggghts"), str(SMALL / "dump.*.liggghts")):
        blocks, frames = read_both(path, max_rows, max_frames)
        assert_blocks_equal(blocks, frames, max_rows, max_frames)


@pytest.mark.parametrize("name", ["si_units_time.dump", "real.dump", "triclinic.dump"])
@pytest.mark.parametrize(("max_rows", "max_frames"), BOUNDS)
def test_time_items_and_triclinic_boxes_frame_by_frame(name, max_rows, max_frames):
    """The kernel takes neither (``ITEM: TIME`` on every frame, a tilted box): the
    per-frame path gives them, with their times and tilts, in blocks all the same."""
    path = str(FEATURES / name)
    with Counting() as c:
        blocks, frames = read_both(path, max_rows, max_frames)
    assert c.taken == 0
    assert (frames[0].time is not None) == (name != "triclinic.dump")
    assert (frames[0].tilt is not None) == (name == "triclinic.dump")
    assert_blocks_equal(blocks, frames, max_rows, max_frames)


def test_a_selection_gives_its_frames():
    t = open_dump(str(FIXTURES / "silo_D3_clog" / "traj.dump.gz"))
    part = t[10:60:3]
    blocks = list(part.iter_blocks(max_rows=200, max_frames=4, skip=2))
    assert_blocks_equal(blocks, list(part)[2:], 200, 4)


def test_bounds_are_checked():
    t = open_dump(str(FEATURES / "scaled.dump"))
    for kw in ({"max_rows": 0}, {"max_frames": 0}, {"skip": -1}):
        with pytest.raises(ValueError, match="at least"):
            list(t.iter_blocks(**kw))


# ------------------------------------------------------------- written dumps
def _write(path: Path, frames, fmt="%.17g", columns=COLS, gz=False) -> str:
    write_dump(path, frames, fmt=fmt, columns=columns)
    if gz:
        path.write_bytes(gzip.compress(path.read_bytes()))
    return str(path)


@pytest.mark.parametrize("gz", [False, True])
@pytest.mark.parametrize("fmt", ["%.17g", "%g", "%.9e"])
@pytest.mark.parametrize(("max_rows", "max_frames"), BOUNDS)
def test_unsorted_ids_and_changing_counts(tmp_path, gz, fmt, max_rows, max_frames):
    ref = reference_frames(n_frames=40, seed=3)
    frames = [shuffled(f, k) for k, f in enumerate(ref)]
    path = _write(tmp_path / "d.dump", frames, fmt=fmt, gz=gz)
    with Counting() as c:
        blocks, got = read_both(path, max_rows, max_frames)
    assert [f.natoms for f in got] == [f.natoms for f in ref]  # the counts change
    assert_blocks_equal(blocks, got, max_rows, max_frames)
    for f, g in zip(ref, got, strict=True):
        np.testing.assert_array_equal(g.ids, f.ids)  # sorted
    if max_rows >= 40:
        assert c.taken == 39


def test_ids_far_apart_are_sorted(tmp_path):
    frames = []
    rng = np.random.default_rng(1)
    for k, f in enumerate(reference_frames(n_frames=8, seed=2)):
        ids = np.sort(rng.choice(10**12, f.natoms, replace=False)) + 1  # span >> 8 * count
        cols = dict(f.columns, id=ids)
        frames.append(shuffled(Frame(f.step, f.box, f.periodic, ids, cols), k))
    path = _write(tmp_path / "d.dump", frames)
    with Counting() as c:
        blocks, got = read_both(path)
    assert c.taken == 7
    assert_blocks_equal(blocks, got)
    assert np.all(np.diff(got[3].ids) > 0)


def test_several_files_with_a_restart_overlap(tmp_path):
    a = _write(tmp_path / "a.dump", reference_frames(n_frames=9, seed=5,
                                                     steps=[100 * k for k in range(9)]))
    b = _write(tmp_path / "b.dump", reference_frames(n_frames=6, seed=6,
                                                     steps=[500 + 100 * k for k in range(6)]),
               gz=True)
    c = _write(tmp_path / "c.dump", reference_frames(n_frames=3, seed=7,
                                                     steps=[1100, 1200, 1300]))
    with warnings.catch_warnings(record=True) as w1:
        warnings.simplefilter("always")
        frames = list(open_dump([c, b, a]).iter_frames())
    with warnings.catch_warnings(record=True) as w2:
        warnings.simplefilter("always")
        blocks = list(open_dump([c, b, a]).iter_blocks(max_frames=4))
    assert [str(w.message) for w in w2] == [str(w.message) for w in w1]
    assert len(w1) == 1 and "repeated by" in str(w1[0].message)
    assert [f.step for f in frames] == [0, 100, 200, 300, 400, *range(500, 1101, 100), 1200,
                                        1300]
    assert_blocks_equal(blocks, frames, max_frames=4)
    # a block holds frames of consecutive files, each frame with its own
    assert [blk.n_frames for blk in blocks] == [4, 4, 4, 2]
    assert [blk.frame(k).source for blk in blocks for k in range(blk.n_frames)] == (
        [a] * 5 + [b] * 6 + [c] * 3)


@pytest.mark.parametrize("style", ["cgs", "real"])
def test_units_given_and_declared(tmp_path, style):
    frames = reference_frames(n_frames=12, seed=8)
    path = _write(tmp_path / "d.dump", frames)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # c_extra is kept in the dump's units (warned)
        blocks, got = read_both(path, 50, 5, units=style)
        assert got[3].box[0, 1] != frames[3].box[0, 1]  # converted
        assert_blocks_equal(blocks, got, 50, 5)
        declared = tmp_path / "u.dump"
        declared.write_text(f"ITEM: UNITS\n{style}\n" + Path(path).read_text())
        with Counting() as c:
            blocks, got = read_both(str(declared), 50, 5)
        assert c.taken > 0
        assert_blocks_equal(blocks, got, 50, 5)
        keep, got2 = read_both(str(declared), to_si=False)
        assert_blocks_equal(keep, got2)


def _frame_text(step: int, flags: str, columns: list[str], rows: list[str]) -> str:
    return (f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(rows)}\n"
            f"ITEM: BOX BOUNDS {flags}\n0 0.05\n-0.001 0.0011\n0 0.1\n"
            f"ITEM: ATOMS {' '.join(columns)}\n" + "".join(r + "\n" for r in rows))


def test_layout_periodicity_and_count_changes_inside_one_file(tmp_path):
    rng = np.random.default_rng(4)
    text = []
    layouts = [("ff ff pp", ["id", "type", "x", "y", "z", "radius"]),
               ("pp ff pp", ["id", "type", "x", "y", "z", "radius"]),
               ("pp ff pp", ["id", "type", "xs", "ys", "zs", "diameter", "ix"]),
               ("pp ff pp", ["id", "type", "xu", "yu", "zu", "mass", "vx"])]
    step = 0
    for flags, cols in layouts:
        for _ in range(7):
            n = int(rng.integers(0, 9))  # empty frames too
            ids = rng.permutation(20)[:n] + 1
            rows = [" ".join([str(i), "1"] + [f"{v:.6g}" for v in rng.random(len(cols) - 3)]
                             + [str(int(rng.integers(-3, 3)))]) for i in ids]
            text.append(_frame_text(step, flags, cols, rows))
            step += 10
    path = tmp_path / "d.dump"
    path.write_text("".join(text))
    with Counting() as c:
        for max_rows, max_frames in BOUNDS:
            blocks, frames = read_both(str(path), max_rows, max_frames)
            assert_blocks_equal(blocks, frames, max_rows, max_frames)
            assert len(frames) == 28
    assert c.taken > 0
    blocks, _ = read_both(str(path))
    assert [b.n_frames for b in blocks] == [7, 7, 7, 7]  # one block per layout


def test_tokens_the_fast_conversion_leaves_and_integers_written_as_floats(tmp_path):
    frames = reference_frames(n_frames=10, seed=9)
    path = tmp_path / "d.dump"
    write_dump(path, frames, fmt="%.17g", columns=COLS)
    text = path.read_text().splitlines()
    atoms = [k for k, line in enumerate(text) if line.startswith("ITEM: ATOMS")]
    # frame 3: a 25-digit number (the general conversion); frame 5: a type of "2.0"
    row = text[atoms[3] + 2].split()
    row[4] = "0.1234567890123456789012345"
    text[atoms[3] + 2] = " ".join(row)
    row = text[atoms[5] + 1].split()
    row[1] = "2.0"
    text[atoms[5] + 1] = " ".join(row)
    row = text[atoms[7] + 1].split()
    row[2] = "1e-320"  # subnormal: the general conversion
    text[atoms[7] + 1] = " ".join(row)
    path.write_text("\n".join(text) + "\n")
    with Counting() as c:
        blocks, got = read_both(str(path), max_frames=4)
    assert c.taken == 9 - 2
    assert_blocks_equal(blocks, got, max_frames=4)
    assert got[3].precision == 25


def test_a_damaged_frame_after_many_good_ones(tmp_path):
    frames = reference_frames(n_frames=300, seed=10, steps=list(range(0, 3000, 10)))
    path = tmp_path / "d.dump"
    write_dump(path, frames, fmt="%g", columns=COLS)
    text = path.read_text()
    at = text.index("ITEM: TIMESTEP\n2500\n")
    line = text[:at].count("\n") + 11  # the frame's second data line
    lines = text.splitlines()
    lines[line - 1] = lines[line - 1].replace(" ", " 1.2.3 ", 1)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DumpFormatError) as e1:
        list(open_dump(str(path)))
    got: list[FrameBlock] = []
    with pytest.raises(DumpFormatError) as e2:
        for b in open_dump(str(path)).iter_blocks(max_frames=64):
            got.append(b)
    assert (e2.value.path, e2.value.line, e2.value.reason) == (
        e1.value.path, e1.value.line, e1.value.reason)
    assert e1.value.line == line
    # every frame before the damaged one was given first
    assert_blocks_equal(got, list(open_dump(str(path))[:250]), max_frames=64)


def test_a_cut_gz_keeps_the_complete_frames_with_the_same_warning(tmp_path):
    frames = reference_frames(n_frames=50, seed=11, steps=list(range(0, 500, 10)))
    path = tmp_path / "d.dump"
    write_dump(path, frames, fmt="%g", columns=COLS)
    data = path.read_bytes()
    gz = tmp_path / "d.dump.gz"
    gz.write_bytes(gzip.compress(data)[:-40])  # the stream's end is lost
    with warnings.catch_warnings(record=True) as w1:
        warnings.simplefilter("always")
        want = list(open_dump(str(gz)).iter_frames())
    with warnings.catch_warnings(record=True) as w2:
        warnings.simplefilter("always")
        blocks = list(open_dump(str(gz)).iter_blocks(max_frames=9))
    assert [str(w.message) for w in w2] == [str(w.message) for w in w1]
    assert len(w1) >= 1 and 0 < len(want) < 50
    assert_blocks_equal(blocks, want, max_frames=9)


def test_frames_larger_than_a_read_chunk(tmp_path):
    from collisio.readers import _stream

    frames = reference_frames(n_frames=12, seed=12)
    path = _write(tmp_path / "d.dump", frames)
    with (mock.patch.dict(_stream.stream_parsed.__kwdefaults__, {"chunk": 1024}),
          Counting() as c):
        blocks = list(open_dump(path).iter_blocks(max_rows=90, max_frames=5))
    assert c.taken == 11  # each frame after the first: read whole (the size of those before)
    assert_blocks_equal(blocks, list(open_dump(path)), 90, 5)


def test_precision_is_that_of_the_positions_of_each_frame(tmp_path):
    rng = np.random.default_rng(13)
    text = []
    cols = ["id", "type", "x", "y", "z", "vx", "radius"]
    for k in range(12):
        digits = 3 + k % 7  # the positions' digits change from frame to frame
        rows = [f"{i} 1 " + " ".join(f"{v:.{digits}g}" for v in rng.random(3) + 0.1)
                + f" {rng.random():.17g} 0.0005" for i in rng.permutation(9) + 1]
        text.append(_frame_text(100 * k, "ff ff pp", cols, rows))
    path = tmp_path / "d.dump"
    path.write_text("".join(text))
    with Counting() as c:
        blocks, frames = read_both(str(path), max_frames=5)
    assert c.taken == 11
    assert [f.precision for f in frames] == [3 + k % 7 for k in range(12)]
    assert_blocks_equal(blocks, frames, max_frames=5)


def test_a_warm_process_loads_the_block_kernel_without_numbas_registries(tmp_path):
    """Every numpy function the kernel calls must load with the cache alone: one whose
    module is imported on load (``ids.min()``: ``numba.np.arraymath``, and ``scipy.linalg``
    with it) costs a fresh process 0.3-0.4 s."""
    import json
    import subprocess
    import sys

    code = ("import json, sys\n"
            "from collisio.readers import open_dump\n"
            "n = sum(b.n_frames for b in open_dump(sys.argv[1]).iter_blocks(max_frames=7))\n"
            "print(json.dumps({'n': n, 'refreshed': 'numba.np.arraymath' in sys.modules}))\n")
    path = _write(tmp_path / "d.dump", [shuffled(f, k) for k, f in
                                        enumerate(reference_frames(n_frames=20, seed=14))])

    def run() -> dict:
        out = subprocess.run([sys.executable, "-c", code, path], capture_output=True,
                             text=True, check=True, cwd=tmp_path)
        return json.loads(out.stdout.strip().splitlines()[-1])

    run()  # warms the cache if it was cold
    assert run() == {"n": 20, "refreshed": False}


@pytest.mark.parametrize(("old", "new"), [
    ("ITEM: NUMBER OF ATOMS\n{n}\n", "ITEM: NUMBER OF ATOMS\n1000000000000000\n"),
    ("ITEM: NUMBER OF ATOMS\n{n}\n", "ITEM: NUMBER OF ATOMS\n99999999999999999999\n"),
    ("ITEM: NUMBER OF ATOMS\n{n}\n", "ITEM: NUMBER OF ATOMS\n{n}x\n"),
    ("ITEM: NUMBER OF ATOMS\n{n}\n", "ITEM: NUMBER OF ATOMS\n +{n} \n"),
    ("ITEM: TIMESTEP\n{step}\n", "ITEM: TIMESTEP\n-{step}\n"),
    ("ITEM: TIMESTEP\n{step}\n", "ITEM: TIMESTEP\n{step}.5\n"),
    ("ITEM: TIMESTEP\n{step}\n", "ITEM: TIMESTEP\n0{step}\n"),
    ("ITEM: TIMESTEP\n{step}\n", "ITEM: TIMESTEP\n{step}0\n"),
    ("ITEM: TIMESTEP\n{step}\n", "ITEM: TIME\n0.25\nITEM: TIMESTEP\n{step}\n"),
    ("ITEM: TIMESTEP\n{step}\n", "ITEM: UNITS\nsi\nITEM: TIMESTEP\n{step}\n"),
    ("-0.01 0.050000000000000003\n", "0.05 -0.01\n"),
    ("-0.01 0.050000000000000003\n", "-0.01 nan\n"),
    ("-0.01 0.050000000000000003\n", "-0.01 1e999\n"),
    ("-0.01 0.050000000000000003\n", "-0.01\n"),
    ("-0.01 0.050000000000000003\n", "\t-0.01   0.050 \n"),
    ("-0.01 0.050000000000000003\n", "-0.01 0.05 0.001\n"),
    ("-0.01 0.050000000000000003\n", "-0.01 0.050000000000000003000000001\n"),
    ("-0.01 0.050000000000000003\n", "-0.01 +.05\n"),
    ("ITEM: BOX BOUNDS ff ff pp\n", "ITEM: BOX BOUNDS pp pp pp\n"),
    ("ITEM: BOX BOUNDS ff ff pp\n", "ITEM: BOX BOUNDS\n"),
    ("ITEM: ATOMS id", "ITEM: ATOMS  id"),
    ("ITEM: ATOMS id type", "ITEM: ATOMS id mol"),
    ("ITEM: ATOMS id type", "ITEM: ATOMS id id"),
    ("ITEM: ATOMS id type", "ITEM: ATOMS id element"),
    ("\nITEM: ATOMS", "\nITEM: FOO\nbar\nITEM: ATOMS"),
])
@pytest.mark.parametrize("which", [1, 7, 19])
def test_a_changed_or_damaged_header_after_good_frames(tmp_path, old, new, which):
    """The kernel leaves the frame to the per-frame path: the same frames, or the same error
    and warnings."""
    frames = reference_frames(n_frames=20, seed=15, steps=list(range(100, 2100, 100)))
    path = tmp_path / "d.dump"
    write_dump(path, frames, fmt="%.17g", columns=COLS)
    text = path.read_text()
    starts = [i for i in range(len(text)) if text.startswith("ITEM: TIMESTEP", i)] + [len(text)]
    a, b = starts[which], starts[which + 1]
    fields = {"n": frames[which].natoms, "step": frames[which].step}
    old, new = old.format(**fields), new.format(**fields)
    assert old in text[a:b]
    path.write_text(text[:a] + text[a:b].replace(old, new, 1) + text[b:])

    def outcome(fn):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            try:
                return fn(), None, [str(x.message) for x in w]
            except DumpFormatError as e:
                return None, (e.path, e.line, e.reason), [str(x.message) for x in w]

    frames_out, err1, w1 = outcome(lambda: list(open_dump(str(path)).iter_frames()))
    blocks_out, err2, w2 = outcome(lambda: list(open_dump(str(path)).iter_blocks(max_frames=6)))
    assert err2 == err1
    assert w2 == w1
    if err1 is None:
        assert_blocks_equal(blocks_out, frames_out, max_frames=6)


@pytest.mark.parametrize("suffix", [".gz", ".bz2", ".xz"])
def test_compressed_dumps(tmp_path, suffix):
    frames = [shuffled(f, k) for k, f in enumerate(reference_frames(n_frames=30, seed=16))]
    path = tmp_path / f"d.dump{suffix}"
    write_dump(path, frames, fmt="%g", columns=COLS)
    assert path.read_bytes()[:2] != b"IT"  # compressed
    with Counting() as c:
        blocks, got = read_both(str(path), 101, 7)
    assert c.taken == 29
    assert_blocks_equal(blocks, got, 101, 7)


def test_blocks_dropped_by_the_consumer_lend_their_arrays_to_later_ones(tmp_path):
    """A block nothing holds any more is filled again: each block, checked as it comes and
    dropped, is still exact; a block (or a view of it) still held is never written over."""
    frames = [shuffled(f, k) for k, f in enumerate(reference_frames(n_frames=200, seed=17))]
    path = _write(tmp_path / "d.dump", frames)
    want = list(open_dump(path).iter_frames())
    reused = []
    allocate = _blocks.BlockSink._allocate

    def spy(sink, ncols):
        n = len(sink._spares)
        allocate(sink, ncols)
        reused.append(len(sink._spares) < n)

    held = []
    with mock.patch.object(_blocks.BlockSink, "_allocate", spy):
        k = 0
        for i, b in enumerate(open_dump(path).iter_blocks(max_rows=300, max_frames=50)):
            assert_blocks_equal([b], want[k : k + b.n_frames], 300, 50)
            if i % 4 == 0:
                held.append((k, b.frame(0)))  # a view of the block, kept
            k += b.n_frames
            del b
    assert k == 200 and any(reused)
    for k, f in held:  # not written over by the blocks after them
        assert_blocks_equal([FrameBlock.from_frames([f])], want[k : k + 1])


def test_a_series_of_one_frame_files_in_blocks(tmp_path):
    """One block for many one-frame files, each frame with its file; a file of other
    columns starts a new block, and a damaged file raises iter_frames' error after the
    blocks of the files before it."""
    ref = [shuffled(f, k) for k, f in enumerate(reference_frames(n_frames=12, seed=21))]
    paths = []
    for k, f in enumerate(ref):
        cols = COLS if k != 7 else [c for c in COLS if c != "vz"]  # file 7: other columns
        paths.append(_write(tmp_path / f"dump{f.step}.liggghts", [f], columns=cols))
    with Counting() as c:
        blocks, frames = read_both(paths)
    assert_blocks_equal(blocks, frames)
    assert [b.n_frames for b in blocks] == [7, 1, 4]  # the layout changes at file 7, and back
    assert c.taken == 12 - 3  # the first file's frame, and the two changes: per frame
    assert blocks[0].frame_sources == tuple(paths[:7])
    text = Path(paths[9]).read_text().splitlines(keepends=True)
    text[12] = "1 2 x\n"  # a damaged row in the 10th file
    Path(paths[9]).write_text("".join(text))
    with pytest.raises(DumpFormatError) as by_frame:
        list(open_dump(paths).iter_frames())
    got: list[FrameBlock] = []
    with pytest.raises(DumpFormatError) as in_blocks:
        for b in open_dump(paths).iter_blocks():
            got.append(b)
    assert str(in_blocks.value) == str(by_frame.value) and paths[9] in str(in_blocks.value)
    assert sum(b.n_frames for b in got) == 9


def test_one_frame_files_taken_whole_and_those_that_are_not(tmp_path):
    """A one-frame file kept from the open goes to the kernel whole (one call, no stream);
    one with blank lines after its rows, or a row more than its count, goes the usual
    way: the same frames, and the same error, as iter_frames."""
    ref = [shuffled(f, k) for k, f in enumerate(reference_frames(n_frames=10, seed=5))]
    paths = [_write(tmp_path / f"dump{f.step}.liggghts", [f]) for f in ref]
    calls = []
    real = DumpTrajectory._take_whole

    def spy(traj, k, sink):
        calls.append(real(traj, k, sink))
        return calls[-1]

    Path(paths[3]).write_text(Path(paths[3]).read_text() + "\n \n")  # blank lines after
    with mock.patch.object(DumpTrajectory, "_take_whole", spy):
        blocks, frames = read_both(paths)
    assert_blocks_equal(blocks, frames)
    assert [b.n_frames for b in blocks] == [10]
    # file 0 teaches the kernel; file 3 goes the usual way; the others are taken whole
    assert calls == [False] + [k != 3 for k in range(1, 10)]
    lines = Path(paths[6]).read_text().splitlines(keepends=True)
    Path(paths[6]).write_text("".join(lines) + lines[-1])  # a row more than the count
    before = []
    with pytest.raises(DumpFormatError) as by_frame:
        for f in open_dump(paths).iter_frames():
            before.append(f)
    got = []
    with pytest.raises(DumpFormatError) as in_blocks:
        for b in open_dump(paths).iter_blocks():
            got.append(b)
    assert str(in_blocks.value) == str(by_frame.value) and paths[6] in str(in_blocks.value)
    assert "more data lines than NUMBER OF ATOMS" in str(in_blocks.value)
    # file 6's own frame is read (its count of rows) before the row too many is met
    assert sum(b.n_frames for b in got) == len(before) == 7
