"""``collisio plot RESULTS``: analogues of the paper's Figs. 4-7 as PNG and/or PDF."""

from __future__ import annotations

import click

__all__ = ["command"]


@click.command("plot", short_help="Plot analogues of the paper's Figs. 4-7.")
@click.argument("results", type=click.Path())
@click.option("-o", "--out", "out_dir", default=None, type=click.Path(file_okay=False),
              help="Folder for the figures (default: RESULTS' folder / figures).")
@click.option("-f", "--format", "formats", multiple=True, type=click.Choice(["png", "pdf", "svg"]),
              default=("png",), show_default=True, help="File format (repeatable).")
@click.option("--dpi", type=int, default=150, show_default=True, help="Raster resolution.")
@click.pass_context
def command(ctx: click.Context, results: str, out_dir: str | None, formats: tuple[str, ...],
            dpi: int) -> None:
    """Plot the results in RESULTS (an analyze/sweep output folder, or a .nc file)."""
    from collisio.report.fitcurves import plot_fits
    from collisio.report.plots import save_figures
    from collisio.report.results import load_results

    res = load_results(results)
    target = out_dir or str(res.path.parent / "figures")
    paths = save_figures(res.dataset, target, formats=formats, dpi=dpi,
                         fits=plot_fits(res.dataset) if res.is_sweep else None)
    for p in paths:
        click.echo(str(p))
