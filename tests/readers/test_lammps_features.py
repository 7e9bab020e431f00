"""Dumps as LAMMPS writes them: one test per feature, on dumps LAMMPS itself wrote.

The files come from ``fixtures/lammps_features/in.features`` run by LAMMPS 2025.7.22
(PyPI); ``tests/lammps/test_lammps_runs.py`` reruns the deck and checks the bytes.
The header items follow LAMMPS's ``DumpCustom::header_item``: ``ITEM: UNITS``
(once) and ``ITEM: TIME`` come *before* ``ITEM: TIMESTEP``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from datafiles import LAMMPS_FEATURES as F

from collisio.errors import DumpFormatError
from collisio.readers import DumpWarning, open_dump
from collisio.readers.steps import step_spacing

from .test_damage import MODES, read_all


def _tokens(path, step: int) -> tuple[list[str], dict[int, list[str]]]:
    """Column names and rows by id of one frame, from the text (a brute-force twin)."""
    lines = path.read_text().splitlines()
    at = [k for k, s in enumerate(lines) if s == "ITEM: TIMESTEP" and lines[k + 1] == str(step)]
    k = at[0]
    n = int(lines[k + 3])
    head = next(j for j in range(k, len(lines)) if lines[j].startswith("ITEM: ATOMS"))
    cols = lines[head].split()[2:]
    rows = {int(r.split()[0]): r.split() for r in lines[head + 1 : head + 1 + n]}
    return cols, rows


@pytest.mark.parametrize("mode", MODES)
def test_units_and_time_items_come_before_the_timestep(tmp_path, mode):
    src = F / "si_units_time.dump"
    text = src.read_text()
    assert text.startswith("ITEM: UNITS\nsi\nITEM: TIME\n0\nITEM: TIMESTEP\n0\n")
    assert text.count("ITEM: TIME\n") == 21 and text.count("ITEM: UNITS") == 1
    path = tmp_path / "d.dump"
    path.write_text(text)
    frames = read_all(str(path), mode)
    assert [f.step for f in frames] == list(range(0, 2001, 100))
    # ITEM: TIME is step * dt (dt = 1e-5 s) as LAMMPS prints it (%.16g)
    assert [f.time for f in frames] == [float(f"{s * 1e-5:.16g}") for s in range(0, 2001, 100)]
    cols, rows = _tokens(src, 1000)
    f = frames[10]
    for name in ("x", "vz", "radius"):
        want = [float(rows[i][cols.index(name)]) for i in f.ids]
        assert np.array_equal(f.columns[name], want)
    traj = open_dump(str(src))
    assert traj.units == "si" and len(traj) == 21 and traj.steps[-1] == 2000


def test_text_column_is_skipped_with_a_note():
    path = F / "element.dump"
    assert "ITEM: ATOMS id element type radius x y z" in path.read_text()
    with pytest.warns(DumpWarning, match=r"column\(s\) 'element' hold text"):
        traj = open_dump(str(path))
    frames = list(traj)
    assert len(frames) == 21
    assert "element" not in frames[0].columns
    cols, rows = _tokens(path, 2000)
    assert {r[1] for r in rows.values()} == {"Gl"}
    f = frames[-1]
    assert np.array_equal(f.columns["z"], [float(rows[i][cols.index("z")]) for i in f.ids])
    assert f.columns["type"].dtype == np.int64


def test_scaled_coordinates_and_integer_image_flags():
    path = F / "scaled.dump"
    f = open_dump(str(path))[20]
    cols, rows = _tokens(path, 2000)
    xs = np.array([float(rows[i][cols.index("xs")]) for i in f.ids])
    lo, hi = f.box[0]
    assert np.array_equal(f.positions[:, 0], lo + xs * (hi - lo))
    for a in ("ix", "iy", "iz"):
        assert f.columns[a].dtype == np.int64
        assert np.array_equal(f.columns[a], [int(rows[i][cols.index(a)]) for i in f.ids])
    assert f.columns["ix"].max() >= 1  # the beads crossed the periodic x boundary
    # xsu = xs + ix for a periodic axis (both written by LAMMPS)
    assert np.allclose(f.columns["xsu"], f.columns["xs"] + f.columns["ix"], atol=1e-5)


def test_unwrapped_coordinates_with_image_flags():
    path = F / "unwrapped.dump"
    f = open_dump(str(path))[20]
    lx = f.box[0, 1] - f.box[0, 0]
    assert np.array_equal(f.positions[:, 0], f.columns["xu"])
    assert f.columns["xu"].max() > f.box[0, 1]  # unwrapped: outside the box
    wrapped = f.columns["xu"] - f.columns["ix"] * lx
    assert np.all((wrapped >= f.box[0, 0] - 1e-9) & (wrapped <= f.box[0, 1] + 1e-9))


def test_log_spaced_steps_are_a_spacing_not_gaps():
    traj = open_dump(str(F / "logsteps.dump"))
    want = [*range(10), *range(10, 100, 10), *range(100, 1000, 100), 1000, 2000]
    assert traj.steps.tolist() == want
    sp = step_spacing(traj.steps)
    assert sp.kind == "log" and sp.intervals == (1, 10, 100, 1000)


def test_log_spaced_steps_in_info():
    from collisio.cli.info import describe_dumps

    info = describe_dumps([str(F / "logsteps.dump")])
    assert info["spacing"] == "log" and info["n_gaps"] == 0 and info["missing_frames"] == 0


@pytest.mark.parametrize("mode", MODES)
def test_one_frame_file(tmp_path, mode):
    path = tmp_path / "one.dump"
    path.write_bytes((F / "one_frame.dump").read_bytes())
    frames = read_all(str(path), mode)
    assert [f.step for f in frames] == [0] and frames[0].natoms == 20
    assert open_dump(str(path)).first().natoms == 20


@pytest.mark.parametrize("mode", MODES)
def test_last_line_without_newline(tmp_path, mode):
    path = tmp_path / "d.dump"
    path.write_bytes((F / "si_units_time.dump").read_bytes().rstrip(b"\n"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DumpWarning)
        frames = read_all(str(path), mode)
    assert len(frames) == 21 and frames[-1].natoms == 20


@pytest.mark.parametrize("mode", MODES)
def test_crlf_line_ends(tmp_path, mode):
    src = (F / "si_units_time.dump").read_bytes()
    path = tmp_path / "d.dump"
    path.write_bytes(src.replace(b"\n", b"\r\n"))
    frames = read_all(str(path), mode)
    plain = list(open_dump(str(F / "si_units_time.dump")))
    assert [f.step for f in frames] == [f.step for f in plain]
    assert frames[-1].time == plain[-1].time
    assert np.array_equal(frames[-1].positions, plain[-1].positions)


def test_triclinic_box_read_with_its_tilt():
    path = F / "triclinic.dump"
    text = path.read_text()
    assert "ITEM: BOX BOUNDS xy xz yz pp pp ff\n" in text
    f = open_dump(str(path))[0]
    assert np.array_equal(f.tilt, [0.003, 0.0, 0.0])
    # LAMMPS prints the bounding box (xhi + xy); the origin cell is 0..0.01
    assert np.allclose(f.box, [[0, 0.01], [0, 0.01], [0, 0.01]], atol=1e-18)
    # x y z and xs ys zs of the same atoms: LAMMPS's x = xlo + xs lx + ys xy + zs xz
    cols, rows = _tokens(path, 0)
    x = np.array([float(rows[i][cols.index("x")]) for i in f.ids])
    assert np.allclose(f.positions[:, 0], x, atol=1e-8)  # %g: 6 digits


def test_triclinic_box_stops_analysis_where_the_search_cannot_tilt():
    from collisio.events.extractor import EventExtractor, ExtractorConfig

    f = open_dump(str(F / "triclinic.dump"))[0]
    ex = EventExtractor(ExtractorConfig(dt=1e-5, dump_interval=10, sample_every=0))
    with pytest.raises(DumpFormatError, match="triclinic box .* with periodic axes"):
        ex.process(f)


def test_general_triclinic_is_refused_clearly():
    path = F / "general.dump"
    assert "ITEM: BOX BOUNDS abc origin pp pp pp\n" in path.read_text()
    with pytest.raises(DumpFormatError) as e:
        open_dump(str(path))
    assert e.value.line == 5
    assert "general triclinic box (ITEM: BOX BOUNDS abc origin) is not supported" in str(e.value)
    assert "dump_modify triclinic/general yes" in str(e.value)


def test_units_real_converted_to_si():
    path = F / "real.dump"
    si = open_dump(str(path))
    raw = open_dump(str(path), to_si=False)
    assert si.units == raw.units == "real"
    a, b = si[1], raw[1]
    assert np.array_equal(a.positions, b.positions * 1e-10)  # Angstrom
    assert np.array_equal(a.velocities, b.velocities * (1e-10 / 1e-15))  # Angstrom/fs
    na = 6.02214076e23
    assert np.allclose(a.columns["fx"], b.columns["fx"] * 4184.0 / na / 1e-10, rtol=1e-15)
    assert np.allclose(a.columns["mass"], 39.948e-3 / na, rtol=1e-15)
    assert np.array_equal(a.box, b.box * 1e-10)
    assert b.time == 10.0 and a.time == pytest.approx(1e-14)  # 5 steps of 2 fs


def test_units_lj_refused_in_one_line():
    with pytest.raises(DumpFormatError) as e:
        open_dump(str(F / "lj.dump"))
    msg = str(e.value)
    assert "\n" not in msg and e.value.line == 2
    assert "units lj" in msg and "rerun with one of si" in msg


def test_units_given_by_the_caller_must_agree():
    with pytest.raises(DumpFormatError, match="says 'units si' but 'units real' was given"):
        open_dump(str(F / "si_units_time.dump"), units="real")
    # a dump without ITEM: UNITS takes the given style (the hook for the log's units)
    traj = open_dump(str(F / "one_frame.dump"), units="cgs")
    raw = open_dump(str(F / "one_frame.dump"))
    assert traj.units == "cgs" and raw.units is None
    assert np.array_equal(traj.first().positions, raw.first().positions * 1e-2)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(
    "cut", ["ITEM: T", "ITEM: TIME\n", "ITEM: TIME\n0.02\n", "ITEM: TIME\n0.02\nITEM: TIMES"]
)
def test_file_cut_inside_the_next_frames_time_item(tmp_path, mode, cut):
    """A run killed between a frame and the next one's ITEM: TIME/TIMESTEP lines:
    the complete frame is kept (by every reader) and the cut is one warning."""
    text = (F / "si_units_time.dump").read_text()
    nxt = text.rindex("ITEM: TIME\n")  # the frame at step 2000 starts here
    assert text[nxt:].startswith("ITEM: TIME\n0.02\nITEM: TIMESTEP\n2000\n")
    path = tmp_path / "d.dump"
    path.write_text(text[:nxt] + cut)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        frames = read_all(str(path), mode)
        traj = open_dump(str(path))
        n, last = len(traj), traj[len(traj) - 1].step
    assert [f.step for f in frames] == list(range(0, 1901, 100))
    assert (n, last) == (20, 1900)
    msgs = {str(w.message) for w in rec if issubclass(w.category, DumpWarning)}
    line = text[:nxt].count("\n") + 1
    assert msgs == {
        f"{path}:{line}: the last frame is truncated (the file ends inside it); it is "
        "skipped and the complete frames before it are kept"
    }


@pytest.mark.parametrize("mode", [*MODES, "info"])
def test_another_units_style_inside_the_file_is_an_error(tmp_path, mode):
    """Two dumps joined with ``cat`` (the later in 'units real'): its ITEM: UNITS is no
    silent SI, whichever reader meets it."""
    text = (F / "si_units_time.dump").read_text()
    at = [i for i in range(len(text)) if text.startswith("ITEM: TIME\n", i)][5]
    path = tmp_path / "d.dump"
    path.write_text(text[:at] + "ITEM: UNITS\nreal\n" + text[at:])
    with pytest.raises(DumpFormatError) as e:
        if mode == "info":
            len(open_dump(str(path)))
        else:
            read_all(str(path), mode)
    assert e.value.line == text[:at].count("\n") + 1
    assert e.value.reason == (
        "the frame at step 500 says ITEM: UNITS 'real' but the trajectory has 'units si': the "
        "file joins dumps of different runs; split it at this line"
    )


def test_run_folder_finds_a_dump_that_starts_with_units_and_time(tmp_path):
    """``dump_modify units yes time yes``: the file starts with ITEM: UNITS, not TIMESTEP."""
    from collisio.readers.paths import find_trajectory, sniff_dump

    src = F / "si_units_time.dump"
    (tmp_path / "traj.dump").write_bytes(src.read_bytes())
    (tmp_path / "elem.dump").write_bytes((F / "element.dump").read_bytes())  # no velocities
    (tmp_path / "log.lammps").write_bytes((F / "log.lammps").read_bytes())
    kind = sniff_dump(tmp_path / "traj.dump")
    assert kind is not None and (kind.kind, kind.first_step) == ("atoms", 0)
    assert kind.columns == ("id", "type", "radius", "x", "y", "z", "vx", "vy", "vz")
    assert find_trajectory(tmp_path) == [str(tmp_path / "traj.dump")]


def test_run_folder_leaves_out_a_sparse_dump_with_time_items(tmp_path):
    """Both dumps start with ITEM: UNITS/TIME: the step interval is still the second
    frame's step minus the first's, so the sparse snapshot dump is left out."""
    from collisio.readers.paths import find_trajectory

    text = (F / "si_units_time.dump").read_text()
    starts = [i for i in range(len(text)) if text.startswith("ITEM: TIME\n", i)] + [len(text)]
    frames = [text[a:b] for a, b in zip(starts, starts[1:], strict=False)]
    sparse = "ITEM: UNITS\nsi\n" + "".join(  # every 10000 steps: 100 x the dense interval
        frames[k].replace(f"ITEM: TIMESTEP\n{100 * k}\n", f"ITEM: TIMESTEP\n{10000 * k}\n")
        for k in (0, 1, 2))
    assert "ITEM: TIMESTEP\n20000\n" in sparse
    (tmp_path / "dense.dump").write_text(text)
    (tmp_path / "snap.dump").write_text(sparse)
    assert find_trajectory(tmp_path) == [str(tmp_path / "dense.dump")]


@pytest.mark.parametrize(("name", "scaled"), [("scaled.dump", True), ("unwrapped.dump", False)])
def test_a_corrected_extraction_of_scaled_coordinates_says_its_bound_may_be_too_small(
        tmp_path, name, scaled):
    """The %g corrections bound the rounding of absolute coordinates; a dump printed as
    xs ys zs rounds up to a box length more coarsely, and the extraction says so."""
    from collisio.events import DataQualityWarning
    from collisio.store import EventStore
    from collisio.workflows.extraction import extract

    traj = open_dump(F / name)
    assert traj.precision == 6
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        with EventStore.open(tmp_path / "st", "a") as st:
            extract(traj, st, dt=1e-5, geometry={}, material={"diameter": 1e-3})
    texts = [str(w.message) for w in record if issubclass(w.category, DataQualityWarning)]
    hits = [t for t in texts if "scaled coordinates" in t]
    assert len(hits) == (1 if scaled else 0), texts
    if scaled:
        assert "(xs, ys, zs)" in hits[0] and "%.15g" in hits[0]
