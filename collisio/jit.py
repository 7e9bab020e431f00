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

A warm load also leaves numba's array-library modules unimported.  A cached overload carries
the *environment* of every function compiled into it (numba's own ``np.empty``, ``np.argsort``,
... implementations among them), pickled as the name of the module whose globals it holds, and
numba's unpickling imports that module (``numba.np.arrayobj``: about 27 ms, with its string and
hashing modules) only to take its ``__dict__``.  Machine code compiled in nopython mode reads
only an environment's constants, never its globals (those are object mode's), so a module not
yet imported gets a stand-in namespace (its ``__name__`` alone) instead
(:class:`WarmIndexFile`); an imported one gives its own, as in numba.

A hit's machine code is linked as numba links it, but the LLVM bitcode numba keeps beside it
(to inline the kernel into another one being compiled) is parsed only if such a compilation asks
for it: numba parses it at every load, only to list the symbols the library defines, about 60 ms
a warm ``collisio analyze``.  Here the symbols come from the machine code's own ELF symbol table
(:func:`elf_defined_symbols`; the same names); an object file that is not ELF is loaded as numba
loads it.

The runtime itself is numba's NRT, whose few LLVM functions (reference counts, atomics) numba
compiles anew in every process (``rtsys.initialize``: about 25 ms).  Their machine code is kept
beside the kernels' cache entries (``collisio-nrt-<key>.nbo``, keyed by numba, llvmlite and the
CPU, as numba keys its own entries) and loaded as numba loads a cached kernel
(:func:`initialize_runtime`); a missing or unreadable file means numba's own compilation, whose
code is then written there.

A cache entry is also stamped with every kernel module (:func:`kernels_stamp`): numba stamps
it with its function's own file, yet a kernel compiles in the kernels it calls from other
modules, so an edit to one of those (a ``git pull`` into an editable install) would leave the
caller's entry valid, running the old code.  Any change to a kernel module now recompiles all.

Nothing is compiled at import: the decorator only builds numba's lazy dispatcher.
"""

from __future__ import annotations

import functools
import hashlib
import io
import os
import pickle
import struct
import sys
import tempfile
from collections.abc import Callable
from typing import Any

import numba
from numba.core import environment
from numba.core.caching import FunctionCache, IndexDataCacheFile

__all__ = ["KERNEL_FOLDERS", "WarmFunctionCache", "WarmIndexFile", "elf_defined_symbols",
           "initialize_runtime", "kernels_stamp", "njit", "unserialize_library"]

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

        The runtime comes from :func:`initialize_runtime`, and the entry's library from
        :func:`unserialize_library` (its bitcode unparsed).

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
        from numba.core.compiler_lock import global_compiler_lock

        initialize_runtime(target_context, getattr(self, "_cache_path", None))
        codegen = target_context.codegen()
        with global_compiler_lock, self._guard_against_spurious_io_errors():
            # (numba's dispatcher holds the lock already: nothing else unserializes meanwhile)
            if "unserialize_library" in vars(codegen):  # a load within a load
                return self._load_overload(sig, target_context)
            codegen.unserialize_library = functools.partial(unserialize_library, codegen)
            try:
                return self._load_overload(sig, target_context)
            finally:
                del codegen.unserialize_library  # numba's own method again


_SHT_SYMTAB = 2
_STT_SECTION, _STT_FILE = 3, 4


def elf_defined_symbols(obj: bytes) -> set[str] | None:
    """The names of the symbols an ELF64 little-endian object file defines, or None when
    `obj` is not one.

    Parameters
    ----------
    obj : bytes
        Relocatable object code (what numba caches for a kernel).

    Returns
    -------
    set of str or None
        Every named symbol of its symbol tables with a section (not undefined), other
        than section and file symbols: the functions and global variables its LLVM
        module defines.
    """
    if len(obj) < 64 or obj[:4] != b"\x7fELF" or obj[4] != 2 or obj[5] != 1:
        return None
    (shoff,) = struct.unpack_from("<Q", obj, 0x28)
    shentsize, shnum = struct.unpack_from("<HH", obj, 0x3A)
    sections = [struct.unpack_from("<IIQQQQIIQQ", obj, shoff + k * shentsize)
                for k in range(shnum)]
    names: set[str] = set()
    for sec in sections:
        if sec[1] != _SHT_SYMTAB:
            continue
        offset, size, link, entsize = sec[4], sec[5], sec[6], sec[9]
        strings = sections[link][4]
        for k in range(size // entsize):
            name, info, _, shndx, _, _ = struct.unpack_from("<IBBHQQ", obj, offset + k * entsize)
            if name and shndx and (info & 0xF) not in (_STT_SECTION, _STT_FILE):
                start = strings + name
                names.add(obj[start:obj.index(b"\0", start)].decode())
    return names


@functools.lru_cache(maxsize=8)
def _lazy_class(base: type) -> type:
    """A subclass of numba's code library `base` whose module for linking (``_shared_module``)
    is parsed from its bitcode on first use."""

    def get(self: Any) -> Any:
        mod = self.__dict__.get("_collisio_shared")
        if mod is None and self.__dict__.get("_collisio_bitcode") is not None:
            from llvmlite import binding as ll

            mod = self.__dict__["_collisio_shared"] = ll.parse_bitcode(
                self.__dict__.pop("_collisio_bitcode"))
        return mod

    def put(self: Any, value: Any) -> None:
        self.__dict__["_collisio_shared"] = value

    return type(f"Lazy{base.__name__}", (base,), {"_shared_module": property(get, put),
                                                  "__module__": __name__})


def unserialize_library(codegen: Any, state: tuple) -> Any:
    """numba's ``codegen.unserialize_library(state)``, the bitcode of an ``"object"`` entry
    left unparsed (see the module docstring); anything else is numba's own.

    Parameters
    ----------
    codegen : numba.core.codegen.JITCPUCodegen
        The CPU target's code generator.
    state : tuple
        ``(name, kind, data)``, what ``serialize_using_object_code`` made.

    Returns
    -------
    numba.core.codegen.CodeLibrary
        The library, finalized: its machine code linked, its symbols known to the engine.
    """
    name, kind, data = state
    names = elf_defined_symbols(data[0]) if kind == "object" else None
    engine = getattr(codegen, "_engine", None)
    if names is None or not isinstance(getattr(engine, "_defined_symbols", None), set):
        return type(codegen).unserialize_library(codegen, state)
    object_code, bitcode = data
    library = codegen.create_library(name)
    library.__class__ = _lazy_class(type(library))
    library.enable_object_caching()
    library._set_compiled_object(object_code)
    library.__dict__["_collisio_bitcode"] = bitcode
    library._finalize_final_module()
    engine._defined_symbols |= names  # what numba's _load_defined_symbols adds
    return library


def _nrt_file(codegen: Any, folder: str) -> str:
    """The file of the NRT library's machine code in `folder`, named by what it depends on."""
    import llvmlite

    key = repr((numba.__version__, llvmlite.__version__, codegen.magic_tuple()))
    return os.path.join(folder, f"collisio-nrt-{hashlib.sha256(key.encode()).hexdigest()[:16]}.nbo")


def _compiled_nrt(ctx: Any) -> Any:
    """numba's ``nrtdynmod.compile_nrt_functions``, with its object code kept (to be saved)."""
    from numba.core.runtime import nrtdynmod

    ir_mod, library = nrtdynmod.create_nrt_module(ctx)
    library.enable_object_caching()
    library.add_ir_module(ir_mod)
    library.finalize()
    return library


def _load_nrt(codegen: Any, path: str) -> Any:
    """The NRT library unserialized from `path`, or None when it is missing or unreadable."""
    try:
        with open(path, "rb") as f:
            state = pickle.load(f)
        return unserialize_library(codegen, state)
    except Exception:  # a missing, partial or foreign file: numba compiles it instead
        return None


def _save_nrt(library: Any, path: str) -> None:
    """Write the NRT library's machine code to `path` (atomically; silently not at all when
    the folder is not writable: numba then compiles it in each process, as it always did)."""
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                pickle.dump(library.serialize_using_object_code(), f, protocol=-1)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError:
        pass


def initialize_runtime(target_context: Any, folder: str | None) -> None:
    """numba's ``rtsys.initialize(target_context)``, with the NRT library's machine code
    loaded from `folder` (written there on first use) instead of compiled.

    Parameters
    ----------
    target_context : numba.core.cpu.CPUContext
        The CPU target.
    folder : str or None
        A kernel's cache folder; None (or a numba whose runtime does not look as
        expected) leaves the initialization to numba.
    """
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.runtime import nrtdynmod, rtsys

    if rtsys._init:
        return
    compile_nrt = getattr(nrtdynmod, "compile_nrt_functions", None)
    if (folder is None or not callable(compile_nrt) or not hasattr(type(rtsys), "library")
            or not callable(getattr(nrtdynmod, "create_nrt_module", None))):
        rtsys.initialize(target_context)
        return
    codegen = target_context.codegen()
    path = _nrt_file(codegen, folder)
    with global_compiler_lock:
        if rtsys._init:
            return
        fresh = False

        def provide(ctx: Any) -> Any:
            # called by numba's initialize once the C helpers its code links to are known
            nonlocal fresh
            library = _load_nrt(codegen, path)
            if library is None:
                fresh = True
                library = _compiled_nrt(ctx)
            return library

        # numba's initialize, its library provided: it registers the C helpers as ever
        nrtdynmod.compile_nrt_functions = provide
        try:
            rtsys.initialize(target_context)
        finally:
            nrtdynmod.compile_nrt_functions = compile_nrt
        if fresh:
            _save_nrt(rtsys.library, path)


def _rebuild_environment(modname: str, consts: list, env_name: str) -> Any:
    """numba's ``environment._rebuild_env``, without importing `modname` when it is not
    imported yet (a namespace holding its ``__name__`` stands in for its globals)."""
    env = environment.lookup_environment(env_name)
    if env is not None:
        return env
    mod = sys.modules.get(modname)
    env = environment.Environment(mod.__dict__ if mod is not None else {"__name__": modname})
    env.consts[:] = consts
    env.env_name = env_name
    environment.Environment._memo[env_name] = env
    return env


class _EntryUnpickler(pickle.Unpickler):
    """Unpickles a cache entry with :func:`_rebuild_environment` for numba's ``_rebuild_env``."""

    def find_class(self, module: str, name: str) -> Any:
        if module == "numba.core.environment" and name == "_rebuild_env":
            return _rebuild_environment
        return super().find_class(module, name)


class WarmIndexFile(IndexDataCacheFile):
    """numba's cache index and data files; entries load without importing the modules
    whose globals their environments name (see the module docstring)."""

    def _load_data(self, name: str) -> Any:
        with open(self._data_path(name), "rb") as f:
            data = f.read()
        return _EntryUnpickler(io.BytesIO(data)).load()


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
        if (type(index) is IndexDataCacheFile and hasattr(index, "_data_path")
                and callable(getattr(environment, "_rebuild_env", None))
                and hasattr(environment, "lookup_environment")):
            index.__class__ = WarmIndexFile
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
