"""``collisio.jit.njit``: warm cache loads skip numba's target refresh, same machine code.

Each check runs in fresh interpreters: the first may compile (a cold cache), the next must
load every kernel from the cache without importing numba's lowering registries
(``numba.np.arraymath``, which imports ``scipy.linalg``) and give the same numbers as the
brute-force NumPy answer computed here.
"""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

from collisio.jit import WarmFunctionCache, njit

ROOT = Path(__file__).resolve().parents[1]

_READ_AND_SEARCH = textwrap.dedent("""
    import json, sys
    from collisio.readers import open_dump
    from collisio.events.kernels.search import find_contacts
    f = open_dump(sys.argv[1])[0]
    import numpy as np
    pos = np.stack([f.columns["x"], f.columns["y"], f.columns["z"]], axis=1)
    i, j, ov, _, _ = find_contacts(pos, f.columns["radius"], f.box, f.periodic, margin=1e-3)
    print(json.dumps({
        "refreshed": "numba.np.arraymath" in sys.modules,
        "scipy": "scipy.linalg" in sys.modules,
        "ids": f.ids.tolist(), "x": f.columns["x"].tolist(),
        "i": i.tolist(), "j": j.tolist(), "ov": ov.tolist(),
    }))
""")


def _run(code: str, *args: str, cwd: Path) -> dict:
    res = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         cwd=cwd, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_dispatchers_carry_the_warm_cache():
    from collisio.events.kernels import diff, keys, search
    from collisio.readers import _kernels

    for disp in (_kernels.parse_table, search._contacts_kernel, diff._update_kernel,
                 keys._row_keys_kernel):
        assert type(disp._cache) is WarmFunctionCache


def test_warm_run_loads_cached_kernels_without_the_refresh(tmp_path):
    dump = ROOT / "fixtures" / "lammps_features" / "one_frame.dump"
    _run(_READ_AND_SEARCH, str(dump), cwd=tmp_path)  # warms the cache if it was cold
    warm = _run(_READ_AND_SEARCH, str(dump), cwd=tmp_path)
    assert warm["refreshed"] is False and warm["scipy"] is False
    # the brute-force answer: every pair closer than r_i + r_j + margin, rows sorted by id
    rows = [ln.split() for ln in dump.read_text().splitlines()[9:] if ln.strip()]
    table = np.array(sorted(rows, key=lambda r: int(r[0])), dtype=float)
    assert warm["ids"] == table[:, 0].astype(int).tolist()
    assert warm["x"] == table[:, 3].tolist()
    pos, rad = table[:, 3:6], table[:, 2]
    want = [(a, b) for a in range(len(rad)) for b in range(a + 1, len(rad))
            if np.linalg.norm(pos[b] - pos[a]) < rad[a] + rad[b] + 1e-3]
    assert list(zip(warm["i"], warm["j"], strict=True)) == want
    assert warm["ov"] == [rad[a] + rad[b] - float(np.linalg.norm(pos[b] - pos[a]))
                          for a, b in want]


_KERN_MOD = textwrap.dedent("""
        import numpy as np
        from collisio.jit import njit

        @njit(cache=True, nogil=True)
        def cumulative(a):
            out = np.empty_like(a)
            s = 0.0
            for k in range(a.shape[0]):
                s += a[k]
                out[k] = s
            return out
    """)

# the kernel's result, the NRT compilations of the process, the array module imported or not
_RUN_KERN_MOD = textwrap.dedent("""
    import json, sys, numpy as np
    from numba.core.runtime import nrtdynmod
    made = []
    create = nrtdynmod.create_nrt_module
    nrtdynmod.create_nrt_module = lambda ctx: made.append(1) or create(ctx)
    import kern_mod
    r = kern_mod.cumulative(np.arange(5.0))
    print(json.dumps({"r": r.tolist(), "nrt_compiled": len(made),
                      "arrayobj": "numba.np.arrayobj" in sys.modules,
                      "hits": sum(kern_mod.cumulative.stats.cache_hits.values())}))
""")


def test_the_runtime_and_the_environments_load_without_compiling_or_importing(tmp_path):
    """A warm process loads numba's runtime (NRT) from the file beside the kernel's cache
    entry, and does not import the module of numba's ``np.empty_like`` (its environment)."""
    (tmp_path / "kern_mod.py").write_text(_KERN_MOD)
    cold = _run(_RUN_KERN_MOD, cwd=tmp_path)
    (nrt,) = (tmp_path / "__pycache__").glob("collisio-nrt-*.nbo")
    warm = _run(_RUN_KERN_MOD, cwd=tmp_path)
    r = [0.0, 1.0, 3.0, 6.0, 10.0]
    assert cold == {"r": r, "nrt_compiled": 1, "arrayobj": True, "hits": 0}
    assert warm == {"r": r, "nrt_compiled": 0, "arrayobj": False, "hits": 1}
    # a damaged file: numba compiles the runtime again, and the file is written anew
    nrt.write_bytes(b"not a pickle")
    again = _run(_RUN_KERN_MOD, cwd=tmp_path)
    assert again == {"r": r, "nrt_compiled": 1, "arrayobj": False, "hits": 1}
    # a kernel compiled (its module changed) links to the runtime loaded from the file
    (tmp_path / "kern_mod.py").write_text(_KERN_MOD + "\n# edited\n")
    edited = _run(_RUN_KERN_MOD, cwd=tmp_path)
    assert edited == {"r": r, "nrt_compiled": 0, "arrayobj": True, "hits": 0}


def test_a_cache_miss_still_compiles(tmp_path):
    (tmp_path / "kern_mod.py").write_text(_KERN_MOD)
    code = ("import json, sys, numpy as np, kern_mod; "
            "r = kern_mod.cumulative(np.arange(5.0)); "
            "print(json.dumps({'r': r.tolist(), 'hits': sum(kern_mod.cumulative.stats.cache_hits"
            ".values()), 'refreshed': 'numba.np.arraymath' in sys.modules}))")
    cold = _run(code, cwd=tmp_path)
    warm = _run(code, cwd=tmp_path)
    assert cold == {"r": [0.0, 1.0, 3.0, 6.0, 10.0], "hits": 0, "refreshed": True}
    assert warm == {"r": [0.0, 1.0, 3.0, 6.0, 10.0], "hits": 1, "refreshed": False}


def test_without_cache_the_dispatcher_is_numbas_own():
    @njit
    def twice(x):  # pragma: no cover - compiled
        return 2 * x

    assert type(twice._cache) is not WarmFunctionCache
    assert twice(21) == 42


def test_every_kernel_takes_njit_from_collisio_jit():
    """A kernel decorated with numba's own njit would bring back the target refresh on the
    warm path (and scipy.linalg with it): only collisio/jit.py may import it from numba."""
    import ast
    from pathlib import Path

    import collisio

    root = Path(collisio.__file__).parent
    offenders = []
    for path in sorted(root.rglob("*.py")):
        if path.name == "jit.py" and path.parent == root:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "numba" and any(
                    a.name in ("njit", "jit") for a in node.names):
                offenders.append(str(path.relative_to(root)))
    assert offenders == []


def test_every_kernel_module_is_in_the_cache_stamp():
    """A kernel's cache entry is stamped with every kernel module (a kernel compiles in the
    ones it calls): a module that defines kernels outside KERNEL_FOLDERS would leave its
    callers' entries valid after an edit, running the old code."""
    import ast

    import collisio
    from collisio.jit import KERNEL_FOLDERS, kernels_stamp

    root = Path(collisio.__file__).parent
    users = set()
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "collisio.jit" and any(
                    a.name == "njit" for a in node.names):
                users.add(path.relative_to(root).as_posix())
    stamped = {name for name, _, _ in kernels_stamp()}
    assert users and users <= stamped, sorted(users - stamped)
    assert all(name.rsplit("/", 1)[0] in KERNEL_FOLDERS for name in stamped)


def test_a_kernel_entry_is_stale_when_any_kernel_module_changes(tmp_path):
    """The stamp of every cached kernel holds kernels_stamp(), which changes with the
    modification time of any kernel module."""
    import os

    from collisio.events.kernels.block import _block_kernel
    from collisio.jit import KERNEL_FOLDERS, kernels_stamp

    stamp = _block_kernel._cache._cache_file._source_stamp
    assert stamp[1] == kernels_stamp()  # (numba's own stamp of its file, the modules')
    for folder in KERNEL_FOLDERS:
        (tmp_path / folder).mkdir(parents=True)
        (tmp_path / folder / "k.py").write_text("x = 1\n")
    before = kernels_stamp(str(tmp_path))
    path = tmp_path / KERNEL_FOLDERS[0] / "k.py"
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    kernels_stamp.cache_clear()
    after = kernels_stamp(str(tmp_path))
    kernels_stamp.cache_clear()
    assert [n for n, _, _ in before] == [f"{f}/k.py" for f in KERNEL_FOLDERS]
    assert after != before


def _object_entries() -> list[tuple[str, tuple]]:
    """``(file, (name, "object", (object code, bitcode)))`` of the kernels' cache entries
    (filled by the warm-up of the first kernels this test process called)."""
    from collisio.readers import open_dump

    open_dump(str(ROOT / "fixtures" / "lammps_features" / "one_frame.dump"))[0]  # warm
    found = []
    for path in sorted((ROOT / "collisio").rglob("__pycache__/*.nbc")):
        try:
            payload = pickle.loads(path.read_bytes())
        except Exception:  # an entry of another numba or Python: not this process's
            continue
        stack = [payload]
        while stack:
            x = stack.pop()
            if isinstance(x, tuple):
                if len(x) == 3 and x[1] == "object" and isinstance(x[2], tuple):
                    found.append((path.name, x))
                    break
                stack.extend(x)
    return found


def test_elf_symbols_are_the_symbols_the_bitcode_defines():
    """The names read from each cached kernel's object code are exactly those numba lists
    from its bitcode (functions and global variables that are not declarations)."""
    from llvmlite import binding as ll

    from collisio.jit import elf_defined_symbols

    entries = _object_entries()
    assert len(entries) >= 5
    for fname, (_, _, (obj, bitcode)) in entries:
        mod = ll.parse_bitcode(bitcode)
        want = {g.name for group in (mod.functions, mod.global_variables) for g in group
                if not g.is_declaration}
        assert elf_defined_symbols(obj) == want, fname
    assert elf_defined_symbols(b"\x7fELF" + bytes(60)) is None  # 32-bit / not ELF64 LE
    assert elf_defined_symbols(b"MZ" + bytes(100)) is None


def test_a_lazily_loaded_library_links_and_parses_its_bitcode_on_demand():
    from llvmlite import binding as ll
    from numba.core.registry import cpu_target

    from collisio.jit import unserialize_library

    codegen = cpu_target.target_context.codegen()
    fname, state = _object_entries()[0]
    lib = unserialize_library(codegen, state)
    assert "_collisio_bitcode" in vars(lib)  # not parsed at load
    mod = lib._get_module_for_linking()  # a compilation inlining it asks for it
    assert "_collisio_bitcode" not in vars(lib)
    assert str(mod) == str(ll.parse_bitcode(state[2][1]))
    names = [f.name for f in mod.functions if not f.is_declaration]
    assert names and all(lib.get_pointer_to_function(n) for n in names), fname
