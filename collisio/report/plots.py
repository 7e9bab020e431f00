"""Analogues of the paper's Figs. 4–7 from observables datasets (matplotlib, no pyplot).

Input is either one run's :func:`collisio.observables.analyze` dataset or the
output of :func:`collisio.observables.combine` (dims ``outlet_width``,
``friction``, ``dt``); one run is treated as a sweep of one point.  Values are
SI in the datasets; axes show D in units of the particle diameter d, and
Γ*, T_L* with D in mm, as the paper does.  Figures are
:class:`matplotlib.figure.Figure` objects (no global pyplot state), so they
can be saved by :func:`save_figures` or shown in a notebook.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter, ScalarFormatter

from collisio.report.stack import _main_dt, as_stacked, particle_diameter

__all__ = ["as_stacked", "fig4", "fig5", "fig6", "fig7", "FIGURES", "make_figures",
           "save_figures", "figure_png"]


#: Axis labels (units in parentheses), shared by all figures.
LABELS: dict[str, str] = {
    "D": "outlet width $D/d$",
    "gamma": r"collision frequency $\Gamma$ (s$^{-1}$)",
    "phi": r"packing fraction $\phi$",
    "gamma_star": r"$\Gamma^* = \Gamma/(D^2\phi)$ (s$^{-1}$ mm$^{-2}$)",
    "v_c": r"exit velocity $V_c$ (m/s)",
    "temperature": r"granular temperature (m$^2$/s$^2$)",
    "u_x": r"$(v_x - \langle v_x\rangle)/\sigma$",
    "u_z": r"$(v_z - \langle v_z\rangle_w)/\sigma$",
    "u_zm": r"$(\langle v_z\rangle_w - \overline{\langle v_z\rangle_w})/\sigma$",
    "pdf": "PDF",
    "lag": r"time lag $\Delta T_L$ (s)",
    "pdf_lag": r"PDF (s$^{-1}$)",
    "t_l_star": r"$T_L^* = T_L D^2 \phi$ (s mm$^2$)",
}


def _series(ds: xr.Dataset, var: str, mu: float, dt: float,
            x_var: str | None = None) -> tuple[np.ndarray, ...]:
    """(x, value, stderr) of one (μ, dt) series, sorted by x, points where either is NaN dropped.

    x is D/d, or the variable ``x_var`` of the same runs (e.g. V_c in m/s).
    """
    sel = ds.sel(friction=mu, dt=dt)
    if x_var is None:
        x = np.asarray(sel["outlet_width"].values, dtype=float) / particle_diameter(ds)
    else:
        x = np.asarray(sel[x_var].values, dtype=float)
    y = np.asarray(sel[var].values, dtype=float)
    err_name = f"{var}_stderr"
    e = (np.asarray(sel[err_name].values, dtype=float) if err_name in sel
         else np.full_like(y, np.nan))
    keep = np.isfinite(y) & np.isfinite(x)
    order = np.argsort(x[keep])
    return x[keep][order], y[keep][order], e[keep][order]


def _errorbar(ax: Any, x: np.ndarray, y: np.ndarray, e: np.ndarray, **kw: Any) -> None:
    yerr = np.where(np.isfinite(e), e, 0.0)
    ax.errorbar(x, y, yerr=yerr, capsize=2, linestyle="none", **kw)


def _d_ticks(ax: Any, ds: xr.Dataset) -> None:
    """Label a log D/d axis at the outlet widths that were run."""
    widths = np.unique(np.asarray(ds["outlet_width"].values, dtype=float)) / particle_diameter(ds)
    ax.set_xticks(widths)
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


_MARKERS = ("o", "s", "^", "D", "v")


def _by_friction(ax: Any, ds: xr.Dataset, var: str, fits: Mapping[Any, Any] | None = None,
                 x_var: str | None = None, fit_key: str | None = None) -> None:
    """Plot var against D/d (or another variable) per μ, plus the dt-check points."""
    main_dt = _main_dt(ds)
    for k, mu in enumerate(np.asarray(ds["friction"].values, dtype=float)):
        x, y, e = _series(ds, var, mu, main_dt, x_var)
        if not x.size:
            continue
        color = f"C{k % 10}"
        _errorbar(ax, x, y, e, marker=_MARKERS[k % len(_MARKERS)], mfc="none", color=color,
                  label=f"μ = {mu:g}")
        fit = (fits or {}).get((fit_key, mu)) if fit_key else None
        if fit is not None and x.size >= 2:
            xs = np.linspace(x.min(), x.max(), 200)
            ax.plot(xs, fit.predict(xs * (particle_diameter(ds) if x_var is None else 1.0)),
                    linewidth=1, color=color)
    for dt in np.asarray(ds["dt"].values, dtype=float):
        if dt == main_dt:
            continue
        for mu in np.asarray(ds["friction"].values, dtype=float):
            x, y, e = _series(ds, var, mu, dt, x_var)
            if x.size:
                _errorbar(ax, x, y, e, marker="o", color="tab:orange", markersize=4,
                          label=f"μ = {mu:g}, dt = {dt:g} s")


def _non_positive(ds: xr.Dataset, var: str) -> list[str]:
    """Runs whose finite ``var`` is <= 0 (a log axis cannot show them), as labels."""
    out = []
    for mu in np.asarray(ds["friction"].values, dtype=float):
        for dt in np.asarray(ds["dt"].values, dtype=float):
            x, y, _ = _series(ds, var, mu, dt)
            out += [f"Γ = {v:g} at D/d = {xx:g} (μ = {mu:g}, dt = {dt:g} s)"
                    for xx, v in zip(x, y, strict=True) if v <= 0]
    return out


def _legend(ax: Any, loc: str = "best") -> None:
    handles, _ = ax.get_legend_handles_labels()
    if handles:
        ax.legend(fontsize="small", frameon=False, loc=loc)


def fig4(ds: xr.Dataset, fits: Mapping[Any, Any] | None = None) -> Figure:
    """Fig. 4: Γ against D/d (log–log), inset φ against D/d.

    Parameters
    ----------
    ds : xarray.Dataset
        One run or a combined sweep (see :func:`as_stacked`).
    fits : mapping, optional
        ``{(fit_key, mu): curve}`` with ``curve.predict(D in m)``: ``"gamma_D"``
        (the Γ ∝ D^α crossover) on the main axes, ``"phi_D"`` (Eq. 12) in the inset.
    """
    ds = as_stacked(ds)
    fig = Figure(figsize=(6.4, 4.8), layout="constrained")
    ax = fig.add_subplot()
    _by_friction(ax, ds, "gamma_per_s", fits=fits, fit_key="gamma_D")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _d_ticks(ax, ds)
    ax.set_xlabel(LABELS["D"])
    ax.set_ylabel(LABELS["gamma"])
    ax.set_title("Fig. 4 analogue: collision frequency")
    _legend(ax, "lower right")
    hidden = _non_positive(ds, "gamma_per_s")
    if hidden:
        ax.text(0.02, 0.02, "not on the log axis: " + "; ".join(hidden), fontsize="x-small",
                transform=ax.transAxes, va="bottom")
    inset = ax.inset_axes((0.17, 0.6, 0.3, 0.3))  # upper left: Γ grows with D
    _by_friction(inset, ds, "phi", fits=fits, fit_key="phi_D")
    inset.set_xlabel(LABELS["D"], fontsize="x-small")
    inset.set_ylabel(LABELS["phi"], fontsize="x-small")
    inset.tick_params(labelsize="x-small")
    return fig


def fig5(ds: xr.Dataset, fits: Mapping[Any, Any] | None = None) -> Figure:
    """Fig. 5: (a) Γ* against D/d, (b) Γ* against V_c, (c) V_c against D/d, inset T.

    ``fits`` keys ``"gamma_star_D"`` (predict takes D in m), ``"gamma_star_vc"``
    (V_c in m/s) and ``"vc_D"`` (D in m) add curves.
    """
    ds = as_stacked(ds)
    fig = Figure(figsize=(6.4, 10.5), layout="constrained")
    a, b, c = fig.subplots(3, 1)
    _by_friction(a, ds, "gamma_star_per_s_mm2", fits=fits, fit_key="gamma_star_D")
    a.set_xlabel(LABELS["D"])
    a.set_ylabel(LABELS["gamma_star"])
    a.set_title("Fig. 5 analogue: (a) normalized collision frequency")
    _by_friction(b, ds, "gamma_star_per_s_mm2", fits=fits, fit_key="gamma_star_vc",
                 x_var="v_c_m_per_s")
    b.set_xlabel(LABELS["v_c"])
    b.set_ylabel(LABELS["gamma_star"])
    b.set_title("(b) against the exit velocity")
    _by_friction(c, ds, "v_c_m_per_s", fits=fits, fit_key="vc_D")
    c.set_xlabel(LABELS["D"])
    c.set_ylabel(LABELS["v_c"])
    c.set_title("(c) exit velocity at the outlet centre")
    for ax in (a, b):
        _legend(ax)
    _legend(c, "lower right")
    inset = c.inset_axes((0.17, 0.6, 0.3, 0.3))  # upper left: V_c grows with D
    _by_friction(inset, ds, "granular_temperature")
    inset.set_xlabel(LABELS["D"], fontsize="x-small")
    inset.set_ylabel(LABELS["temperature"], fontsize="x-small")
    inset.tick_params(labelsize="x-small")
    return fig


def _pick_friction(ds: xr.Dataset) -> float:
    """μ = 0.5 as in the paper's Figs. 6–7 when present, else the first one."""
    mus = np.asarray(ds["friction"].values, dtype=float)
    return 0.5 if np.any(np.isclose(mus, 0.5)) else float(mus[0])


def _curves(ax: Any, ds: xr.Dataset, var: str, xcoord: str, mu: float, dt: float,
            positive: bool = False, suffix: str = "", linestyle: str = "-") -> int:
    """One curve per outlet width; returns how many were drawn."""
    d = particle_diameter(ds)
    sel = ds.sel(friction=mu, dt=dt)
    x = np.asarray(sel[xcoord].values, dtype=float)
    drawn = 0
    for width in np.asarray(sel["outlet_width"].values, dtype=float):
        y = np.asarray(sel[var].sel(outlet_width=width).values, dtype=float)
        keep = np.isfinite(y) & ((y > 0) if positive else np.ones_like(y, dtype=bool))
        if keep.sum() < 1:
            continue
        ax.plot(x[keep], y[keep], marker=".", linewidth=0.8, linestyle=linestyle,
                label=f"D = {width / d:g} d{suffix}")
        drawn += 1
    return drawn


def fig6(ds: xr.Dataset) -> Figure:
    """Fig. 6: velocity PDFs (a) horizontal, (b) vertical minus the window mean,
    (c) fluctuations of the window mean; each with the standard Gaussian."""
    ds = as_stacked(ds)
    mu, dt = _pick_friction(ds), _main_dt(ds)
    fig = Figure(figsize=(6.4, 10.5), layout="constrained")
    axes = fig.subplots(3, 1)
    titles = ("Fig. 6 analogue: (a) horizontal velocity", "(b) vertical velocity minus the "
              "window mean", "(c) fluctuations of the window-mean vertical velocity")
    for ax, var, xl, title in zip(axes, ("pdf_vx", "pdf_vz", "pdf_vz_mean"),
                                  ("u_x", "u_z", "u_zm"), titles, strict=True):
        _curves(ax, ds, var, "u", mu, dt, positive=True)
        u = np.asarray(ds["u"].values, dtype=float)
        ax.plot(u, np.exp(-0.5 * u**2) / np.sqrt(2 * np.pi), color="k", linewidth=1.2,
                label="N(0, 1)")
        ax.set_yscale("log")
        ax.set_xlabel(LABELS[xl])
        ax.set_ylabel(LABELS["pdf"])
        ax.set_title(f"{title} (μ = {mu:g})")
        _legend(ax)
    return fig


def _slope_guide(ax: Any, x: np.ndarray, y: np.ndarray, slope: float = -2.0) -> None:
    keep = np.isfinite(y) & (y > 0)
    if keep.sum() < 2:
        return
    xs, ys = x[keep], y[keep]
    x0 = np.sqrt(xs.min() * xs.max())
    y0 = float(np.exp(np.interp(np.log(x0), np.log(xs), np.log(ys)))) * 3.0
    xx = np.array([x0 / 10, x0 * 10])
    ax.plot(xx, y0 * (xx / x0) ** slope, color="k", linestyle="--", linewidth=1,
            label=f"slope {slope:g}")


def fig7(ds: xr.Dataset) -> Figure:
    """Fig. 7: (a) window-wide time-lag PDFs with a −2 guide, (b) the same at other dt
    (or, with one dt, the per-particle PDFs), (c) T_L* against D/d."""
    ds = as_stacked(ds)
    mu, main_dt = _pick_friction(ds), _main_dt(ds)
    fig = Figure(figsize=(6.4, 10.5), layout="constrained")
    a, b, c = fig.subplots(3, 1)
    lag = np.asarray(ds["lag"].values, dtype=float)
    _curves(a, ds, "pdf_lag_window", "lag", mu, main_dt, positive=True)
    sel = ds["pdf_lag_window"].sel(friction=mu, dt=main_dt)
    _slope_guide(a, lag, np.nanmax(np.asarray(sel.values, dtype=float), axis=0)
                 if sel.ndim == 2 else np.asarray(sel.values, dtype=float))
    a.set_title(f"Fig. 7 analogue: (a) window-wide time lags (μ = {mu:g})")
    other_dts = [float(t) for t in np.asarray(ds["dt"].values, dtype=float) if t != main_dt]
    if other_dts:
        for dt in other_dts:
            for t, style in ((main_dt, "-"), (dt, "--")):
                _curves(b, ds, "pdf_lag_window", "lag", mu, t, positive=True,
                        suffix=f", dt = {t:g} s", linestyle=style)
        b.set_title("(b) the same at a smaller time step")
    else:
        _curves(b, ds, "pdf_lag_particle", "lag", mu, main_dt, positive=True)
        b.set_title("(b) time lags between one particle's collisions")
    for ax in (a, b):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(LABELS["lag"])
        ax.set_ylabel(LABELS["pdf_lag"])
        _legend(ax)
    _by_friction(c, ds, "t_l_star")
    c.set_xlabel(LABELS["D"])
    c.set_ylabel(LABELS["t_l_star"])
    c.set_title("(c) normalized mean time lag")
    _legend(c)
    return fig


#: name -> (function, caption); functions taking fits accept them by keyword.
FIGURES: dict[str, tuple[Any, str]] = {
    "fig4": (fig4, "Fig. 4 analogue: collision frequency Γ against D/d; inset: packing "
                   "fraction φ in the D × D window."),
    "fig5": (fig5, "Fig. 5 analogue: Γ* = Γ/(D²φ) against D/d and against V_c; V_c against "
                   "D/d, inset: granular temperature."),
    "fig6": (fig6, "Fig. 6 analogue: normalized velocity PDFs in the window with N(0, 1)."),
    "fig7": (fig7, "Fig. 7 analogue: time-lag PDFs (dashed: slope −2) and T_L* = T_L D² φ."),
}


def make_figures(ds: xr.Dataset, fits: Mapping[Any, Any] | None = None,
                 names: Sequence[str] | None = None) -> dict[str, Figure]:
    """Build the figures ``names`` (default all four) of a dataset."""
    out: dict[str, Figure] = {}
    for name in names or FIGURES:
        func, _ = FIGURES[name]
        out[name] = func(ds, fits=fits) if name in ("fig4", "fig5") else func(ds)
    return out


def figure_png(fig: Figure, dpi: int = 110) -> bytes:
    """The figure as PNG bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return buf.getvalue()


def save_figures(ds: xr.Dataset, outdir: str | os.PathLike[str],
                 formats: Sequence[str] = ("png",), fits: Mapping[Any, Any] | None = None,
                 dpi: int = 150) -> list[Path]:
    """Write ``fig4``..``fig7`` in each format (``"png"``, ``"pdf"``, ``"svg"``).

    Returns
    -------
    list of Path
        The files written, in figure then format order.
    """
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in make_figures(ds, fits=fits).items():
        for fmt in formats:
            path = out / f"{name}.{fmt}"
            fig.savefig(path, format=fmt, dpi=dpi)
            written.append(path)
    return written
