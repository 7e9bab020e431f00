"""``collisio analyze DUMPS... [-o OUT]``: events, observables and a summary of one run.

The first run extracts the collision events into ``OUT/events/`` (the slow
part, with a progress bar on a terminal).  A second run on the same dumps finds
the store up to date and only replays the events, so another window or binning
costs a fraction of the first run and gives the same numbers as a fresh run
with those settings.
"""

from __future__ import annotations

import json
import logging
import os
import re

import click

from collisio.cli.main import warning_line
from collisio.cli.options import (
    analysis_options,
    extraction_from_kwargs,
    extraction_options,
    geometry_options,
    settings_from_kwargs,
)
from collisio.cli.progress import ExtractionProgress, progress_enabled
from collisio.workflows.parameters import resolve_run_parameters
from collisio.workflows.run import analyze_run, known_dump_diameter

__all__ = ["command"]

log = logging.getLogger(__name__)


@click.command("analyze", short_help="Extract events and observables from dumps.")
@click.argument("dumps", nargs=-1, required=True, metavar="DUMPS... | RUN_DIR")
@click.option("-o", "--out", "out_dir", default="collisio-out", show_default=True,
              type=click.Path(file_okay=False), help="Output folder (event store + netCDF).")
@click.option("--sidecar", type=click.Path(exists=True), default=None,
              help="run.json to use (default: beside, or one folder above, the dumps).")
@geometry_options
@analysis_options
@extraction_options
@click.option("--threads", type=click.IntRange(min=1), default=None,
              help="Threads for the extraction (default: the cores this process may use, "
                   "as taskset or a cgroup allows); the results do not depend on it.")
@click.option("--json", "json_output", is_flag=True,
              help="Print the summary as one JSON object (SI keys) and nothing else.")
@click.pass_context
def command(ctx: click.Context, dumps: tuple[str, ...], out_dir: str, sidecar: str | None,
            dt: float | None, outlet_width: float | None, outlet_center: float | None,
            base_z: float | None, diameter: float | None, density: float | None,
            friction: float | None, threads: int | None, json_output: bool,
            **kwargs: object) -> None:
    """Analyze the trajectory dump files DUMPS (files or globs), or the run folder RUN_DIR.

    Parameters come from the flags, then the run.json sidecar beside the dumps,
    then the LIGGGHTS/LAMMPS log beside them (timestep, density, gravity), then
    the dump's columns (radius, mass); -v says where each one came from.
    """
    from collisio.report.summary import format_summary_table
    from collisio.workflows.parameters import resolve_dumps

    settings = settings_from_kwargs(kwargs)
    extraction = extraction_from_kwargs(kwargs)
    paths = resolve_dumps(list(dumps))
    log.info("trajectory: %s", ", ".join(paths))
    params = resolve_run_parameters(paths, dt=dt, outlet_width=outlet_width,
                                    outlet_center=outlet_center, base_z=base_z,
                                    diameter=diameter, density=density, friction=friction,
                                    sidecar=sidecar,
                                    dump_diameter=known_dump_diameter(out_dir, paths),
                                    outlet=settings.window_box is None)
    for name, where in params.provenance.items():
        log.info("%s = %g from %s%s", name, where["value"], where["source"],
                 f" ({where['file']})" if where["file"] else "")
    if params.density != params.density:
        log.info("density unknown: the kinetic-energy clog rule and the mass flow rate are "
                 "skipped (pass --density)")
    quiet = bool((ctx.obj or {}).get("quiet"))
    show = progress_enabled(quiet=quiet, json_output=json_output)
    # the bar's MB/s only (a stat a file: a series has a file a frame)
    total_bytes = sum(os.path.getsize(p) for p in paths) if show else 0
    with ExtractionProgress(None, total_bytes, enabled=show) as bar:
        result = analyze_run(paths, out_dir, params, settings, extraction=extraction,
                             progress=bar, threads=threads)
    if json_output:
        click.echo(json.dumps(result.summary))
        return
    click.echo(format_summary_table({**result.summary, "warnings": []}))
    for w in result.summary.get("warnings") or ():
        if not quiet:
            click.echo(warning_line(re.sub(r"^\w*Warning: ", "", str(w))), err=True)
    if not quiet:
        click.echo(f"wrote {result.dataset_path} and the event store {result.store_dir}: "
                   f"{result.frames_extracted} new frames, {result.frames_skipped} already "
                   f"stored (events {result.extract_seconds:.2f} s, observables "
                   f"{result.analyze_seconds:.2f} s)", err=True)
