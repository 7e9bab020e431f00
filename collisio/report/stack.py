"""Sweep-shaped views of observables datasets (no matplotlib: cheap to import)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from collisio.observables.sweep import SWEEP_DIMS

__all__ = ["SWEEP_DIMS", "as_stacked", "particle_diameter"]


def as_stacked(ds: xr.Dataset) -> xr.Dataset:
    """Give a dataset the sweep dims ``outlet_width``, ``friction``, ``dt``.

    A single run carries them as scalar coordinates; they become length-1
    dimensions.  A combined dataset is returned unchanged (its dims ordered).

    Raises
    ------
    collisio.errors.ParameterError
        If a sweep coordinate is missing (not an observables dataset).
    """
    from collisio.errors import ParameterError

    missing = [d for d in SWEEP_DIMS if d not in ds.coords and d not in ds.dims]
    if missing:
        raise ParameterError(
            f"dataset {ds.attrs.get('source', '<memory>')} lacks the coordinate(s) "
            f"{', '.join(missing)}; pass a dataset written by `collisio analyze` or `sweep`"
        )
    out = ds
    for d in SWEEP_DIMS:
        if d not in out.dims:
            out = out.expand_dims(d)
    return out


def particle_diameter(ds: xr.Dataset) -> float:
    """The particle diameter d (m) of the runs; D is plotted in units of it."""
    from collisio.errors import ParameterError

    if "diameter" in ds.coords or "diameter" in ds:
        values = np.asarray(ds["diameter"].values, dtype=float).ravel()
        values = np.unique(values[np.isfinite(values)])
        if values.size == 1:
            return float(values[0])
        if values.size > 1:
            raise ParameterError(f"runs of different particle diameters {values.tolist()} m "
                                 "cannot share a D/d axis; plot them separately")
    raise ParameterError("dataset has no particle 'diameter'; it is not from collisio analyze")


def _main_dt(ds: xr.Dataset) -> float:
    """The dt with the most runs (the main series); others are the dt checks."""
    n = ds["gamma_per_s"].notnull().sum(dim=[d for d in ds["gamma_per_s"].dims if d != "dt"])
    counts = np.asarray(n.values)
    dts = np.asarray(ds["dt"].values, dtype=float)
    return float(dts[counts == counts.max()].max())  # ties: the largest dt


