"""The LIGGGHTS/LAMMPS log of a run: where it is, and the time step it sets.

LIGGGHTS and LAMMPS echo every input line of the run into ``log.liggghts`` /
``log.lammps``; collisio reads the ``timestep`` (and the ``units``) from it
for dumps that came without a ``run.json`` sidecar.
"""

from __future__ import annotations

import logging
import os
import re
from pathlib import Path

from collisio.errors import ParameterError

__all__ = ["LOG_NAMES", "find_log", "timestep_from_log"]

log = logging.getLogger(__name__)

#: Log names looked for beside the dumps, in this order (then ``*.log``).
LOG_NAMES: tuple[str, ...] = ("log.liggghts", "log.lammps")

_TIMESTEP = re.compile(r"^\s*timestep\s+(\S+)")
_UNITS = re.compile(r"^\s*units\s+(\S+)")


def find_log(dump_paths: list[str | os.PathLike[str]]) -> Path | None:
    """Return the LIGGGHTS/LAMMPS log beside the first dump, if there is one.

    Looks for ``log.liggghts``, then ``log.lammps``, then the only ``*.log``
    file of the folder (several ``*.log`` files are ambiguous and ignored).
    """
    if not dump_paths:
        return None
    folder = Path(dump_paths[0]).resolve().parent
    for name in LOG_NAMES:
        cand = folder / name
        if cand.is_file():
            return cand
    logs = sorted(p for p in folder.glob("*.log") if p.is_file())
    if len(logs) == 1:
        return logs[0]
    if len(logs) > 1:
        log.info("several *.log files in %s; not guessing which holds the time step", folder)
    return None


def timestep_from_log(path: str | os.PathLike[str]) -> float:
    """Read the time step (s) from the ``timestep`` command echoed in a log.

    LIGGGHTS and LAMMPS echo each input line, and after it the line with its
    variables substituted, so ``timestep ${dt}`` is followed by
    ``timestep 1e-05``; only numeric values count.

    Parameters
    ----------
    path : path-like
        A ``log.liggghts`` / ``log.lammps`` file.

    Returns
    -------
    float
        The time step in s.

    Raises
    ------
    ParameterError
        If the log sets no numeric time step, sets several different ones, or
        uses a unit system other than SI.
    """
    p = Path(path)
    values: dict[float, int] = {}
    units: tuple[str, int] | None = None
    first_line = ""
    try:
        with p.open(errors="replace") as fh:
            for lineno, line in enumerate(fh, start=1):
                if lineno == 1:
                    first_line = line
                text = line.split("#", 1)[0]
                m = _UNITS.match(text)
                if m:
                    units = (m.group(1), lineno)
                    continue
                m = _TIMESTEP.match(text)
                if not m:
                    continue
                try:
                    value = float(m.group(1))
                except ValueError:  # "${dt}" or "v_dt": the substituted echo follows
                    continue
                values.setdefault(value, lineno)
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read the log ({exc.strerror}); pass --dt") from None
    if not values:
        raise ParameterError(f"{p}: the log has no numeric 'timestep' command; pass --dt (s)")
    if len(values) > 1:
        by_line = sorted(values.items(), key=lambda t: t[1])
        found = ", ".join(f"{v:g} s (line {n})" for v, n in by_line)
        raise ParameterError(
            f"{p}: the log sets several time steps ({found}); pass the one of the dumped "
            "stretch with --dt (s)"
        )
    unit_system = units[0] if units else ("si" if first_line.startswith("LIGGGHTS") else "lj")
    if unit_system != "si":
        where = f"line {units[1]}" if units else "no 'units' command, so LAMMPS's default"
        raise ParameterError(
            f"{p}: the log uses 'units {unit_system}' ({where}); collisio needs SI dumps "
            "(units si): convert the dumps, or pass --dt in s if they are SI after all"
        )
    (value,) = values
    if not value > 0:
        raise ParameterError(f"{p}:{values[value]}: timestep {value:g} is not positive; pass --dt")
    return value
