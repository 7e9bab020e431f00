"""The one writer of a stacked result folder: ``combined.nc`` and ``table1.json``.

A sweep (``collisio sweep``) and the campaign's write-up (``collisio campaign
--write-up``) both end in a folder with the runs stacked by
:func:`collisio.observables.combine` and their Table I fits, which ``collisio
plot`` and ``collisio report`` read.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from collisio.atomic import write_netcdf, write_text

__all__ = ["COMBINED_NAME", "TABLE1_NAME", "write_combined"]

COMBINED_NAME = "combined.nc"
TABLE1_NAME = "table1.json"


def write_combined(combined: Any, folder: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Write ``combined`` to ``folder/combined.nc`` and its Table I to ``folder/table1.json``.

    Parameters
    ----------
    combined : xarray.Dataset
        Runs stacked by :func:`collisio.observables.combine`.
    folder : path-like
        Output folder (exists).

    Returns
    -------
    list of dict
        The Table I rows (:func:`collisio.report.fitcurves.table1_rows`).
    """
    from collisio.report.fitcurves import table1_rows

    out = Path(folder)
    write_netcdf(combined, out / COMBINED_NAME, engine="netcdf4")
    rows = table1_rows(combined)
    write_text(out / TABLE1_NAME, json.dumps({"rows": rows}, indent=2) + "\n")
    return rows
