"""One run from dumps to results: extract events into a store, project observables, write.

:func:`analyze_run` is the library function behind ``collisio analyze``, each
task of ``collisio sweep`` and each case of ``collisio campaign``.  An output folder ``OUT/`` holds

- ``OUT/events/``: the event store (resumable; re-running on the same dumps
  processes no frame again, so another window or binning only replays events);
- ``OUT/observables.nc``: the observables dataset (netCDF4, plain xarray opens it);
- ``OUT/summary.json``: the ``--json`` summary, the settings, the inputs, and where each
  parameter came from (``parameters``: value, source flag|sidecar|log|dump, file);
- ``OUT/tables.npz`` and ``OUT/wall_forces.npz``: read caches (the store's small
  tables in one file, not the contact tables, which the projection streams from the
  segments; the wall-force table), keyed on what they were made from and rebuilt
  when stale; deleting them changes nothing but the time of a re-run.

``summary.json`` is written last: its presence with the same settings and
inputs marks the run as done (the sweep's resume test).  It also records what
the event store was last brought up to date with (inputs by size and mtime,
parameters, extraction options, and the extraction's warnings): when none of
that changed, a re-run does not call the extraction at all, it only replays the
stored events with the new window or binning.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import logging
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from collisio.atomic import atomic_path, write_netcdf, write_text
from collisio.errors import ParameterError
from collisio.workflows.extraction import stat_fingerprint
from collisio.workflows.parameters import RunParameters

if TYPE_CHECKING:
    import numpy as np

__all__ = ["AnalysisSettings", "AnalysisResult", "STORE_DIR", "DATASET_NAME", "SUMMARY_NAME",
           "analyze_run", "input_fingerprint", "is_done", "known_dump_diameter",
           "summary_text"]

log = logging.getLogger(__name__)

STORE_DIR = "events"
DATASET_NAME = "observables.nc"
SUMMARY_NAME = "summary.json"
#: Cache of the wall-force table read from the sidecar's wall dumps (Janssen profile).
WALLS_NAME = "wall_forces.npz"
#: Consolidated copy of the event store's small tables (frames, exit, flow, samples).
TABLES_CACHE_NAME = "tables.npz"


@dataclass(frozen=True)
class AnalysisSettings:
    """How observables are projected from the events (none of it needs the dumps again).

    Attributes
    ----------
    window_width, window_height : float or None
        Window size, m (None: the outlet width D, the paper's D × D).
    window_offset_x, window_offset_z : float
        Shift of the window centre from the outlet centre along x, and of its
        bottom above the base, m.
    window_box : str or None
        ``XLO:XHI,ZLO:ZHI`` (or ``XLO:XHI,YLO:YHI,ZLO:ZHI``), absolute, m: the
        window of a run without an outlet (see
        :func:`collisio.observables.window.parse_window_box`).
    window_rule : {"contact", "centre"}
        A collision is in the window by its contact point, or by a centre.
    vc_band : float or None
        Width of the band about the outlet centre for V_c, m (None: one d).
    lag_bins_per_decade : int
        Log bins per decade of the time-lag and contact-duration PDFs (1e-6..1e2 s).
    u_bin_width : float
        Bin width of the normalized velocity PDFs (1), over -5..5.
    include_flagged : bool
        Count collisions of particles entering/leaving the dumped set.
    """

    window_width: float | None = None
    window_height: float | None = None
    window_offset_x: float = 0.0
    window_offset_z: float = 0.0
    window_box: str | None = None
    window_rule: str = "contact"
    vc_band: float | None = None
    lag_bins_per_decade: int = 10
    u_bin_width: float = 0.25
    include_flagged: bool = False

    def __post_init__(self) -> None:
        if self.lag_bins_per_decade < 1:
            raise ParameterError(
                f"--lag-bins-per-decade must be >= 1, got {self.lag_bins_per_decade}")
        if not 0 < self.u_bin_width <= 5:
            raise ParameterError(f"--u-bin-width must be in (0, 5], got {self.u_bin_width}")
        if self.window_box is not None:
            from collisio.observables.window import parse_window_box

            try:
                parse_window_box(self.window_box)
            except ParameterError as exc:
                raise ParameterError(f"--window-box: {exc}") from None

    def lag_edges(self) -> np.ndarray:
        """Log-bin edges of the lag PDFs, s: 1e-6 .. 1e2 with this many bins per decade."""
        import numpy as np

        n = 8 * self.lag_bins_per_decade
        return np.logspace(-6.0, 2.0, n + 1)

    def u_edges(self) -> np.ndarray:
        """Edges of the normalized-velocity bins (1), symmetric about 0 within ±5."""
        import numpy as np

        half = int(np.floor(5.0 / self.u_bin_width + 1e-9))
        return np.arange(-half, half + 1) * self.u_bin_width

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass
class AnalysisResult:
    """What :func:`analyze_run` produced.

    ``frames_extracted`` frames were processed now; ``frames_skipped`` were
    already in the store (a re-run on the same dumps extracts 0).  When the
    outputs were already up to date, nothing was recomputed nor rewritten and
    :attr:`dataset` is read from ``observables.nc`` on first access.
    """

    out_dir: Path
    _dataset: Any
    summary: dict[str, Any]
    extract_seconds: float
    analyze_seconds: float
    warnings: list[str] = field(default_factory=list)
    frames_extracted: int = 0
    frames_skipped: int = 0

    @property
    def dataset(self) -> Any:
        """The observables (``xarray.Dataset``; loaded from ``observables.nc`` if not in memory)."""
        from collisio.observables.plain import PlainDataset

        if self._dataset is None:
            import xarray as xr

            self._dataset = xr.load_dataset(self.dataset_path, engine="netcdf4")
        elif isinstance(self._dataset, PlainDataset):
            self._dataset = self._dataset.to_xarray()
        return self._dataset

    @property
    def store_dir(self) -> Path:
        return self.out_dir / STORE_DIR

    @property
    def dataset_path(self) -> Path:
        return self.out_dir / DATASET_NAME


#: The inputs as ``[{"path", "size", "mtime_ns"}]`` (see :func:`stat_fingerprint`).
input_fingerprint = stat_fingerprint


@functools.lru_cache(maxsize=1)
def projection_fingerprint() -> str:
    """Hash of the source of :mod:`collisio.observables`, the projections.

    Results record it, so that observables written by another version of the
    projections are recomputed (from the event store, without re-extracting)
    instead of being taken as up to date.
    """
    import collisio.observables as obs

    h = hashlib.sha256()
    for f in sorted(Path(obs.__file__).parent.glob("*.py")):
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def summary_text(doc: dict[str, Any]) -> str:
    """``json.dumps(doc, indent=2)``, except that each ``"inputs"`` list (one record a file)
    is written on one line, by the C encoder.

    ``indent=`` takes the pure-Python JSON encoder: 0.03 s a list for a 4001-file
    one-frame-per-file series, against 0.004 s compact.  The text parses to the same
    object (``json.loads``).
    """
    lists: list[list[Any]] = []

    def swap(o: Any) -> Any:
        if isinstance(o, dict):
            out = {}
            for k, v in o.items():
                if k == "inputs" and isinstance(v, list) and v:
                    out[k] = f"\x00inputs{len(lists)}\x00"
                    lists.append(v)
                else:
                    out[k] = swap(v)
            return out
        if isinstance(o, list):
            return [swap(v) for v in o]
        return o

    text = json.dumps(swap(doc), indent=2)
    for n, records in enumerate(lists):
        mark = json.dumps(f"\x00inputs{n}\x00")
        at = text.index(mark)
        text = text[:at] + json.dumps(records) + text[at + len(mark):]
    return text


def _record(dump_paths: list[str], params: RunParameters, settings: AnalysisSettings,
            inputs: list[dict[str, Any]] | None = None) -> dict:
    inputs = input_fingerprint(dump_paths) if inputs is None else inputs
    return {"inputs": inputs, "parameters": params.overrides(),
            "settings": settings.to_dict(), "projections": projection_fingerprint()}


def _store_record(dump_paths: list[str], params: RunParameters,
                  extraction: dict[str, Any],
                  inputs: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """What the event store depends on: inputs (size, mtime), parameters, extraction options.

    ``inputs``: :func:`input_fingerprint` of ``dump_paths`` when the caller has it already
    (one ``stat`` a file per run: a series has a file a frame)."""
    opts = {"correction": "auto", **{k: v for k, v in extraction.items() if k != "rebuild"}}
    opts = dict(sorted(opts.items()))
    inputs = input_fingerprint(dump_paths) if inputs is None else inputs
    return json.loads(json.dumps({"inputs": inputs,
                                  "parameters": params.overrides(), "extraction": opts}))


def _read_summary(out: Path) -> dict[str, Any]:
    try:
        return json.loads((out / SUMMARY_NAME).read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def known_dump_diameter(out_dir: str | os.PathLike[str], dump_paths: list[str]) -> float | None:
    """The dumps' uniform diameter (m) recorded by a previous run in ``out_dir``, if any.

    Only when ``summary.json`` took it from these very files (same paths,
    sizes and mtimes); then :func:`~collisio.workflows.parameters.resolve_run_parameters`
    need not read the first frame again (``dump_diameter=``).
    """
    store = _read_summary(Path(out_dir)).get("store", {})
    d = store.get("dump_diameter")
    if d is None or store.get("record", {}).get("inputs") != input_fingerprint(dump_paths):
        return None
    return float(d)


def _texts(record: list[warnings.WarningMessage]) -> list[str]:
    return list(dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in record))


def is_done(out_dir: str | os.PathLike[str], dump_paths: list[str], params: RunParameters,
            settings: AnalysisSettings, extraction: dict[str, Any] | None = None) -> bool:
    """True when ``out_dir`` holds results of these inputs, parameters, settings and
    extraction options (``rebuild`` is never done)."""
    extraction = dict(extraction or {})
    if extraction.get("rebuild") or not (Path(out_dir) / DATASET_NAME).is_file():
        return False
    done = _read_summary(Path(out_dir))
    return (done.get("record") == json.loads(json.dumps(_record(dump_paths, params, settings)))
            and done.get("store", {}).get("record") == _store_record(dump_paths, params,
                                                                     extraction))


def _extract(dump_paths: list[str], store_dir: Path, params: RunParameters,
             extraction: dict[str, Any], progress: Callable[..., None] | None,
             threads: int | None = None) -> dict:
    """Bring the event store up to date with the dumps (only new frames are processed)."""
    from collisio.workflows.extraction import run

    return run(dump_paths, store_dir, sidecar=params.sidecar, dt=params.dt,
               geometry=params.geometry(), material=params.material(),
               progress=progress, threads=threads, **extraction)


def _wall_files(sidecar: dict[str, Any] | None) -> list[Path]:
    """The wall dump files the sidecar names, when they all exist (else none)."""
    walls = (sidecar or {}).get("dumps", {}).get("walls") or {}
    files = [Path(sidecar["_dir"]) / f for f in walls.get("files", [])] if walls else []
    return files if files and all(f.is_file() for f in files) else []


def _wall_forces(sidecar: dict[str, Any] | None,
                 cache: Path | None = None) -> dict[str, np.ndarray] | None:
    """The wall-force columns of a run with a wall dump in its sidecar (Janssen), else None.

    The columns (name -> array) of :func:`collisio.observables.wall_force_columns`
    (no pandas).  With ``cache`` (``OUT/wall_forces.npz``), they are kept there with
    the wall dumps' fingerprint (paths, sizes, mtimes) and the first step, and read
    back instead of parsing the wall dumps again while they are unchanged.
    """
    files = _wall_files(sidecar)
    if not files:
        return None
    import numpy as np

    first = (sidecar.get("stages") or {}).get("open_step")
    key = json.dumps({"walls": input_fingerprint([str(f) for f in files]),
                      "first_step": first}, sort_keys=True)
    if cache is not None and cache.is_file():
        try:
            with np.load(cache, allow_pickle=False) as npz:
                if str(npz["key"]) == key:
                    names = [str(n) for n in npz["columns"]]
                    return {n: npz[f"col_{n}"] for n in names}
        except (OSError, ValueError, KeyError):
            log.info("ignoring an unreadable %s", cache)
    from collisio.observables import wall_force_columns
    from collisio.observables.janssen import WALL_FX_COLUMNS
    from collisio.readers import open_dump

    # the heights and the x-forces only: the other force components are read past
    table = wall_force_columns(open_dump([str(f) for f in files],
                                         columns=("z", *WALL_FX_COLUMNS)), first_step=first)
    if cache is not None:
        with atomic_path(cache, suffix=".npz") as tmp:
            np.savez(tmp, key=np.array(key), columns=np.array(list(table)),
                     **{f"col_{n}": np.asarray(table[n]) for n in table})
    return table


def analyze_run(
    dump_paths: list[str],
    out_dir: str | os.PathLike[str],
    params: RunParameters,
    settings: AnalysisSettings | None = None,
    *,
    extraction: dict[str, Any] | None = None,
    progress: Callable[..., None] | None = None,
    threads: int | None = None,
) -> AnalysisResult:
    """Extract (or resume) the events of one run and write its observables.

    Parameters
    ----------
    dump_paths : list of str
        The run's trajectory dump files.
    out_dir : path-like
        Output folder (created): ``events/``, ``observables.nc``, ``summary.json``.
    params : RunParameters
        dt and geometry (see :func:`collisio.workflows.parameters.resolve_run_parameters`).
    settings : AnalysisSettings, optional
        Window and binning; default the paper's.
    extraction : dict, optional
        Options of the event extraction (:func:`collisio.workflows.extraction.run`:
        ``sample_every``, ``correction``, ``rebuild``, ...).  Changing them
        after the first run needs ``rebuild=True``.
    progress : callable, optional
        ``progress(frames_done, frames_total)``, called by the extraction.
    threads : int, optional
        Threads that parse the dumps during the extraction (default: the cores
        this process may use); the results do not depend on it.

    Returns
    -------
    AnalysisResult
        The dataset, the summary (the ``--json`` object, with Python warnings
        raised during the run appended to ``"warnings"``) and timings (s).
    """
    settings = AnalysisSettings() if settings is None else settings
    extraction = dict(extraction or {})
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    inputs = input_fingerprint(dump_paths)  # before the extraction: what it reads
    store_record = _store_record(dump_paths, params, extraction, inputs)
    previous = _read_summary(out)
    walls = input_fingerprint([str(f) for f in _wall_files(params.sidecar)])
    t0 = time.perf_counter()
    if (not extraction.get("rebuild") and (out / STORE_DIR).is_dir()
            and (out / DATASET_NAME).is_file()
            and previous.get("store", {}).get("record") == store_record
            and previous.get("record") == json.loads(json.dumps(
                _record(dump_paths, params, settings, inputs)))
            and previous.get("walls") == walls):
        # Same inputs (and wall dumps), parameters, extraction, settings and projection
        # code as the outputs on disk: they are up to date, nothing is recomputed.
        summ = previous["summary"]
        n_stored = int(previous["store"].get("n_frames", 0))
        return AnalysisResult(out, None, summ, 0.0, time.perf_counter() - t0,
                              list(summ.get("warnings", [])), 0, n_stored)
    from collisio.observables import Window, analyze_plain, summary
    from collisio.store import EventStore

    if (not extraction.get("rebuild") and (out / STORE_DIR).is_dir()
            and previous.get("store", {}).get("record") == store_record):
        # The dumps are unchanged (same size and mtime) since this store was brought up
        # to date with the same parameters: nothing to extract, replay the events only.
        extract_warnings = list(previous["store"].get("warnings", []))
        extracted = {"frames": 0, "skipped": int(previous["store"].get("n_frames", 0))}
    else:
        # An extraction is about to change the store: until it and the observables are
        # complete, no summary may vouch for the store (nor mark the run as done).
        (out / SUMMARY_NAME).unlink(missing_ok=True)
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            extracted = _extract(dump_paths, out / STORE_DIR, params, extraction, progress,
                                 threads)
        extract_warnings = _texts(record)
    t1 = time.perf_counter()
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        store = EventStore.open(out / STORE_DIR)
        try:
            from collisio.observables.window import parse_window_box

            box = (None if settings.window_box is None
                   else parse_window_box(settings.window_box, settings.window_rule))
            window = Window(width=settings.window_width, height=settings.window_height,
                            offset_x=settings.window_offset_x, offset_z=settings.window_offset_z,
                            rule=settings.window_rule, box=box)  # type: ignore[arg-type]
            ds = analyze_plain(store, window=window, vc_band=settings.vc_band,
                         wall_forces=_wall_forces(params.sidecar, out / WALLS_NAME),
                         tables_cache=out / TABLES_CACHE_NAME,
                         include_flagged=settings.include_flagged,
                         lag_edges=settings.lag_edges(), duration_edges=settings.lag_edges(),
                         u_edges=settings.u_edges(), **params.overrides())
        finally:
            store.close()
    analyze_warnings = _texts(record)
    t2 = time.perf_counter()
    caught = list(dict.fromkeys([*extract_warnings, *analyze_warnings]))
    summ = summary(ds)
    summ["warnings"] = list(dict.fromkeys([*params.notes, *summ.get("warnings", []),
                                           *caught]))
    # PlainDataset: the file xarray would write, without importing xarray
    write_netcdf(ds, out / DATASET_NAME)
    n_frames = int(extracted.get("frames", 0)) + int(extracted.get("skipped", 0))
    write_text(out / SUMMARY_NAME, summary_text(
        {"summary": summ, "parameters": params.provenance,
         "record": _record(dump_paths, params, settings, inputs),
         "store": {"record": store_record, "warnings": extract_warnings, "n_frames": n_frames,
                   "dump_diameter": (params.diameter if params.sources.get("diameter")
                                     == "dump radius" else None)},
         "walls": walls, "timings_s": {"extract": t1 - t0, "analyze": t2 - t1}}) + "\n")
    return AnalysisResult(out, ds, summ, t1 - t0, t2 - t1, caught,
                          int(extracted.get("frames", 0)), int(extracted.get("skipped", 0)))
