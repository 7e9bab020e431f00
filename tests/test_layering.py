"""The package's layers, read from the imports (AST): data flows one way.

Every ``import``/``from ... import`` of a ``collisio`` module, at module level or
inside a function, is checked against the layer order of docs/ARCHITECTURE.md:
a module may import its own layer and the layers before it, never a later one.
No private name (``_x``) nor private module is taken across packages, and the
CLI stays thin: no ``collisio/cli`` module over :data:`CLI_MAX_LINES` lines.

Deprecation aliases resolve their targets by name at attribute access
(:mod:`collisio.deprecation`), not by an import, so they add no edge here;
:func:`test_deprecation_aliases_resolve` checks that every one still works.
"""

from __future__ import annotations

import ast
import importlib
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "collisio"

#: The layers, first to last; a name is a top-level module or package of collisio.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("__init__", "errors", "physics", "atomic", "deprecation", "lazy", "jit", "version"),
    ("schema", "sidecar"),
    ("decks",),
    ("readers",),
    ("events",),
    ("store",),
    ("observables",),
    ("fits",),
    ("report",),
    ("workflows",),
    ("cli",),
)
RANK = {name: k for k, layer in enumerate(LAYERS) for name in layer}
CLI_MAX_LINES = 150


def _unit(module: str) -> str:
    """``collisio.a.b`` -> ``a`` (the layer unit); ``collisio`` -> ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _module_name(path: Path, root: Path = ROOT) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports_of(path: Path, root: Path = ROOT) -> list[tuple[int, str, list[str]]]:
    """``(line, imported module, imported names)`` of every collisio import in ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = _module_name(path, root)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, []) for a in node.names
                    if a.name == "collisio" or a.name.startswith("collisio.")]
        elif isinstance(node, ast.ImportFrom):
            mod = node.module or ""
            if node.level:  # relative import
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join([*base, mod] if mod else base)
            if mod == "collisio" or mod.startswith("collisio."):
                out.append((node.lineno, mod, [a.name for a in node.names]))
    return out


def violations(root: Path = ROOT) -> list[str]:
    """Every breach of the layering rules under ``root``, as ``file:line: what``."""
    problems = []
    for path in sorted(root.rglob("*.py")):
        here = _module_name(path, root)
        unit = _unit(here)
        if unit not in RANK:
            problems.append(f"{path}: module {here} is in no layer (add it to LAYERS)")
            continue
        where = path.relative_to(root.parent)
        for line, mod, names in imports_of(path, root):
            target = _unit(mod)
            if target not in RANK:
                problems.append(f"{where}:{line}: imports {mod}, which is in no layer")
                continue
            if RANK[target] > RANK[unit]:
                problems.append(f"{where}:{line}: {unit} (layer {RANK[unit]}) imports {mod} "
                                f"(layer {RANK[target]}): an upward import")
            if target != unit:
                private = [p for p in mod.split(".")[2:] if p.startswith("_")]
                private += [n for n in names if n.startswith("_") and n != "__version__"]
                if private:
                    problems.append(f"{where}:{line}: {unit} takes the private "
                                    f"{', '.join(private)} of {mod} across packages")
        if unit == "cli":
            n = len(path.read_text().splitlines())
            if n > CLI_MAX_LINES:
                problems.append(f"{where}: {n} lines; a cli module stays under "
                                f"{CLI_MAX_LINES} (move the work to workflows/ or report/)")
    return problems


def test_imports_follow_the_layers():
    assert violations() == []


def test_an_upward_import_fails(tmp_path):
    """The check is not vacuous: an events module importing the store is caught."""
    import shutil

    copy = tmp_path / "collisio"
    shutil.copytree(ROOT, copy, ignore=shutil.ignore_patterns("__pycache__"))
    bad = copy / "events" / "clogs.py"
    bad.write_text(bad.read_text() + "\n\ndef _f():\n    from collisio.store import EventStore\n"
                   "    from collisio.readers._io import open_bytes\n")
    long_cli = copy / "cli" / "info.py"
    long_cli.write_text(long_cli.read_text() + "\n" * CLI_MAX_LINES)
    found = violations(copy)
    assert any("events (layer 4) imports collisio.store (layer 5)" in p for p in found)
    assert any("takes the private _io of collisio.readers._io" in p for p in found)
    assert any("cli/info.py" in p and "lines" in p for p in found)
    assert len(found) == 3


def test_layers_match_the_package():
    units = {p.stem if p.is_file() else p.name for p in ROOT.iterdir()
             if (p.suffix == ".py" or (p / "__init__.py").is_file())}
    assert units == set(RANK)


ALIASES = [
    ("collisio.events", "run", "collisio.workflows.extraction"),
    ("collisio.events", "extract", "collisio.workflows.extraction"),
    ("collisio.events.pipeline", "extract", "collisio.workflows.extraction"),
    ("collisio.events.runner", "run", "collisio.workflows.extraction"),
    ("collisio.events.runner", "fingerprint", "collisio.workflows.extraction"),
    ("collisio.events.schema", "TABLES", "collisio.schema"),
    ("collisio.cli.pipeline", "analyze_run", "collisio.workflows.run"),
    ("collisio.cli.pipeline", "AnalysisSettings", "collisio.workflows.run"),
    ("collisio.cli.runparams", "resolve_run_parameters", "collisio.workflows.parameters"),
    ("collisio.cli.runparams", "timestep_from_log", "collisio.readers.log"),
    ("collisio.cli.reproduction", "write_reproduction", "collisio.report.reproduction"),
    ("collisio.cli.campaign", "run_case", "collisio.workflows.campaign"),
    ("collisio.cli.campaign", "discharge_dataset", "collisio.workflows.campaign"),
    ("collisio.cli.sweep", "find_runs", "collisio.workflows.sweep"),
]


@pytest.mark.parametrize(("old", "name", "new"), ALIASES)
def test_deprecation_aliases_resolve(old, name, new):
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        value = getattr(importlib.import_module(old), name)
    assert value is getattr(importlib.import_module(new), name)


def test_renamed_aliases_resolve():
    import collisio.decks
    import collisio.observables
    from collisio.decks import SiloParams
    from collisio.schema import TABLE_NAMES

    with pytest.warns(DeprecationWarning, match="TABLE_NAMES"):
        assert collisio.observables.TABLES == TABLE_NAMES
    with pytest.warns(DeprecationWarning, match="contact_time"):
        t = collisio.decks.hertz_contact_time(SiloParams(), 0.1)
    assert t == SiloParams().contact_time(0.1)


def test_public_api_is_lazy_and_complete():
    import subprocess
    import sys

    code = ("import sys, collisio\n"
            "print(sorted(m for m in ('numpy', 'numba', 'xarray', 'pandas') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
    import collisio

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # none of the public names is a deprecated alias
        for name in collisio.__all__:
            assert getattr(collisio, name) is not None
    from collisio.workflows.run import analyze_run

    assert collisio.analyze_run is analyze_run
