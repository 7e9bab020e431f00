"""Running the LAMMPS of PyPI from tests (``scripts/run_lammps.py``)."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _runner():
    spec = importlib.util.spec_from_file_location("run_lammps", ROOT / "scripts" / "run_lammps.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.run_lammps


@pytest.fixture(scope="session")
def run_lammps():
    """``run_lammps(deck, workdir, args)``; skipped without ``lammps`` unless CI=true."""
    if importlib.util.find_spec("lammps") is None:
        if os.environ.get("CI"):
            pytest.fail("lammps[mpi] is not installed (bash scripts/setup.sh --test)")
        pytest.skip("lammps[mpi] is not installed")
    return _runner()


__all__ = ["ROOT", "run_lammps", "sys"]
