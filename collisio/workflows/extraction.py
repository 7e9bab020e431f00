"""Frames -> event store, resumable: :func:`extract` (a frame stream) and :func:`run` (dump files).

:func:`extract` streams frames through an
:class:`~collisio.events.EventExtractor` and commits its tables segment by
segment into an :class:`~collisio.store.EventStore`, resuming from the store's
checkpoint.  :func:`run` opens the dump files and the sidecar, checks them
against the store's recorded inputs (:func:`fingerprint`) and calls it.

Inputs are checked against the store: the store remembers its input files
(absolute path, size, and a SHA-256 of their first 64 KiB).  Running again is
allowed when the same files grew (and optionally new files were appended to
the series); anything else (another file, a shrunk or rewritten file, other
parameters) raises :class:`~collisio.errors.StoreError` unless
``rebuild=True``, which deletes the store's segments and starts from scratch.
:func:`stat_fingerprint` is the cheap form (size and mtime) that
:mod:`collisio.workflows.run` uses to see that nothing changed at all.
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import os
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from collisio import __version__
from collisio.errors import ParameterError, StoreError
from collisio.events.clogs import CLOG_ENERGY
from collisio.events.guards import DataQualityWarning, check_dump_interval
from collisio.events.precision import (
    DEFAULT_WIDTH,
    FULL_PRECISION_DIGITS,
    coordinate_quantum,
    resolve_correction,
)
from collisio.workflows.pipeline import (
    available_cores,
    prefetched,
    small_frames,
    threads_for,
)

__all__ = ["DEFAULT_SEGMENT_BYTES", "DEFAULT_SEGMENT_GRAINS", "HEAD_BYTES", "extract",
           "fingerprint", "resolved_paths", "run", "stat_fingerprint"]

#: Grain-frames (the grains of a segment's frames, summed) that close a segment by default:
#: 500 frames of 10,000 grains, 83,000 frames of 60.  A segment is the resume granularity
#: after a crash, so it is sized by the work in it, not by its frames: each commit costs
#: ~35 ms (a netCDF file), and each segment a file to open in the projection.
DEFAULT_SEGMENT_GRAINS = 5_000_000
#: Bytes of buffered event rows that also close a segment (memory flat in frames).
DEFAULT_SEGMENT_BYTES = 32 * 2**20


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
    segment_frames: int | None = None,
    segment_grains: int | None = None,
    inputs: list[dict[str, Any]] | None = None,
    progress: Callable[[int, int | None], None] | None = None,
    prefetch: int | None = None,
    segment_bytes: int = DEFAULT_SEGMENT_BYTES,
    background_commits: bool | None = None,
    blocks: bool | None = None,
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
    correction : {"auto", "kinematic", "hysteresis", "none"}
        Precision correction; ``"auto"`` applies the kinematic correction
        (positions narrowed by the dumped motion, then the hysteresis on the
        bound left; :mod:`collisio.events.precision`) when the positions have
        fewer than 10 significant digits.
    precision : int, optional
        Significant digits of the positions (default: from the frames).
    width : float
        Hysteresis half-width in rounding bounds (>= 1).
    sample_every : int
        Store all particle states every this many frames (0: never).
    dump_interval : int, optional
        Steps between frames (default: sidecar, then ``frames.step_interval``,
        then the first step difference).  A trajectory's ``step_interval`` (the
        most common step difference) is not asked for before the pass, which
        would read the whole input once more: the pass starts with the first
        step difference and, when the most common one of the steps it saw
        differs, the store is rebuilt with that (a second pass, never for a
        regular dump); so is a store resumed with another interval than the
        trajectory's (a first pass cut short, or made on fewer frames).
    radius : float, optional
        Radius for dumps without radius/diameter, m (default: material diameter / 2).
    clog_energy : float
        Clog threshold on the kinetic energy of the dumped particles, J.
    segment_frames : int, optional
        Commit a segment every this many frames (at multiples of the store's
        frame count).  By default (neither this nor `segment_grains` given) a
        segment is committed once its frames hold :data:`DEFAULT_SEGMENT_GRAINS`
        grains in all; a resumed store keeps the rule it was made with (stores
        made before collisio had ``segment_grains`` resume every 500 frames).
    segment_grains : int, optional
        Commit a segment once its frames hold this many grains in all (the
        sum of their atom counts).  The tables are the same however the
        segments are cut; only the files of the store differ.
    segment_bytes : int
        A segment is also committed once its buffered event rows reach this
        many bytes, so that the memory of the extraction does not grow with
        the frames per segment (the tables are the same however they are cut).
    inputs : list of dict, optional
        Input files (``path``, ``size``) recorded in the attrs.
    progress : callable, optional
        Called as ``progress(frames_done, frames_total_or_None)`` after each frame
        (with `blocks`, after each piece of a block: at most every
        :data:`BLOCK_CHECK_FRAMES` frames).
    prefetch : int, optional
        Frames read ahead in a worker thread (0: read in the calling thread).
        The default (None) reads 4 frames ahead when this process may use more
        than one core: on the 10k x 200 benchmark dump it cuts the whole
        extraction from 1.15 s to 0.91 s on two free cores
        (``benchmarks/bench_extract.py --prefetch 4``).  Results are identical
        either way.
    background_commits : bool, optional
        Assemble and write each segment in a thread while the events of the
        next one are computed (:class:`collisio.workflows.pipeline.BackgroundCommits`);
        default: when this process may use more than one core.  The store is
        the same either way, segment by segment.
    blocks : bool, optional
        Read and process the frames of a trajectory in blocks
        (:meth:`collisio.readers.DumpTrajectory.iter_blocks`,
        :meth:`collisio.events.EventExtractor.process_block`; other iterables
        go frame by frame): the Python cost is then paid per block, not per
        frame.  Default: for a trajectory whose first frame has fewer than
        :data:`~collisio.workflows.pipeline.THREADED_MIN_GRAINS` grains, read
        in one thread (its ``threads`` 1, no `prefetch`).  The events are the
        same either way; the byte rule of the segments (`segment_bytes`) is
        then checked every :data:`BLOCK_CHECK_FRAMES` frames of a segment
        instead of every frame.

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

    for name, value in (("segment_frames", segment_frames), ("segment_grains", segment_grains)):
        if value is not None and int(value) < 1:
            raise ParameterError(f"{name} must be >= 1, got {value}")
    if segment_bytes < 1:
        raise ParameterError(f"segment_bytes must be >= 1, got {segment_bytes}")
    own = not isinstance(store, EventStore)
    st = EventStore.open(store, "a") if own else store
    opts = dict(dt=dt, geometry=geometry, material=material, sidecar=sidecar,
                correction=correction, precision=precision, width=width,
                sample_every=sample_every, radius=radius, clog_energy=clog_energy,
                segment_frames=segment_frames, segment_grains=segment_grains, inputs=inputs,
                progress=progress,
                prefetch=prefetch, segment_bytes=int(segment_bytes),
                background_commits=background_commits, blocks=blocks)
    try:
        # the warnings of a pass that may be redone with another interval wait for its end
        caught: list[warnings.WarningMessage] | None = None
        res: Any = None
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                res = _extract(frames, st, dump_interval=dump_interval, **opts)
        finally:
            if not isinstance(res, _Redo):  # also when it raised
                for w in caught or ():
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno,
                                           source=w.source)
        if not isinstance(res, _Redo):
            return res
        st.clear()  # gaps were flagged against the first step difference, not the mode
        return _extract(frames, st, dump_interval=res.interval, **opts)
    finally:
        if own:
            st.close()


def _extract(frames, st, *, dt, geometry, material, sidecar, correction, precision, width,
             sample_every, dump_interval, radius, clog_energy, segment_frames,
             segment_grains, inputs, progress, prefetch, segment_bytes,
             background_commits, blocks) -> dict[str, Any]:
    from collisio.events.extractor import EventExtractor, ExtractorConfig  # numba: on use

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

    if blocks is None:  # the one-thread pass of small frames (workflows.pipeline)
        blocks = (small_frames(getattr(frames, "first_natoms", None))
                  and getattr(frames, "threads", 1) == 1 and not prefetch)
    blocks = bool(blocks) and hasattr(frames, "iter_blocks")

    # Skip what the store already holds.
    skipped = 0
    indexed = last_step is not None and hasattr(frames, "steps") and hasattr(frames, "__getitem__")
    if indexed:
        steps = np.asarray(frames.steps)
        skipped = int(np.searchsorted(steps, last_step, side="right"))
    if blocks:  # small frames: the whole pass in blocks (one compiled call a block)
        it: Iterator[Any] = _coalesced(frames.iter_blocks(skip=skipped), BLOCK_CHECK_FRAMES)
        skipped, head, it = _block_head(it, last_step, skipped)
    else:
        it = iter(frames[skipped:] if indexed and skipped else frames)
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
    # A trajectory's step_interval needs every step before the pass (a full read of the
    # input): start from the first difference and check it against the steps seen.
    check_interval = False
    if dump_interval is None and state is None:
        if hasattr(type(frames), "step_interval"):
            check_interval = True
        else:
            dump_interval = getattr(frames, "step_interval", None)
        if dump_interval is None and len(head) == 2 and head[1].step > head[0].step:
            dump_interval = int(head[1].step) - int(head[0].step)
    if dump_interval is None and state is not None:
        dump_interval = (st.attrs.get("config") or {}).get("dump_interval")
        # The stored interval may be the first step difference of a pass that was cut
        # short (interrupted, or the dump had fewer frames then); resuming needs the
        # trajectory's steps anyway (the skip above), so its most common difference is
        # known: when it is another, start again with it, as a pass from scratch would.
        mode = frames.step_interval if hasattr(type(frames), "step_interval") else None
        if mode is not None and dump_interval is not None and int(mode) != int(dump_interval):
            return _Redo(int(mode))
    if dump_interval is None:
        dump_interval = 1
    dump_interval = int(dump_interval)

    if precision is None and state is None and head and hasattr(type(frames), "precision"):
        precision = head[0].precision  # the trajectory's: its first frame's (parsed already)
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
        if method in ("hysteresis", "kinematic"):
            what = (f"applying the {method} correction (width {width:g} rounding bounds; "
                    "pass correction='none' to count raw flips)")
        else:
            what = "no correction applied: collision counts are inflated by flips"
        warnings.warn(
            f"positions are printed with {precision} significant digits (precision about "
            f"{ref:.0e} m at 0.025 m, the size of a fresh contact's overlap): rounding flips "
            f"near-touching pairs on and off; {what}. Dump with `dump_modify format` %.12g "
            "for exact counts", DataQualityWarning, stacklevel=3)
        scaled = _scaled_axes(getattr(frames, "columns", None) or ())
        if scaled and method != "none":
            warnings.warn(
                f"positions are printed as scaled coordinates ({', '.join(scaled)}) with "
                f"{precision} significant digits: the {method} correction bounds the rounding "
                "of absolute coordinates, which for scaled ones is up to a box length times "
                "larger, so near-touching pairs may still flip and collision counts may be "
                "inflated. Dump x y z, or scaled coordinates at %.15g",
                DataQualityWarning, stacklevel=3)

    attrs = {
        "config": config.to_dict(),
        "dt": float(dt), "dump_interval": dump_interval, "precision": config.precision,
        "correction": method, "correction_width": float(width), "sample_every": int(sample_every),
        "geometry": geometry, "material": material,
        **_segment_rule(st.attrs if state is not None else None, segment_frames,
                        segment_grains, st.path),
        "guards": guard, "collisio_version": __version__,
        "inputs": list(inputs or []),
    }
    st.set_attrs(attrs)

    ex = (EventExtractor(config) if state is None
          else EventExtractor.from_state(config, state))
    # The frame count of a trajectory is known without a read of its own only once its
    # index is built (resuming asked for its steps); else the total is left unknown.
    known = state is not None or not hasattr(type(frames), "step_interval")
    total = len(frames) - skipped if known and hasattr(frames, "__len__") else None
    n_before = ex.n_frames
    cores = available_cores()
    if prefetch is None:
        prefetch = 4 if cores > 1 and not blocks else 0
    if background_commits is None:
        background_commits = cores > 1
    ahead = prefetched(it, prefetch) if prefetch > 0 else it
    steps: list[int] | None = [] if check_interval else None
    try:  # (the blocks hold the head frames: read once, processed with the others)
        _loop(ahead if blocks else itertools.chain(head, ahead), ex, st,
              attrs["segment_frames"], attrs["segment_grains"], segment_bytes, progress,
              total, steps, bool(background_commits), BLOCK_CHECK_FRAMES if blocks else 1)
    finally:
        close = getattr(ahead, "close", None)
        if close is not None:
            close()
    if steps is not None:
        mode = _most_common_difference(steps)
        if mode is not None and mode != dump_interval:
            # the most common difference always changes a flag (of the first difference or
            # of the mode): the caller starts again with it (only for such irregular dumps)
            return _Redo(mode)
    return {"frames": ex.n_frames - n_before, "skipped": skipped, "attrs": st.attrs}


def _scaled_axes(names: Any) -> list[str]:
    """The scaled position columns (``xs``/``xsu``, ...) of dump columns `names` that
    give an axis's positions (no ``x``/``xu`` column for that axis)."""
    names = set(names)
    return [next(a + s for s in ("s", "su") if a + s in names) for a in "xyz"
            if a not in names and a + "u" not in names
            and (a + "s" in names or a + "su" in names)]


def _optional_float(value: Any) -> float | None:
    return None if value is None else float(value)


@dataclass(frozen=True)
class _Redo:
    """The pass flagged gaps against another interval than the trajectory's (steps)."""

    interval: int


def _most_common_difference(steps: list[int]) -> int | None:
    """The most common step difference (the smallest of equally common ones), as
    :attr:`collisio.readers.DumpTrajectory.step_interval` defines it; None for < 2 steps."""
    d = np.diff(np.asarray(steps, dtype=np.int64))
    if d.size == 0:
        return None
    vals, counts = np.unique(d, return_counts=True)
    return int(vals[np.argmax(counts)])


def _segment_rule(stored: dict[str, Any] | None, frames: int | None, grains: int | None,
                  where: object) -> dict[str, int | None]:
    """The store attrs ``segment_frames`` and ``segment_grains`` of an extraction.

    A new store takes the values given (by default a rule on grains only); a
    resumed one keeps its own when none is given (stores made before
    ``segment_grains`` existed cut every ``segment_frames`` = 500 frames), and
    refuses other values.
    """
    given = frames is not None or grains is not None
    if stored is not None and not given:
        return {"segment_frames": stored.get("segment_frames"),
                "segment_grains": stored.get("segment_grains")}
    rule = {"segment_frames": None if frames is None else int(frames),
            "segment_grains": (None if grains is None else int(grains)) if given
            else DEFAULT_SEGMENT_GRAINS}
    if stored is not None:
        old = {k: stored.get(k) for k in rule}
        if old != rule:
            raise StoreError(f"{where}: store was built with {old}, asked for {rule}; resume "
                             "with the same values (or leave them out)")
    return rule


#: Frames of a segment between two checks of its buffered event bytes when the frames
#: come in blocks (small frames): the checks fall every this many frames from the
#: segment's first, wherever the reader's blocks begin, so that a pass resumed in blocks
#: cuts its segments where an uninterrupted pass in blocks does.
BLOCK_CHECK_FRAMES = 256


def _loop(stream, ex, st, segment_frames, segment_grains, segment_bytes, progress, total,
          steps, background: bool, byte_check_every: int = 1) -> None:
    """Feed the frames to the extractor, committing a segment every `segment_frames`
    frames, once its frames hold `segment_grains` grains, or at `segment_bytes` bytes
    of events (in a thread when `background`).

    `stream` yields frames, or :class:`~collisio.readers.FrameBlock` objects (given
    to :meth:`~collisio.events.EventExtractor.process_block` in pieces cut where a
    segment may end).  The frame and grain rules cut after the same frames either
    way; the byte rule is checked every `byte_check_every` frames of a segment
    (:data:`BLOCK_CHECK_FRAMES` for a stream of blocks: a check falls between pieces).
    """
    from collisio.readers import FrameBlock
    from collisio.workflows.pipeline import BackgroundCommits

    commits = BackgroundCommits(st.commit, ex.assemble) if background else None

    def commit(first: int) -> None:
        n = ex.buffered_frames
        if commits is None:
            st.commit(ex.flush(), ex.state(), first_step=first, last_step=ex.last_step,
                      n_frames=n)
        else:
            commits.submit(ex.take(), ex.state(), first_step=first, last_step=ex.last_step,
                           n_frames=n)

    done = 0
    seg_first: int | None = None
    seg_grains = 0
    seg_frames = 0  # frames of the segment so far (the block path's byte checks)

    def after(n: int, grains: int, first: int, check_bytes: bool) -> None:
        """Count `n` frames of `grains` grains just processed; commit at a segment's end."""
        nonlocal done, seg_first, seg_grains, seg_frames
        if seg_first is None:
            seg_first = first
        done += n
        seg_grains += grains
        seg_frames += n
        if ((segment_frames is not None and ex.n_frames % segment_frames == 0)
                or (segment_grains is not None and seg_grains >= segment_grains)
                or (check_bytes and ex.buffered_bytes >= segment_bytes)):
            commit(seg_first)
            seg_first = None
            seg_grains = seg_frames = 0
        if progress is not None:
            progress(done, total)

    try:
        for item in stream:
            if not isinstance(item, FrameBlock):
                ex.process(item)
                if steps is not None:
                    steps.append(ex.last_step)
                after(1, int(item.natoms), int(item.step),
                      (seg_frames + 1) % byte_check_every == 0)
                continue
            k = 0
            while k < item.n_frames:
                n = _piece_frames(item, k, ex.n_frames, seg_grains, seg_frames,
                                  segment_frames, segment_grains, byte_check_every)
                piece = item.sub(k, k + n) if n < item.n_frames else item
                ex.process_block(piece)
                if steps is not None:
                    steps.extend(piece.steps.tolist())
                k += n
                after(n, int(piece.offsets[-1]), int(piece.steps[0]),
                      (seg_frames + n) % byte_check_every == 0)
        if ex.buffered_frames:
            commit(seg_first)
    except BaseException:
        if commits is not None:
            with contextlib.suppress(Exception):  # the first error is the one to tell
                commits.close()
        raise
    if commits is not None:
        commits.close()  # every segment is in the store (or its error is raised)


def _block_head(blocks: Iterator[Any], last_step: int | None, skipped: int
                ) -> tuple[int, list[Any], Iterator[Any]]:
    """The head of a pass in blocks: ``(skipped, head, blocks)``.

    Frames up to the store's `last_step` (when resuming) are left out (and counted in
    `skipped`), as the frame-by-frame pass skips them; `head` is the first frame left
    (resuming) or the first two (a new store), for the parameters taken from the
    frames; the blocks returned still hold them (each frame is read once).
    """
    want = 1 if last_step is not None else 2
    held: list[Any] = []
    head: list[Any] = []
    for block in blocks:
        if last_step is not None and not held:
            after = np.flatnonzero(block.steps > last_step)
            if not after.size:
                skipped += block.n_frames
                continue
            k = int(after[0])
            skipped += k
            block = block.sub(k, block.n_frames) if k else block
        held.append(block)
        head.extend(block.frame(i) for i in range(min(block.n_frames, want - len(head))))
        if len(head) >= want:
            break
    return skipped, head, itertools.chain(held, blocks)


def _coalesced(items: Iterable[Any], frames: int):
    """The frames and blocks of `items` as blocks of at least `frames` frames where
    they can be joined (:meth:`~collisio.readers.FrameBlock.concat`: a series of
    one-frame files becomes blocks of many), else as they come."""
    from collisio.readers import FrameBlock

    held: list[Any] = []
    count = 0
    it = iter(items)
    while True:
        try:
            item = next(it)
        except StopIteration:
            break
        except Exception:  # a damaged frame: the frames before it first, as frame by frame
            if held:
                yield FrameBlock.concat(held)
            raise
        block = item if isinstance(item, FrameBlock) else FrameBlock.from_frames([item])
        if held and not held[0].joins(block):
            yield FrameBlock.concat(held)
            held, count = [], 0
        held.append(block)
        count += block.n_frames
        if count >= frames:
            yield FrameBlock.concat(held)
            held, count = [], 0
    if held:
        yield FrameBlock.concat(held)


def _piece_frames(block, k: int, n_frames: int, seg_grains: int, seg_frames: int,
                  segment_frames: int | None, segment_grains: int | None, every: int) -> int:
    """Frames of `block` from its frame `k` up to the next place a segment may end: the
    frame rule, the grain rule or a byte check (every `every` frames of the segment),
    whichever comes first; at least 1."""
    n = min(block.n_frames - k, every - seg_frames % every)
    if segment_frames is not None:
        n = min(n, segment_frames - n_frames % segment_frames)
    if segment_grains is not None:
        left = segment_grains - seg_grains  # > 0: a segment at the rule was committed
        grains = np.cumsum(block.natoms[k:k + n])
        n = min(n, int(np.searchsorted(grains, left, side="left")) + 1)
    return max(1, n)


#: Bytes hashed at the head of each input file.
HEAD_BYTES = 65536


#: Paths in one folder from which its symbolic links are found by one ``os.scandir``
#: (the entries' types) rather than an ``lstat`` each.
SCAN_FROM = 32


def _links_among(folder: str, names: set[str]) -> set[str] | None:
    """Which of `names` are symbolic links in `folder`, from one ``os.scandir``; None
    (``lstat`` each) when the folder cannot be listed or holds many more entries."""
    limit = 16 * len(names) + 1024
    links = set()
    try:
        with os.scandir(folder) as entries:
            for n, entry in enumerate(entries):
                if n > limit:
                    return None
                if entry.name in names and entry.is_symlink():
                    links.add(entry.name)
    except OSError:
        return None
    return links


def resolved_paths(paths: Sequence[str | os.PathLike[str]]) -> list[str]:
    """``str(Path(p).resolve())`` of each path, resolving each folder once.

    A file that is not a symbolic link resolves to its resolved folder and its
    name, so a run of 1500 one-frame files costs one ``lstat`` each instead of
    one per path component (0.2 s a call under load); from :data:`SCAN_FROM`
    files in one folder, its links are found by listing it once instead.
    """
    split: list[tuple[Any, str, str] | None] = []
    groups: dict[str, set[str]] = {}
    absolute: dict[str, str] = {}  # os.path.abspath of each folder as given, once
    for p in paths:
        s = os.fspath(p)
        if ".." in s and ".." in Path(s).parts:
            split.append(None)  # what a lexical join could get wrong
            continue
        head, name = os.path.split(s)
        if name in ("", "."):
            folder, name = os.path.split(os.path.abspath(s))
        else:  # abspath(head)/name is abspath(s): normalising never touches a plain name
            folder = absolute.get(head)
            if folder is None:
                folder = absolute[head] = os.path.abspath(head or os.curdir)
        split.append((p, folder, name))
        groups.setdefault(folder, set()).add(name)
    links = {f: _links_among(f, names) for f, names in groups.items() if len(names) >= SCAN_FROM}
    folders: dict[str, str] = {}
    out = []
    for p, item in zip(paths, split, strict=True):
        if item is None:
            out.append(str(Path(p).resolve()))
            continue
        _, folder, name = item
        known = links.get(folder)
        if (name in known) if known is not None else os.path.islink(os.path.join(folder, name)):
            out.append(str(Path(p).resolve()))
            continue
        real = folders.get(folder)
        if real is None:
            real = folders[folder] = str(Path(folder).resolve())
        out.append(os.path.join(real, name))
    return out


def _head_hash(path: str | os.PathLike[str], nbytes: int) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read(nbytes)).hexdigest()


def _head_sha256(record: dict[str, Any], nbytes: int) -> str:
    """SHA-256 of the first `nbytes` bytes of the file of a :func:`fingerprint` `record`:
    the record's own hash when it hashed as many (no open: a resumed series of
    one-frame files is opened once a file), else read from the file."""
    if record.get("head_bytes") == nbytes and "head_sha256" in record:
        return str(record["head_sha256"])
    return _head_hash(record["path"], nbytes)


def fingerprint(paths: Sequence[str | os.PathLike[str]]) -> list[dict[str, Any]]:
    """``[{"path", "size", "head_bytes", "head_sha256"}]`` of each input file.

    ``head_sha256`` hashes the first ``head_bytes = min(size, HEAD_BYTES)`` bytes.
    """
    out = []
    for p in resolved_paths(paths):
        # one open a file (its size from the open file): a series has a file a frame
        with open(p, "rb") as fh:  # a buffered read(n) reads on to n bytes or the end
            size = os.fstat(fh.fileno()).st_size
            nb = min(size, HEAD_BYTES)
            head = fh.read(nb)
        out.append({"path": p, "size": size, "head_bytes": nb,
                    "head_sha256": hashlib.sha256(head).hexdigest()})
    return out


def _fingerprint_of(paths: Sequence[str | os.PathLike[str]], traj: Any) -> list[dict[str, Any]]:
    """:func:`fingerprint` of `paths`, from the heads `traj` read as it opened them
    (``open_dump(fingerprint_bytes=HEAD_BYTES)``): the same records without a second
    open a file; :func:`fingerprint` itself when the trajectory's files are not these
    (a glob expanded)."""
    heads = getattr(traj, "heads", ())
    names = [os.fspath(p) for p in paths]
    if len(heads) != len(names) or any(h.path != n for h, n in zip(heads, names, strict=True)):
        return fingerprint(paths)
    return [{"path": p, "size": h.size, "head_bytes": h.head_bytes,
             "head_sha256": h.head_sha256}
            for p, h in zip(resolved_paths(paths), heads, strict=True)]


def _check_grown(store_path: Path, old: list[dict[str, Any]], new: list[dict[str, Any]]) -> None:
    if len(new) < len(old):
        raise StoreError(f"{store_path}: store was built from {len(old)} file(s), now given "
                         f"{len(new)}; pass the same files (or rebuild=True / --rebuild)")
    for o, n in zip(old, new, strict=False):
        if o["path"] != n["path"]:
            raise StoreError(f"{store_path}: store was built from {o['path']}, not "
                             f"{n['path']}; analyze into a new store (or rebuild=True)")
        if n["size"] < o["size"] or _head_sha256(n, o["head_bytes"]) != o["head_sha256"]:
            raise StoreError(f"{store_path}: {n['path']} changed since the store was built "
                             "(shrunk or rewritten, not appended to); rebuild=True / --rebuild")


def run(dump_paths: Sequence[str | os.PathLike[str]], store_dir: str | os.PathLike[str], *,
        sidecar: str | os.PathLike[str] | dict[str, Any] | None = None,
        rebuild: bool = False,
        progress: Callable[[int, int | None], None] | None = None,
        threads: int | None = None,
        **options: Any) -> dict[str, Any]:
    """Open the dumps, load the sidecar, and extract (or resume) into ``store_dir``.

    Parameters
    ----------
    dump_paths : sequence of path-like
        Trajectory dump files (one series, in order).
    store_dir : path-like
        Event store folder (created when missing).
    sidecar : path-like or dict, optional
        ``run.json`` (or its loaded dict); default: found beside the first dump.
    rebuild : bool
        Delete an existing store built from other inputs or parameters and start over.
    progress : callable, optional
        ``progress(frames_done, frames_total_or_None)``.
    threads : int, optional
        Threads that parse the dumps (:func:`collisio.readers.open_dump`), while
        the events are computed in the calling thread (default: the cores this
        process may use, :func:`collisio.workflows.pipeline.available_cores`, or
        1 when the first frame has fewer than
        :data:`~collisio.workflows.pipeline.THREADED_MIN_GRAINS` grains).  With
        1 the frames are parsed in one read-ahead thread, or, on one core or
        for such small frames (unless ``prefetch`` or ``background_commits``
        ask otherwise), the whole pass runs in the calling thread.  The events
        are the same for any number.
    **options
        Passed to :func:`extract` (``dt``, ``geometry``,
        ``material``, ``correction``, ``precision``, ``sample_every``, ...).

    Returns
    -------
    dict
        The summary of :func:`extract`.
    """
    from collisio.events.extractor import FRAME_COLUMNS
    from collisio.readers import open_dump
    from collisio.sidecar import find_sidecar, load_sidecar
    from collisio.store import EventStore

    paths = [Path(p) for p in dump_paths]
    if not paths:
        raise StoreError("no dump files given")
    if threads is not None and int(threads) < 1:
        raise ParameterError(f"threads must be >= 1, got {threads}")
    if isinstance(sidecar, dict):
        info = sidecar
    else:
        sp = sidecar if sidecar is not None else find_sidecar(paths)
        info = load_sidecar(sp) if sp is not None else None
    with EventStore.open(store_dir, "a") as st:
        # the fingerprint is read in the same open as each file's first header
        # the columns the events read: a wide dump's others are read past, not converted
        traj = open_dump([str(p) for p in paths], fingerprint_bytes=HEAD_BYTES,
                         columns=FRAME_COLUMNS)
        inputs = _fingerprint_of(paths, traj)
        if not st.is_empty:
            old = (st.attrs.get("inputs") or [])
            try:
                _check_grown(st.path, old, inputs)
            except StoreError:
                if not rebuild:
                    raise
                st.clear()
        natoms = getattr(traj, "first_natoms", None)
        traj.threads = threads_for(natoms, threads)
        if traj.threads == 1 and small_frames(natoms):  # the whole pass in one thread
            options.setdefault("prefetch", 0)
            options.setdefault("background_commits", False)
        try:
            return _extract_rebuilding(extract, traj, st, info, inputs, rebuild, progress,
                                       options)
        finally:
            close = getattr(traj, "close", None)
            if close is not None:
                close()


def _extract_rebuilding(extract, traj, st, info, inputs, rebuild, progress, options):
    try:
        return extract(traj, st, sidecar=info, inputs=inputs, progress=progress, **options)
    except StoreError:
        if not rebuild or st.is_empty:
            raise
        st.clear()
        return extract(traj, st, sidecar=info, inputs=inputs, progress=progress, **options)


def stat_fingerprint(paths: Sequence[str | os.PathLike[str]]) -> list[dict[str, Any]]:
    """The inputs as ``[{"path", "size", "mtime_ns"}]`` (absolute paths, sorted, unique).

    The cheap fingerprint, reading no file: equal fingerprints mean nothing was
    appended, rewritten nor touched since.
    """
    out = []
    for p in sorted(set(resolved_paths(paths))):
        st = os.stat(p)
        out.append({"path": p, "size": st.st_size, "mtime_ns": st.st_mtime_ns})
    return out
