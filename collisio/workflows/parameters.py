"""The single resolver of a run's parameters: flags > sidecar > log > dump.

The analysis needs the time step ``dt`` (s) and the outlet geometry (outlet
width, outlet centre, base height; m), and the particle diameter.  They are
taken, in this order of precedence, from

1. command-line flags (``--dt``, ``--outlet-width``, ``--outlet-center``,
   ``--base-z``, and for the material ``--diameter``, ``--density``,
   ``--friction``), all SI;
2. the collisio sidecar (``run.json`` with ``sidecar_version``) beside, or one
   folder above, the dumps; a ``run.json`` of another tool is ignored with one
   warning (a damaged collisio sidecar is an error);
3. the LIGGGHTS/LAMMPS log beside the dumps (``log.liggghts``, ``log.lammps``
   or the only ``*.log``; :func:`collisio.readers.log.read_log`): ``timestep``,
   the density (``particletemplate/sphere ... density constant``, ``set ...
   density``, ``fix property/global``), gravity (``fix gravity``), and its
   ``units``, which must be SI;
4. the dump's own columns: the diameter from a uniform ``radius``/``diameter``,
   the density from a ``mass`` column with it.

The density is needed only where the mass is: the kinetic-energy clog rule
and the mass flow rate.  Without one from anywhere it is NaN, those parts are
skipped, and the observables say so in one warning that names ``--density``.
Anything else still missing is a :class:`~collisio.errors.ParameterError` that
names the flag to pass.  :attr:`RunParameters.provenance` records where each value came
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
from collisio.readers.log import RunLog, find_log, read_log
from collisio.sidecar import SIDECAR_NAME, find_foreign, find_sidecar, load_sidecar

__all__ = ["RunParameters", "resolve_dumps", "resolve_run_parameters"]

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
        Particle density, kg/m³; NaN when unknown (no mass: the kinetic-energy
        clog rule and the mass flow rate are skipped).
    friction : float
        Friction coefficient μ (1); NaN when unknown.
    sidecar : dict or None
        The loaded sidecar, if one was found.
    sources : dict of str to str
        For each parameter name, ``"flag"``, ``"sidecar"``, ``"log <path>"``,
        ``"dump radius"`` or ``"dump mass"``.
    gravity : float
        Magnitude of gravity, m/s²; NaN when neither the sidecar nor the log
        gives it (the observables then use 9.81).
    notes : tuple of str
        Warnings raised while resolving (a foreign ``run.json`` ignored).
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
    gravity: float = float("nan")
    notes: tuple[str, ...] = ()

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
        mat["diameter"] = self.diameter
        if self.density == self.density:
            mat["density"] = self.density
        else:
            mat.pop("density", None)
        if self.friction == self.friction:  # not NaN
            mat["friction"] = self.friction
        return mat

    def overrides(self) -> dict[str, float]:
        """Keywords for :func:`collisio.observables.analyze_tables` (SI)."""
        out = {"dt": self.dt, "outlet_width": self.outlet_width,
               "outlet_center_x": self.outlet_center_x, "base_z": self.base_z,
               "diameter": self.diameter}
        for name in ("density", "friction", "gravity"):
            value = getattr(self, name)
            if value == value:  # not NaN
                out[name] = value
        return out


def _positive(name: str, value: float | None) -> None:
    if value is not None and not value > 0:
        raise ParameterError(f"--{name} must be positive (SI units), got {value!r}")


def _diameter_from_dump(dump_paths: list[str | os.PathLike[str]]) -> float | None:
    """2 × the radius of the first frame when every particle has the same one."""
    return _from_dump(dump_paths)[0]


def _from_dump(dump_paths: list[str | os.PathLike[str]]) -> tuple[float | None, float | None]:
    """``(diameter, density)`` from the first frame's uniform radius and mass columns (m, kg/m³).

    Either is None when the column is missing or not uniform (the density
    needs both a uniform radius and a uniform mass).
    """
    import numpy as np

    from collisio.readers import open_dump

    try:
        first = open_dump([str(p) for p in dump_paths]).first()
    except StopIteration:
        return None, None

    def uniform(name: str) -> float | None:
        if name not in first.columns:
            return None
        a = np.asarray(first.columns[name], dtype=float)
        if a.size == 0 or not np.all(a == a[0]) or not a[0] > 0:
            return None
        return float(a[0])

    r, m = uniform("radius"), uniform("mass")
    d = None if r is None else 2 * r
    rho = None if d is None or m is None else m / (np.pi * d**3 / 6.0)
    return d, rho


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
    outlet: bool = True,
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
    outlet : bool
        False for a ``--window-box`` run: the outlet's width, centre and base
        may be missing (NaN).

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
    notes: list[str] = []
    if sidecar is None:
        side_path = find_sidecar(list(dump_paths))
        foreign = find_foreign(list(dump_paths)) if side_path is None else None
        if foreign is not None:
            notes.append(f"{foreign}: not a collisio sidecar (no sidecar_version), ignored; "
                         "the parameters come from the flags, the log and the dump")
            log.warning("%s", notes[-1])
    else:
        side_path = Path(sidecar)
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
        ("dt", dt, info or {}, "dt"),
        ("gravity", None, info or {}, "gravity"),
    ):
        if flag_value is not None:
            values[name], sources[name] = float(flag_value), "flag"
            if key in table and float(table[key]) != float(flag_value):
                log.warning("--%s %g overrides the sidecar's %s = %g", name.replace("_", "-"),
                            flag_value, key, table[key])
        elif table.get(key) is not None:
            values[name], sources[name] = float(table[key]), "sidecar"
        else:
            values[name] = None
    # the log beside the dumps: read only when it has something still missing to give
    if info is None and any(values[k] is None for k in ("dt", "density", "gravity")):
        log_path = find_log(list(dump_paths))
        run_log: RunLog | None = read_log(log_path) if log_path is not None else None
        if run_log is not None:
            for name, get in (("dt", run_log.timestep), ("density", run_log.density),
                              ("gravity", run_log.gravity)):
                if values[name] is None:
                    value = get()
                    if value is not None:
                        values[name], sources[name] = value, f"log {log_path}"
    # the dump's own columns
    if values["diameter"] is None and dump_diameter is not None:
        values["diameter"], sources["diameter"] = dump_diameter, "dump radius"
    if values["diameter"] is None or values["density"] is None:
        d, rho = _from_dump(dump_paths)
        if values["diameter"] is None and d is not None:
            values["diameter"], sources["diameter"] = d, "dump radius"
        if values["density"] is None and rho is not None:
            values["density"], sources["density"] = rho, "dump mass"
    flags = {"dt": "--dt (s)", "outlet_width": "--outlet-width (m)",
             "outlet_center_x": "--outlet-center (m)", "base_z": "--base-z (m)",
             "diameter": "--diameter (m)"}
    if not outlet:  # a window-box run: no outlet needed (NaN: its observables are null)
        for k in ("outlet_width", "outlet_center_x", "base_z"):
            if values.get(k) is None:
                values[k], sources[k] = float("nan"), "none (window box)"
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

    def value_or_nan(name: str) -> float:
        v = values.get(name)
        return float("nan") if v is None else float(v)

    return RunParameters(
        dt=float(values["dt"]),  # type: ignore[arg-type]
        outlet_width=float(values["outlet_width"]),  # type: ignore[arg-type]
        outlet_center_x=float(values["outlet_center_x"]),  # type: ignore[arg-type]
        base_z=float(values["base_z"]),  # type: ignore[arg-type]
        diameter=float(values["diameter"]),  # type: ignore[arg-type]
        density=value_or_nan("density"),
        friction=value_or_nan("friction"),
        sidecar=info,
        sources=sources,
        gravity=value_or_nan("gravity"),
        notes=tuple(notes),
    )


def resolve_dumps(paths: list[str | os.PathLike[str]]) -> list[str]:
    """The trajectory dump files of what the user named: files, globs, or one run folder.

    A run folder gives the trajectory its collisio sidecar lists
    (``dumps.trajectory.files``), else the dumps recognised by content
    (:func:`collisio.readers.paths.find_trajectory`: not logs, not ``dump
    local`` contact files, not the sparse snapshot dump).

    Raises
    ------
    DumpFormatError
        A path does not exist, a folder holds no or several candidate
        trajectories (listed), or a folder is given with other paths.
    SidecarError
        The folder's collisio sidecar lists dumps that do not exist.
    """
    from collisio.errors import DumpFormatError, SidecarError
    from collisio.readers.paths import expand_paths, find_trajectory
    from collisio.sidecar import is_foreign

    items = [os.fspath(p) for p in paths]
    if len(items) != 1 or not os.path.isdir(items[0]):
        # files (one stat each, in expand_paths: a series has a file a frame); a folder
        # among them is told apart only when they do not all expand
        try:
            return expand_paths(items)
        except DumpFormatError:
            if not any(os.path.isdir(p) for p in items):
                raise
    folders = [p for p in items if os.path.isdir(p)]
    if len(items) > 1:
        raise DumpFormatError(folders[0], None, "a run folder is one run: give it alone, or "
                              "give the dump files of the run instead")
    folder = Path(folders[0])
    side = folder / SIDECAR_NAME
    if side.is_file() and not is_foreign(side):
        info = load_sidecar(side)
        files = ((info.get("dumps") or {}).get("trajectory") or {}).get("files") or []
        if files:
            out = [str(folder / f) for f in files]
            gone = [f for f in out if not os.path.isfile(f)]
            if gone:
                raise SidecarError(f"{side}: trajectory dump {gone[0]} does not exist; was "
                                   "the run moved or its dumps dropped?")
            return out
    return find_trajectory(folder)
