"""``collisio info``: exit codes and parsed output, text and --json."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from collisio.cli.main import cli, main
from collisio.readers import Frame, write_dump


def _frame(step: int, n: int) -> Frame:
    ids = np.arange(1, n + 1, dtype=np.int64)
    x = 1e-3 * ids + np.pi * 1e-6  # irrational parts: every printed digit is significant
    cols = {"id": ids, "type": np.ones(n, dtype=np.int64), "x": x,
            "y": 0.5e-3 + np.e * 1e-7 + 0 * x,
            "z": 2e-3 + 1e-4 * step + np.sqrt(2) * 1e-6 + 0 * x, "radius": np.full(n, 5e-4)}
    return Frame(step=step, box=np.array([[0, 0.02], [0, 0.0011], [-0.004, 0.04]]),
                 periodic=(False, False, True), ids=ids, columns=cols)


def _gappy_dump(path):
    # steps 0,10,20 then a gap to 50 (2 frames missing), then 60; 3..5 atoms
    frames = [_frame(s, n) for s, n in ((0, 3), (10, 4), (20, 4), (50, 5), (60, 5))]
    write_dump(path, frames, fmt="%.12g")
    return path


def test_info_json_values(tmp_path):
    path = _gappy_dump(tmp_path / "dump.gappy")
    res = CliRunner().invoke(cli, ["info", "--json", str(path)])
    assert res.exit_code == 0, res.output
    info = json.loads(res.output)
    assert info["n_frames"] == 5
    assert (info["first_step"], info["last_step"], info["step_interval"]) == (0, 60, 10)
    assert (info["n_gaps"], info["missing_frames"]) == (1, 2)
    assert info["gaps"] == [{"after_step": 20, "next_step": 50}]
    assert (info["natoms_min"], info["natoms_max"]) == (3, 5)
    assert info["columns"][:3] == ["id", "type", "x"]
    assert info["precision"] == 12
    assert info["files"] == [str(path)]
    assert info["total_bytes"] == path.stat().st_size


def test_info_text(tmp_path):
    path = _gappy_dump(tmp_path / "dump.gappy")
    res = CliRunner().invoke(cli, ["info", str(path)])
    assert res.exit_code == 0, res.output
    lines = dict(ln.split(None, 1) for ln in res.output.splitlines() if not ln.startswith(" "))
    assert lines["frames"] == "5"
    assert lines["steps"] == "0 .. 60"
    assert lines["interval"] == "10 steps"
    assert lines["gaps"] == "1 (2 frames missing)"
    assert "20 -> 50" in res.output
    assert lines["atoms"] == "3 .. 5 per frame"
    assert lines["precision"] == "12 significant digits"


def test_info_gz_and_g_precision(tmp_path):
    path = tmp_path / "dump.liggghts.gz"
    write_dump(path, [_frame(s, 3) for s in (0, 1, 2)], fmt="%g")
    res = CliRunner().invoke(cli, ["info", "--json", str(path)])
    info = json.loads(res.output)
    assert (info["n_frames"], info["step_interval"], info["precision"]) == (3, 1, 6)


def test_info_user_errors_one_line_exit_2(tmp_path, capsys):
    assert main(["info", str(tmp_path / "missing.liggghts")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("collisio: error: ")
    assert "Traceback" not in err
    bad = tmp_path / "bad.liggghts"
    bad.write_text("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\nabc\n")
    assert main(["info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(bad) in err
