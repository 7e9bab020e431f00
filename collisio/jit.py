"""``njit``: numba's ``njit(cache=True)`` whose warm cache loads skip the compiler's set-up.

Every collisio kernel is ``@njit(cache=True, nogil=True)`` from here instead of from numba.
The decorator is numba's own; the one difference is what happens on a kernel's first call
when its machine code is already in the on-disk cache (the usual case after the first run).

numba's ``FunctionCache.load_overload`` first *refreshes* the CPU target: it imports and
registers every lowering and typing implementation numba has (``numba.np.arraymath`` imports
``scipy.linalg`` to look for BLAS, ``numba.np.linalg``, the typed containers, the random
generators, the entry points of third-party extensions, ...).  Those registries are what a
*compilation* needs; loading cached machine code needs only numba's runtime (NRT: the
allocator and the array adapters the compiled wrappers call).  That refresh is the largest
single item of the start-up of a small ``collisio analyze`` (about 0.3-0.45 s of CPU on a
2-core machine).  Here a cache *hit* initializes the runtime and loads the cached overload
directly; a cache *miss* returns nothing, and numba compiles the function as it always does,
whose compiler refreshes both contexts itself (``numba.core.compiler.CompilerBase``), so a
compilation never sees a half-initialized target.

This touches numba internals (``Dispatcher._cache``, ``FunctionCache._load_overload``,
``rtsys``), so it is applied only when they look as expected (numba 0.60-0.68, the range
``pyproject.toml`` allows); otherwise the dispatcher is left exactly as numba made it.
``tests/test_jit.py`` checks, in a fresh interpreter, that a warm run takes this path (the
registries are not imported) and gives the same arrays as numba's own path.

A cache entry is also stamped with every kernel module (:func:`kernels_stamp`): numba stamps
it with its function's own file, yet a kernel compiles in the kernels it calls from other
modules, so an edit to one of those (a ``git pull`` into an editable install) would leave the
caller's entry valid, running the old code.  Any change to a kernel module now recompiles all.

Nothing is compiled at import: the decorator only builds numba's lazy dispatcher.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from typing import Any

import numba
from numba.core.caching import FunctionCache

__all__ = ["KERNEL_FOLDERS", "WarmFunctionCache", "kernels_stamp", "njit"]

#: The folders (relative to the ``collisio`` package) of every module that defines kernels.
#: A kernel's cache entry is stale when any of their ``.py`` files changes, not only its
#: own: numba stamps an entry with its function's file alone, yet a kernel compiles in the
#: kernels it calls from other modules (``kernels.block`` calls ``kernels.search``), so an
#: edit there would leave the caller running the old code from its cache.
KERNEL_FOLDERS = ("events/kernels", "readers")


class WarmFunctionCache(FunctionCache):
    """numba's per-function cache, loading hits without refreshing the whole target."""

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        """Load the cached overload for ``sig``, or return None (numba then compiles).

        Parameters
        ----------
        sig : numba signature
            The argument types of the call.
        target_context : numba.core.cpu.CPUContext
            The CPU target; only its runtime (NRT) is initialized here.

        Returns
        -------
        numba.core.compiler.CompileResult or None
            The rebuilt overload on a hit, None on a miss.
        """
        from numba.core.runtime import rtsys

        rtsys.initialize(target_context)  # idempotent; what a cached wrapper calls into
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)


@functools.lru_cache(maxsize=1)
def kernels_stamp(root: str = os.path.dirname(os.path.abspath(__file__))) -> tuple:
    """``(name, mtime_ns, size)`` of every ``.py`` file of :data:`KERNEL_FOLDERS` under `root`
    (the ``collisio`` package), sorted: the part of each kernel's cache stamp that changes
    with any kernel module (read once a process: a ``stat`` a file)."""
    out = []
    for folder in KERNEL_FOLDERS:
        path = os.path.join(root, folder)
        for name in sorted(os.listdir(path)):
            if name.endswith(".py"):
                st = os.stat(os.path.join(path, name))
                out.append((f"{folder}/{name}", st.st_mtime_ns, st.st_size))
    return tuple(out)


def _warm(dispatcher: Any) -> Any:
    """Swap ``dispatcher``'s cache for a :class:`WarmFunctionCache` and stamp its entries
    with :func:`kernels_stamp` too, if numba looks as expected."""
    cache = getattr(dispatcher, "_cache", None)
    if type(cache) is FunctionCache and hasattr(cache, "_load_overload"):
        cache.__class__ = WarmFunctionCache
        index = getattr(cache, "_cache_file", None)
        if index is not None and hasattr(index, "_source_stamp"):
            index._source_stamp = (index._source_stamp, kernels_stamp())
    return dispatcher


def njit(*args: Any, **options: Any) -> Any:
    """``numba.njit`` (same arguments); with ``cache=True``, warm loads skip the target refresh.

    Used as ``@njit(cache=True, nogil=True)`` (or bare ``@njit``), exactly as numba's.

    Returns
    -------
    numba.core.registry.CPUDispatcher or Callable
        The dispatcher (``@njit``/``njit(fn)``), or the decorator (``@njit(...)``).
    """
    if args and callable(args[0]):
        return _warm(numba.njit(*args, **options))
    decorate = numba.njit(*args, **options)

    def wrap(fn: Callable[..., Any]) -> Any:
        return _warm(decorate(fn))

    return wrap
