"""``collisio plot`` and ``collisio report`` on results folders; Table I rows from a sweep.

The datasets are schema-conformant synthetic ones (tests/cli/synthetic.py): these
tests check the plumbing (files, exit codes, fits recovering the generating
parameters), not physics.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner
from synthetic import run_dataset, sweep_dataset

from collisio.cli.main import cli, main
from collisio.report.fitcurves import format_table1, table1_rows

WIDTHS = (3e-3, 4e-3, 5e-3, 6e-3, 8e-3, 10e-3, 12e-3)


def test_table1_recovers_generating_parameters():
    # synthetic phi = 0.72 (1 - 0.6 exp(-D / 2.5 mm)), V_c = sqrt(1.0 g D)
    rows = {(r["key"], r["friction"]): r for r in table1_rows(sweep_dataset(widths=WIDTHS))}
    for mu in (0.25, 0.5):
        assert rows[("phi_D.a", mu)]["value"] == pytest.approx(0.72, rel=1e-6)
        assert rows[("phi_D.c", mu)]["value"] == pytest.approx(2.5, rel=1e-5)
        assert rows[("vc_D.gamma", mu)]["value"] == pytest.approx(1.0, rel=1e-9)
        assert rows[("phi_D.a", mu)]["n"] == len(WIDTHS)
    assert rows[("phi_D.a", 0.5)]["paper"] == 0.725
    assert rows[("phi_D.a", 0.25)]["paper"] == 0.758


def test_table1_too_few_runs_says_why():
    rows = table1_rows(sweep_dataset(widths=(3e-3, 6e-3), frictions=(0.5,)))
    phi_a = next(r for r in rows if r["key"] == "phi_D.a")
    assert phi_a["value"] is None and "needs at least 4" in phi_a["reason"]
    gamma = next(r for r in rows if r["key"] == "vc_D.gamma")
    assert gamma["value"] == pytest.approx(1.0, rel=1e-9) and gamma["n"] == 2
    text = format_table1(rows)
    assert "— (too few runs)" in text and "0.993" in text


@pytest.fixture
def sweep_dir(tmp_path):
    ds = sweep_dataset(widths=WIDTHS)
    ds.to_netcdf(tmp_path / "combined.nc")
    rows = table1_rows(ds)
    (tmp_path / "table1.json").write_text(json.dumps({"rows": rows}))
    return tmp_path


def test_plot_cli_png_and_pdf(sweep_dir):
    res = CliRunner().invoke(cli, ["plot", str(sweep_dir), "-f", "png", "-f", "pdf",
                                   "--dpi", "40"])
    assert res.exit_code == 0, res.output
    paths = res.output.split()
    assert [p.rsplit("/", 1)[1] for p in paths] == [
        f"fig{n}.{e}" for n in (4, 5, 6, 7) for e in ("png", "pdf")]
    assert all((sweep_dir / "figures" / p.rsplit("/", 1)[1]).stat().st_size > 5000
               for p in paths)


def test_report_cli_sweep_table(sweep_dir):
    res = CliRunner().invoke(cli, ["report", str(sweep_dir)])
    assert res.exit_code == 0, res.output
    page = (sweep_dir / "report.html").read_text()
    assert res.output.strip() == str(sweep_dir / "report.html")
    assert page.count("data:image/png;base64,") == 4
    assert '<td class="ours">0.7200 ± ' in page  # phi_D.a of the sweep beside 0.758 / 0.725
    assert "D/d = 3, 4, 5, 6, 8, 10, 12" in page


def test_report_cli_one_run(tmp_path):
    run_dataset(6e-3, 0.5).to_netcdf(tmp_path / "observables.nc")
    (tmp_path / "summary.json").write_text(json.dumps({"summary": {
        "n_frames": 10, "gamma_per_s": 100.0, "gamma_per_s_stderr": 5.0, "warnings": []}}))
    res = CliRunner().invoke(cli, ["report", str(tmp_path), "-o", str(tmp_path / "r.html")])
    assert res.exit_code == 0, res.output
    page = (tmp_path / "r.html").read_text()
    assert "100.0 ± 5.0" in page and "Table I needs a sweep" in page


@pytest.mark.parametrize("cmd", ["plot", "report"])
def test_results_user_errors(tmp_path, capsys, cmd):
    assert main([cmd, str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("collisio: error: ") and err.count("\n") == 1
    assert "no such file or folder" in err
    assert main([cmd, str(tmp_path)]) == 2  # exists, but holds no results
    err = capsys.readouterr().err
    assert "holds neither combined.nc nor observables.nc" in err and "Traceback" not in err


def test_fit_curves_drawn_in_fig4():
    from collisio.report.fitcurves import crossover_fits, plot_fits
    from collisio.report.plots import make_figures

    ds = sweep_dataset(widths=WIDTHS, frictions=(0.5,))
    fit = crossover_fits(ds)[("gamma_D", 0.5)]
    # synthetic Gamma = 600 (D/mm)^2 phi(D): locally steeper than D^2 below, ~D^2 above
    assert fit.params["alpha1"] > fit.params["alpha2"] > 1.9
    fig = make_figures(ds, fits=plot_fits(ds), names=["fig4"])["fig4"]
    main_ax, inset = fig.axes[0], fig.axes[0].child_axes[0]
    assert len(main_ax.lines) >= 2 and len(inset.lines) >= 2  # points + fitted curve each
    curve = main_ax.lines[-1]
    assert curve.get_xdata()[0] == pytest.approx(3.0) and curve.get_xdata()[-1] == 12.0
    few = crossover_fits(sweep_dataset(widths=(3e-3, 6e-3), frictions=(0.5,)))
    assert isinstance(few[("gamma_D", 0.5)], str)
