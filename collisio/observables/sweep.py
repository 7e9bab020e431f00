"""One-run summaries and multi-run stacking."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from collisio.errors import ParameterError
from collisio.observables.dataset import SUMMARY_KEYS

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["summary", "combine", "SWEEP_DIMS", "PER_RUN_DIMS", "BIN_DIMS"]

#: Dimensions ``combine`` stacks runs along.
SWEEP_DIMS = ("outlet_width", "friction", "dt")
#: Per-run dimensions whose length differs between runs (time series, event lists).
PER_RUN_DIMS = ("frame", "sample", "avalanche", "clog", "window_lag", "particle_lag",
                "discharge_avalanche")
#: Bin dimensions, which must be identical in every run that is combined.
BIN_DIMS = ("u", "lag", "duration", "exit_x")

_INT_KEYS = {"n_frames", "collisions_in_window", "n_clogs"}
#: Summary keys that only a run with an outlet has (None for a window-box run without one).
OUTLET_KEYS = {"v_c_m_per_s", "v_c_m_per_s_stderr", "n_clogs", "flow_rate_per_s",
               "flow_rate_per_s_stderr"}


def summary(ds: xr.Dataset) -> dict[str, Any]:
    """The run's scalar results, keyed as the CLI ``--json`` output.

    Parameters
    ----------
    ds : xarray.Dataset
        One run, from :func:`collisio.observables.analyze_tables`.

    Returns
    -------
    dict
        Exactly the keys of ``SUMMARY_KEYS`` (SI, with units in the key names)
        and ``warnings`` (list of str).  NaN is given as None.
    """
    out: dict[str, Any] = {}
    no_outlet = ds.attrs.get("outlet") == "none"
    for key in SUMMARY_KEYS:
        if key not in ds:
            raise ParameterError(f"dataset has no variable {key!r}: not a collisio run dataset")
        if no_outlet and key in OUTLET_KEYS:
            out[key] = None
            continue
        value = ds[key].values
        if value.ndim:
            raise ParameterError(
                f"{key!r} is not a scalar (dims {ds[key].dims}); summarize one run at a time"
            )
        if key in _INT_KEYS:
            out[key] = int(value)
        else:
            f = float(value)
            out[key] = None if math.isnan(f) else f
    out["warnings"] = list(json.loads(ds.attrs.get("warnings", "[]")))
    return out


def combine(datasets: Iterable[xr.Dataset], *, series: bool = False) -> xr.Dataset:
    """Stack runs along outlet width D, friction mu and time step dt.

    Parameters
    ----------
    datasets : iterable of xarray.Dataset
        Runs from :func:`analyze_tables`, each with scalar coords ``outlet_width``,
        ``friction``, ``dt``; no two runs may share all three.
    series : bool
        Keep the per-run series (dims ``frame``, ``sample``, ``avalanche``,
        ``clog``, ``window_lag``, ``particle_lag``, ``discharge_avalanche``), padded with NaN to the
        longest run.  By default they are dropped: only scalars, PDFs and
        profiles are stacked.

    Returns
    -------
    xarray.Dataset
        Dims ``outlet_width`` (m), ``friction`` (1), ``dt`` (s), plus the bin
        dims; combinations that were not run are NaN.  The attr ``runs`` holds
        each run's provenance (JSON list).

    Raises
    ------
    ParameterError
        No datasets, a dataset without the sweep coords, or duplicated runs.
    """
    import xarray as xr

    runs = list(datasets)
    if not runs:
        raise ParameterError("combine needs at least one dataset")
    for dim in BIN_DIMS:
        ref = runs[0][dim].values if dim in runs[0].coords else None
        for n, ds in enumerate(runs[1:], start=1):
            here = ds[dim].values if dim in ds.coords else None
            same = (ref is None and here is None) or (
                ref is not None and here is not None and ref.shape == here.shape
                and np.allclose(ref, here, rtol=1e-12, atol=0))
            if not same:
                raise ParameterError(
                    f"datasets 0 and {n} have different {dim!r} bins: analyze every run with "
                    "the same bins (lag, duration, u, exit profile) before combining"
                )
    seen: dict[tuple[float, float, float], int] = {}
    prepared = []
    provenance = []
    for n, ds in enumerate(runs):
        missing = [c for c in SWEEP_DIMS if c not in ds.coords]
        if missing:
            raise ParameterError(f"dataset {n} lacks coordinate(s) {missing}")
        key = tuple(float(ds[c]) for c in SWEEP_DIMS)
        if key in seen:
            raise ParameterError(
                f"datasets {seen[key]} and {n} are the same run point (D={key[0]:g} m, "
                f"mu={key[1]:g}, dt={key[2]:g} s); combine runs that differ in D, mu or dt"
            )
        seen[key] = n
        provenance.append({k: ds.attrs.get(k) for k in ("collisio_version", "inputs",
                                                        "parameters", "window")})
        if not series:
            ds = ds.drop_dims([d for d in PER_RUN_DIMS if d in ds.dims])
        else:
            # Per-run coordinates (frame_time, sample_time, ...) differ between runs: they
            # become variables stacked like the series, on a positional index.
            per_run = [c for c in ds.coords if c not in SWEEP_DIMS
                       and set(ds[c].dims) & set(PER_RUN_DIMS)]
            ds = ds.reset_coords(per_run)
            ds = ds.assign_coords({d: np.arange(ds.sizes[d]) for d in PER_RUN_DIMS if d in ds.dims})
        attrs = {c: ds[c].attrs for c in SWEEP_DIMS}
        ds = ds.drop_vars(list(SWEEP_DIMS)).expand_dims({c: [key[i]] for i, c in
                                                          enumerate(SWEEP_DIMS)})
        for c in SWEEP_DIMS:
            ds[c].attrs.update(attrs[c])
        prepared.append(ds)
    try:
        out = xr.merge(prepared, join="outer", compat="no_conflicts",
                       combine_attrs="drop_conflicts")
    except xr.MergeError as exc:
        raise ParameterError(
            f"runs cannot be stacked ({str(exc).splitlines()[0]}): analyze them with the same "
            "bins (lag, duration, u, exit profile)"
        ) from None
    out = out.sortby(list(SWEEP_DIMS))
    for c in ("diameter",):
        if c in out.coords and out[c].dims:
            out = out.set_coords(c)
    out.attrs["runs"] = json.dumps(provenance, default=str)
    out.attrs["title"] = "collisio observables of a sweep of runs"
    return out
