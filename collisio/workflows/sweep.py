"""Many runs on dask.distributed: analyze each, combine them, fit Table I (``collisio sweep``).

Each RUN_DIR is a run folder with a ``run.json`` sidecar (as written by
``collisio simulate``); its trajectory dumps are the sidecar's
``dumps.trajectory.files``.  Each run is analyzed by one dask task into
``OUT/runs/<run folder name>/`` (the layout of ``collisio analyze -o``).  A run
whose results exist for the same inputs and settings is skipped, so an
interrupted sweep continues where it stopped.  Then the runs are stacked
(:func:`collisio.observables.combine`) into ``OUT/combined.nc`` and fitted to
Table I (``OUT/table1.json``).

The runs are tasks of :func:`collisio.workflows.cluster.run_tasks`: a
LocalCluster of ``workers`` worker processes by default, or an existing
cluster given by its scheduler address.
"""

from __future__ import annotations

import json
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from collisio.errors import ParameterError, SidecarError
from collisio.workflows.cluster import run_tasks
from collisio.workflows.parameters import resolve_run_parameters
from collisio.workflows.run import DATASET_NAME, AnalysisSettings, analyze_run, is_done

__all__ = ["RunSpec", "find_runs", "sweep", "analyze_task", "SweepResult"]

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


def _ends(path: str, nbytes: int = 65536) -> tuple[int, str]:
    """Size and SHA-256 of the first and last ``nbytes`` of a file (a copy's are equal)."""
    import hashlib

    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        h = hashlib.sha256(fh.read(nbytes))
        fh.seek(max(size - nbytes, 0))
        h.update(fh.read(nbytes))
    return size, h.hexdigest()


def find_runs(run_dirs: list[str], out_dir: str | os.PathLike[str]) -> list[RunSpec]:
    """Resolve RUN_DIRS into :class:`RunSpec` (validating each sidecar).

    Raises
    ------
    SidecarError, ParameterError
        A folder has no valid sidecar, a dump is missing, two runs share a name,
        or two runs hold the same trajectory (a copy).
    """
    specs: list[RunSpec] = []
    seen: dict[str, str] = {}
    contents: dict[tuple, str] = {}
    for d in run_dirs:
        p = Path(d).resolve()
        if not p.is_dir():
            raise ParameterError(f"{d}: not a run folder (expected a folder with run.json)")
        _, dumps = _dumps_of(p)
        if p.name in seen:
            raise ParameterError(f"{d} and {seen[p.name]} have the same folder name "
                                 f"{p.name!r}; their outputs would collide: rename one")
        seen[p.name] = d
        # runs of one point are averaged as replicates: a copy would add a zero spread
        key = tuple(_ends(f) for f in dumps)
        if key in contents:
            raise ParameterError(f"{d} and {contents[key]} hold the same trajectory (same "
                                 "sizes, first and last 64 KiB): a copy is not a replicate; "
                                 "give one of them")
        contents[key] = d
        specs.append(RunSpec(p.name, str(p), tuple(dumps), str(Path(out_dir) / "runs" / p.name)))
    return specs


def analyze_task(spec: RunSpec, settings: dict[str, Any],
                 extraction: dict[str, Any] | None = None) -> dict[str, Any]:
    """Analyze one run (executed on a dask worker); returns a small picklable record."""
    t0 = time.perf_counter()
    params = resolve_run_parameters(list(spec.dumps), sidecar=Path(spec.run_dir) / "run.json")
    # the sweep's cores go to its runs (one worker process each): one parse thread per run
    result = analyze_run(list(spec.dumps), spec.out_dir, params, AnalysisSettings(**settings),
                         extraction=extraction, threads=1)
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
        Event-extraction options for :func:`collisio.workflows.extraction.run` (``sample_every``,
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
    bar = None
    if todo and progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(todo), desc="runs", unit="run")
    for spec, rec, exc in run_tasks(analyze_task, todo, key=lambda s: f"analyze-{s.name}",
                                    scheduler=scheduler, workers=workers,
                                    settings=settings.to_dict(), extraction=extraction):
        if exc is not None:
            failed[spec.name] = f"{type(exc).__name__}: {exc}"
            log.error("run %s failed: %s", spec.name, exc)
        else:
            analyzed.append(spec.name)
            pids.add(int(rec["pid"]))
            log.info("run %s analyzed in %.1f s", spec.name, rec["seconds"])
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    done = [s for s in specs if s.name not in failed]
    combined_path = table1_path = None
    table1: list[dict[str, Any]] = []
    if done:
        combined_path, table1_path, table1 = _combine_and_fit(done, out)
    return SweepResult(analyzed, [s.name for s in skipped], failed, combined_path, table1_path,
                       table1, pids)


def _combine_and_fit(specs: list[RunSpec], out: Path) -> tuple[Path, Path, list[dict]]:
    import xarray as xr

    from collisio.observables import combine
    from collisio.report.combined import COMBINED_NAME, TABLE1_NAME, write_combined

    datasets = [xr.load_dataset(Path(s.out_dir) / DATASET_NAME) for s in specs]
    combined = combine(datasets)
    combined.attrs["run_names"] = json.dumps([s.name for s in specs])
    rows = write_combined(combined, out)
    return out / COMBINED_NAME, out / TABLE1_NAME, rows
