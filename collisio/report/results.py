"""Find and load results: one run's ``observables.nc`` or a sweep's ``combined.nc``.

``RESULTS`` for ``collisio plot`` / ``report`` is a netCDF file written by
collisio, an ``analyze`` output folder (``observables.nc``), or a ``sweep``
output folder (``combined.nc`` and ``table1.json``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from collisio.errors import ParameterError

__all__ = ["Results", "load_results", "COMBINED_NAME", "TABLE1_NAME", "table1_from_json"]

COMBINED_NAME = "combined.nc"
TABLE1_NAME = "table1.json"
RUN_NAME = "observables.nc"


@dataclass
class Results:
    """Loaded results.

    Attributes
    ----------
    dataset : xarray.Dataset
        One run, or runs stacked along outlet_width, friction, dt.
    path : Path
        The netCDF file read.
    is_sweep : bool
        Whether the dataset has the sweep dims.
    table1 : dict
        collisio's Table-I fits, ``{(row key, friction): (value, stderr)}`` in
        the paper's units (empty when there are none).
    summary : dict or None
        One run's ``--json`` summary, when ``summary.json`` is beside it.
    """

    dataset: Any
    path: Path
    is_sweep: bool
    table1: dict[tuple[str, float], tuple[float, float | None]] = field(default_factory=dict)
    summary: dict[str, Any] | None = None


def table1_from_json(path: str | os.PathLike[str]) -> dict[tuple[str, float], tuple[float, Any]]:
    """Read ``table1.json`` (``{"rows": [{"key", "friction", "value", "stderr"}]}``)."""
    data = json.loads(Path(path).read_text())
    return {(r["key"], float(r["friction"])): (float(r["value"]),
                                               None if r.get("stderr") is None
                                               else float(r["stderr"]))
            for r in data.get("rows", []) if r.get("value") is not None}


def load_results(path: str | os.PathLike[str]) -> Results:
    """Load ``RESULTS`` (see the module docstring).

    Raises
    ------
    ParameterError
        If the path does not exist or holds no collisio results.
    """
    import xarray as xr

    p = Path(path)
    if not p.exists():
        raise ParameterError(f"{p}: no such file or folder; pass the output folder of "
                             "`collisio analyze` or `collisio sweep`, or a .nc file")
    folder = p if p.is_dir() else p.parent
    if p.is_dir():
        for name in (COMBINED_NAME, RUN_NAME):
            if (p / name).is_file():
                p = p / name
                break
        else:
            raise ParameterError(f"{folder}: holds neither {COMBINED_NAME} nor {RUN_NAME}; run "
                                 "`collisio analyze -o` or `collisio sweep -o` into it first")
    try:
        ds = xr.load_dataset(p)
    except (OSError, ValueError) as exc:
        raise ParameterError(f"{p}: not a readable netCDF file ({exc})") from None
    is_sweep = "outlet_width" in ds.dims
    if not is_sweep and "outlet_width" not in ds.coords:
        raise ParameterError(f"{p}: not a collisio observables dataset (no outlet_width); "
                             "pass the output of `collisio analyze` or `collisio sweep`")
    table1 = {}
    if (folder / TABLE1_NAME).is_file():
        table1 = table1_from_json(folder / TABLE1_NAME)
    summary = None
    if (folder / "summary.json").is_file() and not is_sweep:
        summary = json.loads((folder / "summary.json").read_text()).get("summary")
    return Results(ds, p, is_sweep, table1, summary)
