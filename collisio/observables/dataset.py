"""Assemble every observable of one run into one unit-carrying ``xarray.Dataset``.

The core, :func:`analyze_tables`, is a pure function of the event tables (as
DataFrames) and the store attrs; :func:`analyze` only reads them from a store.
The schema (names, dims, units, definitions) is ``docs/observables.md``.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from collisio.errors import CollisioError, ParameterError
from collisio.observables.binning import (
    DEFAULT_LOG_EDGES,
    DEFAULT_U_EDGES,
    bin_centres,
    pdf,
)
from collisio.observables.blocking import block_average
from collisio.observables.collisions import (
    particle_time_lags,
    select_collisions,
    window_contact_durations,
    window_time_lags,
)
from collisio.observables.flow import FlowIntervals, clog_intervals
from collisio.observables.janssen import janssen_profile
from collisio.observables.kinematics import (
    exit_speed_profile,
    outlet_cell_speeds,
    sample_series,
    velocity_pdfs,
)
from collisio.observables.plain import PlainDataset
from collisio.observables.window import Window, resolve_geometry

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["analyze", "analyze_plain", "analyze_tables", "analyze_tables_plain", "SUMMARY_KEYS",
           "TABLES"]

#: The store tables the observables read.
TABLES = ("contact_begin", "contact_end", "exit", "flow", "frames", "samples")
#: The columns the observables read of the two big tables (the others are read whole).
COLUMNS_USED = {
    "contact_begin": ("step", "i", "j", "cx", "cz", "flags"),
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

MM = 1e-3  # m per mm


def _var(data: Any, dims: tuple[str, ...], units: str, long_name: str, **extra: Any):
    attrs = {"units": units, "long_name": long_name}
    attrs.update(extra)
    return (dims, np.asarray(data), attrs)


def _ratio_stderr(value: float, parts: list[tuple[float, float]]) -> float:
    """Stderr of a product/quotient by relative errors in quadrature (independent parts)."""
    rel2 = 0.0
    for x, err in parts:
        if not np.isfinite(x) or x == 0:
            return np.nan
        rel2 += (err / x) ** 2
    return float(abs(value) * np.sqrt(rel2))


def _frame_steps(tables: dict[str, pd.DataFrame], attrs: dict[str, Any]) -> np.ndarray:
    frames = tables.get("frames")
    if frames is not None and len(frames):
        steps = np.unique(frames["step"].to_numpy(np.int64))
        return steps
    first, last = attrs.get("first_step"), attrs.get("last_step")
    interval = attrs.get("dump_interval")
    if first is None or last is None or not interval:
        raise ParameterError(
            "no 'frames' table and no first_step/last_step/dump_interval in the store attrs: "
            "cannot know the recorded time; rebuild the event store"
        )
    return np.arange(int(first), int(last) + 1, int(interval), dtype=np.int64)


def _blocked_mean_rate(counts: np.ndarray, total_time: float) -> tuple[float, float]:
    """Rate ``sum(counts) / total_time`` and its block-averaging stderr (per s).

    ``counts`` are per flowing frame; the series ``counts * K / total_time`` has
    exactly the rate as its mean, whatever the spacing.
    """
    k = counts.size
    if k == 0 or not total_time > 0:
        return np.nan, np.nan
    rate = float(counts.sum() / total_time)
    res = block_average(counts.astype(np.float64) * (k / total_time))
    return rate, res.stderr


def analyze_tables(tables: dict[str, pd.DataFrame], attrs: dict[str, Any],
                   **kwargs: Any) -> xr.Dataset:
    """Every observable of one run, as an ``xarray.Dataset``.

    Parameters
    ----------
    tables : dict of str to DataFrame
        ``contact_begin``, ``contact_end``, ``exit``, ``flow``, ``frames``,
        ``samples`` (columns as in ``docs/ARCHITECTURE.md``); optional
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
    tables: dict[str, pd.DataFrame],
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
) -> PlainDataset:
    """:func:`analyze_tables` as plain arrays: the same variables, before xarray.

    Takes the same arguments as :func:`analyze_tables`; returns the
    :class:`~collisio.observables.plain.PlainDataset` whose ``to_xarray()`` is
    what :func:`analyze_tables` returns, and whose ``to_netcdf(path)`` writes the
    same file without importing xarray (a fast ``collisio analyze`` re-run).
    """
    from collisio import __version__

    window = Window() if window is None else window
    warnings: list[str] = []
    samples_in = tables.get("samples")
    if (diameter is None and not (attrs.get("material") or {}).get("diameter")
            and samples_in is not None and len(samples_in) and "radius" in samples_in.columns):
        diameter = 2.0 * float(np.median(samples_in["radius"].to_numpy(np.float64)))
        warnings.append(f"no particle diameter given: using 2 x median sample radius "
                        f"= {diameter:g} m")
    geo = resolve_geometry(
        attrs,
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
    for name in TABLES:
        if name not in tables or tables[name] is None:
            warnings.append(f"table {name!r} missing: its observables are NaN")

    # --- record, clogs, flowing time ------------------------------------------------
    frame_steps = _frame_steps(tables, attrs)
    first, last = int(frame_steps[0]), int(frame_steps[-1])
    diffs = np.diff(frame_steps)
    dump_interval = int(attrs.get("dump_interval") or (np.median(diffs) if diffs.size else 1))
    intervals = clog_intervals(tables.get("flow"), first, last)
    t_flow = intervals.flowing_steps() * geo.dt
    frame_flowing = intervals.is_flowing(frame_steps)
    if not t_flow > 0:
        warnings.append("no flowing time in the record: rates are NaN")

    # --- collisions -----------------------------------------------------------------
    begin = tables.get("contact_begin")
    begin = _empty_begin() if begin is None else begin
    sel = select_collisions(
        begin, box, intervals, include_flagged=include_flagged, samples=tables.get("samples")
    )
    if box.rule == "centre" and int(attrs.get("sample_every") or 1) > 1:
        warnings.append(
            "window rule 'centre' uses centres from samples taken every "
            f"{attrs.get('sample_every')} frames: membership is approximate"
        )
    ev_steps = sel.events["step"].to_numpy(np.int64)
    n_coll = int(ev_steps.size)
    coll_per_frame, off = _per_frame(ev_steps, frame_steps)
    if off:
        warnings.append(f"{off} counted collisions at steps that are not frames of the record")
    if sel.n_after_gap:
        warnings.append(
            f"{sel.n_after_gap} counted collisions follow a gap in the dump (flags & 1): they "
            "may merge several real collisions"
        )
    if sel.n_flagged_excluded:
        warnings.append(
            f"{sel.n_flagged_excluded} window contacts not counted: a particle entered/left the "
            "dumped set (flags & 2); include_flagged=True counts them"
        )
    gamma, gamma_err = _blocked_mean_rate(coll_per_frame[frame_flowing], t_flow)
    if n_coll == 0:
        warnings.append("no counted collisions in the window")

    # --- exits, flow rate, V_c, avalanches -------------------------------------------
    exits = tables.get("exit")
    exit_valid_steps = np.empty(0, dtype=np.int64)
    v_c = v_c_err = np.nan
    n_vc = 0
    nb = int(exit_bins)
    x_edges = np.linspace(-0.5, 0.5, nb + 1)
    prof = (np.full(nb, np.nan), np.full(nb, np.nan), np.zeros(nb, dtype=np.int64))
    n_removal_exits = 0
    if exits is not None and len(exits):
        missing = [c for c in ("step", "x", "vz") if c not in exits.columns]
        if missing:
            raise ParameterError(f"table 'exit' lacks column(s) {missing}")
        ex = exits.sort_values("step", kind="stable")
        es = ex["step"].to_numpy(np.int64)
        removal = intervals.near_removal(es, dump_interval)
        valid = intervals.is_flowing(es) & ~removal
        n_removal_exits = int((removal & (es >= first) & (es <= last)).sum())
        exit_valid_steps = es[valid]
        xr_ = (ex["x"].to_numpy(np.float64)[valid] - geo.outlet_center_x) / geo.outlet_width
        vz = ex["vz"].to_numpy(np.float64)[valid]
        in_band = np.abs(xr_ * geo.outlet_width) < band / 2
        n_vc = int(in_band.sum())
        if n_vc:
            res = block_average(-vz[in_band])
            v_c, v_c_err = res.mean, res.stderr
        else:
            warnings.append(f"no exits within the V_c band |x - xc| < {band / 2:g} m: V_c is NaN")
        prof = exit_speed_profile(xr_, vz, x_edges)
        if n_removal_exits:
            warnings.append(
                f"{n_removal_exits} exits during a clog or at its arch removal are not flow: "
                "left out of the flow rate, V_c and avalanches"
            )
    exits_per_frame, _ = _per_frame(exit_valid_steps, frame_steps)
    flow_rate, flow_rate_err = _blocked_mean_rate(exits_per_frame[frame_flowing], t_flow)
    if exits is None:
        flow_rate = flow_rate_err = np.nan
    aval_size, aval_dur, n_censored = _avalanches(exit_valid_steps, intervals, geo.dt)

    # --- samples: phi, temperature, PDFs ---------------------------------------------
    samples = tables.get("samples")
    nan3 = (np.nan, np.nan, np.nan)
    sample_steps = np.empty(0, dtype=np.int64)
    phi_series = n_in_window = vz_mean = temp_series = np.empty(0)
    sample_flowing = np.empty(0, dtype=bool)
    phi = phi_err = temp = temp_err = v_cell = v_cell_err = np.nan
    n_cell = 0
    temps = nan3
    pdfs = None
    if samples is not None and len(samples):
        ss = sample_series(samples, box, default_radius=geo.diameter / 2)
        if "radius" not in samples.columns:
            warnings.append("samples have no radius: phi uses d/2 for every particle")
        sample_steps, phi_series = ss.steps, ss.phi
        n_in_window, vz_mean = ss.n_in_window, ss.vz_mean
        sample_flowing = intervals.is_flowing(sample_steps)
        if sample_flowing.any():
            res = block_average(phi_series[sample_flowing])
            phi, phi_err = res.mean, res.stderr
        temps, temp, temp_err, temp_series = _temperature(ss, sample_flowing)
        pdfs = velocity_pdfs(ss, sample_flowing, u_edges)
        cell_steps, cell_speed = outlet_cell_speeds(
            samples, geo.outlet_center_x, geo.base_z, band
        )
        cell_speed = cell_speed[intervals.is_flowing(cell_steps)]
        n_cell = int(cell_speed.size)
        if n_cell:
            res = block_average(cell_speed)
            v_cell, v_cell_err = res.mean, res.stderr
    elif samples is not None:
        warnings.append("table 'samples' is empty: phi, temperature and PDFs are NaN")

    # --- time lags and contact durations ---------------------------------------------
    lags_w = window_time_lags(ev_steps, geo.dt, intervals)
    lags_p = particle_time_lags(
        ev_steps, sel.events["i"].to_numpy(), sel.events["j"].to_numpy(), geo.dt, intervals
    )
    tl, tl_err = _mean_err(lags_w)
    tlp, tlp_err = _mean_err(lags_p)
    zero_frac = float(np.mean(lags_w == 0)) if lags_w.size else np.nan
    pdf_w, cnt_w, out_w = pdf(lags_w[lags_w > 0], lag_edges)
    pdf_p, cnt_p, out_p = pdf(lags_p[lags_p > 0], lag_edges)
    durations, n_unfinished = window_contact_durations(tables.get("contact_end"), sel.events)
    pdf_d, _, out_d = pdf(durations, duration_edges)
    for label, n_out in (("window lag", out_w), ("particle lag", out_p), ("duration", out_d)):
        if n_out:
            warnings.append(f"{n_out} {label} values fall outside the bins")

    # --- derived --------------------------------------------------------------------
    d_mm2 = (geo.outlet_width / MM) ** 2
    gamma_d2 = gamma / d_mm2
    gamma_star = gamma / (d_mm2 * phi) if phi > 0 else np.nan
    gamma_star_err = _ratio_stderr(gamma_star, [(gamma, gamma_err), (phi, phi_err)])
    t_l_star = tl * d_mm2 * phi
    t_l_star_err = _ratio_stderr(t_l_star, [(tl, tl_err), (phi, phi_err)])
    mass = geo.particle_mass
    mean_aval, aval_err = _mean_err(aval_size.astype(np.float64))

    # --- dataset --------------------------------------------------------------------
    data: dict[str, Any] = {
        "n_frames": _var(frame_steps.size, (), "1", "number of frames analysed"),
        "flowing_time_s": _var(t_flow, (), "s", "flowing (not clogged) time"),
        "collisions_in_window": _var(n_coll, (), "1", "counted collisions in the window"),
        "gamma_per_s": _var(gamma, (), "s-1", "collision frequency in the window per second "
                            "of flow"),
        "gamma_per_s_stderr": _var(gamma_err, (), "s-1", "standard error of gamma_per_s"),
        "gamma_over_d2_per_s_mm2": _var(gamma_d2, (), "s-1 mm-2", "Gamma / D^2 (D in mm)"),
        "gamma_over_d2_per_s_mm2_stderr": _var(gamma_err / d_mm2, (), "s-1 mm-2",
                                               "standard error of Gamma / D^2"),
        "phi": _var(phi, (), "1", "mean area packing fraction in the window"),
        "phi_stderr": _var(phi_err, (), "1", "standard error of phi"),
        "gamma_star_per_s_mm2": _var(gamma_star, (), "s-1 mm-2",
                                     "normalized collision frequency Gamma / (D^2 phi), D in mm"),
        "gamma_star_per_s_mm2_stderr": _var(gamma_star_err, (), "s-1 mm-2",
                                            "standard error of gamma_star_per_s_mm2"),
        "v_c_m_per_s": _var(v_c, (), "m s-1", "downward exit speed at the outlet centre",
                            band_m=band),
        "v_c_m_per_s_stderr": _var(v_c_err, (), "m s-1", "standard error of v_c_m_per_s"),
        "n_exits_vc": _var(n_vc, (), "1", "exits used for V_c"),
        "v_c_cell_m_per_s": _var(v_cell, (), "m s-1", "mean downward speed of the sampled "
                                 "particles in the cell at the outlet centre (volume-weighted "
                                 "V_c)", band_m=band),
        "v_c_cell_m_per_s_stderr": _var(v_cell_err, (), "m s-1",
                                        "standard error of v_c_cell_m_per_s"),
        "n_samples_vc_cell": _var(n_cell, (), "1", "particle samples used for v_c_cell_m_per_s"),
        "granular_temperature": _var(temp, (), "m2 s-2",
                                     "granular temperature (T_x + T_z) / 2 in the window"),
        "granular_temperature_stderr": _var(temp_err, (), "m2 s-2",
                                            "standard error of granular_temperature"),
        "temperature_x": _var(temps[0], (), "m2 s-2", "variance of vx in the window"),
        "temperature_y": _var(temps[1], (), "m2 s-2", "variance of vy in the window"),
        "temperature_z": _var(temps[2], (), "m2 s-2", "variance of vz in the window"),
        "mean_time_lag_s": _var(tl, (), "s", "window-wide mean time lag between successive "
                                "collisions"),
        "mean_time_lag_s_stderr": _var(tl_err, (), "s", "standard error of mean_time_lag_s"),
        "t_l_star": _var(t_l_star, (), "s mm2", "normalized mean time lag T_L D^2 phi, D in mm"),
        "t_l_star_stderr": _var(t_l_star_err, (), "s mm2", "standard error of t_l_star"),
        "mean_time_lag_particle_s": _var(tlp, (), "s", "per-particle mean time lag between "
                                         "successive collisions"),
        "mean_time_lag_particle_s_stderr": _var(tlp_err, (), "s",
                                                "standard error of mean_time_lag_particle_s"),
        "n_clogs": _var(intervals.n_clogs, (), "1", "number of clogs"),
        "flow_rate_per_s": _var(flow_rate, (), "s-1", "particles out per second of flow"),
        "flow_rate_per_s_stderr": _var(flow_rate_err, (), "s-1",
                                       "standard error of flow_rate_per_s"),
        "flow_rate_kg_per_s": _var(flow_rate * mass, (), "kg s-1", "mass flow rate"),
        "flow_rate_kg_per_s_stderr": _var(flow_rate_err * mass, (), "kg s-1",
                                          "standard error of flow_rate_kg_per_s"),
        "mean_avalanche_size": _var(mean_aval, (), "1", "mean exits per complete avalanche"),
        "mean_avalanche_size_stderr": _var(aval_err, (), "1",
                                           "standard error of mean_avalanche_size"),
        "mean_contact_duration_s": _var(float(durations.mean()) if durations.size else np.nan,
                                        (), "s", "mean duration of contacts begun in the window"),
        # series
        "collisions_per_frame": _var(coll_per_frame, ("frame",), "1",
                                     "counted collisions in the window at the frame"),
        "exits_per_frame": _var(exits_per_frame, ("frame",), "1", "exits at the frame"),
        "frame_flowing": _var(frame_flowing.astype(np.int8), ("frame",), "1",
                              "1 if the frame is in flowing time"),
        "phi_series": _var(phi_series, ("sample",), "1", "area packing fraction in the window"),
        "n_in_window": _var(np.asarray(n_in_window, dtype=np.int64), ("sample",), "1",
                            "particles with centre in the window"),
        "vz_window_mean": _var(vz_mean, ("sample",), "m s-1",
                               "mean vz of the particles in the window"),
        "temperature_series": _var(temp_series, ("sample",), "m2 s-2",
                                   "(T_x + T_z)/2 at the sampled frame, about the pooled mean"),
        "sample_flowing": _var(sample_flowing.astype(np.int8), ("sample",), "1",
                               "1 if the sampled frame is in flowing time"),
        # lags, durations
        "pdf_lag_window": _var(pdf_w, ("lag",), "s-1",
                               "PDF of window-wide time lags between successive collisions"),
        "pdf_lag_particle": _var(pdf_p, ("lag",), "s-1",
                                 "PDF of per-particle time lags between successive collisions"),
        "count_lag_window": _var(cnt_w, ("lag",), "1", "window-wide time lags per bin"),
        "count_lag_particle": _var(cnt_p, ("lag",), "1", "per-particle time lags per bin"),
        "time_lags_window": _var(lags_w, ("window_lag",), "s",
                                 "window-wide time lags in time order (input of tail fits)"),
        "time_lags_particle": _var(lags_p, ("particle_lag",), "s",
                                   "per-particle time lags in time order (input of tail fits)"),
        "pdf_contact_duration": _var(pdf_d, ("duration",), "s-1",
                                     "PDF of durations of contacts begun in the window"),
        # exit profile
        "exit_speed_profile": _var(prof[0], ("exit_x",), "m s-1",
                                   "mean downward exit speed across the outlet"),
        "exit_speed_profile_stderr": _var(prof[1], ("exit_x",), "m s-1",
                                          "standard error of exit_speed_profile"),
        "exit_count_profile": _var(prof[2], ("exit_x",), "1", "exits per bin across the outlet"),
        # avalanches, clogs
        "avalanche_size": _var(aval_size, ("avalanche",), "1",
                               "exits in each complete avalanche"),
        "avalanche_duration": _var(aval_dur, ("avalanche",), "s",
                                   "flowing time of each complete avalanche"),
        "clog_start_time": _var(intervals.starts * geo.dt, ("clog",), "s", "clog start time"),
        "clog_end_time": _var(_clog_end_times(intervals, geo.dt), ("clog",), "s",
                              "clog end time (NaN if the clog never ends)"),
    }
    u = bin_centres(u_edges)
    u_pdfs = pdfs if pdfs is not None else (None, None, None)
    for key, res, label in zip(
        ("vx", "vz", "vz_mean"),
        u_pdfs,
        ("(a) horizontal velocity, normalized",
         "(b) vertical velocity minus the window mean, normalized",
         "(c) fluctuation of the window-mean vertical velocity, normalized"),
        strict=True,
    ):
        dens = res.density if res is not None else np.full(u.size, np.nan)
        data[f"pdf_{key}"] = _var(dens, ("u",), "1", f"PDF of {label}")
        for stat, attr, unit in (("kurtosis", "excess_kurtosis", "excess kurtosis"),
                                 ("skewness", "skewness", "skewness"),
                                 ("ks", "ks_distance", "Kolmogorov-Smirnov distance to N(0,1)")):
            value = getattr(res, attr) if res is not None else np.nan
            data[f"{stat}_{key}"] = _var(value, (), "1", f"{unit} of {label}")
    data["gaussian"] = _var(np.exp(-0.5 * u * u) / np.sqrt(2 * np.pi), ("u",), "1",
                            "standard normal density")

    coords: dict[str, Any] = {
        "frame_time": _var(frame_steps * geo.dt, ("frame",), "s", "time of the frame"),
        "frame_step": _var(frame_steps, ("frame",), "1", "timestep of the frame"),
        "sample_time": _var(sample_steps * geo.dt, ("sample",), "s", "time of the sampled frame"),
        "u": _var(u, ("u",), "1", "normalized velocity", bounds="u_bnds"),
        "u_bnds": _var(_bnds(u_edges), ("u", "nv"), "1", "normalized velocity bin edges"),
        "lag": _var(bin_centres(lag_edges, geometric=True), ("lag",), "s",
                    "time lag (geometric bin centre)", bounds="lag_bnds"),
        "lag_bnds": _var(_bnds(lag_edges), ("lag", "nv"), "s", "time lag bin edges"),
        "duration": _var(bin_centres(duration_edges, geometric=True), ("duration",), "s",
                         "contact duration (geometric bin centre)", bounds="duration_bnds"),
        "duration_bnds": _var(_bnds(duration_edges), ("duration", "nv"), "s",
                              "contact duration bin edges"),
        "exit_x": _var(bin_centres(x_edges), ("exit_x",), "1",
                       "(x - outlet centre) / D across the outlet", bounds="exit_x_bnds"),
        "exit_x_bnds": _var(_bnds(x_edges), ("exit_x", "nv"), "1", "exit_x bin edges"),
        "outlet_width": _var(geo.outlet_width, (), "m", "outlet width D"),
        "friction": _var(geo.friction, (), "1", "particle friction coefficient mu"),
        "dt": _var(geo.dt, (), "s", "integration time step"),
        "diameter": _var(geo.diameter, (), "m", "particle diameter d"),
    }

    wall = tables.get("wall_forces")
    if wall is not None and len(wall):
        step = geo.diameter if janssen_bin is None else float(janssen_bin)
        top = float((wall["z"] - geo.base_z).max())
        z_edges = np.arange(0.0, top + step, step)
        jf, jerr, jn = janssen_profile(wall, z_edges, base_z=geo.base_z)
        coords["janssen_z"] = _var(bin_centres(z_edges), ("janssen_z",), "m",
                                   "height above the base")
        data["janssen_force"] = _var(jf, ("janssen_z",), "N",
                                     "mean horizontal force on the side walls per height bin")
        data["janssen_force_stderr"] = _var(jerr, ("janssen_z",), "N",
                                            "standard error of janssen_force")
        data["janssen_n_frames"] = _var(jn, (), "1", "frames in the Janssen average")
    else:
        warnings.append("no wall-force data: no Janssen profile")

    parameters = {
        "window": asdict(window),
        "include_flagged": include_flagged,
        "vc_band": band,
        "exit_bins": nb,
        "janssen_bin": janssen_bin,
        "geometry": asdict(geo),
        "u_edges": u_edges.tolist(),
        "lag_edges": lag_edges.tolist(),
        "duration_edges": duration_edges.tolist(),
    }
    ds_attrs = {
        "title": "collisio observables of one silo discharge run",
        "Conventions": "CF-1.8",
        "collisio_version": __version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "source": json.dumps(attrs.get("inputs", []), default=str),
        "inputs": json.dumps(attrs.get("inputs", []), default=str),
        "store_attrs": json.dumps(attrs, default=str, sort_keys=True),
        "parameters": json.dumps(parameters, sort_keys=True),
        "window": json.dumps(box.to_dict(), sort_keys=True),
        "window_rule": box.rule,
        "flagged_events_counted": int(include_flagged),
        "vc_band": band,
        "dt": geo.dt,
        "dump_interval": dump_interval,
        "precision": -1 if attrs.get("precision") is None else int(attrs["precision"]),
        "zero_lag_fraction": zero_frac,
        "n_censored_avalanches": n_censored,
        "n_removal_exits": n_removal_exits,
        "n_unfinished_contacts": n_unfinished,
        "n_clogged_collisions": sel.n_clogged,
        "n_flagged_excluded": sel.n_flagged_excluded,
        "n_after_gap": sel.n_after_gap,
        "warnings": json.dumps(warnings),
    }
    return PlainDataset(data, coords, ds_attrs)


def _bnds(edges: np.ndarray) -> np.ndarray:
    return np.stack([edges[:-1], edges[1:]], axis=1)


def _empty_begin() -> pd.DataFrame:
    cols = {c: np.empty(0, dtype=np.int64) for c in ("step", "i", "j", "flags")}
    cols.update({c: np.empty(0) for c in ("cx", "cy", "cz")})
    return pd.DataFrame(cols)


def _per_frame(steps: np.ndarray, frame_steps: np.ndarray) -> tuple[np.ndarray, int]:
    """Counts of ``steps`` per frame (shape of ``frame_steps``) and how many match no frame."""
    idx = np.searchsorted(frame_steps, steps)
    ok = (idx < frame_steps.size) & (frame_steps[np.clip(idx, 0, frame_steps.size - 1)] == steps)
    counts = np.bincount(idx[ok], minlength=frame_steps.size).astype(np.int64)
    return counts, int((~ok).sum())


def _mean_err(values: np.ndarray) -> tuple[float, float]:
    if not values.size:
        return np.nan, np.nan
    res = block_average(values)
    return res.mean, res.stderr


def _temperature(ss, flowing: np.ndarray):
    """Pooled component variances, (T_x + T_z)/2, its stderr and its per-frame series."""
    rows = ss.in_window
    idx = np.searchsorted(ss.steps, rows["step"].to_numpy(np.int64))
    use = flowing[idx]
    n = int(use.sum())
    series = np.full(ss.steps.size, np.nan)
    if n < 2:
        return (np.nan, np.nan, np.nan), np.nan, np.nan, series
    v = {c: rows[c].to_numpy(np.float64)[use] for c in ("vx", "vy", "vz")}
    temps = tuple(float(v[c].var()) for c in ("vx", "vy", "vz"))
    dev2 = 0.5 * ((v["vx"] - v["vx"].mean()) ** 2 + (v["vz"] - v["vz"].mean()) ** 2)
    k = ss.steps.size
    s_k = np.bincount(idx[use], weights=dev2, minlength=k)
    n_k = np.bincount(idx[use], minlength=k)
    with np.errstate(invalid="ignore", divide="ignore"):
        series = np.where(n_k > 0, s_k / np.maximum(n_k, 1), np.nan)
    # The series S_k K / N over flowing frames has the pooled value as its mean.
    frames = flowing
    res = block_average(s_k[frames] * (frames.sum() / n))
    temp = 0.5 * (temps[0] + temps[2])
    return temps, temp, res.stderr, series


def _avalanches(
    exit_steps: np.ndarray, intervals: FlowIntervals, dt: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Sizes (exits) and flowing durations (s) of complete avalanches, and the censored count."""
    s = np.sort(exit_steps)
    k = intervals.n_clogs
    if k == 0:
        return np.empty(0, dtype=np.int64), np.empty(0), 1
    lo = intervals.ends[:-1]
    hi = intervals.starts[1:]
    sizes = np.searchsorted(s, hi, side="left") - np.searchsorted(s, lo, side="left")
    censored = 1 + (0 if intervals.open_end else 1)
    return sizes.astype(np.int64), (hi - lo) * dt, censored


def _clog_end_times(intervals: FlowIntervals, dt: float) -> np.ndarray:
    ends = intervals.ends * dt
    if intervals.open_end and ends.size:
        ends = ends.astype(np.float64)
        ends[-1] = np.nan
    return ends


def analyze(
    store: Any, *, wall_forces: pd.DataFrame | None = None, **kwargs: Any
) -> xr.Dataset:
    """Observables of the run in an event store.

    Parameters
    ----------
    store : collisio.store.EventStore
        Anything with ``table(name) -> DataFrame`` and ``attrs -> dict``.
    wall_forces : DataFrame, optional
        Wall-force table (``step``, ``z``, ``fx``) for the Janssen profile, e.g.
        :func:`collisio.observables.wall_forces_from_frames` of the run's
        ``walls.dump``; the event store itself holds no wall data.
    **kwargs
        Passed to :func:`analyze_tables`.

    Returns
    -------
    xarray.Dataset
    """
    return analyze_plain(store, wall_forces=wall_forces, **kwargs).to_xarray()


def analyze_plain(
    store: Any, *, wall_forces: pd.DataFrame | None = None,
    tables_cache: str | os.PathLike[str] | None = None, **kwargs: Any
) -> PlainDataset:
    """Observables of the run in an event store, as plain arrays (:func:`analyze_tables_plain`).

    Parameters
    ----------
    store : collisio.store.EventStore
        Anything with ``table(name) -> DataFrame`` and ``attrs -> dict``.
    wall_forces : DataFrame, optional
        Wall-force table (``step``, ``z``, ``fx``) for the Janssen profile, e.g.
        :func:`collisio.observables.wall_forces_from_frames` of the run's
        ``walls.dump``; the event store itself holds no wall data.
    tables_cache : path-like, optional
        Consolidated copy of the store's tables (``.npz``), read instead of the
        segments while the store is unchanged (see
        :meth:`collisio.store.EventStore.tables`); only for an ``EventStore``.
    **kwargs
        Passed to :func:`analyze_tables`.

    Returns
    -------
    PlainDataset
    """
    tables: dict[str, pd.DataFrame] = {}
    if hasattr(store, "tables"):  # an EventStore: every segment is opened once
        # only the columns the observables read of the contact tables (40 % of them)
        tables = store.tables(*TABLES, cache=tables_cache, columns=COLUMNS_USED)
    else:  # any object with .table(name) and .attrs
        for name in TABLES:
            try:
                tables[name] = store.table(name)
            except (CollisioError, KeyError, FileNotFoundError):
                continue
    if wall_forces is not None:
        tables["wall_forces"] = wall_forces
    return analyze_tables_plain(tables, dict(store.attrs), **kwargs)

