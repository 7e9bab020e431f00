"""Header sanity: a count, step or box the file cannot hold is a DumpFormatError with the
file and line, never a giant allocation (a MemoryError) or an OverflowError."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from collisio.errors import DumpFormatError
from collisio.readers import DumpWarning, open_dump

from .test_damage import MODES, read_all


def _frame(step, n=3, box=("0 1", "0 1", "0 1"), count=None) -> str:
    rows = "".join(f"{i} 1 0.{i} 0.5 0.5 0.05\n" for i in range(1, n + 1))
    return (
        f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n if count is None else count}\n"
        f"ITEM: BOX BOUNDS ff ff ff\n{box[0]}\n{box[1]}\n{box[2]}\n"
        f"ITEM: ATOMS id type x y z radius\n{rows}"
    )


def _write(tmp_path, frames: list[str]) -> str:
    path = tmp_path / "d.dump"
    path.write_text("".join(frames))
    return str(path)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("count", [10**9, 10**15, 2**62])
def test_a_count_the_file_cannot_hold_is_an_error_with_its_line(tmp_path, mode, count):
    path = _write(tmp_path, [_frame(0), _frame(10, count=count), _frame(20)])
    with pytest.raises(DumpFormatError) as e:
        read_all(path, mode)
    assert e.value.path == path
    assert e.value.line == 16  # the NUMBER OF ATOMS value of the second frame
    assert f"NUMBER OF ATOMS is {count}" in e.value.reason
    assert "header is damaged" in e.value.reason


@pytest.mark.parametrize("count", [10**9, 10**15])
def test_a_huge_count_in_the_first_frame_is_an_error(tmp_path, count):
    path = _write(tmp_path, [_frame(0, count=count), _frame(10)])
    with pytest.raises(DumpFormatError, match=f"NUMBER OF ATOMS is {count}"):
        list(open_dump(path))
    with pytest.raises(DumpFormatError, match=f"NUMBER OF ATOMS is {count}"):
        len(open_dump(path))


def test_a_huge_count_in_a_one_frame_file_reads_as_truncated_then_refused(tmp_path):
    # nothing follows: as a file cut inside its only frame (the count may be genuine)
    path = _write(tmp_path, [_frame(0, count=10**12)])
    traj = open_dump(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DumpWarning)
        assert len(traj) == 0
        with pytest.raises(DumpFormatError, match="no complete frame"):
            traj.first()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("step", [2**63, 10**30, -1])
def test_a_step_outside_bigint_is_an_error(tmp_path, mode, step):
    path = _write(tmp_path, [_frame(0), _frame(step)])
    with pytest.raises(DumpFormatError) as e:
        read_all(path, mode)
    assert e.value.line == 14  # the TIMESTEP value line of the second frame
    assert f"the TIMESTEP is {step}" in e.value.reason and "2^63-1" in e.value.reason


def test_the_largest_bigint_step_is_fine(tmp_path):
    path = _write(tmp_path, [_frame(0), _frame(2**63 - 1)])
    traj = open_dump(path)
    assert traj.steps.tolist() == [0, 2**63 - 1]
    assert traj.steps.dtype == np.int64


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(
    ("box", "line", "what"),
    [
        (("1 0", "0 1", "0 1"), 18, "upper bound 0 is below the lower bound 1"),
        (("0 1", "0 1", "0 -1"), 20, "upper bound -1 is below the lower bound 0"),
        (("0 1", "-1e308 1.7e308", "0 1"), 18, "NaN or inf (or overflow)"),
        (("0 inf", "0 1", "0 1"), 18, "NaN or inf"),
        (("0 nan", "0 1", "0 1"), 18, "NaN or inf"),
    ],
)
def test_a_box_the_file_cannot_hold_is_an_error(tmp_path, mode, box, line, what):
    path = _write(tmp_path, [_frame(0), _frame(10, box=box)])
    with pytest.raises(DumpFormatError) as e:
        read_all(path, mode)
    assert e.value.line == line
    assert what in e.value.reason


@pytest.mark.parametrize("mode", MODES)
def test_fewer_lines_than_the_count_before_the_next_frame(tmp_path, mode):
    path = _write(tmp_path, [_frame(0), _frame(10, count=5), _frame(20)])
    with pytest.raises(DumpFormatError) as e:
        read_all(path, mode)
    assert e.value.path == path
    assert "ITEM:" in e.value.reason or "cut short" in e.value.reason or "5" in e.value.reason


@pytest.mark.parametrize("mode", MODES)
def test_first_data_line_longer_than_the_header_window(tmp_path, mode):
    """1500 per-atom values a line (``c_cn[*]``): the header is read, not 'cut short'."""
    rng = np.random.default_rng(0)
    cols = ["id", "type", "radius", "x", "y", "z"] + [f"c_cn[{k}]" for k in range(1, 1501)]
    text, values = [], []
    for step in (0, 100, 200):
        text += ["ITEM: TIMESTEP", str(step), "ITEM: NUMBER OF ATOMS", "3",
                 "ITEM: BOX BOUNDS ff ff ff", "0 1", "0 1", "0 1", "ITEM: ATOMS " + " ".join(cols)]
        v = rng.random((3, 1500))
        values.append(v)
        text += [" ".join([str(i + 1), "1", "0.0005", "0.1", "0.2", "0.3"]
                          + [f"{x:.6e}" for x in v[i]]) for i in range(3)]
    assert len(text[9]) > 16384
    path = tmp_path / "wide.dump"
    path.write_text("\n".join(text) + "\n")
    frames = read_all(str(path), mode)
    assert [f.step for f in frames] == [0, 100, 200]
    for f, v in zip(frames, values, strict=True):
        want = [float(f"{x:.6e}") for x in v[:, -1]]
        assert np.array_equal(f.columns["c_cn[1500]"], want)
