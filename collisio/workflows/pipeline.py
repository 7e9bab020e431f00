"""The extraction's threads: read-ahead of frames, and segment commits off the event loop.

One trajectory is extracted by a pipeline, never split in time: the events
of frame t need the state left by frame t-1 (open contacts, the kinematic
correction's intervals carried from frame to frame, the clog state), so only
a pipeline gives the serial answer by construction.  Its stages:

1. **Parse** (:func:`collisio.readers.open_dump` with ``threads``): worker
   threads parse byte ranges of a plain file (or decompress and parse blocks
   of a compressed one); the parse kernels release the GIL.
2. **Read-ahead** (:func:`prefetched`): a thread pulls the frames in order,
   so the per-frame Python of the reader never runs on the event loop.
3. **Events** (the calling thread): :class:`~collisio.events.EventExtractor`,
   whose kernels release the GIL, frame after frame in step order.
4. **Commits** (:class:`BackgroundCommits`): the tables of a segment are
   concatenated and written (netCDF4 releases the GIL while it writes) in a
   thread, while the event loop goes on with the next segment.  Commits keep
   their order; the store holds what a serial run commits, segment by segment.
"""

from __future__ import annotations

import functools
import os
import queue
import threading
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

__all__ = ["THREADED_MIN_GRAINS", "BackgroundCommits", "available_cores", "prefetched",
           "release_free_memory", "small_frames", "threads_for"]

#: Grains a frame below which one trajectory is extracted in one thread.  A small
#: frame is mostly Python (header, frame object, the extractor's steps): threads
#: then only contend for the GIL, and each kernel that releases it waits to take
#: it back (the contact kernel of a 55-grain frame took 155 us with a read-ahead
#: thread, 42 us without).  Measured on 2 cores (``collisio analyze``, whole
#: process): 55 grains 3.1 s in one thread, 3.2-4.4 s threaded; 1000 grains
#: 2.05-2.14 s against 2.13-2.44 s; 3000 grains 3.15-3.62 s against 2.38-2.76 s.
THREADED_MIN_GRAINS = 1000


def available_cores() -> int:
    """Cores this process may run on: its CPU affinity (``taskset``, cgroups' cpusets), >= 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # no sched_getaffinity (macOS, Windows)
        return max(1, os.cpu_count() or 1)


def small_frames(natoms: int | None) -> bool:
    """Whether frames of `natoms` grains are too small for threads (:data:`THREADED_MIN_GRAINS`)."""
    return natoms is not None and natoms < THREADED_MIN_GRAINS


def threads_for(natoms: int | None, threads: int | None = None) -> int:
    """Parse threads for a trajectory whose first frame has `natoms` grains.

    `threads` when given; else 1 for frames under :data:`THREADED_MIN_GRAINS`
    grains, and :func:`available_cores` for larger ones (or an unknown size).
    """
    if threads is not None:
        return int(threads)
    return 1 if small_frames(natoms) else available_cores()


def prefetched(iterable: Iterable[Any], depth: int):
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
                del item  # the consumer's now: not held while the next one is made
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


def release_free_memory() -> None:
    """Give the allocator's free pages back to the system (glibc's ``malloc_trim``).

    A segment's tables are made and freed in the commit thread while the
    event loop allocates the next segment's rows: glibc keeps the freed
    memory of each thread's arena, and the resident memory of a long run
    would grow with it.  Elsewhere (no glibc) this does nothing.
    """
    trim = _malloc_trim()
    if trim is not None:
        trim(0)


@functools.cache
def _malloc_trim() -> Callable[[int], int] | None:
    try:
        import ctypes

        return ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


def _own_arrays(state: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint whose arrays are copies (the extractor reuses its buffers)."""
    return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in state.items()}


class BackgroundCommits:
    """Commit segments of an event store in one thread, in order, one behind the caller.

    :meth:`submit` hands over the raw buffers of a segment (see
    :meth:`collisio.events.EventExtractor.take`) and its checkpoint; the thread
    assembles the tables and commits them while the caller goes on with the next
    segment; a second :meth:`submit` waits for the first commit to end, so the
    memory is that of two segments, as a serial run's while it commits.  The
    store must not be used otherwise until :meth:`close` (netCDF-C is not
    thread-safe: only one thread at a time may use it).  An error of a commit is raised
    by the next :meth:`submit` or by
    :meth:`close`; :meth:`close` waits for every submitted commit.

    Parameters
    ----------
    commit : callable
        ``commit(tables, checkpoint, first_step=, last_step=, n_frames=)``
        (:meth:`collisio.store.EventStore.commit`).
    assemble : callable
        Turns the raw buffers into the tables
        (:meth:`collisio.events.EventExtractor.assemble`).
    """

    def __init__(self, commit: Callable[..., None], assemble: Callable[[Any], dict]) -> None:
        self._commit = commit
        self._assemble = assemble
        self._q: queue.Queue = queue.Queue(maxsize=1)
        self._error: BaseException | None = None
        self._failed = False  # after a failed commit, none may follow it
        self._th = threading.Thread(target=self._work, name="collisio-commit", daemon=True)
        self._th.start()

    def _work(self) -> None:
        while True:
            job = self._q.get()
            try:
                if job is None:
                    return
                if not self._failed:
                    raw, state, first, last, n = job
                    job = None
                    tables = self._assemble(raw)
                    del raw
                    self._commit(tables, state, first_step=first, last_step=last, n_frames=n)
                    del tables, state
                    release_free_memory()
            except BaseException as exc:  # raised in the caller's thread
                self._error = exc
                self._failed = True
            finally:
                job = None
                self._q.task_done()

    def _raise(self) -> None:
        if self._error is not None:
            err, self._error = self._error, None
            raise err

    def submit(self, raw: Any, state: dict[str, Any], *, first_step: int, last_step: int,
               n_frames: int) -> None:
        """Hand one segment over (its checkpoint's arrays are copied here), once the
        previous one is written: one segment is written while the next is buffered."""
        state = _own_arrays(state)
        self._q.join()
        self._raise()
        self._q.put((raw, state, int(first_step), int(last_step), int(n_frames)))

    def close(self) -> None:
        """Wait for every submitted commit, stop the thread, and raise a commit's error."""
        if self._th.is_alive():
            self._q.put(None)
            self._th.join()
        self._raise()
