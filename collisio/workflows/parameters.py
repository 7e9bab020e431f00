"""The single resolver of a run's parameters: flags > sidecar > log > dump.

The analysis needs the time step ``dt`` (s) and the outlet geometry (outlet
width, outlet centre, base height; m).  They are taken, in this order of
precedence, from

1. command-line flags (``--dt``, ``--outlet-width``, ``--outlet-center``,
   ``--base-z``, and for the material ``--diameter``, ``--density``,
   ``--friction``), all SI;
2. the run sidecar (``run.json``) beside, or one folder above, the dumps;
3. for ``dt``: the ``timestep`` command echoed in a LIGGGHTS/LAMMPS log
   beside the dumps (``log.liggghts``, ``log.lammps`` or ``*.log``); for the
   diameter: the dump's ``radius``/``diameter`` column when all particles
   have the same size.

Anything still missing is a :class:`~collisio.errors.ParameterError` that names
the flag to pass.  :attr:`RunParameters.provenance` records where each value came
from (``flag``, ``sidecar``, ``log`` or ``dump``, and which file).

This is the only place that decides the parameters of a run; the extraction
and the observables take the resolved values (:meth:`RunParameters.geometry`,
:meth:`RunParameters.material`, :meth:`RunParameters.overrides`).
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from collisio.errors import ParameterError
from collisio.readers.log import find_log, timestep_from_log
from collisio.sidecar import SIDECAR_NAME, find_sidecar, load_sidecar

__all__ = ["RunParameters", "resolve_run_parameters"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunParameters:
    """Parameters of one run, each with where it came from.

    Attributes
    ----------
    dt : float
        Integration time step, s.
    outlet_width : float
        Outlet width D, m.
    outlet_center_x : float
        x of the outlet centre, m.
    base_z : float
        z of the silo base, m.
    diameter : float
        Particle diameter d, m.
    density : float
        Particle density, kg/m³.
    friction : float
        Friction coefficient μ (1); NaN when unknown.
    sidecar : dict or None
        The loaded sidecar, if one was found.
    sources : dict of str to str
        For each parameter name, ``"flag"``, ``"sidecar"``, ``"log <path>"``
        or ``"dump radius"``.
    """

    dt: float
    outlet_width: float
    outlet_center_x: float
    base_z: float
    diameter: float
    density: float
    friction: float = float("nan")
    sidecar: dict[str, Any] | None = None
    sources: dict[str, str] = field(default_factory=dict)

    @property
    def provenance(self) -> dict[str, dict[str, Any]]:
        """Where each resolved value came from.

        Returns
        -------
        dict
            ``{name: {"value": float, "source": "flag" | "sidecar" | "log" | "dump",
            "file": str or None}}`` for every parameter that has a value (``file``:
            the sidecar or log it was read from).
        """
        folder = (self.sidecar or {}).get("_dir")
        out: dict[str, dict[str, Any]] = {}
        for name, src in self.sources.items():
            kind, _, where = src.partition(" ")
            if kind == "log":
                file = where
            elif kind == "sidecar":
                file = None if folder is None else str(Path(folder) / SIDECAR_NAME)
            else:
                file = None
            out[name] = {"value": getattr(self, name), "source": kind, "file": file}
        return out

    def geometry(self) -> dict[str, float]:
        """The geometry as sidecar-style keys (m), the sidecar's other keys kept."""
        geo = dict((self.sidecar or {}).get("geometry") or {})
        geo.update(outlet_width=self.outlet_width, outlet_center_x=self.outlet_center_x,
                   base_z=self.base_z)
        return geo

    def material(self) -> dict[str, float]:
        """The material as sidecar-style keys (SI), the sidecar's other keys kept."""
        mat = dict((self.sidecar or {}).get("material") or {})
        mat.update(diameter=self.diameter, density=self.density)
        if self.friction == self.friction:  # not NaN
            mat["friction"] = self.friction
        return mat

    def overrides(self) -> dict[str, float]:
        """Keywords for :func:`collisio.observables.analyze_tables` (SI)."""
        out = {"dt": self.dt, "outlet_width": self.outlet_width,
               "outlet_center_x": self.outlet_center_x, "base_z": self.base_z,
               "diameter": self.diameter, "density": self.density}
        if self.friction == self.friction:
            out["friction"] = self.friction
        return out


def _positive(name: str, value: float | None) -> None:
    if value is not None and not value > 0:
        raise ParameterError(f"--{name} must be positive (SI units), got {value!r}")


def _diameter_from_dump(dump_paths: list[str | os.PathLike[str]]) -> float | None:
    """2 × the radius of the first frame when every particle has the same one."""
    import numpy as np

    from collisio.readers import open_dump

    try:
        first = open_dump([str(p) for p in dump_paths]).first()
        radius = np.asarray(first.radius, dtype=float)
    except (KeyError, StopIteration):
        return None
    if radius.size == 0 or not np.all(radius == radius[0]) or not radius[0] > 0:
        return None
    return float(2 * radius[0])


def resolve_run_parameters(
    dump_paths: list[str | os.PathLike[str]],
    *,
    dt: float | None = None,
    outlet_width: float | None = None,
    outlet_center: float | None = None,
    base_z: float | None = None,
    diameter: float | None = None,
    density: float | None = None,
    friction: float | None = None,
    sidecar: str | os.PathLike[str] | None = None,
    dump_diameter: float | None = None,
) -> RunParameters:
    """Combine flags, sidecar, log and dump into the parameters of one run.

    Parameters
    ----------
    dump_paths : list of path-like
        The dump files of the run (the sidecar and log are looked for beside
        the first one).
    dt : float, optional
        Time step, s (``--dt``).
    outlet_width : float, optional
        Outlet width D, m (``--outlet-width``).
    outlet_center : float, optional
        x of the outlet centre, m (``--outlet-center``).
    base_z : float, optional
        z of the base, m (``--base-z``).
    diameter : float, optional
        Particle diameter, m (``--diameter``; default the sidecar's, else the
        dump's uniform radius × 2).
    density : float, optional
        Particle density, kg/m³ (``--density``).
    friction : float, optional
        Friction coefficient μ (``--friction``; only labels the run).
    sidecar : path-like, optional
        An explicit sidecar; by default :func:`collisio.sidecar.find_sidecar`.
    dump_diameter : float, optional
        The dumps' uniform diameter (radius x 2), m, when it is already known
        for these very files (a previous run's ``summary.json``, see
        :func:`collisio.workflows.run.known_dump_diameter`): used instead of
        reading the first frame again when neither the flag nor the sidecar
        gives the diameter.

    Returns
    -------
    RunParameters

    Raises
    ------
    ParameterError
        If a parameter is not positive or cannot be found anywhere.
    SidecarError
        If a sidecar exists but is malformed.
    """
    for name, value in (("dt", dt), ("outlet-width", outlet_width), ("diameter", diameter),
                        ("density", density)):
        _positive(name, value)
    if friction is not None and not friction >= 0:
        raise ParameterError(f"--friction must be >= 0, got {friction!r}")
    side_path = Path(sidecar) if sidecar is not None else find_sidecar(list(dump_paths))
    info = load_sidecar(side_path) if side_path is not None else None
    geo = info["geometry"] if info else {}
    mat = info["material"] if info else {}
    sources: dict[str, str] = {}
    values: dict[str, float | None] = {}
    for name, flag_value, table, key in (
        ("outlet_width", outlet_width, geo, "outlet_width"),
        ("outlet_center_x", outlet_center, geo, "outlet_center_x"),
        ("base_z", base_z, geo, "base_z"),
        ("diameter", diameter, mat, "diameter"),
        ("density", density, mat, "density"),
        ("friction", friction, mat, "friction"),
    ):
        if flag_value is not None:
            values[name], sources[name] = float(flag_value), "flag"
            if key in table and float(table[key]) != float(flag_value):
                log.warning("--%s %g overrides the sidecar's %s = %g", name.replace("_", "-"),
                            flag_value, key, table[key])
        elif key in table:
            values[name], sources[name] = float(table[key]), "sidecar"
        else:
            values[name] = None
    if values["diameter"] is None:
        d = dump_diameter if dump_diameter is not None else _diameter_from_dump(dump_paths)
        if d is not None:
            values["diameter"], sources["diameter"] = d, "dump radius"
    if dt is not None:
        values["dt"], sources["dt"] = float(dt), "flag"
    elif info is not None:
        values["dt"], sources["dt"] = float(info["dt"]), "sidecar"
    else:
        log_path = find_log(list(dump_paths))
        if log_path is not None:
            values["dt"], sources["dt"] = timestep_from_log(log_path), f"log {log_path}"
        else:
            values["dt"] = None
    flags = {"dt": "--dt (s)", "outlet_width": "--outlet-width (m)",
             "outlet_center_x": "--outlet-center (m)", "base_z": "--base-z (m)",
             "diameter": "--diameter (m)", "density": "--density (kg/m3)"}
    missing = [flag for k, flag in flags.items() if values.get(k) is None]
    if missing:
        first = Path(dump_paths[0]) if dump_paths else Path(".")
        if info is not None:
            hint = f"the sidecar {side_path} lacks them"
        elif values["dt"] is None:
            hint = f"no run.json sidecar and no log.liggghts/log.lammps beside {first}"
        else:
            hint = f"no run.json sidecar beside {first}"
        raise ParameterError(f"{hint}; pass {', '.join(missing)}")
    return RunParameters(
        dt=float(values["dt"]),  # type: ignore[arg-type]
        outlet_width=float(values["outlet_width"]),  # type: ignore[arg-type]
        outlet_center_x=float(values["outlet_center_x"]),  # type: ignore[arg-type]
        base_z=float(values["base_z"]),  # type: ignore[arg-type]
        diameter=float(values["diameter"]),  # type: ignore[arg-type]
        density=float(values["density"]),  # type: ignore[arg-type]
        friction=float("nan") if values["friction"] is None else float(values["friction"]),
        sidecar=info,
        sources=sources,
    )
