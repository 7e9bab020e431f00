"""Runs as users have them: no sidecar, only a log, a foreign run.json, run folders.

Every case is a copy of the real D = 6 d fixture (a LIGGGHTS 3.8 run of the bundled deck)
with files left out or added, analyzed by the ``collisio`` command line; the reference is
the same dump analyzed with its collisio sidecar.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from collisio.cli.main import cli, main
from tests.datafiles import D6_FLOW_RUN, D6_FLOW_SIDECAR

GEOMETRY = ["--outlet-width", "0.006", "--outlet-center", "0.01", "--base-z", "0"]
KEYS = ("collisions_in_window", "gamma_per_s", "phi", "gamma_star_per_s_mm2", "v_c_m_per_s",
        "granular_temperature", "mean_time_lag_s", "n_clogs", "flow_rate_per_s")


def _copy(dst: Path, names: list[str]) -> Path:
    dst.mkdir(parents=True)
    for name in names:
        shutil.copy(D6_FLOW_RUN / name, dst / name)
    return dst


def _analyze(*args: str) -> dict:
    res = CliRunner().invoke(cli, ["analyze", *args, "--json"])
    assert res.exit_code == 0, (res.output, res.exception)
    return json.loads(res.stdout)


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:
    """The fixture analyzed with its sidecar, given as a run folder."""
    out = tmp_path_factory.mktemp("ref") / "out"
    return _analyze(str(D6_FLOW_RUN), "-o", str(out))


def _same_numbers(a: dict, b: dict) -> None:
    for key in KEYS:
        assert a[key] == pytest.approx(b[key], rel=1e-9, abs=0), key


def test_run_folder_without_sidecar_takes_dt_and_density_from_the_log(reference, tmp_path):
    # every file of the run but its sidecar: the trajectory is found by content among the
    # sparse, wall-force and contact dumps, the log gives dt, density and gravity
    names = [p.name for p in D6_FLOW_RUN.iterdir() if p.name != "run.json"]
    run = _copy(tmp_path / "run", names)
    out = tmp_path / "out"
    data = _analyze(str(run), "-o", str(out), *GEOMETRY, "--friction", "0.5")
    _same_numbers(data, reference)
    rec = json.loads((out / "summary.json").read_text())
    params = rec["parameters"]
    log = str((run / "log.liggghts").resolve())
    assert params["dt"] == {"value": 1e-5, "source": "log", "file": log}
    assert params["density"] == {"value": 2500.0, "source": "log", "file": log}
    assert params["gravity"]["value"] == 9.81 and params["gravity"]["source"] == "log"
    assert params["diameter"]["source"] == "dump" and params["diameter"]["value"] == 1e-3
    assert params["outlet_width"]["source"] == "flag"
    assert rec["record"]["inputs"][0]["path"] == str((run / "traj.dump.gz").resolve())


def test_provenance_is_printed_with_v(tmp_path):
    run = _copy(tmp_path / "run", ["traj.dump.gz", "log.liggghts"])
    res = subprocess.run([sys.executable, "-m", "collisio.cli.main", "-v", "analyze",
                          str(run / "traj.dump.gz"), "-o", str(tmp_path / "out"), *GEOMETRY],
                         capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    assert "density = 2500 from log" in res.stderr
    assert "dt = 1e-05 from log" in res.stderr
    assert "outlet_width = 0.006 from flag" in res.stderr
    assert "diameter = 0.001 from dump" in res.stderr


def test_only_the_log_and_the_readme_flags_give_the_sidecars_numbers(reference, tmp_path):
    run = _copy(tmp_path / "run", ["traj.dump.gz", "log.liggghts"])
    data = _analyze(str(run / "traj.dump.gz"), "-o", str(tmp_path / "out"), *GEOMETRY)
    _same_numbers(data, reference)
    assert not any("--density" in w for w in data["warnings"])


def test_without_any_density_one_warning_and_the_rest_runs(reference, tmp_path):
    # the README's command for old dumps: no sidecar, no log, no --density
    run = _copy(tmp_path / "old", ["traj.dump.gz"])
    res = CliRunner().invoke(cli, ["analyze", str(run / "traj.dump.gz"), "-o",
                                   str(tmp_path / "out"), "--dt", "1e-5", *GEOMETRY, "--json"])
    assert res.exit_code == 0, (res.output, res.exception)
    data = json.loads(res.stdout)
    named = [w for w in data["warnings"] if "--density" in w]
    assert len(named) == 1 and "clog rule" in named[0]
    # nothing that needs no mass changes (this flowing run has no clog to find)
    _same_numbers(data, reference)
    ds_path = tmp_path / "out" / "observables.nc"
    import xarray as xr

    with xr.open_dataset(ds_path) as ds:
        assert bool(ds["flow_rate_kg_per_s"].isnull())


def test_foreign_run_json_is_ignored_with_one_warning(reference, tmp_path):
    run = _copy(tmp_path / "run", ["traj.dump.gz"])
    (run / "run.json").write_text(json.dumps({"tool": "my-campaign-manager", "seed": 7,
                                              "dt": 0.5}))
    data = _analyze(str(run / "traj.dump.gz"), "-o", str(tmp_path / "out"), "--dt", "1e-5",
                    *GEOMETRY, "--density", "2500")
    _same_numbers(data, reference)
    foreign = [w for w in data["warnings"] if "not a collisio sidecar" in w]
    assert len(foreign) == 1 and "run.json" in foreign[0]
    # a run folder with a foreign run.json: the trajectory is found by content
    data = _analyze(str(run), "-o", str(tmp_path / "out2"), "--dt", "1e-5", *GEOMETRY,
                    "--density", "2500")
    _same_numbers(data, reference)


def test_damaged_collisio_sidecar_is_still_an_error(tmp_path, capsys):
    run = _copy(tmp_path / "run", ["traj.dump.gz"])
    info = json.loads(D6_FLOW_SIDECAR.read_text())
    del info["dt"]
    (run / "run.json").write_text(json.dumps(info))
    code = main(["analyze", str(run / "traj.dump.gz"), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "sidecar lacks dt" in err and len(err.strip().splitlines()) == 1


def test_run_folder_errors_are_one_line(tmp_path, capsys):
    # two candidate trajectories (same interval): listed, not guessed
    run = _copy(tmp_path / "two", ["traj.dump.gz", "log.liggghts"])
    shutil.copy(run / "traj.dump.gz", run / "other.dump.gz")
    code = main(["analyze", str(run), "-o", str(tmp_path / "out"), *GEOMETRY])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "several candidate trajectories" in err
    assert "other.dump.gz" in err and "traj.dump.gz" in err
    # a folder without any trajectory: says what it saw, never "no such file"
    empty = _copy(tmp_path / "logs_only", ["log.liggghts", "contacts.dump.gz",
                                           "walls.dump.gz"])
    code = main(["analyze", str(empty), "-o", str(tmp_path / "out2"), *GEOMETRY])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "no trajectory dump" in err and "no such file" not in err


def test_info_on_a_run_folder(tmp_path):
    names = [p.name for p in D6_FLOW_RUN.iterdir() if p.name != "run.json"]
    run = _copy(tmp_path / "run", names)
    res = CliRunner().invoke(cli, ["info", str(run), "--json"])
    assert res.exit_code == 0, res.output
    info = json.loads(res.stdout)
    assert info["files"] == [str(run / "traj.dump.gz")]
    assert info["n_frames"] == 1501 and info["step_interval"] == 1
    assert info["log"] == str((run / "log.liggghts").resolve()) and info["sidecar"] is None
    res = CliRunner().invoke(cli, ["info", str(D6_FLOW_RUN), "--json"])
    info = json.loads(res.stdout)
    assert info["sidecar"] == str(D6_FLOW_SIDECAR.resolve())
    assert info["files"] == [str(D6_FLOW_RUN / "traj.dump.gz")]
