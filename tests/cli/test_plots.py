"""Figures 4-7: produced, non-empty, axes labelled with units (mechanics on synthetic data)."""

from __future__ import annotations

import pytest
from matplotlib.image import imread
from synthetic import run_dataset, sweep_dataset

from collisio.errors import ParameterError
from collisio.report.plots import make_figures, save_figures
from collisio.report.stack import as_stacked


def _labels(fig):
    """(xlabel, ylabel) of every axes, each followed by its insets."""
    out = []
    for ax in fig.axes:
        out += [(a.get_xlabel(), a.get_ylabel()) for a in (ax, *ax.child_axes)]
    return out


def test_axes_labels_and_units():
    figs = make_figures(sweep_dataset(dts=(1e-5, 5e-6)))
    f4 = _labels(figs["fig4"])
    assert f4[0] == ("outlet width $D/d$", r"collision frequency $\Gamma$ (s$^{-1}$)")
    assert f4[1] == ("outlet width $D/d$", r"packing fraction $\phi$")  # the inset
    f5 = _labels(figs["fig5"])
    assert f5[0][1] == f5[1][1] == r"$\Gamma^* = \Gamma/(D^2\phi)$ (s$^{-1}$ mm$^{-2}$)"
    assert f5[1][0] == f5[2][1] == r"exit velocity $V_c$ (m/s)"
    assert f5[3][1] == r"granular temperature (m$^2$/s$^2$)"
    f6 = _labels(figs["fig6"])
    assert [y for _, y in f6] == ["PDF"] * 3
    f7 = _labels(figs["fig7"])
    assert f7[0] == (r"time lag $\Delta T_L$ (s)", r"PDF (s$^{-1}$)")
    assert f7[2] == ("outlet width $D/d$", r"$T_L^* = T_L D^2 \phi$ (s mm$^2$)")
    assert figs["fig7"].axes[1].get_title() == "(b) the same at a smaller time step"


def test_points_are_d_units():
    fig = make_figures(sweep_dataset(widths=(3e-3, 6e-3), frictions=(0.5,)), names=["fig4"])
    line = fig["fig4"].axes[0].lines[0]
    assert list(line.get_xdata()) == [3.0, 6.0]


def test_one_run_is_a_sweep_of_one():
    ds = as_stacked(run_dataset(3e-3, 0.5))
    assert ds["gamma_per_s"].shape == (1, 1, 1)


def test_not_an_observables_dataset():
    import xarray as xr

    with pytest.raises(ParameterError, match="lacks the coordinate.*outlet_width"):
        as_stacked(xr.Dataset({"a": 1.0}))


def test_files_written_png_and_pdf(tmp_path):
    paths = save_figures(run_dataset(6e-3, 0.5), tmp_path, formats=("png", "pdf"), dpi=50)
    assert [p.name for p in paths] == [f"fig{n}.{e}" for n in (4, 5, 6, 7) for e in ("png", "pdf")]
    for p in paths:
        assert p.stat().st_size > 5000
        if p.suffix == ".pdf":
            assert p.read_bytes()[:5] == b"%PDF-"
        else:
            assert imread(p)[..., :3].std() > 0.05


def test_nan_in_one_run_drops_only_that_point():
    ds = sweep_dataset(widths=(3e-3, 6e-3), frictions=(0.5,))
    ds["v_c_m_per_s"].loc[{"outlet_width": 3e-3}] = float("nan")  # e.g. no exits in the band
    fig = make_figures(ds, names=["fig5"])["fig5"]
    b = fig.axes[1]  # Gamma* against V_c: only the D = 6 d run has both
    assert [float(v) for v in b.lines[0].get_xdata()] == [pytest.approx((9.81 * 6e-3) ** 0.5)]
    assert len(fig.axes[0].lines[0].get_xdata()) == 2  # Gamma* against D keeps both


def test_zero_gamma_is_said_not_hidden():
    ds = sweep_dataset(widths=(3e-3, 6e-3), frictions=(0.5,))
    ds["gamma_per_s"].loc[{"outlet_width": 3e-3}] = 0.0  # e.g. a run clogged all along
    ax = make_figures(ds, names=["fig4"])["fig4"].axes[0]
    assert [t.get_text() for t in ax.texts] == [
        "not on the log axis: Γ = 0 at D/d = 3 (μ = 0.5, dt = 1e-05 s)"]
