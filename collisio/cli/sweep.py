"""``collisio sweep RUN_DIRS...``: analyze many runs on dask.distributed, combine, fit Table I.

Each RUN_DIR is a run folder with a ``run.json`` sidecar (as written by
``collisio simulate``); its trajectory dumps are the sidecar's
``dumps.trajectory.files``.  Each run is analyzed by one dask task into
``OUT/runs/<run folder name>/`` (the layout of ``collisio analyze -o``).  A run
whose results exist for the same inputs and settings is skipped, so an
interrupted sweep continues where it stopped.  Then the runs are stacked
(:func:`collisio.observables.combine`) into ``OUT/combined.nc`` and fitted to
Table I (``OUT/table1.json``).

By default a :class:`distributed.LocalCluster` of worker *processes* is
started (``--workers``, one thread each: the numba kernels and the parser hold
the GIL only briefly, but the observables are pandas/numpy code);
``--scheduler tcp://host:8786`` uses an existing cluster instead.
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import click

from collisio.cli.options import (
    analysis_options,
    extraction_from_kwargs,
    extraction_options,
    settings_from_kwargs,
)
from collisio.cli.pipeline import AnalysisSettings, analyze_run, is_done
from collisio.errors import CollisioError, ParameterError, SidecarError

__all__ = ["command", "RunSpec", "find_runs", "sweep", "analyze_task", "SweepResult"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: its folder, dumps and output folder."""

    name: str
    run_dir: str
    dumps: tuple[str, ...]
    out_dir: str


def _dumps_of(run_dir: Path) -> tuple[dict[str, Any], list[str]]:
    from collisio.sidecar import load_sidecar

    info = load_sidecar(run_dir)
    files = (info.get("dumps", {}).get("trajectory", {}) or {}).get("files") or []
    if not files:
        raise SidecarError(f"{run_dir / 'run.json'}: dumps.trajectory.files is empty; "
                           "list the trajectory dumps there, or use `collisio analyze`")
    paths = [str((run_dir / f).resolve()) for f in files]
    missing = [p for p in paths if not os.path.exists(p)]
    if missing:
        raise SidecarError(f"{run_dir / 'run.json'}: trajectory dump {missing[0]} does not "
                           "exist; was the run moved or its dumps dropped?")
    return info, paths


def find_runs(run_dirs: list[str], out_dir: str | os.PathLike[str]) -> list[RunSpec]:
    """Resolve RUN_DIRS into :class:`RunSpec` (validating each sidecar).

    Raises
    ------
    SidecarError, ParameterError
        A folder has no valid sidecar, a dump is missing, or two runs share a name.
    """
    specs: list[RunSpec] = []
    seen: dict[str, str] = {}
    for d in run_dirs:
        p = Path(d).resolve()
        if not p.is_dir():
            raise ParameterError(f"{d}: not a run folder (expected a folder with run.json)")
        _, dumps = _dumps_of(p)
        if p.name in seen:
            raise ParameterError(f"{d} and {seen[p.name]} have the same folder name "
                                 f"{p.name!r}; their outputs would collide: rename one")
        seen[p.name] = d
        specs.append(RunSpec(p.name, str(p), tuple(dumps), str(Path(out_dir) / "runs" / p.name)))
    return specs


def analyze_task(spec: RunSpec, settings: dict[str, Any],
                 extraction: dict[str, Any] | None = None) -> dict[str, Any]:
    """Analyze one run (executed on a dask worker); returns a small picklable record."""
    from collisio.cli.runparams import resolve_run_parameters

    t0 = time.perf_counter()
    params = resolve_run_parameters(list(spec.dumps), sidecar=Path(spec.run_dir) / "run.json")
    result = analyze_run(list(spec.dumps), spec.out_dir, params, AnalysisSettings(**settings),
                         extraction=extraction)
    return {"name": spec.name, "out_dir": spec.out_dir, "seconds": time.perf_counter() - t0,
            "summary": result.summary, "pid": os.getpid()}


@dataclass
class SweepResult:
    """What :func:`sweep` did."""

    analyzed: list[str]
    skipped: list[str]
    failed: dict[str, str]
    combined_path: Path | None
    table1_path: Path | None
    table1: list[dict[str, Any]]
    worker_pids: set[int]


def _client(scheduler: str | None, workers: int):
    """A client of the given scheduler, or of a new LocalCluster of worker processes.

    dask's own INFO logging is lowered to errors unless ``-vv`` was given.
    """
    import dask
    from distributed import Client, LocalCluster

    if not log.isEnabledFor(logging.DEBUG):
        for name in ("distributed", "bokeh", "tornado"):
            logging.getLogger(name).setLevel(logging.ERROR)
        dask.config.set({"logging.distributed": "error",
                         "distributed.admin.system-monitor.gil.enabled": False})
    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=":0", scheduler_kwargs={"dashboard": False},
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def sweep(run_dirs: list[str], out_dir: str | os.PathLike[str], *,
          settings: AnalysisSettings | None = None, extraction: dict[str, Any] | None = None,
          scheduler: str | None = None, workers: int = 2,
          progress: bool = False) -> SweepResult:
    """Analyze runs in parallel, then combine and fit them.

    Parameters
    ----------
    run_dirs : list of str
        Run folders, each with a ``run.json``.
    out_dir : path-like
        Output folder: ``runs/<name>/``, ``combined.nc``, ``table1.json``.
    settings : AnalysisSettings, optional
        Window and binning, the same for every run.
    extraction : dict, optional
        Event-extraction options for :func:`collisio.events.run` (``sample_every``,
        ``correction``, ``rebuild``), the same for every run.
    scheduler : str, optional
        Address of an existing dask scheduler; default a new LocalCluster.
    workers : int
        Worker processes of the LocalCluster.
    progress : bool
        Draw a tqdm bar of finished runs.

    Returns
    -------
    SweepResult
    """
    from collisio.cli.runparams import resolve_run_parameters

    if workers < 1:
        raise ParameterError(f"--workers must be >= 1, got {workers}")
    settings = AnalysisSettings() if settings is None else settings
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    specs = find_runs(run_dirs, out)
    todo, skipped = [], []
    for s in specs:
        params = resolve_run_parameters(list(s.dumps), sidecar=Path(s.run_dir) / "run.json")
        done = is_done(s.out_dir, list(s.dumps), params, settings, extraction)
        (skipped if done else todo).append(s)
    analyzed: list[str] = []
    failed: dict[str, str] = {}
    pids: set[int] = set()
    if todo:
        from distributed import as_completed

        client, cluster = _client(scheduler, workers)
        try:
            futures = {client.submit(analyze_task, s, settings.to_dict(), extraction,
                                     key=f"analyze-{s.name}", pure=False): s for s in todo}
            bar = None
            if progress:
                from tqdm.auto import tqdm

                bar = tqdm(total=len(futures), desc="runs", unit="run")
            for fut in as_completed(list(futures)):
                spec = futures[fut]
                if fut.status == "error":
                    exc = fut.exception()
                    failed[spec.name] = f"{type(exc).__name__}: {exc}"
                    log.error("run %s failed: %s", spec.name, exc)
                else:
                    rec = fut.result()
                    analyzed.append(spec.name)
                    pids.add(int(rec["pid"]))
                    log.info("run %s analyzed in %.1f s", spec.name, rec["seconds"])
                if bar is not None:
                    bar.update(1)
            if bar is not None:
                bar.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    done = [s for s in specs if s.name not in failed]
    combined_path = table1_path = None
    table1: list[dict[str, Any]] = []
    if done:
        combined_path, table1_path, table1 = _combine_and_fit(done, out)
    return SweepResult(analyzed, [s.name for s in skipped], failed, combined_path, table1_path,
                       table1, pids)


def _combine_and_fit(specs: list[RunSpec], out: Path) -> tuple[Path, Path, list[dict]]:
    import xarray as xr

    from collisio.cli.pipeline import DATASET_NAME
    from collisio.observables import combine
    from collisio.report.fitcurves import table1_rows

    datasets = [xr.load_dataset(Path(s.out_dir) / DATASET_NAME) for s in specs]
    combined = combine(datasets)
    combined.attrs["run_names"] = json.dumps([s.name for s in specs])
    cpath = out / "combined.nc"
    tmp = out / "combined.nc.tmp"
    combined.to_netcdf(tmp, engine="netcdf4")
    os.replace(tmp, cpath)
    rows = table1_rows(combined)
    tpath = out / "table1.json"
    tmp = out / "table1.json.tmp"
    tmp.write_text(json.dumps({"rows": rows}, indent=2) + "\n")
    os.replace(tmp, tpath)
    return cpath, tpath, rows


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
