"""The version has one source, ``collisio/version.py``, read by the packaging metadata."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from importlib.metadata import version
from pathlib import Path

import collisio
from collisio.version import __version__

ROOT = Path(__file__).resolve().parents[1]


def test_version_matches_installed_metadata():
    assert collisio.__version__ == __version__ == version("collisio")


def test_pyproject_reads_the_version_module():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"]
    assert project["project"]["dynamic"] == ["version"]
    attr = project["tool"]["setuptools"]["dynamic"]["version"]["attr"]
    module, _, name = attr.rpartition(".")
    assert (module, name) == ("collisio.version", "__version__")


def test_import_collisio_needs_no_importlib_metadata():
    code = "import sys, collisio; print('importlib.metadata' in sys.modules, collisio.__version__)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT / "tests").stdout.split()
    assert out == ["False", __version__]
