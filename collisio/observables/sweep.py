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

__all__ = ["summary", "combine", "average_replicates", "SWEEP_DIMS", "PER_RUN_DIMS",
           "BIN_DIMS", "REPLICATE_DIM"]

#: Dimensions ``combine`` stacks runs along.
SWEEP_DIMS = ("outlet_width", "friction", "dt")
#: Per-run dimensions whose length differs between runs (time series, event lists).
PER_RUN_DIMS = ("frame", "sample", "avalanche", "clog", "window_lag", "particle_lag",
                "discharge_avalanche")
#: Bin dimensions, which must be identical in every run that is combined.
BIN_DIMS = ("u", "lag", "duration", "exit_x")
#: Dimension along which the replicates of one run point (other seeds) are stacked.
REPLICATE_DIM = "run"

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


def average_replicates(runs: list[xr.Dataset]) -> xr.Dataset:
    """Average replicates of one run point (same D, mu, dt; other seeds).

    Each run's variables are stacked along :data:`REPLICATE_DIM`; every variable
    becomes the mean over the replicates (NaN ignored), and every variable
    ``X`` with an ``X_stderr`` gets as its error the replicates' spread, the
    standard error of their mean ``std(X, ddof=1) / sqrt(n)`` (with one finite
    replicate, that replicate's own error).  The per-replicate values of the
    scalars are kept as ``X_replicates`` (dim ``run``), and ``n_replicates``
    counts them.  Per-run series must have been dropped.

    Parameters
    ----------
    runs : list of xarray.Dataset
        The replicates (without per-run series dims).

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr

    stacked = xr.concat(runs, dim=REPLICATE_DIM, data_vars="all", coords="minimal",
                        compat="override", join="outer", combine_attrs="drop_conflicts")
    mean = stacked.mean(REPLICATE_DIM, skipna=True, keep_attrs=True)
    n_rep = len(runs)
    for name in list(stacked.data_vars):
        err = f"{name}_stderr"
        var = stacked[name]
        if not np.issubdtype(var.dtype, np.number):
            continue
        if err in stacked.data_vars:
            n = var.count(REPLICATE_DIM)
            spread = var.std(REPLICATE_DIM, ddof=1, skipna=True) / np.sqrt(n.where(n > 0))
            own = stacked[err].mean(REPLICATE_DIM, skipna=True)
            mean[err] = spread.where(n >= 2, own)
            mean[err].attrs.update(stacked[err].attrs)
            mean[err].attrs["error"] = ("spread of the replicates, std(ddof=1)/sqrt(n), "
                                        "where n >= 2; else the run's own standard error")
        if var.dims == (REPLICATE_DIM,):
            mean[f"{name}_replicates"] = var.assign_attrs(
                {**var.attrs, "long_name": f"{var.attrs.get('long_name', name)}, per replicate"})
    mean["n_replicates"] = xr.DataArray(n_rep, attrs={"units": "1",
                                                      "long_name": "replicates averaged"})
    for c in stacked.coords:
        if REPLICATE_DIM not in stacked[c].dims and c not in mean.coords:
            mean = mean.assign_coords({c: stacked[c]})
    mean = mean.assign_coords({REPLICATE_DIM: xr.DataArray(
        np.arange(n_rep), dims=(REPLICATE_DIM,),
        attrs={"units": "1", "long_name": "replicate index at the run point"})})
    return mean


def combine(datasets: Iterable[xr.Dataset], *, series: bool = False) -> xr.Dataset:
    """Stack runs along outlet width D, friction mu and time step dt.

    Replicates (runs that share D, mu and dt, e.g. other seeds) are averaged
    (:func:`average_replicates`): their mean, with their spread as the error,
    takes the run point's place, so Table I's fits use all of them; their
    values are kept along the ``run`` dimension (``<name>_replicates``), and
    ``n_replicates`` counts them at each point.

    Parameters
    ----------
    datasets : iterable of xarray.Dataset
        Runs from :func:`analyze_tables`, each with scalar coords ``outlet_width``,
        ``friction``, ``dt``.
    series : bool
        Keep the per-run series (dims ``frame``, ``sample``, ``avalanche``,
        ``clog``, ``window_lag``, ``particle_lag``, ``discharge_avalanche``), padded with NaN to the
        longest run.  By default they are dropped: only scalars, PDFs and
        profiles are stacked.  When some point has replicates, no series is
        kept (series of different runs are not averaged).

    Returns
    -------
    xarray.Dataset
        Dims ``outlet_width`` (m), ``friction`` (1), ``dt`` (s), plus the bin
        dims (and ``run`` when some point has replicates); combinations that
        were not run are NaN.  The attr ``runs`` holds each run's provenance
        (JSON list).

    Raises
    ------
    ParameterError
        No datasets, a dataset without the sweep coords, or runs with other bins.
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
    groups: dict[tuple[float, float, float], list[int]] = {}
    provenance = []
    for n, ds in enumerate(runs):
        missing = [c for c in SWEEP_DIMS if c not in ds.coords]
        if missing:
            raise ParameterError(f"dataset {n} lacks coordinate(s) {missing}")
        key = tuple(float(ds[c]) for c in SWEEP_DIMS)
        groups.setdefault(key, []).append(n)
        provenance.append({k: ds.attrs.get(k) for k in ("collisio_version", "inputs",
                                                        "parameters", "window")})
    replicated = any(len(m) > 1 for m in groups.values())
    points = []
    for key, members in groups.items():
        if not replicated:
            points.append((key, runs[members[0]], series))
            continue
        reps = [runs[i].drop_dims([d for d in PER_RUN_DIMS if d in runs[i].dims])
                for i in members]
        reps = [r.drop_vars([c for c in SWEEP_DIMS if c in r.coords]) for r in reps]
        avg = average_replicates(reps)
        avg = avg.assign_coords({c: runs[members[0]][c] for c in SWEEP_DIMS})
        points.append((key, avg, False))
    prepared = []
    for key, ds, keep_series in points:
        if not keep_series:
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
