"""``collisio sweep`` on a real multi-process dask LocalCluster over the two fixture runs.

Two worker processes with one thread each.  The sweep must run the analyses in
other processes, combine them (values identical to each run's own dataset),
write Table I, and on a second call skip both runs without starting a cluster.
"""

from __future__ import annotations

import json
import logging
import os

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner
from datafiles import D3_CLOG_RUN, D6_FLOW_RUN

from collisio.cli.main import cli
from collisio.workflows.sweep import sweep

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep")
    res = CliRunner().invoke(cli, ["sweep", str(D3_CLOG_RUN), str(D6_FLOW_RUN), "-o", str(out),
                                   "--workers", "2", "--json"])
    assert res.exit_code == 0, (res.output, res.exception)
    return out, json.loads(res.stdout)


def test_sweep_analyzes_on_worker_processes(swept):
    out, outcome = swept
    assert sorted(outcome["analyzed"]) == ["silo_D3_clog", "silo_D6_flow"]
    assert outcome["skipped"] == [] and outcome["failed"] == {}
    for name in outcome["analyzed"]:
        saved = json.loads((out / "runs" / name / "summary.json").read_text())
        assert saved["summary"]["n_frames"] == {"silo_D3_clog": 8501, "silo_D6_flow": 1501}[name]


def test_combined_equals_each_run(swept):
    out, outcome = swept
    combined = xr.load_dataset(out / "combined.nc")
    assert combined["outlet_width"].values.tolist() == [0.003, 0.006]
    assert combined["friction"].values.tolist() == [0.5]
    assert combined["dt"].values.tolist() == [1e-5]
    for name, width in (("silo_D3_clog", 0.003), ("silo_D6_flow", 0.006)):
        run = xr.load_dataset(out / "runs" / name / "observables.nc")
        for var in ("gamma_per_s", "phi", "collisions_in_window", "granular_temperature"):
            a = float(combined[var].sel(outlet_width=width, friction=0.5, dt=1e-5))
            b = float(run[var])
            assert a == b or (np.isnan(a) and np.isnan(b)), (name, var)


def test_table1_rows_beside_the_paper(swept):
    out, outcome = swept
    rows = json.loads((out / "table1.json").read_text())["rows"]
    assert rows == outcome["table1"]
    assert [(r["key"], r["friction"]) for r in rows] == [
        (k, 0.5) for k in ("phi_D.a", "phi_D.c", "gamma_star_D.a", "gamma_star_D.c",
                           "gamma_star_vc.a", "gamma_star_vc.c", "vc_D.gamma")]
    phi_a = rows[0]
    assert phi_a["paper"] == 0.725 and phi_a["value"] is None  # 2 outlet widths: no Eq. 12
    assert "needs at least 4" in phi_a["reason"]


def test_second_sweep_skips_without_a_cluster(swept, monkeypatch):
    out, _ = swept

    def no_cluster(*args, **kwargs):
        raise AssertionError("a cluster was started although every run is done")

    monkeypatch.setattr("collisio.workflows.cluster.client", no_cluster)
    res = sweep([str(D3_CLOG_RUN), str(D6_FLOW_RUN)], out, workers=2)
    assert res.analyzed == [] and sorted(res.skipped) == ["silo_D3_clog", "silo_D6_flow"]
    assert res.combined_path == out / "combined.nc"


def test_existing_scheduler_address_and_a_failing_run(tmp_path):
    """On a cluster given by address; a run with a malformed dump fails alone, named."""
    import shutil

    from distributed import LocalCluster

    broken = tmp_path / "broken_run"
    broken.mkdir()
    shutil.copy(D6_FLOW_RUN / "run.json", broken / "run.json")
    (broken / "traj.dump.gz").write_text("ITEM: TIMESTEP\n119000\nITEM: NUMBER OF ATOMS\nx\n")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.ERROR) as cluster:
        res = sweep([str(D6_FLOW_RUN), str(broken)], tmp_path / "out",
                    scheduler=cluster.scheduler_address)
    assert res.analyzed == ["silo_D6_flow"]
    assert res.worker_pids and os.getpid() not in res.worker_pids
    assert list(res.failed) == ["broken_run"]
    assert res.failed["broken_run"].startswith("DumpFormatError: ")
    assert str(broken / "traj.dump.gz") in res.failed["broken_run"]
    assert res.combined_path is not None  # the good run is still combined


def test_sweep_user_errors(tmp_path, capsys):
    from collisio.cli.main import main

    assert main(["sweep", str(tmp_path), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "run.json" in err and "Traceback" not in err
    assert main(["sweep", str(D6_FLOW_RUN), "--workers", "2", "--scheduler", "tcp://x:1"]) == 2
    assert "either --scheduler or --workers" in capsys.readouterr().err


def test_a_copied_run_folder_is_refused_not_averaged(tmp_path, capsys):
    """Runs of one point are averaged as replicates: a copy of a run would add a zero spread
    (stderr 0, n_replicates 2); it is one line, exit 2, before any analysis."""
    import shutil

    from collisio.cli.main import main

    for name in ("a", "b"):
        shutil.copytree(D6_FLOW_RUN, tmp_path / name)
    assert main(["sweep", str(tmp_path / "a"), str(tmp_path / "b"), "-o",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "same trajectory" in err and "Traceback" not in err
    assert not (tmp_path / "o" / "runs").exists()


def test_plot_and_report_of_the_real_sweep(swept, tmp_path):
    import re

    from browser import open_page
    from matplotlib.image import imread

    out, _ = swept
    res = CliRunner().invoke(cli, ["plot", str(out), "-f", "png", "--dpi", "60"])
    assert res.exit_code == 0, (res.output, res.exception)
    assert [p.rsplit("/", 1)[1] for p in res.output.split()] == [
        "fig4.png", "fig5.png", "fig6.png", "fig7.png"]
    res = CliRunner().invoke(cli, ["report", str(out), "-o", str(tmp_path / "report.html")])
    assert res.exit_code == 0, (res.output, res.exception)
    page = (tmp_path / "report.html").read_text()
    assert "D/d = 3, 6; μ = 0.5; dt = 1e-05 s." in page
    combined = xr.load_dataset(out / "combined.nc")
    n6 = int(combined["collisions_in_window"].sel(outlet_width=0.006).squeeze())
    runs = page[page.index('<table id="runs">'):]
    rows = runs[:runs.index("</table>")].split("<tr>")[2:]
    assert [r.split("</td>")[0].removeprefix("<td>") for r in rows] == ["3", "6"]  # D/d
    assert rows[1].split("</td>")[-3].removeprefix("<td>") == str(n6)  # collisions
    load = open_page(tmp_path / "report.html", tmp_path)
    assert load.console == []
    m = re.search(r'data-images-loaded="(\d+)" data-images-total="(\d+)"', load.dom)
    assert m and m.group(1) == m.group(2) == "4"
    assert imread(load.screenshot)[..., :3].std() > 0.05


def test_done_depends_on_extraction_options(swept):
    from datafiles import D6_FLOW_TRAJ

    from collisio.workflows.parameters import resolve_run_parameters
    from collisio.workflows.run import AnalysisSettings, is_done

    out, _ = swept
    run_out = out / "runs" / "silo_D6_flow"
    dumps = [str(D6_FLOW_TRAJ.resolve())]
    params = resolve_run_parameters(dumps, sidecar=D6_FLOW_RUN / "run.json")
    assert is_done(run_out, dumps, params, AnalysisSettings())
    assert is_done(run_out, dumps, params, AnalysisSettings(), {"correction": "auto"})
    assert not is_done(run_out, dumps, params, AnalysisSettings(), {"sample_every": 10})
    assert not is_done(run_out, dumps, params, AnalysisSettings(), {"rebuild": True})
    assert not is_done(run_out, dumps, params, AnalysisSettings(window_height=0.01))
