"""Assemble every observable of one run into one unit-carrying ``xarray.Dataset``.

The core, :func:`analyze_tables`, is a pure function of the event tables (as
DataFrames, or as mappings of columns: the store's :meth:`~collisio.store.EventStore.arrays`,
so that ``collisio analyze`` never imports pandas) and the store attrs;
:func:`analyze` only reads them from a store.
The variables are built family by family (:mod:`collisio.observables.families`)
and laid out in one order (:data:`DATA_ORDER`, :data:`COORD_ORDER`).
The schema (names, dims, units, definitions) is ``docs/observables.md``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import numpy as np

from collisio.errors import CollisioError, ParameterError
from collisio.observables._tables import Table, column, column_names, n_rows
from collisio.observables.binning import DEFAULT_LOG_EDGES, DEFAULT_U_EDGES
from collisio.observables.collisions import select_collisions_by_segment
from collisio.observables.families import (
    collision_family,
    derived_family,
    exit_family,
    janssen_family,
    lag_family,
    record_family,
    sample_family,
    var,
    window_size,
)
from collisio.observables.plain import PlainDataset
from collisio.observables.window import Window, resolve_geometry
from collisio.schema import TABLE_NAMES

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["analyze", "analyze_plain", "analyze_tables", "analyze_tables_plain", "SUMMARY_KEYS"]

#: The columns the observables read of the two big tables (the others are read whole).
COLUMNS_USED = {
    "contact_begin": ("step", "i", "j", "cx", "cy", "cz", "flags"),
    "contact_end": ("i", "j", "begin_step", "duration"),
}

#: Keys of :func:`collisio.observables.summary` (the CLI ``--json`` keys), besides ``warnings``.
SUMMARY_KEYS = (
    "n_frames",
    "flowing_time_s",
    "collisions_in_window",
    "gamma_per_s",
    "gamma_per_s_stderr",
    "phi",
    "phi_stderr",
    "gamma_star_per_s_mm2",
    "gamma_star_per_s_mm2_stderr",
    "v_c_m_per_s",
    "v_c_m_per_s_stderr",
    "granular_temperature",
    "granular_temperature_stderr",
    "mean_time_lag_s",
    "mean_time_lag_s_stderr",
    "t_l_star",
    "t_l_star_stderr",
    "n_clogs",
    "flow_rate_per_s",
    "flow_rate_per_s_stderr",
)

#: Data variables in the dataset's order (then each family's remaining ones: the
#: velocity PDFs and their moments, the Janssen profile).
DATA_ORDER = (
    "n_frames", "flowing_time_s", "collisions_in_window", "gamma_per_s", "gamma_per_s_stderr",
    "gamma_over_d2_per_s_mm2", "gamma_over_d2_per_s_mm2_stderr", "phi", "phi_stderr",
    "gamma_star_per_s_mm2", "gamma_star_per_s_mm2_stderr", "v_c_m_per_s", "v_c_m_per_s_stderr",
    "n_exits_vc", "v_c_cell_m_per_s", "v_c_cell_m_per_s_stderr", "n_samples_vc_cell",
    "granular_temperature", "granular_temperature_stderr", "temperature_x", "temperature_y",
    "temperature_z", "mean_time_lag_s", "mean_time_lag_s_stderr", "t_l_star", "t_l_star_stderr",
    "mean_time_lag_particle_s", "mean_time_lag_particle_s_stderr", "n_clogs", "flow_rate_per_s",
    "flow_rate_per_s_stderr", "flow_rate_kg_per_s", "flow_rate_kg_per_s_stderr",
    "mean_avalanche_size", "mean_avalanche_size_stderr", "mean_contact_duration_s",
    "collisions_per_frame", "exits_per_frame", "frame_flowing", "phi_series", "n_in_window",
    "vz_window_mean", "temperature_series", "sample_flowing", "pdf_lag_window",
    "pdf_lag_particle", "count_lag_window", "count_lag_particle", "time_lags_window",
    "time_lags_particle", "pdf_contact_duration", "exit_speed_profile",
    "exit_speed_profile_stderr", "exit_count_profile", "avalanche_size", "avalanche_duration",
    "clog_start_time", "clog_end_time",
)
#: Coordinates in the dataset's order (then the Janssen heights, when there is a profile).
COORD_ORDER = (
    "frame_time", "frame_step", "sample_time", "u", "u_bnds", "lag", "lag_bnds", "duration",
    "duration_bnds", "exit_x", "exit_x_bnds", "outlet_width", "friction", "dt", "diameter",
)


def _ordered(parts: list[dict[str, Any]], order: tuple[str, ...]) -> dict[str, Any]:
    """Merge the families' dicts: names of ``order`` first, in that order, then the rest."""
    pool: dict[str, Any] = {}
    for part in parts:
        pool.update(part)
    out = {k: pool.pop(k) for k in order if k in pool}
    out.update(pool)
    return out


def analyze_tables(tables: dict[str, Table], attrs: dict[str, Any],
                   **kwargs: Any) -> xr.Dataset:
    """Every observable of one run, as an ``xarray.Dataset``.

    Parameters
    ----------
    tables : dict of str to DataFrame or to a mapping of str to ndarray
        ``contact_begin``, ``contact_end``, ``exit``, ``flow``, ``frames``,
        ``samples`` (columns as in ``docs/ARCHITECTURE.md``), each a DataFrame
        or its columns (name -> array, as :meth:`collisio.store.EventStore.arrays`
        gives them; the results are the same); optional
        ``wall_forces`` (``step``, ``z``, ``fx``) for the Janssen profile.
        Missing tables give NaN observables and a warning.
    attrs : dict
        The store attrs (``dt``, ``dump_interval``, ``geometry``, ``material``, ...).
    window : Window, optional
        The observation window; default the D x D square on the outlet, contact rule.
    include_flagged : bool
        Count collisions flagged 2 (a particle entered/left the dumped set).
    vc_band : float, optional
        Width (m) of the band about the outlet centre for V_c; default d.
    u_edges : ndarray, optional
        Bin edges of the normalized velocities (1); default -5..5, width 0.25.
    lag_edges, duration_edges : ndarray, optional
        Bin edges (s) of the time-lag and contact-duration PDFs; default 1e-6..1e2 s,
        10 log bins per decade.
    exit_bins : int
        Bins of the exit-speed profile across the outlet.
    janssen_bin : float, optional
        Height bin (m) of the Janssen profile; default d.
    outlet_width, outlet_center_x, base_z, diameter, density, dt, friction, gravity : float
        Override (or supply, for stores without a sidecar) the geometry, SI.

    Returns
    -------
    xarray.Dataset
        See ``docs/observables.md``.

    Raises
    ------
    ParameterError
        Geometry missing or invalid, or a table lacks a column.
    """
    return analyze_tables_plain(tables, attrs, **kwargs).to_xarray()


def analyze_tables_plain(
    tables: dict[str, Table],
    attrs: dict[str, Any],
    *,
    window: Window | None = None,
    include_flagged: bool = False,
    vc_band: float | None = None,
    u_edges: np.ndarray | None = None,
    lag_edges: np.ndarray | None = None,
    duration_edges: np.ndarray | None = None,
    exit_bins: int = 10,
    janssen_bin: float | None = None,
    outlet_width: float | None = None,
    outlet_center_x: float | None = None,
    base_z: float | None = None,
    diameter: float | None = None,
    density: float | None = None,
    dt: float | None = None,
    friction: float | None = None,
    gravity: float | None = None,
    contact_segments: Callable[[], Iterable[tuple[Table, Table | None]]]
    | None = None,
) -> PlainDataset:
    """:func:`analyze_tables` as plain arrays: the same variables, before xarray.

    Takes the same arguments as :func:`analyze_tables`; returns the
    :class:`~collisio.observables.plain.PlainDataset` whose ``to_xarray()`` is
    what :func:`analyze_tables` returns, and whose ``to_netcdf(path)`` writes the
    same file without importing xarray (a fast ``collisio analyze`` re-run).

    ``contact_segments``, when given, replaces ``tables["contact_begin"]`` and
    ``tables["contact_end"]``: called once, it yields their rows segment by
    segment (``(begin, end)`` pairs, in store order), reduced as they come
    (:func:`~collisio.observables.collisions.select_collisions_by_segment`), so
    that the memory does not grow with the number of events.  The values are
    the same as with the whole tables.
    """
    from collisio import __version__

    window = Window() if window is None else window
    warnings: list[str] = []
    samples_in = tables.get("samples")
    if (diameter is None and not (attrs.get("material") or {}).get("diameter")
            and samples_in is not None and n_rows(samples_in)
            and "radius" in column_names(samples_in)):
        diameter = 2.0 * float(np.median(column(samples_in, "radius", np.float64)))
        warnings.append(f"no particle diameter given: using 2 x median sample radius "
                        f"= {diameter:g} m")
    geo = resolve_geometry(
        attrs,
        outlet=window.box is None,
        outlet_width=outlet_width,
        outlet_center_x=outlet_center_x,
        base_z=base_z,
        diameter=diameter,
        density=density,
        dt=dt,
        friction=friction,
        gravity=gravity,
    )
    if np.isnan(geo.density):
        warnings.append(
            "no particle density (pass --density in kg/m3, or density=; the run has no "
            "sidecar, log or mass column that gives it): the kinetic-energy clog rule "
            "and the mass flow rate are skipped, the rest of the analysis does not use it")
    box = window.resolve(geo)
    # A run analysed in an absolute box may have no outlet (a hopper, a chute, a bed):
    # then V_c, exits, flow rate and clogs are not computed (NaN, null in --json).
    has_outlet = bool(np.isfinite([geo.outlet_width, geo.outlet_center_x, geo.base_z]).all())
    if not has_outlet:
        warnings.append("no outlet (window box): V_c, exits, flow rate and clogs are not "
                        "computed")
        tables = {k: v for k, v in tables.items() if k not in ("exit", "flow")}
    band = geo.diameter if vc_band is None else float(vc_band)
    if not band > 0:
        raise ParameterError(f"vc_band must be > 0 m, got {band!r}")
    if exit_bins < 1:
        raise ParameterError(f"exit_bins must be >= 1, got {exit_bins}")
    u_edges = DEFAULT_U_EDGES if u_edges is None else np.asarray(u_edges, dtype=np.float64)
    lag_edges = DEFAULT_LOG_EDGES if lag_edges is None else np.asarray(lag_edges, np.float64)
    duration_edges = (
        DEFAULT_LOG_EDGES if duration_edges is None else np.asarray(duration_edges, np.float64)
    )
    streamed = ("contact_begin", "contact_end") if contact_segments is not None else ()
    for name in TABLE_NAMES:
        if not has_outlet and name in ("exit", "flow"):
            continue
        if name not in streamed and (name not in tables or tables[name] is None):
            warnings.append(f"table {name!r} missing: its observables are NaN")

    rec_f, rec = record_family(tables, attrs, geo, warnings)
    selection = None
    if contact_segments is not None:
        selection, ends = select_collisions_by_segment(
            contact_segments(), box, rec.intervals, include_flagged=include_flagged,
            samples=tables.get("samples"))
        tables = {**tables, "contact_end": ends}  # only the ends of counted pairs
    size = window_size(window, box, geo)
    coll_f = collision_family(tables, attrs, box, rec, geo, include_flagged, warnings, size,
                              selection=selection)
    exit_f = exit_family(tables, rec, geo, band, exit_bins, warnings)
    samp_f = sample_family(tables, box, rec, geo, band, u_edges, warnings,
                           has_outlet=has_outlet)
    lag_f = lag_family(tables, coll_f, rec, geo, lag_edges, duration_edges, warnings)
    families = [rec_f, coll_f, exit_f, samp_f, lag_f, derived_family(size, coll_f, samp_f, lag_f),
                janssen_family(tables, geo, janssen_bin, warnings)]
    run_coords = {
        "outlet_width": var(geo.outlet_width, (), "m", "outlet width D"),
        "friction": var(geo.friction, (), "1", "particle friction coefficient mu"),
        "dt": var(geo.dt, (), "s", "integration time step"),
        "diameter": var(geo.diameter, (), "m", "particle diameter d"),
    }
    data = _ordered([f.data for f in families], DATA_ORDER)
    coords = _ordered([*(f.coords for f in families), run_coords], COORD_ORDER)
    fattrs: dict[str, Any] = {}
    for f in families:
        fattrs.update(f.attrs)

    parameters = {
        "window": asdict(window),
        "include_flagged": include_flagged,
        "vc_band": band,
        "exit_bins": exit_f.values["exit_bins"],
        "janssen_bin": janssen_bin,
        "geometry": asdict(geo),
        "u_edges": u_edges.tolist(),
        "lag_edges": lag_edges.tolist(),
        "duration_edges": duration_edges.tolist(),
    }
    inputs_json = json.dumps(attrs.get("inputs", []), default=str)  # once: a record a file
    ds_attrs = {
        "title": "collisio observables of one silo discharge run",
        "Conventions": "CF-1.8",
        "collisio_version": __version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "source": inputs_json,
        "inputs": inputs_json,
        "store_attrs": json.dumps(attrs, default=str, sort_keys=True),
        "parameters": json.dumps(parameters, sort_keys=True),
        "window": json.dumps(box.to_dict(), sort_keys=True),
        "window_rule": box.rule,
        "outlet": "yes" if has_outlet else "none",
        "flagged_events_counted": int(include_flagged),
        "vc_band": band,
        "dt": geo.dt,
        "dump_interval": fattrs["dump_interval"],
        "precision": -1 if attrs.get("precision") is None else int(attrs["precision"]),
        "zero_lag_fraction": fattrs["zero_lag_fraction"],
        "n_censored_avalanches": fattrs["n_censored_avalanches"],
        "n_removal_exits": fattrs["n_removal_exits"],
        "n_unfinished_contacts": fattrs["n_unfinished_contacts"],
        "n_clogged_collisions": fattrs["n_clogged_collisions"],
        "n_flagged_excluded": fattrs["n_flagged_excluded"],
        "n_after_gap": fattrs["n_after_gap"],
        "warnings": json.dumps(warnings),
    }
    return PlainDataset(data, coords, ds_attrs)


def analyze(
    store: Any, *, wall_forces: Table | None = None, **kwargs: Any
) -> xr.Dataset:
    """Observables of the run in an event store.

    Parameters
    ----------
    store : collisio.store.EventStore
        Anything with ``table(name) -> DataFrame`` and ``attrs -> dict``.
    wall_forces : DataFrame or mapping of str to ndarray, optional
        Wall-force table (``step``, ``z``, ``fx``) for the Janssen profile, e.g.
        :func:`collisio.observables.wall_forces_from_frames` (or
        :func:`~collisio.observables.janssen.wall_force_columns`) of the run's
        ``walls.dump``; the event store itself holds no wall data.
    **kwargs
        Passed to :func:`analyze_tables`.

    Returns
    -------
    xarray.Dataset
    """
    return analyze_plain(store, wall_forces=wall_forces, **kwargs).to_xarray()


def analyze_plain(
    store: Any, *, wall_forces: Table | None = None,
    tables_cache: str | os.PathLike[str] | None = None, **kwargs: Any
) -> PlainDataset:
    """Observables of the run in an event store, as plain arrays (:func:`analyze_tables_plain`).

    Parameters
    ----------
    store : collisio.store.EventStore
        Anything with ``table(name) -> DataFrame`` and ``attrs -> dict``.
    wall_forces : DataFrame or mapping of str to ndarray, optional
        Wall-force table (``step``, ``z``, ``fx``) for the Janssen profile, e.g.
        :func:`collisio.observables.wall_forces_from_frames` (or
        :func:`~collisio.observables.janssen.wall_force_columns`) of the run's
        ``walls.dump``; the event store itself holds no wall data.
    tables_cache : path-like, optional
        Consolidated copy of the store's small tables (``.npz``: every table but
        the two contact tables), read instead of the segments while the store
        is unchanged (see :meth:`collisio.store.EventStore.tables`); only for an
        ``EventStore``.
    **kwargs
        Passed to :func:`analyze_tables`.

    Returns
    -------
    PlainDataset

    Notes
    -----
    From an ``EventStore`` the tables are read as numpy columns
    (:meth:`~collisio.store.EventStore.arrays`; no pandas), and the contact
    tables segment by segment (:meth:`~collisio.store.EventStore.iter_segment_arrays`),
    reduced as they come: the memory is that of one segment and the counted
    collisions, flat in the number of frames and events.
    """
    tables: dict[str, Table] = {}
    segments = None
    if hasattr(store, "iter_segment_arrays"):  # an EventStore
        small = tuple(t for t in TABLE_NAMES if t not in COLUMNS_USED)
        tables = store.arrays(*small, cache=tables_cache)

        def segments() -> Iterator[tuple[Table, Table | None]]:
            n = 0
            for seg in store.iter_segment_arrays(*COLUMNS_USED, columns=COLUMNS_USED):
                n += 1
                pair = seg.pop("contact_begin"), seg.pop("contact_end")
                del seg
                yield pair
                del pair
            if not n:  # an empty store: its empty tables, typed
                seg = store.arrays(*COLUMNS_USED, columns=COLUMNS_USED)
                yield seg["contact_begin"], seg["contact_end"]
    else:  # any object with .table(name) and .attrs
        for name in TABLE_NAMES:
            try:
                tables[name] = store.table(name)
            except (CollisioError, KeyError, FileNotFoundError):
                continue
    if wall_forces is not None:
        tables["wall_forces"] = wall_forces
    return analyze_tables_plain(tables, dict(store.attrs), contact_segments=segments, **kwargs)

