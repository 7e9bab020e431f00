"""The one dask.distributed driver of collisio: sweeps and campaigns run their tasks here.

:func:`client` connects to an existing scheduler (``--scheduler ADDRESS``) or
starts a :class:`distributed.LocalCluster` of single-threaded worker
*processes* (the numba kernels and the parser hold the GIL only briefly, but
the observables are pandas/numpy code).  :func:`run_tasks` submits one task
per item and yields each outcome as it finishes; a failing task is reported
with its exception and does not stop the others.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from collisio.errors import ParameterError

__all__ = ["client", "run_tasks"]

log = logging.getLogger(__name__)


@contextlib.contextmanager
def client(scheduler: str | None = None, workers: int = 2) -> Iterator[Any]:
    """A ``distributed.Client`` of ``scheduler``, or of a new LocalCluster; closed on exit.

    Parameters
    ----------
    scheduler : str, optional
        Address of a running dask scheduler (e.g. ``tcp://host:8786``).
    workers : int
        Worker processes of the LocalCluster, one thread each (ignored with
        ``scheduler``).

    Notes
    -----
    dask's own INFO logging is lowered to errors unless DEBUG logging (``-vv``) is on.
    """
    import dask
    from distributed import Client, LocalCluster

    if workers < 1:
        raise ParameterError(f"--workers must be >= 1, got {workers}")
    if not log.isEnabledFor(logging.DEBUG):
        for name in ("distributed", "bokeh", "tornado"):
            logging.getLogger(name).setLevel(logging.ERROR)
        dask.config.set({"logging.distributed": "error",
                         "distributed.admin.system-monitor.gil.enabled": False})
    cluster = None
    if scheduler:
        cl = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", scheduler_kwargs={"dashboard": False},
                               silence_logs=logging.ERROR)
        cl = Client(cluster)
    try:
        yield cl
    finally:
        cl.close()
        if cluster is not None:
            cluster.close()


def run_tasks(fn: Callable[..., Any], items: Sequence[Any], *, key: Callable[[Any], str],
              scheduler: str | None = None, workers: int = 2, **kwargs: Any
              ) -> Iterator[tuple[Any, Any, BaseException | None]]:
    """Run ``fn(item, **kwargs)`` for each item on dask; yield outcomes in completion order.

    Parameters
    ----------
    fn : callable
        A picklable function (run on a worker process).
    items : sequence
        One task per item (nothing is started when empty).
    key : callable
        ``key(item)``: the dask key of its task (unique).
    scheduler, workers
        See :func:`client`; a LocalCluster gets at most ``len(items)`` workers.
    **kwargs
        Passed to every call of ``fn``.

    Yields
    ------
    (item, result, error)
        ``error`` is the task's exception (``result`` None), or None.
    """
    from distributed import as_completed

    if not items:
        return
    with client(scheduler, min(workers, len(items))) as cl:
        futures = {cl.submit(fn, it, key=key(it), pure=False, **kwargs): it for it in items}
        for fut in as_completed(list(futures)):
            item = futures[fut]
            if fut.status == "error":
                yield item, None, fut.exception()
            else:
                yield item, fut.result(), None
