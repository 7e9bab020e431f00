"""``extract``: stream frames into an event store, resuming from its checkpoint."""

from __future__ import annotations

import itertools
import os
import queue
import threading
import warnings
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from collisio.errors import ParameterError, StoreError
from collisio.events.clogs import CLOG_ENERGY
from collisio.events.extractor import EventExtractor, ExtractorConfig
from collisio.events.guards import DataQualityWarning, check_dump_interval
from collisio.events.precision import (
    DEFAULT_WIDTH,
    FULL_PRECISION_DIGITS,
    coordinate_quantum,
    resolve_correction,
)

__all__ = ["DEFAULT_SEGMENT_FRAMES", "extract"]

#: Frames per committed segment (also the resume granularity after a crash).
DEFAULT_SEGMENT_FRAMES = 500


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("collisio")
    except Exception:  # pragma: no cover - not installed
        return "unknown"


def extract(
    frames: Iterable[Any],
    store: Any,
    *,
    dt: float | None = None,
    geometry: dict[str, Any] | None = None,
    material: dict[str, Any] | None = None,
    sidecar: dict[str, Any] | None = None,
    correction: str = "auto",
    precision: int | None = None,
    width: float = DEFAULT_WIDTH,
    sample_every: int = 100,
    dump_interval: int | None = None,
    radius: float | None = None,
    clog_energy: float = CLOG_ENERGY,
    segment_frames: int = DEFAULT_SEGMENT_FRAMES,
    inputs: list[dict[str, Any]] | None = None,
    progress: Callable[[int, int | None], None] | None = None,
    prefetch: int | None = None,
) -> dict[str, Any]:
    """Extract the event tables of a frame stream into a store.

    Parameters
    ----------
    frames : iterable of Frame
        Frames in increasing step order (a
        :class:`~collisio.readers.DumpTrajectory` or any iterable).  When the
        store already holds frames, frames up to its last step are skipped
        (by index when ``frames`` has ``.steps`` and slicing).
    store : EventStore or path-like
        A store opened with ``mode="a"``, or its folder (opened and closed here).
    dt : float, optional
        Time step, s (default: the sidecar's ``dt``).
    geometry : dict, optional
        Sidecar-style geometry (``base_z`` for exits, ``outlet_width`` ...);
        default: the sidecar's.
    material : dict, optional
        Sidecar-style material (``diameter``, ``density``, ``youngs_modulus``,
        ``poisson_ratio``); default: the sidecar's.
    sidecar : dict, optional
        A loaded ``run.json`` (:func:`collisio.sidecar.load_sidecar`).
    correction : {"auto", "hysteresis", "none"}
        Precision correction; ``"auto"`` applies the hysteresis when the
        positions have fewer than 10 significant digits.
    precision : int, optional
        Significant digits of the positions (default: from the frames).
    width : float
        Hysteresis half-width in rounding bounds (>= 1).
    sample_every : int
        Store all particle states every this many frames (0: never).
    dump_interval : int, optional
        Steps between frames (default: sidecar, then ``frames.step_interval``,
        then the first step difference).
    radius : float, optional
        Radius for dumps without radius/diameter, m (default: material diameter / 2).
    clog_energy : float
        Clog threshold on the kinetic energy of the dumped particles, J.
    segment_frames : int
        Frames per committed segment.
    inputs : list of dict, optional
        Input files (``path``, ``size``) recorded in the attrs.
    progress : callable, optional
        Called as ``progress(frames_done, frames_total_or_None)`` after each frame.
    prefetch : int, optional
        Frames read ahead in a worker thread (0: read in the calling thread).
        The default (None) reads 4 frames ahead when this process may use more
        than one core: on the 10k x 200 benchmark dump it cuts the whole
        extraction from 1.15 s to 0.91 s on two free cores
        (``benchmarks/bench_extract.py --prefetch 4``).  Results are identical
        either way.

    Returns
    -------
    dict
        ``{"frames": processed now, "skipped": already in the store,
        "attrs": store attrs}``.

    Warns
    -----
    DataQualityWarning
        Coarse frame spacing against t_c; positions printed with too few
        digits ("precision").
    """
    from collisio.store import EventStore

    if segment_frames < 1:
        raise ParameterError(f"segment_frames must be >= 1, got {segment_frames}")
    own = not isinstance(store, EventStore)
    st = EventStore.open(store, "a") if own else store
    try:
        return _extract(frames, st, dt=dt, geometry=geometry, material=material,
                        sidecar=sidecar, correction=correction, precision=precision,
                        width=width, sample_every=sample_every, dump_interval=dump_interval,
                        radius=radius, clog_energy=clog_energy, segment_frames=segment_frames,
                        inputs=inputs, progress=progress, prefetch=prefetch)
    finally:
        if own:
            st.close()


def _extract(frames, st, *, dt, geometry, material, sidecar, correction, precision, width,
             sample_every, dump_interval, radius, clog_energy, segment_frames, inputs,
             progress, prefetch) -> dict[str, Any]:
    sc = sidecar or {}
    dt = dt if dt is not None else sc.get("dt")
    if dt is None:
        raise ParameterError("the time step is unknown: pass dt= (or --dt), or a sidecar")
    geometry = dict(geometry if geometry is not None else sc.get("geometry") or {})
    material = dict(material if material is not None else sc.get("material") or {})
    for key, want in (("vertical_axis", "z"), ("horizontal_axis", "x")):
        if geometry.get(key, want) != want:
            raise ParameterError(
                f"geometry.{key} is {geometry[key]!r}: the event engine assumes the bundled "
                f"silo's axes (x across, y depth, z vertical, gravity along -z); rotate the "
                "dump or the sidecar geometry to that frame")
    if radius is None and material.get("diameter") is not None:
        radius = float(material["diameter"]) / 2
    state = st.checkpoint()
    last_step = None if state is None else int(state["last_step"])

    # Skip what the store already holds.
    skipped = 0
    if last_step is not None and hasattr(frames, "steps") and hasattr(frames, "__getitem__"):
        steps = np.asarray(frames.steps)
        skipped = int(np.searchsorted(steps, last_step, side="right"))
        it: Iterable[Any] = frames[skipped:] if skipped else frames
    else:
        it = frames
    it = iter(it)
    if last_step is not None:
        first_new = None
        for f in it:
            if int(f.step) > last_step:
                first_new = f
                break
            skipped += 1
        head = [first_new] if first_new is not None else []
    else:
        head = list(itertools.islice(it, 2))

    if dump_interval is None:
        dump_interval = (sc.get("dumps", {}).get("trajectory", {}) or {}).get("interval")
    if dump_interval is None and state is None:
        dump_interval = getattr(frames, "step_interval", None)
        if dump_interval is None and len(head) == 2 and head[1].step > head[0].step:
            dump_interval = int(head[1].step) - int(head[0].step)
    if dump_interval is None and state is not None:
        dump_interval = (st.attrs.get("config") or {}).get("dump_interval")
    if dump_interval is None:
        dump_interval = 1
    dump_interval = int(dump_interval)

    if precision is None:
        precision = getattr(frames, "precision", None)
    if precision is None and head:
        precision = head[0].precision
    if precision is None and state is not None:
        precision = (st.attrs.get("config") or {}).get("precision")
    method = resolve_correction(correction, precision)

    config = ExtractorConfig(
        dt=float(dt), dump_interval=dump_interval,
        base_z=None if geometry.get("base_z") is None else float(geometry["base_z"]),
        correction=method, precision=None if precision is None else int(precision),
        width=float(width), sample_every=int(sample_every),
        radius=None if radius is None else float(radius),
        density=None if material.get("density") is None else float(material["density"]),
        clog_energy=float(clog_energy),
        n_particles=None if sc.get("n_particles") is None else int(sc["n_particles"]),
        sidecar_clogs=list(sc.get("clogs") or []),
        outlet_center_x=_optional_float(geometry.get("outlet_center_x")),
        outlet_width=_optional_float(geometry.get("outlet_width")))

    guard = check_dump_interval(dump_interval, float(dt), material)
    if precision is not None and precision < FULL_PRECISION_DIGITS:
        ref = float(coordinate_quantum(np.array([0.025]), precision)[0])
        if method == "hysteresis":
            what = (f"applying the hysteresis correction (width {width:g} rounding bounds; "
                    "pass correction='none' to count raw flips)")
        else:
            what = "no correction applied: collision counts are inflated by flips"
        warnings.warn(
            f"positions are printed with {precision} significant digits (precision about "
            f"{ref:.0e} m at 0.025 m, the size of a fresh contact's overlap): rounding flips "
            f"near-touching pairs on and off; {what}. Dump with `dump_modify format` %.12g "
            "for exact counts", DataQualityWarning, stacklevel=3)

    attrs = {
        "config": config.to_dict(),
        "dt": float(dt), "dump_interval": dump_interval, "precision": config.precision,
        "correction": method, "correction_width": float(width), "sample_every": int(sample_every),
        "geometry": geometry, "material": material, "segment_frames": int(segment_frames),
        "guards": guard, "collisio_version": _version(),
        "inputs": list(inputs or []),
    }
    if state is not None and (st.attrs.get("segment_frames") != int(segment_frames)):
        raise StoreError(f"{st.path}: store was built with segment_frames="
                         f"{st.attrs.get('segment_frames')}; resume with the same value")
    st.set_attrs(attrs)

    ex = (EventExtractor(config) if state is None
          else EventExtractor.from_state(config, state))
    total = len(frames) - skipped if hasattr(frames, "__len__") else None
    n_before = ex.n_frames
    if prefetch is None:
        prefetch = 4 if len(os.sched_getaffinity(0)) > 1 else 0
    ahead = _prefetched(it, prefetch) if prefetch > 0 else it
    try:
        _loop(itertools.chain(head, ahead), ex, st, segment_frames, progress, total)
    finally:
        close = getattr(ahead, "close", None)
        if close is not None:
            close()
    return {"frames": ex.n_frames - n_before, "skipped": skipped, "attrs": st.attrs}


def _optional_float(value: Any) -> float | None:
    return None if value is None else float(value)


def _loop(stream, ex, st, segment_frames, progress, total) -> None:
    done = 0
    seg_first: int | None = None
    for frame in stream:
        if seg_first is None:
            seg_first = int(frame.step)
        ex.process(frame)
        done += 1
        if ex.n_frames % segment_frames == 0:
            n = ex.buffered_frames
            st.commit(ex.flush(), ex.state(), first_step=seg_first, last_step=ex.last_step,
                      n_frames=n)
            seg_first = None
        if progress is not None:
            progress(done, total)
    if ex.buffered_frames:
        n = ex.buffered_frames
        st.commit(ex.flush(), ex.state(), first_step=seg_first, last_step=ex.last_step,
                  n_frames=n)


def _prefetched(iterable: Iterable[Any], depth: int):
    """Iterate ``iterable`` in a worker thread, ``depth`` items ahead of the consumer.

    The readers' parse kernel and the event kernels release the GIL, so parsing
    frame t+1 overlaps the events of frame t.  Exceptions of the worker are
    re-raised here; closing the generator stops and joins the worker.
    """
    q: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    done = object()

    def work() -> None:
        try:
            for item in iterable:
                while not stop.is_set():
                    try:
                        q.put((True, item), timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop.is_set():
                    return
            q.put((True, done))
        except BaseException as exc:  # forwarded to the consumer
            q.put((False, exc))

    th = threading.Thread(target=work, name="collisio-prefetch", daemon=True)
    th.start()
    try:
        while True:
            ok, item = q.get()
            if not ok:
                raise item
            if item is done:
                return
            yield item
    finally:
        stop.set()
        while th.is_alive():
            try:
                q.get_nowait()
            except queue.Empty:
                th.join(timeout=0.05)


def file_inputs(paths: Iterable[str | os.PathLike[str]]) -> list[dict[str, Any]]:
    """``[{"path": absolute path, "size": bytes}]`` of the input files."""
    out = []
    for p in paths:
        ap = os.path.abspath(os.fspath(p))
        try:
            size = os.path.getsize(ap)
        except OSError:
            size = None
        out.append({"path": ap, "size": size})
    return out
