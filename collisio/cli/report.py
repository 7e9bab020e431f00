"""``collisio report RESULTS``: one self-contained HTML page (figures, summary, Table I).

The page is :func:`collisio.report.content.build_report`; this module parses the flags.
"""

from __future__ import annotations

import click

from collisio.report.content import build_report

__all__ = ["command"]


@click.command("report", short_help="Write a self-contained HTML report.")
@click.argument("results", type=click.Path())
@click.option("-o", "--out", default=None, type=click.Path(dir_okay=False),
              help="HTML file (default: RESULTS' folder / report.html).")
@click.option("--title", default=None, help="Page title.")
def command(results: str, out: str | None, title: str | None) -> None:
    """Write one HTML page with the figures and Table I of RESULTS."""
    click.echo(str(build_report(results, out, title)))
