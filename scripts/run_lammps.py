"""Run a LAMMPS input deck with the LAMMPS of PyPI (``lammps[mpi]``, serial) in a folder.

    .venv/bin/python scripts/run_lammps.py DECK [WORKDIR] [-var NAME VALUE ...]

The wheel's MPI library (``libmpi.so.12``, from the ``mpich`` wheel) sits in the
virtual environment's ``lib/``, which the dynamic loader does not search: this
script runs LAMMPS in a child process with that folder on ``LD_LIBRARY_PATH``.
The log goes to ``WORKDIR/log.lammps``; outputs are written in WORKDIR (default: .).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

_CHILD = (
    "import sys, lammps\n"
    "lmp = lammps.lammps(cmdargs=['-log', 'log.lammps', '-screen', 'none', '-nocite',"
    " *sys.argv[2:]])\n"
    "lmp.file(sys.argv[1])\n"
    "lmp.close()\n"
)


def run_lammps(deck: str | os.PathLike[str], workdir: str | os.PathLike[str] = ".",
               args: list[str] | None = None, timeout: float = 300.0) -> Path:
    """Run `deck` in `workdir` with extra LAMMPS command-line `args`; return the log's path.

    Raises
    ------
    subprocess.CalledProcessError
        When LAMMPS fails (its error is the last line of the log and of stderr).
    """
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    lib = str(Path(sys.prefix) / "lib")
    env["LD_LIBRARY_PATH"] = lib + (os.pathsep + env["LD_LIBRARY_PATH"]
                                    if env.get("LD_LIBRARY_PATH") else "")
    subprocess.run([sys.executable, "-c", _CHILD, str(Path(deck).resolve()), *(args or [])],
                   cwd=work, env=env, check=True, timeout=timeout, capture_output=True)
    return work / "log.lammps"


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    argv = sys.argv[1:]
    where = argv[1] if len(argv) > 1 and not argv[1].startswith("-") else "."
    rest = argv[2:] if where != "." or (len(argv) > 1 and argv[1] == ".") else argv[1:]
    try:
        print(run_lammps(argv[0], where, rest))
    except subprocess.CalledProcessError as exc:
        sys.exit((exc.stderr or b"").decode(errors="replace").strip().splitlines()[-1:] or 1)
