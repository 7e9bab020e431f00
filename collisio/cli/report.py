"""``collisio report RESULTS``: one self-contained HTML page (figures, summary, Table I)."""

from __future__ import annotations

from pathlib import Path

import click

__all__ = ["command", "build_report"]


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
    content = ReportContent(
        title=title or ("collisio sweep report" if res.is_sweep else "collisio run report"),
        figures=embedded, summary=summary_rows(summ) if summ else (),
        table1={k: FitValue(v, e) for k, (v, e) in res.table1.items()},
        notes=notes, provenance=provenance)
    return write_report(content, out or res.path.parent / "report.html")


@click.command("report", short_help="Write a self-contained HTML report.")
@click.argument("results", type=click.Path())
@click.option("-o", "--out", default=None, type=click.Path(dir_okay=False),
              help="HTML file (default: RESULTS' folder / report.html).")
@click.option("--title", default=None, help="Page title.")
def command(results: str, out: str | None, title: str | None) -> None:
    """Write one HTML page with the figures and Table I of RESULTS."""
    click.echo(str(build_report(results, out, title)))
