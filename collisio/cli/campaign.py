"""``collisio campaign ROOT``: run the paper's grid with the bundled decks, resumably.

The work is :mod:`collisio.workflows.campaign` (the grids, one case end to end,
the dask driver) and :func:`collisio.report.reproduction.write_reproduction`
(the write-up); this module parses the flags and prints the outcome.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import click

from collisio.errors import ParameterError
from collisio.workflows.campaign import avalanche_grid, paper_grid, quick_grid, run_campaign

__all__ = ["command"]


@click.command("campaign")
@click.argument("root", type=click.Path(file_okay=False), default="results/campaign")
@click.option("--grid", type=click.Choice(["paper", "avalanche", "quick"]), default="paper",
              show_default=True,
              help="paper: 11 D x 3 mu at 1e-5 s + dt = 5e-6 s checks; avalanche: 10 s "
              "discharges at D 3-5 d, each mu; quick: 3 D at mu 0.5.")
@click.option("--size", type=click.Choice(["paper", "small"]), default="paper",
              show_default=True, help="Silo size and run lengths (small: machinery trials).")
@click.option("--only", multiple=True, metavar="CASE",
              help="Run only these cases (names like D4.5_mu0.5_dt1e-05). Repeatable.")
@click.option("--workers", type=int, default=2, show_default=True,
              help="Processes of the local dask cluster.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Address of an existing dask scheduler instead of a local cluster.")
@click.option("--np", "np_", type=int, default=1, show_default=True,
              help="MPI ranks per LIGGGHTS run.")
@click.option("--work", type=click.Path(file_okay=False), default=None,
              help="Scratch folder for the runs (default ROOT/work).")
@click.option("--keep-dumps", is_flag=True, help="Keep each case's dumps and event store.")
@click.option("--reanalyze", is_flag=True,
              help="Analyze kept simulations again and replace their results.")
@click.option("--seed", type=int, default=1, show_default=True)
@click.option("--list", "list_only", is_flag=True, help="List the cases and their state.")
@click.option("--write-up", "write_up", type=click.Path(dir_okay=False), default=None,
              metavar="DOC", help="Only write the reproduction page (Table I, figures) from the "
              "finished cases to DOC (e.g. docs/reproduction.md); run nothing.")
@click.option("--figures", type=click.Path(file_okay=False), default=None,
              help="Folder for the write-up's figures (default: DOC's folder / "
              "figures/reproduction).")
def command(root: str, grid: str, size: str, only: tuple[str, ...], workers: int,
            scheduler: str | None, np_: int, work: str | None, keep_dumps: bool,
            reanalyze: bool, seed: int, list_only: bool, write_up: str | None,
            figures: str | None) -> None:
    """Run the paper's simulation grid into ROOT (default results/campaign), resumably.

    Finished cases (ROOT/results/CASE.nc) are skipped; interrupted ones restart
    cleanly.  Run the same command again to continue.
    """
    if not logging.getLogger().isEnabledFor(logging.INFO):
        logging.getLogger("distributed").setLevel(logging.WARNING)
    cases = {"paper": paper_grid, "avalanche": avalanche_grid, "quick": quick_grid}[grid]()
    if only:
        names = {c.name: c for c in cases}
        unknown = [n for n in only if n not in names]
        if unknown:
            raise ParameterError(f"--only: unknown case(s) {', '.join(unknown)}; "
                                 f"see `collisio campaign --list`")
        cases = [names[n] for n in only]
    rootp = Path(root)
    if write_up:
        from collisio.report.reproduction import write_reproduction

        figdir = Path(figures) if figures else Path(write_up).parent / "figures" / "reproduction"
        page = write_reproduction(rootp, write_up, figdir, planned=[c.name for c in cases])
        click.echo(f"wrote {page} and the figures in {figdir}")
        table1 = rootp / "table1.json"
        if table1.is_file():  # Table I of the finished cases, as the sweep prints it
            import json

            from collisio.report.fitcurves import format_table1

            click.echo(format_table1(json.loads(table1.read_text())["rows"]))
        return
    if list_only:
        for c in cases:
            wdir = (Path(work) if work else rootp / "work") / c.name
            state = "done" if (rootp / "results" / f"{c.name}.nc").is_file() else (
                "interrupted" if wdir.exists() else "todo")
            click.echo(f"{c.name}\t{state}")
        return

    def report(rec: dict[str, Any]) -> None:
        extra = f" in {rec['seconds']:.0f} s" if "seconds" in rec else ""
        err = f": {rec['error']}" if rec.get("error") else ""
        click.echo(f"{rec['case']}: {rec['status']}{extra}{err}", err=True)

    recs = run_campaign(cases, rootp, size=size, work=work, workers=workers,
                        scheduler=scheduler, np=np_, keep_dumps=keep_dumps, seed=seed,
                        reanalyze=reanalyze, on_result=report)
    n_failed = sum(r["status"] == "failed" for r in recs)
    n_ok = sum(r["status"] in ("done", "analyzed", "skipped") for r in recs)
    click.echo(f"campaign: {n_ok}/{len(recs)} cases "
               f"done in {rootp / 'results'}" + (f"; {n_failed} failed" if n_failed else ""))
    if n_failed:
        raise SystemExit(1)


def __getattr__(name: str) -> Any:
    """The library names that lived here (``run_case``, ``discharge_dataset``, ...): moved."""
    from collisio.deprecation import moved_attribute

    return moved_attribute(__name__, name, "collisio.workflows.campaign")
