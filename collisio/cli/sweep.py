"""``collisio sweep RUN_DIRS...``: analyze many runs on dask.distributed, combine, fit Table I.

The work is :func:`collisio.workflows.sweep.sweep`; this module parses the
flags and prints the outcome.
"""

from __future__ import annotations

import json
import os
from typing import Any

import click

from collisio.cli.options import (
    analysis_options,
    extraction_from_kwargs,
    extraction_options,
    settings_from_kwargs,
)
from collisio.errors import CollisioError
from collisio.workflows.sweep import sweep

__all__ = ["command"]


@click.command("sweep", short_help="Analyze many runs in parallel on dask and fit them.")
@click.argument("run_dirs", nargs=-1, required=True)
@click.option("-o", "--out", "out_dir", default="collisio-sweep", show_default=True,
              type=click.Path(file_okay=False), help="Output folder.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Address of a running dask scheduler (default: a LocalCluster).")
@click.option("--workers", type=int, default=None,
              help="Worker processes of the LocalCluster (default: the CPU count).")
@analysis_options
@extraction_options
@click.option("--json", "json_output", is_flag=True, help="Print the outcome as one JSON object.")
@click.pass_context
def command(ctx: click.Context, run_dirs: tuple[str, ...], out_dir: str, scheduler: str | None,
            workers: int | None, json_output: bool, **kwargs: Any) -> None:
    """Analyze the runs RUN_DIRS (folders with run.json), then combine and fit them."""
    from collisio.cli.progress import progress_enabled

    if scheduler and workers:
        raise click.UsageError("give either --scheduler or --workers, not both")
    settings = settings_from_kwargs(kwargs)
    extraction = extraction_from_kwargs(kwargs)
    quiet = bool((ctx.obj or {}).get("quiet"))
    res = sweep(list(run_dirs), out_dir, settings=settings, extraction=extraction,
                scheduler=scheduler,
                workers=workers or (os.cpu_count() or 1),
                progress=progress_enabled(quiet=quiet, json_output=json_output))
    outcome = {"analyzed": res.analyzed, "skipped": res.skipped, "failed": res.failed,
               "combined": str(res.combined_path) if res.combined_path else None,
               "table1": res.table1}
    if json_output:
        click.echo(json.dumps(outcome))
    else:
        click.echo(f"analyzed {len(res.analyzed)}, skipped {len(res.skipped)} (already done), "
                   f"failed {len(res.failed)}")
        if res.combined_path:
            click.echo(f"wrote {res.combined_path} and {res.table1_path}")
        from collisio.report.fitcurves import format_table1

        if res.table1:
            click.echo(format_table1(res.table1))
    if res.failed:
        name, msg = next(iter(res.failed.items()))
        raise CollisioError(f"{len(res.failed)} run(s) failed, first {name}: {msg}")


def __getattr__(name: str) -> Any:
    """The library names that lived here (``find_runs``, ``RunSpec``, ...): moved."""
    from collisio.deprecation import moved_attribute

    return moved_attribute(__name__, name, "collisio.workflows.sweep")
