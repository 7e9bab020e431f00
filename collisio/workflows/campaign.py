"""The paper's grid with the bundled decks, resumably (``collisio campaign``).

Each case (outlet width D/d, friction mu, time step dt) is simulated with the
real LIGGGHTS, analyzed, and reduced to one small netCDF dataset of
observables, ``ROOT/results/<case>.nc``.  That file is the only thing a case
leaves behind by default (the bulky dumps are deleted unless ``--keep-dumps``);
it is written last and atomically, so its presence is what "done" means.

Resuming:

- a case whose ``results/<case>.nc`` exists is skipped;
- a case that was killed part-way (its ``work/<case>/`` folder exists but no
  result) is wiped and restarted cleanly from the fill stage, so a kill can
  never leave half a trajectory mixed into a result;
- the campaign can therefore be stopped at any moment and started again, in
  the same or a later session; committing ``results/`` carries it across
  machines.

Parallelism: cases run as tasks on dask.distributed, a ``LocalCluster`` of
``--workers`` single-threaded processes by default, or an existing cluster
given by ``--scheduler ADDRESS``.  Each LIGGGHTS runs serially, or with
``mpirun -np`` ranks (``--np``).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import shutil
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from collisio.atomic import write_netcdf, write_text
from collisio.errors import ParameterError
from collisio.workflows.cluster import run_tasks
from collisio.workflows.parameters import resolve_run_parameters
from collisio.workflows.run import analyze_run

__all__ = ["Case", "paper_grid", "avalanche_grid", "quick_grid", "case_params", "run_case",
           "run_campaign", "discharge_dataset"]

log = logging.getLogger(__name__)

#: The paper's outlet widths D/d (Sec. II, Figs. 4-7).
PAPER_D: tuple[float, ...] = (3, 3.5, 4, 4.5, 5, 6, 7, 8, 10, 12, 15)
#: The paper's friction coefficients.
PAPER_MU: tuple[float, ...] = (0.25, 0.5, 0.75)
#: D/d of the dt = 5e-6 s check at mu = 0.5 (the paper shows "a few D").
PAPER_SMALL_DT_D: tuple[float, ...] = (4, 6, 10)


@dataclass(frozen=True, order=True)
class Case:
    """One cell of the grid.

    Attributes
    ----------
    outlet_width_d : float
        D in grain diameters.
    friction : float
        mu.
    dt : float
        Time step, s.
    kind : {"paper", "avalanche"}
        ``paper``: the paper's protocol (:func:`case_params`); ``avalanche``: a
        long discharge (10 s) with a short record, for avalanche statistics.
    """

    outlet_width_d: float
    friction: float
    dt: float = 1e-5
    kind: str = "paper"

    @property
    def name(self) -> str:
        """Folder-safe name, e.g. ``D4.5_mu0.5_dt1e-05`` (``..._avalanche`` for that kind)."""
        base = f"D{self.outlet_width_d:g}_mu{self.friction:g}_dt{self.dt:g}"
        return base if self.kind == "paper" else f"{base}_{self.kind}"


def paper_grid() -> list[Case]:
    """The paper's grid: 11 D x 3 mu at dt = 1e-5 s, plus dt = 5e-6 s for a few D at mu = 0.5.

    Ordered by value to a partial campaign: mu = 0.5 first (the paper's reference
    friction, Figs. 6-7), then 0.25, 0.75, then the small-dt checks.
    """
    cases = [Case(d, mu, 1e-5) for mu in (0.5, 0.25, 0.75) for d in PAPER_D]
    cases += [Case(d, 0.5, 5e-6) for d in PAPER_SMALL_DT_D]
    return cases


#: D/d of the long discharges for avalanche statistics (the paper sees clogs up to 5 d).
AVALANCHE_D: tuple[float, ...] = (3, 3.5, 4, 4.5, 5)
#: Flow (discharge) steps of an avalanche case at dt = 1e-5 s: 10 s.
AVALANCHE_FLOW_STEPS = 1_000_000


def avalanche_grid() -> list[Case]:
    """Long discharges for D = 3-5 d at each friction: the avalanches between clogs.

    The paper's protocol discharges for 3 s, which holds a dozen clogs at
    D = 3 d and none at 5 d; these cases discharge for 10 s with the same deck
    and seed (so their first 3 s are the paper case's, step for step).  Ordered
    mu = 0.5 (the reference friction), then 0.25, whose paper cases predate the
    exit counter, then 0.75.
    """
    return [Case(d, mu, 1e-5, "avalanche") for mu in (0.5, 0.25, 0.75) for d in AVALANCHE_D]


def quick_grid() -> list[Case]:
    """A small grid (3 D at mu = 0.5) for trying the machinery on a small silo."""
    return [Case(d, 0.5, 1e-5) for d in (3, 5, 8)]


def silo_height_d(outlet_width_d: float) -> float:
    """Silo height H/d used by the paper: 100 d, 200 d for large outlets, 220 d for 15 d.

    The paper does not say where "large" starts; collisio uses 200 d from D = 10 d.
    """
    if outlet_width_d >= 15:
        return 220.0
    if outlet_width_d >= 10:
        return 200.0
    return 100.0


def case_params(case: Case, *, size: str = "paper", seed: int = 1,
                overrides: dict[str, Any] | None = None):
    """The deck parameters of a case.

    Parameters
    ----------
    case : Case
    size : {"paper", "small"}
        ``paper``: W = 50 d, H as :func:`silo_height_d`, 300,000 flow steps,
        20,000 recorded steps (scaled by 1e-5 s / dt, so that the recorded
        *time* is the same at dt = 5e-6 s, as in the paper).  ``small``:
        W = 20 d, H = 40 d, 20,000 flow steps, 2,000 recorded steps, for tests
        and trials of the machinery (not for physics).
    seed : int
        Insertion seed.
    overrides : dict, optional
        Any further :class:`~collisio.decks.params.SiloParams` fields.

    Returns
    -------
    SiloParams
    """
    from collisio.decks.params import SiloParams

    scale = max(1, round(1e-5 / case.dt))
    if case.kind not in ("paper", "avalanche"):
        raise ParameterError(f"case kind must be 'paper' or 'avalanche', not {case.kind!r}")
    if size == "paper" and case.kind == "avalanche":
        kw: dict[str, Any] = dict(silo_width_d=50.0,
                                  silo_height_d=silo_height_d(case.outlet_width_d),
                                  flow_steps=AVALANCHE_FLOW_STEPS * scale,
                                  record_steps=2_000 * scale, sparse_every=100_000 * scale)
    elif size == "paper":
        height = silo_height_d(case.outlet_width_d)
        kw = dict(silo_width_d=50.0, silo_height_d=height,
                                  flow_steps=300_000 * scale, record_steps=20_000 * scale,
                                  sparse_every=10_000 * scale)
        if height >= 200:
            # A 200 d silo needs ~60 batches with the default 8 d slab; a 16 d slab halves
            # the filling (measured by the decks engineer; the combination validates).
            kw.update(fill_slab_d=16.0, fill_batch_steps=5000 * scale)
    elif size == "small":
        kw = dict(silo_width_d=20.0, silo_height_d=40.0, flow_steps=20_000 * scale,
                  record_steps=2_000 * scale, sparse_every=1_000 * scale)
    else:
        raise ParameterError(f"--size must be 'paper' or 'small', not {size!r}")
    kw.update(outlet_width_d=float(case.outlet_width_d), friction=float(case.friction),
              dt=float(case.dt), seed=seed, contacts=False)
    if overrides:
        kw.update(overrides)
    return SiloParams(**kw)


def _write_result(ds: Any, dst: Path) -> None:
    """Write a case's dataset compressed (zlib) and atomically."""
    encoding = {name: {"zlib": True, "complevel": 4} for name in ds.data_vars
                if ds[name].dtype.kind in "fiub"}
    write_netcdf(ds, dst, engine="netcdf4", encoding=encoding)


def run_case(case: Case, root: str | os.PathLike[str], *, work: str | os.PathLike[str] | None
             = None, size: str = "paper", np: int = 1, keep_dumps: bool = False, seed: int = 1,
             reanalyze: bool = False, overrides: dict[str, Any] | None = None
             ) -> dict[str, Any]:
    """Simulate, analyze and reduce one case; skip it when its result exists.

    Parameters
    ----------
    case : Case
    root : path-like
        Campaign folder; results go to ``ROOT/results/``.
    work : path-like, optional
        Scratch folder for the runs (default ``ROOT/work``); ``WORK/<case>/run``
        holds the LIGGGHTS run, ``WORK/<case>/analysis`` the event store.
    size, seed, overrides
        See :func:`case_params`.
    np : int
        MPI ranks per LIGGGHTS run.
    keep_dumps : bool
        Keep ``WORK/<case>/`` (dumps, event store) instead of deleting it.  A
        kept, finished simulation is never run again: only its analysis is.
    reanalyze : bool
        Analyze a kept simulation again and replace its result (after a change
        of the analysis); a case without a kept simulation is left as it is.
        Its kept event store is reused: the events are extracted again only if
        the dumps or the extraction options changed, and the observables are
        projected again from them.

    Returns
    -------
    dict
        ``{"case", "status" ("done" | "analyzed" | "skipped" | "busy"), "result",
        "seconds", "summary"}``; "busy" when another campaign process holds the
        case's lock (``WORK/<case>.lock``), so two campaigns can share a folder.
    """
    root = Path(root)
    result = root / "results" / f"{case.name}.nc"
    case_dir = (Path(work) if work is not None else root / "work") / case.name
    case_dir.parent.mkdir(parents=True, exist_ok=True)
    with _case_lock(case_dir.with_name(case.name + ".lock")) as mine:
        if not mine:
            return {"case": case.name, "status": "busy",
                    "error": "another campaign process is running this case"}
        return _run_case_locked(case, root, result, case_dir, size=size, np=np,
                                keep_dumps=keep_dumps, seed=seed, reanalyze=reanalyze,
                                overrides=overrides)


@contextlib.contextmanager
def _case_lock(path: Path) -> Iterator[bool]:
    """Hold an exclusive ``flock`` on ``path``; yields False if another process holds it."""
    with path.open("a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _run_case_locked(case: Case, root: Path, result: Path, case_dir: Path, *, size: str,
                     np: int, keep_dumps: bool, seed: int, reanalyze: bool,
                     overrides: dict[str, Any] | None) -> dict[str, Any]:
    from collisio.decks.simulate import is_finished, simulate
    from collisio.sidecar import load_sidecar

    run_dir = case_dir / "run"
    have_run = is_finished(run_dir)
    if result.is_file() and not (reanalyze and have_run):
        return {"case": case.name, "status": "skipped", "result": str(result)}
    result.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    status = "analyzed"
    if not have_run:
        if case_dir.exists():
            log.warning("%s: a previous attempt was interrupted; restarting it cleanly",
                        case.name)
            shutil.rmtree(case_dir)
        case_dir.mkdir(parents=True)
        params = case_params(case, size=size, seed=seed, overrides=overrides)
        simulate(params, run_dir, np=np)
        status = "done"
    side = load_sidecar(run_dir)
    dumps = [str(run_dir / f) for f in side["dumps"]["trajectory"]["files"]]
    rp = resolve_run_parameters(dumps, sidecar=run_dir / "run.json")
    analysis = case_dir / "analysis"
    if analysis.exists() and not reanalyze:
        shutil.rmtree(analysis)  # a first analysis (or a retried one) starts from scratch
    # On --reanalyze a kept event store is reused: analyze_run re-extracts it only if
    # the dumps or the extraction options changed, and re-projects the observables.
    res = analyze_run(dumps, analysis, rp, threads=1)  # the cores go to the cases
    ds = res.dataset.merge(discharge_dataset(side, run_dir))
    ds.attrs["campaign_case"] = case.name
    ds.attrs["campaign_size"] = size
    _write_result(ds, result)
    write_text(root / "results" / f"{case.name}.json", json.dumps(
        {"case": asdict(case), "size": size, "seed": seed, "summary": res.summary,
         "simulation": side.get("timing", {}), "liggghts": side.get("liggghts", {}),
         "n_particles": side.get("n_particles")}, indent=2, default=str) + "\n")
    if not keep_dumps:
        shutil.rmtree(case_dir)
    return {"case": case.name, "status": status, "result": str(result),
            "seconds": time.perf_counter() - t0, "summary": res.summary}


def discharge_dataset(side: dict[str, Any], run_dir: Path) -> Any:
    """Avalanches over the whole discharge of a run (opening to end), as a Dataset.

    Parameters
    ----------
    side : dict
        The run's sidecar (``run.json``): its ``stages``, ``clogs``, ``dt`` and
        ``dumps.energy``.
    run_dir : Path
        The run folder holding the energy series.

    Returns
    -------
    xarray.Dataset
        Variables with the prefix ``discharge_`` (dim ``discharge_avalanche``);
        see :func:`collisio.observables.discharge.discharge_avalanches` for
        the definitions.  Sizes are NaN for runs of decks older than the exit
        counter (``n_exited``).
    """
    import xarray as xr

    from collisio.observables.discharge import discharge_avalanches
    from collisio.readers.series import read_print_series

    stages = side["stages"]
    files = side.get("dumps", {}).get("energy", {}).get("files", [])
    series = read_print_series(run_dir / files[0]) if files else {}
    counter = series.get("n_exited")
    clogs = side.get("clogs", [])
    av = discharge_avalanches(
        int(stages["open_step"]), int(stages["record_end_step"]), float(side["dt"]),
        [c["detected_step"] for c in clogs], [c["n_moved"] for c in clogs],
        series.get("step") if counter is not None else None, counter)
    dim = ("discharge_avalanche",)
    how = ("exits between consecutive clog detections, arch grains included"
           if av["has_counter"] else "unknown: the run's deck had no exit counter")
    return xr.Dataset({
        "discharge_avalanche_size": (dim, av["size"], {"units": "1", "long_name": how}),
        "discharge_avalanche_duration": (dim, av["duration"], {
            "units": "s", "long_name": "time between consecutive clog detections"}),
        "discharge_avalanche_arch_size": (dim, av["arch_size"], {
            "units": "1", "long_name": "grains of the arch removed at the avalanche's start"}),
        "discharge_avalanche_start_step": (dim, av["start_step"], {
            "units": "1", "long_name": "step of the clog detection that starts it"}),
        "discharge_n_clogs": ((), av["n_clogs"], {
            "units": "1", "long_name": "clogs detected from the opening to the end"}),
        "discharge_time": ((), av["discharge_time"], {
            "units": "s", "long_name": "time from the opening to the end of the run"}),
        "discharge_n_exited": ((), av["n_exited_total"], {
            "units": "1", "long_name": "grains out from the opening to the end"}),
        "discharge_initial_size": ((), av["initial_size"], {
            "units": "1", "long_name": "grains out before the first clog (censored)"}),
        **_sparse_phi(side, run_dir),
    }, attrs={"discharge_definition": "collisio.observables.discharge (docs/observables.md)"})


#: Sparse frames this long after the opening are left out of the discharge averages, steps
#: at dt = 1e-5 s (0.5 s: the flow out of a settled packing takes ~0.3 s to become steady).
SPARSE_SKIP_S = 0.5


def _sparse_phi(side: dict[str, Any], run_dir: Path) -> dict[str, Any]:
    """phi in the D x D window averaged over the sparse frames of the discharge.

    This is the paper's averaging protocol (frames 10,000 steps apart, Sec.
    II.C), with the frames the run has (about 27 over 2.7 s, against the paper's
    1000 over 100 s), beside the every-step record's phi.  The window and the
    area rule are the analysis defaults: the exact area of each disk inside
    the window.  Frames during clogs are included, as the paper says nothing of
    leaving them out.
    """
    from collisio.observables import Window, resolve_geometry
    from collisio.observables.area import disk_rectangle_area
    from collisio.readers import open_dump

    info = side.get("dumps", {}).get("sparse") or {}
    files = [run_dir / f for f in info.get("files", [])]
    nan = ((), np.nan, {"units": "1", "long_name": "no sparse dump in the run"})
    if not files or not all(f.is_file() for f in files):
        return {"discharge_phi": nan, "discharge_phi_stderr": nan}
    box = Window().resolve(resolve_geometry(side))  # the analysis's default D x D window
    first = int(side["stages"]["open_step"]) + round(SPARSE_SKIP_S / float(side["dt"]))
    phis = []
    for f in open_dump([str(p) for p in files]):
        if f.step < first:
            continue
        pos = f.positions
        area = disk_rectangle_area(pos[:, 0], pos[:, 2], f.radius, box.xlo, box.xhi,
                                   box.zlo, box.zhi)
        phis.append(float(area.sum()) / box.area)
    v = np.asarray(phis)
    mean = float(v.mean()) if v.size else np.nan
    err = float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else np.nan
    what = (f"area fraction in the D x D window over {v.size} sparse frames from "
            f"{SPARSE_SKIP_S:g} s after the opening")
    return {"discharge_phi": ((), mean, {"units": "1", "long_name": what}),
            "discharge_phi_stderr": ((), err, {"units": "1",
                                               "long_name": "standard error of discharge_phi "
                                                            "(frames taken as independent)"})}


def run_campaign(cases: Iterable[Case], root: str | os.PathLike[str], *, size: str = "paper",
                 work: str | os.PathLike[str] | None = None, workers: int = 2,
                 scheduler: str | None = None, np: int = 1, keep_dumps: bool = False,
                 seed: int = 1, reanalyze: bool = False,
                 overrides: dict[str, Any] | None = None,
                 on_result: Callable[[dict[str, Any]], None] | None = None
                 ) -> list[dict[str, Any]]:
    """Run every case not yet done, in parallel on dask.distributed.

    Parameters
    ----------
    cases : iterable of Case
    root : path-like
        Campaign folder.
    workers : int
        Processes of the LocalCluster (ignored with ``scheduler``).
    scheduler : str, optional
        Address of an existing dask scheduler.
    work, np, keep_dumps, size, seed, reanalyze, overrides
        See :func:`run_case`.
    on_result : callable, optional
        Called with each case's record as it finishes.

    Returns
    -------
    list of dict
        One record per case, in completion order.  A failing case is reported
        as ``{"status": "failed", "error": ...}`` and does not stop the others.
    """
    todo = list(dict.fromkeys(cases))
    root = Path(root)
    done = [] if reanalyze else [c for c in todo
                                 if (root / "results" / f"{c.name}.nc").is_file()]
    records: list[dict[str, Any]] = [
        {"case": c.name, "status": "skipped", "result": str(root / "results" / f"{c.name}.nc")}
        for c in done]
    for r in records:
        if on_result:
            on_result(r)
    pending = [c for c in todo if c not in done]
    if not pending:
        return records
    if workers < 1:
        raise ParameterError(f"--workers must be >= 1, got {workers}")
    for case, rec, exc in run_tasks(run_case, pending, key=lambda c: f"case-{c.name}",
                                    scheduler=scheduler, workers=workers, root=str(root),
                                    work=None if work is None else str(work), size=size,
                                    np=np, keep_dumps=keep_dumps, seed=seed,
                                    reanalyze=reanalyze, overrides=overrides):
        if exc is not None:  # one failed case must not stop the campaign
            rec = {"case": case.name, "status": "failed", "error": f"{exc}"}
        records.append(rec)
        if on_result:
            on_result(rec)
    return records
