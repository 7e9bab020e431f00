"""The content of the HTML report of a result folder: figures, summary, Table I, runs.

:func:`build_report` gathers them from an ``analyze``/``sweep`` output (or a
collisio ``.nc`` file) and writes one self-contained page
(:func:`collisio.report.html.write_report`); ``collisio report`` calls it.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["RUN_COLUMNS", "build_report"]


def build_report(results: str, out: str | None = None, title: str | None = None) -> Path:
    """Write the HTML report of RESULTS; return its path.

    Parameters
    ----------
    results : str
        An ``analyze``/``sweep`` output folder or a collisio ``.nc`` file.
    out : str, optional
        The HTML file (default ``RESULTS' folder/report.html``).
    title : str, optional
        Page title.
    """
    import json

    from collisio import __version__
    from collisio.report.fitcurves import plot_fits
    from collisio.report.html import EmbeddedFigure, FitValue, ReportContent, write_report
    from collisio.report.plots import FIGURES, figure_png, make_figures
    from collisio.report.results import load_results
    from collisio.report.summary import summary_rows

    res = load_results(results)
    ds = res.dataset
    figs = make_figures(ds, fits=plot_fits(ds) if res.is_sweep else None)
    embedded = [EmbeddedFigure(name, FIGURES[name][1], figure_png(fig))
                for name, fig in figs.items()]
    summ = res.summary
    if summ is None and not res.is_sweep:
        from collisio.observables import summary

        summ = summary(ds)
    notes = []
    if res.is_sweep:
        d = float(ds["diameter"].values.ravel()[0]) if "diameter" in ds.coords else 1e-3
        notes.append("Runs: D/d = " + ", ".join(f"{w / d:g}" for w in ds["outlet_width"].values)
                     + "; μ = " + ", ".join(f"{m:g}" for m in ds["friction"].values)
                     + "; dt = " + ", ".join(f"{t:g} s" for t in ds["dt"].values) + ".")
    else:
        notes.append("One run: Table I needs a sweep over outlet widths (`collisio sweep`); "
                     "the collisio columns stay empty.")
    for w in (summ or {}).get("warnings", []):
        notes.append(f"Warning: {w}")
    provenance = {"results": str(res.path), "collisio": __version__}
    if "inputs" in ds.attrs:
        try:
            inputs = json.loads(ds.attrs["inputs"])
            provenance["inputs"] = ", ".join(str(i.get("path", i)) if isinstance(i, dict)
                                             else str(i) for i in inputs)[:500]
        except (TypeError, ValueError):
            provenance["inputs"] = str(ds.attrs["inputs"])[:500]
    runs = _runs_table(ds) if res.is_sweep else None
    content = ReportContent(
        title=title or ("collisio sweep report" if res.is_sweep else "collisio run report"),
        figures=embedded, summary=summary_rows(summ) if summ else (),
        table1={k: FitValue(v, e) for k, (v, e) in res.table1.items()},
        notes=notes, provenance=provenance, runs=runs)
    return write_report(content, out or res.path.parent / "report.html")


#: Columns of the runs table of a sweep: (header, variable); values ± stderr.
RUN_COLUMNS = (("Γ (s⁻¹)", "gamma_per_s"), ("φ", "phi"), ("Γ* (s⁻¹ mm⁻²)", "gamma_star_per_s_mm2"),
               ("V_c (m/s)", "v_c_m_per_s"), ("T (m²/s²)", "granular_temperature"),
               ("T_L* (s mm²)", "t_l_star"))


def _runs_table(ds):
    """One row per run of a combined dataset: D/d, μ, dt, then the main values ± errors."""
    import numpy as np

    from collisio.report.html import format_value
    from collisio.report.stack import particle_diameter

    d = particle_diameter(ds)
    headers = ["D/d", "μ", "dt (s)", *[h for h, _ in RUN_COLUMNS], "collisions", "clogs"]
    rows = []
    for w in ds["outlet_width"].values:
        for mu in ds["friction"].values:
            for dt in ds["dt"].values:
                one = ds.sel(outlet_width=w, friction=mu, dt=dt)
                if "n_frames" in one and not np.isfinite(float(one["n_frames"])):
                    continue  # this combination was not run
                cells = [f"{w / d:g}", f"{mu:g}", f"{dt:g}"]
                for _, var in RUN_COLUMNS:
                    err = f"{var}_stderr"
                    e = float(one[err]) if err in one else None
                    cells.append(format_value(float(one[var]), e) if var in one else "n/a")
                for var in ("collisions_in_window", "n_clogs"):
                    v = float(one[var]) if var in one else float("nan")
                    cells.append(f"{v:.0f}" if np.isfinite(v) else "n/a")
                rows.append(cells)
    return headers, rows
