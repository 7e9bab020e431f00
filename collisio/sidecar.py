"""The run sidecar (``run.json``): everything the analysis needs without flags.

The decks write it beside every run; readers of a run (events, observables,
cli) load it with :func:`load_sidecar`.  All values are SI (m, s, kg, Pa).

Coordinates of the bundled silo: ``x`` is horizontal across the silo (walls at
``x = 0`` and ``x = W``), ``y`` is the thin depth axis (walls at ``y = 0`` and
``y = depth``), ``z`` is vertical with gravity along ``-z`` and the base at
``z = base_z``.  The outlet spans ``|x - outlet_center_x| < outlet_width / 2``
on the base.

Schema (``sidecar_version`` 1)::

    {
      "sidecar_version": 1,
      "units": "SI",
      "geometry": {"silo_width": W, "silo_height": H, "depth": ..., "outlet_width": D,
                   "outlet_center_x": ..., "base_z": ..., "removal_depth": 4 d,
                   "box": [[xlo, xhi], [ylo, yhi], [zlo, zhi]], "periodic": [false, false, true],
                   "vertical_axis": "z", "horizontal_axis": "x", "depth_axis": "y"},
      "material": {"diameter": d, "density": rho, "youngs_modulus": Y, "poisson_ratio": nu,
                   "restitution": e, "friction": mu, "wall_friction": mu_w},
      "dt": 1e-5, "gravity": 9.81,
      "n_particles": N,
      "dumps": {"trajectory": {"files": [...], "interval": 1, "first_step": s0, "last_step": s1,
                                "region": [[xlo, xhi], [ylo, yhi], [zlo, zhi]] or null,
                                "format": "%.15g"},
                "sparse": {...}, "contacts": {...} or null, "walls": {...} or null,
                "energy": {"files": [...]}},
      "stages": {"open_step": ..., "record_start_step": ..., "record_end_step": ...,
                 "settle_kinetic_energy": ...},
      "clogs": [{"detected_step": s, "removed_step": s, "n_moved": k,
                 "kinetic_energy": Ek}],
      "liggghts": {"version": "...", "command": [...], "input": "in.silo"},
      "parameters": {... every deck parameter ...},
      "collisio_version": "..."
    }

Paths in ``dumps`` are relative to the sidecar's folder.

The decks also write fields beyond the required ones, which readers may use when
present: ``geometry.walls``, ``material.contact_model``, ``dumps.*.columns`` and
``dumps.*.sorted``, ``dumps.contacts.{compute, filter, rows, rows_before_filter,
frames}``, ``dumps.walls.{units, meaning}``, ``stages.{fill_end_step, settle_step,
check_every, fill_batches, grains_after_batch}``, ``clogs[].z_lowest_in_outlet``,
``clog_detection``, ``liggghts.{log, np, warnings}`` and ``timing`` (wall and CPU
seconds per stage).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from collisio.atomic import write_text
from collisio.errors import SidecarError

__all__ = ["SIDECAR_NAME", "SIDECAR_VERSION", "REQUIRED_KEYS", "find_foreign", "find_sidecar",
           "is_foreign", "load_sidecar", "write_sidecar"]

SIDECAR_NAME = "run.json"
SIDECAR_VERSION = 1

#: Keys every sidecar must have, as dotted paths.
REQUIRED_KEYS: tuple[str, ...] = (
    "sidecar_version",
    "geometry.silo_width",
    "geometry.depth",
    "geometry.outlet_width",
    "geometry.outlet_center_x",
    "geometry.base_z",
    "material.diameter",
    "material.density",
    "material.youngs_modulus",
    "material.poisson_ratio",
    "material.restitution",
    "material.friction",
    "dt",
    "gravity",
    "dumps.trajectory.interval",
    "clogs",
    "liggghts.version",
    "liggghts.command",
)


def _get(d: dict[str, Any], dotted: str) -> Any:
    cur: Any = d
    for part in dotted.split("."):
        if not isinstance(cur, dict) or part not in cur:
            raise KeyError(dotted)
        cur = cur[part]
    return cur


def validate_sidecar(info: dict[str, Any], path: str | os.PathLike[str] = "<memory>") -> None:
    """Raise :class:`SidecarError` naming every missing required key."""
    missing = []
    for key in REQUIRED_KEYS:
        try:
            _get(info, key)
        except KeyError:
            missing.append(key)
    if missing:
        raise SidecarError(
            f"{path}: sidecar lacks {', '.join(missing)}; regenerate it with `collisio simulate` "
            "or pass the geometry with --outlet-width/--outlet-center/--base-z/--dt"
        )
    if info["sidecar_version"] > SIDECAR_VERSION:
        raise SidecarError(
            f"{path}: sidecar_version {info['sidecar_version']} is newer than this collisio "
            f"understands ({SIDECAR_VERSION}); upgrade collisio"
        )


def load_sidecar(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Load and validate a sidecar.

    Parameters
    ----------
    path : path-like
        The ``run.json`` file, or the run folder that holds it.

    Returns
    -------
    dict
        The parsed sidecar, with ``"_dir"`` set to the folder it was read from.
    """
    p = Path(path)
    if p.is_dir():
        p = p / SIDECAR_NAME
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise SidecarError(f"{p}: no sidecar here; run `collisio simulate` or pass flags") from None
    try:
        info = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SidecarError(f"{p}:{exc.lineno}: not valid JSON ({exc.msg})") from None
    validate_sidecar(info, p)
    info["_dir"] = str(p.parent)
    return info


def write_sidecar(info: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Validate and write a sidecar atomically (temporary file, then rename).

    Returns
    -------
    Path
        The file written.
    """
    p = Path(path)
    if p.is_dir():
        p = p / SIDECAR_NAME
    clean = {k: v for k, v in info.items() if not k.startswith("_")}
    validate_sidecar(clean, p)
    write_text(p, json.dumps(clean, indent=2, sort_keys=True) + "\n")
    return p


def is_foreign(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` is a JSON object without ``sidecar_version``: another tool's file.

    A file that is not valid JSON is not called foreign: it may be a damaged
    collisio sidecar, and :func:`load_sidecar` reports it.
    """
    try:
        info = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return not (isinstance(info, dict) and "sidecar_version" in info)


def find_sidecar(dump_paths: list[str | os.PathLike[str]]) -> Path | None:
    """Return the collisio ``run.json`` beside (or one folder above) the first dump, if any.

    A ``run.json`` written by another tool (no ``sidecar_version``, see
    :func:`is_foreign`) is not a sidecar and is passed over; :func:`find_foreign`
    names it.
    """
    if not dump_paths:
        return None
    first = Path(dump_paths[0]).resolve()
    for folder in (first.parent, first.parent.parent):
        cand = folder / SIDECAR_NAME
        if cand.is_file():  # the nearest run.json decides, even a foreign one
            return None if is_foreign(cand) else cand
    return None


def find_foreign(dump_paths: list[str | os.PathLike[str]]) -> Path | None:
    """The first ``run.json`` of another tool beside (or one folder above) the first dump."""
    if not dump_paths:
        return None
    first = Path(dump_paths[0]).resolve()
    for folder in (first.parent, first.parent.parent):
        cand = folder / SIDECAR_NAME
        if cand.is_file():
            return cand if is_foreign(cand) else None
    return None
