"""``collisio analyze``: exit codes, --json keys and values, store reuse, quiet runs, user errors.

Input: a real LIGGGHTS 3.8 dump (30 particles settling, 30 frames 100 steps apart,
``%.15g`` scaled positions) from the readers' test data; it has no sidecar, so the
geometry comes from flags (and dt from a log.liggghts placed beside it).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from collisio.cli.main import cli, main
from collisio.observables import SUMMARY_KEYS, Window, analyze, summary
from collisio.store import EventStore

DUMP = (Path(__file__).parents[1] / "readers" / "data" / "liggghts_small"
        / "multi_scaled_15g.liggghts")
FLAGS = ["--outlet-width", "0.003", "--outlet-center", "0.005", "--base-z", "0",
         "--density", "2500", "--friction", "0.5", "--sample-every", "1"]


@pytest.fixture
def run_dir(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    shutil.copy(DUMP, d / "dump.liggghts")
    return d


def _analyze(args):
    res = CliRunner().invoke(cli, ["analyze", *args])
    assert res.exit_code == 0, (res.output, res.exception)
    return res


def test_json_keys_and_values_match_the_library(run_dir, tmp_path):
    out = tmp_path / "out"
    res = _analyze([str(run_dir / "dump.liggghts"), "-o", str(out), "--dt", "1e-5", *FLAGS,
                    "--json"])
    data = json.loads(res.stdout)  # exactly one JSON object on stdout
    assert set(data) == set(SUMMARY_KEYS) | {"warnings"}
    assert data["n_frames"] == 30
    assert data["flowing_time_s"] == pytest.approx(29 * 100 * 1e-5, rel=1e-12)
    assert data["collisions_in_window"] == 2
    assert data["gamma_per_s"] == pytest.approx(2 / 0.029, rel=1e-12)
    assert data["n_clogs"] == 0 and data["flow_rate_per_s"] == 0.0
    assert data["v_c_m_per_s"] is None  # nothing left through the outlet: NaN -> null
    assert 0.3 < data["phi"] < 0.85
    # the same numbers from the library API on the same store
    with EventStore.open(out / "events") as st:
        ds = analyze(st, window=Window(), outlet_width=0.003, outlet_center_x=0.005,
                     base_z=0.0, density=2500.0, diameter=1e-3, dt=1e-5, friction=0.5)
    lib = summary(ds)
    for key in SUMMARY_KEYS:
        assert data[key] == lib[key], key
    assert (out / "observables.nc").is_file()
    saved = json.loads((out / "summary.json").read_text())
    assert saved["summary"] == data


def test_rerun_with_other_window_reuses_store_and_equals_fresh(run_dir, tmp_path):
    dump = str(run_dir / "dump.liggghts")
    out = tmp_path / "out"
    _analyze([dump, "-o", str(out), "--dt", "1e-5", *FLAGS])
    other = ["--window-height", "0.006", "--lag-bins-per-decade", "5"]
    again = _analyze([dump, "-o", str(out), "--dt", "1e-5", *FLAGS, *other])
    assert "0 new frames, 30 already stored" in again.stderr  # no frame parsed again
    fresh = _analyze([dump, "-o", str(tmp_path / "fresh"), "--dt", "1e-5", *FLAGS, *other,
                      "--json"])
    reused = json.loads((out / "summary.json").read_text())["summary"]
    assert reused == json.loads(fresh.stdout)
    first = json.loads((tmp_path / "fresh" / "summary.json").read_text())["record"]
    assert first["settings"]["window_height"] == 0.006


def test_dt_from_the_log_beside_the_dumps(run_dir, tmp_path):
    (run_dir / "log.liggghts").write_text(
        "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0)\nunits si\ntimestep ${dt}\ntimestep 1e-05\n")
    res = _analyze([str(run_dir / "dump.liggghts"), "-o", str(tmp_path / "o"), *FLAGS,
                    "--json"])
    assert json.loads(res.stdout)["flowing_time_s"] == pytest.approx(0.029, rel=1e-12)


def test_quiet_and_piped_runs_print_no_progress(run_dir, tmp_path, capfd):
    code = main(["-q", "analyze", str(run_dir / "dump.liggghts"), "-o", str(tmp_path / "o"),
                 "--dt", "1e-5", *FLAGS])
    assert code == 0
    cap = capfd.readouterr()
    assert cap.err == ""  # no bar, no "wrote ..." line
    assert cap.out.splitlines()[0].split() == ["frames", "analysed", "30"]


def test_no_dt_anywhere_is_one_line_exit_2(run_dir, tmp_path, capsys):
    code = main(["analyze", str(run_dir / "dump.liggghts"), "-o", str(tmp_path / "o"), *FLAGS])
    assert code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "no run.json sidecar and no log.liggghts/log.lammps" in err and "--dt (s)" in err


def test_missing_dump_and_bad_flag(tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "none.liggghts"), "--dt", "1e-5", *FLAGS]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["analyze", str(DUMP), "--dt", "-1", *FLAGS]) == 2
    assert "--dt must be positive" in capsys.readouterr().err


def test_debug_shows_the_traceback(tmp_path):
    with pytest.raises(Exception, match="no such file"):
        main(["--debug", "analyze", str(tmp_path / "none.liggghts"), "--dt", "1e-5", *FLAGS])


@pytest.fixture(scope="module")
def d6_json(tmp_path_factory):
    """``collisio analyze --json`` of the D = 6 d fixture, geometry from its run.json."""
    from datafiles import D6_FLOW_TRAJ

    out = tmp_path_factory.mktemp("d6")
    res = CliRunner().invoke(cli, ["analyze", str(D6_FLOW_TRAJ), "-o", str(out), "--json"])
    assert res.exit_code == 0, (res.output, res.exception)
    return out, json.loads(res.stdout)


def test_fixture_json_keys_values_and_ranges(d6_json):
    import math

    from datafiles import D6_FLOW_SIDECAR

    out, data = d6_json
    side = json.loads(D6_FLOW_SIDECAR.read_text())
    assert set(data) == set(SUMMARY_KEYS) | {"warnings"}
    assert data["n_frames"] == 1501
    assert data["flowing_time_s"] == pytest.approx(1500 * side["dt"], rel=1e-12)  # no clog
    assert data["n_clogs"] == 0
    assert data["gamma_per_s"] == pytest.approx(
        data["collisions_in_window"] / data["flowing_time_s"], rel=1e-12)
    d_mm = side["geometry"]["outlet_width"] * 1e3
    assert data["gamma_star_per_s_mm2"] == pytest.approx(
        data["gamma_per_s"] / (d_mm**2 * data["phi"]), rel=1e-12)
    assert 0.3 < data["phi"] < 0.85
    vc_ref = math.sqrt(9.81 * side["geometry"]["outlet_width"])
    assert vc_ref / 2 < data["v_c_m_per_s"] < 2 * vc_ref
    assert data["collisions_in_window"] > 0 and data["flow_rate_per_s"] > 0
    with EventStore.open(out / "events") as st:
        lib = summary(analyze(st))  # library defaults = the sidecar's geometry
    assert {k: data[k] for k in SUMMARY_KEYS} == {k: lib[k] for k in SUMMARY_KEYS}


def test_fixture_info_json():
    from datafiles import D6_FLOW_TRAJ

    res = CliRunner().invoke(cli, ["info", "--json", str(D6_FLOW_TRAJ)])
    info = json.loads(res.stdout)
    assert (info["n_frames"], info["first_step"], info["last_step"]) == (1501, 119000, 120500)
    assert (info["step_interval"], info["n_gaps"], info["precision"]) == (1, 0, 15)
    assert info["columns"] == ["id", "type", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz",
                               "omegax", "omegay", "omegaz", "radius"]
    assert (info["natoms_min"], info["natoms_max"]) == (68, 74)  # grains in the record region


def test_progress_bar_on_a_real_terminal(run_dir, tmp_path):
    """Under a pseudo-terminal (120 columns) the bar shows frames, MB/s and the ETA field."""
    import fcntl
    import os
    import pty
    import struct
    import sys
    import termios

    exe = str(Path(sys.executable).with_name("collisio"))
    args = [exe, "analyze", str(run_dir / "dump.liggghts"), "-o", str(tmp_path / "o"),
            "--dt", "1e-5", *FLAGS]
    pid, fd = pty.fork()
    if pid == 0:  # pragma: no cover - the child
        os.execv(exe, args)
    fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 120, 0, 0))
    chunks = []
    while True:
        try:
            data = os.read(fd, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    screen = b"".join(chunks).decode(errors="replace").replace("\r", "\n")
    final = [ln for ln in screen.splitlines() if ln.startswith("extracting: 100%")]
    assert final, screen
    assert "30/30 frames [" in final[-1] and "<00:00" in final[-1] and "MB/s]" in final[-1]


def test_interrupted_extraction_never_takes_the_fast_path(run_dir, tmp_path, monkeypatch):
    """A failed (or killed) extraction leaves no summary.json that could vouch for the store."""
    import collisio.workflows.run as pipeline

    dump = str(run_dir / "dump.liggghts")
    out = tmp_path / "out"
    _analyze([dump, "-o", str(out), "--dt", "1e-5", *FLAGS])
    assert (out / "summary.json").is_file()

    def crash(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(pipeline, "_extract", crash)
    res = CliRunner().invoke(cli, ["analyze", dump, "-o", str(out), "--dt", "1e-5", *FLAGS,
                                   "--rebuild"])
    assert res.exit_code != 0
    assert not (out / "summary.json").exists()  # the next run must call the extraction
