"""The LIGGGHTS/LAMMPS log of a run: where it is, and the parameters it sets.

LIGGGHTS and LAMMPS echo every input line of the run into ``log.liggghts`` /
``log.lammps``; collisio reads from it, for dumps that came without a
``run.json`` sidecar (:func:`read_log`):

- ``units`` (collisio needs ``si``; LIGGGHTS's default is si, LAMMPS's lj);
- ``timestep``;
- the particle density: ``fix ... particletemplate/sphere ... density constant
  RHO`` (LIGGGHTS), ``set ... density RHO`` (LAMMPS), or a ``fix ...
  property/global density... peratomtype|scalar RHO``;
- gravity: ``fix ... gravity G vector ...`` (its magnitude G).

Only numeric values count: ``timestep ${dt}`` is followed in the log by its
echo with the variable substituted.
"""

from __future__ import annotations

import logging
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from collisio.errors import ParameterError

__all__ = ["LOG_NAMES", "RunLog", "find_log", "read_log", "timestep_from_log"]

log = logging.getLogger(__name__)

#: Log names looked for beside the dumps, in this order (then ``*.log``).
LOG_NAMES: tuple[str, ...] = ("log.liggghts", "log.lammps")

_TIMESTEP = re.compile(r"^\s*timestep\s+(\S+)")
_UNITS = re.compile(r"^\s*units\s+(\S+)")
_DENSITY = (
    re.compile(r"^\s*fix\s+\S+\s+\S+\s+particletemplate/\S+\s.*?\bdensity\s+constant\s+(\S+)"),
    re.compile(r"^\s*set\s+\S+\s+\S+\s.*?\bdensity\s+(\S+)"),
    re.compile(r"^\s*fix\s+\S+\s+\S+\s+property/global\s+\w*density\w*\s+"
               r"(?:peratomtype|scalar)\s+(\S+)"),
)
_GRAVITY = re.compile(r"^\s*fix\s+\S+\s+\S+\s+gravity\s+(\S+)")


@dataclass(frozen=True)
class RunLog:
    """What a LIGGGHTS/LAMMPS log says about its run.

    Attributes
    ----------
    path : Path
        The log.
    units : str
        The unit system (``units`` command; ``si`` for LIGGGHTS without one,
        ``lj`` for LAMMPS without one).
    units_line : int or None
        Line of the ``units`` command.
    timesteps, densities, gravities : dict of float to int
        Each distinct numeric value set in the log, with the line of its first
        occurrence (time step s, density kg/m³, gravity m/s²).
    """

    path: Path
    units: str
    units_line: int | None = None
    timesteps: dict[float, int] = field(default_factory=dict)
    densities: dict[float, int] = field(default_factory=dict)
    gravities: dict[float, int] = field(default_factory=dict)

    def check_si(self, flag: str) -> None:
        """Raise :class:`ParameterError` (naming ``flag``) unless the log is SI."""
        if self.units != "si":
            where = (f"line {self.units_line}" if self.units_line
                     else "no 'units' command, so LAMMPS's default")
            raise ParameterError(
                f"{self.path}: the log uses 'units {self.units}' ({where}); collisio needs "
                f"SI dumps (units si): convert the dumps, or pass {flag} in SI if they are "
                "SI after all")

    def timestep(self) -> float:
        """The one time step the log sets, s.

        Raises
        ------
        ParameterError
            If the log sets none, several different ones, or is not SI.
        """
        p, values = self.path, self.timesteps
        if not values:
            raise ParameterError(f"{p}: the log has no numeric 'timestep' command; pass --dt (s)")
        if len(values) > 1:
            by_line = sorted(values.items(), key=lambda t: t[1])
            found = ", ".join(f"{v:g} s (line {n})" for v, n in by_line)
            raise ParameterError(
                f"{p}: the log sets several time steps ({found}); pass the one of the dumped "
                "stretch with --dt (s)")
        self.check_si("--dt")
        (value,) = values
        if not value > 0:
            raise ParameterError(
                f"{p}:{values[value]}: timestep {value:g} is not positive; pass --dt")
        return value

    def _single(self, values: dict[float, int], what: str, flag: str) -> float | None:
        if not values:
            return None
        if len(values) > 1:
            found = ", ".join(f"{v:g} (line {n})" for v, n in sorted(values.items(),
                                                                      key=lambda t: t[1]))
            log.warning("%s: the log sets several %s (%s); not taking any: pass %s",
                        self.path, what, found, flag)
            return None
        self.check_si(flag)
        (value,) = values
        return value if value > 0 else None

    def density(self) -> float | None:
        """The particle density, kg/m³ (None: not set, or several different ones)."""
        return self._single(self.densities, "particle densities", "--density (kg/m3)")

    def gravity(self) -> float | None:
        """The magnitude of gravity, m/s² (None: no ``fix gravity``, or several)."""
        return self._single(self.gravities, "gravities", "--gravity")


def read_log(path: str | os.PathLike[str]) -> RunLog:
    """Read the units, time step, density and gravity a LIGGGHTS/LAMMPS log sets.

    Parameters
    ----------
    path : path-like
        A ``log.liggghts`` / ``log.lammps`` file.

    Returns
    -------
    RunLog

    Raises
    ------
    ParameterError
        If the log cannot be read.
    """
    p = Path(path)
    units: tuple[str, int] | None = None
    first_line = ""
    found: dict[str, dict[float, int]] = {"dt": {}, "rho": {}, "g": {}}

    def note(key: str, text: str, lineno: int) -> None:
        try:
            value = float(text)
        except ValueError:  # "${dt}" or "v_dt": the substituted echo follows
            return
        found[key].setdefault(value, lineno)

    try:
        with p.open(errors="replace") as fh:
            for lineno, line in enumerate(fh, start=1):
                if lineno == 1:
                    first_line = line
                text = line.split("#", 1)[0]
                if not text.strip():
                    continue
                m = _UNITS.match(text)
                if m:
                    units = (m.group(1), lineno)
                    continue
                m = _TIMESTEP.match(text)
                if m:
                    note("dt", m.group(1), lineno)
                    continue
                m = _GRAVITY.match(text)
                if m:
                    note("g", m.group(1), lineno)
                    continue
                for rx in _DENSITY:
                    m = rx.match(text)
                    if m:
                        note("rho", m.group(1), lineno)
                        break
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read the log ({exc.strerror}); pass --dt") from None
    unit_system = units[0] if units else ("si" if first_line.startswith("LIGGGHTS") else "lj")
    return RunLog(p, unit_system, units[1] if units else None, found["dt"], found["rho"],
                  found["g"])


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
    return read_log(path).timestep()
