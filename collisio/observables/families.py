"""The observables of one run, family by family: each builder returns its variables.

:func:`collisio.observables.analyze_tables_plain` calls, in this order,

* :func:`record_family` -- the record: frames, clogs, flowing time;
* :func:`collision_family` -- the collisions counted in the window, Γ;
* :func:`exit_family` -- exits: V_c, flow rate, exit profile, avalanches;
* :func:`sample_family` -- the particle samples: φ, temperature, velocity PDFs, cell V_c;
* :func:`lag_family` -- time lags between collisions and contact durations;
* :func:`derived_family` -- Γ* and T_L*, which combine the families above;
* :func:`janssen_family` -- the wall-force (Janssen) profile;

and lays their variables out in the dataset's order.  Each builder is a pure
function of the tables and the resolved geometry; it returns a
:class:`Family` (data variables, coordinates, dataset attributes) and appends
its warnings to the list it is given, in the order it meets them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from collisio.errors import ParameterError
from collisio.observables._tables import Table, column, column_names, n_rows
from collisio.observables.binning import bin_centres, pdf
from collisio.observables.blocking import block_average
from collisio.observables.collisions import (
    CollisionSelection,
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
from collisio.observables.window import RunGeometry, WindowBox

__all__ = ["Family", "Record", "WindowSize", "collision_family", "derived_family",
           "exit_family", "janssen_family", "lag_family", "record_family", "sample_family",
           "window_size"]

MM = 1e-3  # m per mm


@dataclass
class Family:
    """The variables one builder contributes.

    Attributes
    ----------
    data, coords : dict
        ``name -> (dims, values, attrs)`` (the :class:`PlainDataset` layout).
    attrs : dict
        Dataset attributes (scalars).
    values : dict
        Plain numbers other builders need (e.g. ``gamma`` for Γ*).
    """

    data: dict[str, Any] = field(default_factory=dict)
    coords: dict[str, Any] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)
    values: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Record:
    """What was recorded: frame steps, clog intervals and the flowing time."""

    frame_steps: np.ndarray
    first: int
    last: int
    dump_interval: int
    intervals: FlowIntervals
    t_flow: float
    frame_flowing: np.ndarray


def var(data: Any, dims: tuple[str, ...], units: str, long_name: str, **extra: Any):
    """One variable as ``(dims, values, attrs)`` with ``units`` and ``long_name``."""
    attrs = {"units": units, "long_name": long_name}
    attrs.update(extra)
    return (dims, np.asarray(data), attrs)


def bnds(edges: np.ndarray) -> np.ndarray:
    """CF bounds ``(n, 2)`` of bin edges ``(n + 1,)``."""
    return np.stack([edges[:-1], edges[1:]], axis=1)


def _ratio_stderr(value: float, parts: list[tuple[float, float]]) -> float:
    """Stderr of a product/quotient by relative errors in quadrature (independent parts)."""
    rel2 = 0.0
    for x, err in parts:
        if not np.isfinite(x) or x == 0:
            return np.nan
        rel2 += (err / x) ** 2
    return float(abs(value) * np.sqrt(rel2))


def _frame_steps(tables: dict[str, Table], attrs: dict[str, Any]) -> np.ndarray:
    frames = tables.get("frames")
    if frames is not None and n_rows(frames):
        steps = np.unique(column(frames, "step", np.int64))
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


def _empty_begin() -> dict[str, np.ndarray]:
    cols = {c: np.empty(0, dtype=np.int64) for c in ("step", "i", "j", "flags")}
    cols.update({c: np.empty(0) for c in ("cx", "cy", "cz")})
    return cols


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
    idx = np.searchsorted(ss.steps, column(rows, "step", np.int64))
    vel = {c: column(rows, c, np.float64) for c in ("vx", "vy", "vz")}
    # rows without velocities (NaN: a dump without vx vy vz) do not count
    use = flowing[idx] & np.isfinite(vel["vx"]) & np.isfinite(vel["vy"]) & np.isfinite(vel["vz"])
    n = int(use.sum())
    series = np.full(ss.steps.size, np.nan)
    if n < 2:
        return (np.nan, np.nan, np.nan), np.nan, np.nan, series
    v = {c: a[use] for c, a in vel.items()}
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


def record_family(tables: dict[str, Table], attrs: dict[str, Any], geo: RunGeometry,
                  warnings: list[str]) -> tuple[Family, Record]:
    """Frames, clog intervals and flowing time of the record (``frames``, ``flow`` tables)."""
    frame_steps = _frame_steps(tables, attrs)
    first, last = int(frame_steps[0]), int(frame_steps[-1])
    diffs = np.diff(frame_steps)
    dump_interval = int(attrs.get("dump_interval") or (np.median(diffs) if diffs.size else 1))
    intervals = clog_intervals(tables.get("flow"), first, last)
    t_flow = intervals.flowing_steps() * geo.dt
    frame_flowing = intervals.is_flowing(frame_steps)
    if not t_flow > 0:
        warnings.append("no flowing time in the record: rates are NaN")
    rec = Record(frame_steps, first, last, dump_interval, intervals, t_flow, frame_flowing)
    fam = Family(data={
        "n_frames": var(frame_steps.size, (), "1", "number of frames analysed"),
        "flowing_time_s": var(t_flow, (), "s", "flowing (not clogged) time"),
        "n_clogs": var(intervals.n_clogs, (), "1", "number of clogs"),
        "frame_flowing": var(frame_flowing.astype(np.int8), ("frame",), "1",
                             "1 if the frame is in flowing time"),
        "clog_start_time": var(intervals.starts * geo.dt, ("clog",), "s", "clog start time"),
        "clog_end_time": var(_clog_end_times(intervals, geo.dt), ("clog",), "s",
                             "clog end time (NaN if the clog never ends)"),
    }, coords={
        "frame_time": var(frame_steps * geo.dt, ("frame",), "s", "time of the frame"),
        "frame_step": var(frame_steps, ("frame",), "1", "timestep of the frame"),
    }, attrs={"dump_interval": dump_interval})
    return fam, rec


def collision_family(tables: dict[str, Table], attrs: dict[str, Any], box: WindowBox,
                     rec: Record, geo: RunGeometry, include_flagged: bool,
                     warnings: list[str], size: WindowSize,
                     selection: CollisionSelection | None = None) -> Family:
    """Collisions counted in the window (``contact_begin``) and their rate Γ.

    ``values``: ``gamma``, ``gamma_err`` (s^-1), ``events`` (the counted rows)
    and ``steps`` (their steps).  ``selection``: the counted collisions already
    selected (segment by segment), instead of ``tables["contact_begin"]``.
    ``size``: the window's normalization (:func:`window_size`).
    """
    if selection is not None:
        sel = selection
    else:
        begin = tables.get("contact_begin")
        begin = _empty_begin() if begin is None else begin
        sel = select_collisions(begin, box, rec.intervals, include_flagged=include_flagged,
                                samples=tables.get("samples"))
    if box.rule == "centre" and int(attrs.get("sample_every") or 1) > 1:
        warnings.append(
            "window rule 'centre' uses centres from samples taken every "
            f"{attrs.get('sample_every')} frames: membership is approximate"
        )
    ev_steps = column(sel.events, "step", np.int64)
    n_coll = int(ev_steps.size)
    coll_per_frame, off = _per_frame(ev_steps, rec.frame_steps)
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
    gamma, gamma_err = _blocked_mean_rate(coll_per_frame[rec.frame_flowing], rec.t_flow)
    if n_coll == 0:
        warnings.append("no counted collisions in the window")
    d_mm2 = size.value
    if size.is_d2:
        name, err_name = "Gamma / D^2 (D in mm)", "standard error of Gamma / D^2"
    else:
        name, err_name = f"Gamma / {size.label}", "standard error of gamma_over_d2_per_s_mm2"
    return Family(data={
        "collisions_in_window": var(n_coll, (), "1", "counted collisions in the window"),
        "gamma_per_s": var(gamma, (), "s-1", "collision frequency in the window per second "
                           "of flow"),
        "gamma_per_s_stderr": var(gamma_err, (), "s-1", "standard error of gamma_per_s"),
        "gamma_over_d2_per_s_mm2": var(gamma / d_mm2, (), f"s-1 {size.unit}", name),
        "gamma_over_d2_per_s_mm2_stderr": var(gamma_err / d_mm2, (), f"s-1 {size.unit}",
                                              err_name),
        "collisions_per_frame": var(coll_per_frame, ("frame",), "1",
                                    "counted collisions in the window at the frame"),
    }, attrs={"n_clogged_collisions": sel.n_clogged,
              "n_flagged_excluded": sel.n_flagged_excluded, "n_after_gap": sel.n_after_gap},
        values={"gamma": gamma, "gamma_err": gamma_err, "events": sel.events,
                "steps": ev_steps})


def exit_family(tables: dict[str, Table], rec: Record, geo: RunGeometry, band: float,
                exit_bins: int, warnings: list[str]) -> Family:
    """Exits (``exit`` table): V_c in the band, flow rate, exit profile, avalanches."""
    intervals = rec.intervals
    exits = tables.get("exit")
    exit_valid_steps = np.empty(0, dtype=np.int64)
    v_c = v_c_err = np.nan
    n_vc = 0
    nb = int(exit_bins)
    x_edges = np.linspace(-0.5, 0.5, nb + 1)
    prof = (np.full(nb, np.nan), np.full(nb, np.nan), np.zeros(nb, dtype=np.int64))
    n_removal_exits = 0
    if exits is not None and n_rows(exits):
        have = column_names(exits)
        missing = [c for c in ("step", "x", "vz") if c not in have]
        if missing:
            raise ParameterError(f"table 'exit' lacks column(s) {missing}")
        # the exits in step order, ties in their order (sort_values(kind="stable"))
        order = np.argsort(column(exits, "step"), kind="stable")
        es = column(exits, "step", np.int64)[order]
        removal = intervals.near_removal(es, rec.dump_interval)
        valid = intervals.is_flowing(es) & ~removal
        n_removal_exits = int((removal & (es >= rec.first) & (es <= rec.last)).sum())
        exit_valid_steps = es[valid]
        xr_ = (column(exits, "x", np.float64)[order][valid]
               - geo.outlet_center_x) / geo.outlet_width
        vz = column(exits, "vz", np.float64)[order][valid]
        moving = np.isfinite(vz)  # NaN for a dump without velocities
        xr_, vz = xr_[moving], vz[moving]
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
    exits_per_frame, _ = _per_frame(exit_valid_steps, rec.frame_steps)
    flow_rate, flow_rate_err = _blocked_mean_rate(exits_per_frame[rec.frame_flowing], rec.t_flow)
    if exits is None:
        flow_rate = flow_rate_err = np.nan
    aval_size, aval_dur, n_censored = _avalanches(exit_valid_steps, intervals, geo.dt)
    mass = geo.particle_mass
    mean_aval, aval_err = _mean_err(aval_size.astype(np.float64))
    return Family(data={
        "v_c_m_per_s": var(v_c, (), "m s-1", "downward exit speed at the outlet centre",
                           band_m=band),
        "v_c_m_per_s_stderr": var(v_c_err, (), "m s-1", "standard error of v_c_m_per_s"),
        "n_exits_vc": var(n_vc, (), "1", "exits used for V_c"),
        "flow_rate_per_s": var(flow_rate, (), "s-1", "particles out per second of flow"),
        "flow_rate_per_s_stderr": var(flow_rate_err, (), "s-1",
                                      "standard error of flow_rate_per_s"),
        "flow_rate_kg_per_s": var(flow_rate * mass, (), "kg s-1", "mass flow rate"),
        "flow_rate_kg_per_s_stderr": var(flow_rate_err * mass, (), "kg s-1",
                                         "standard error of flow_rate_kg_per_s"),
        "mean_avalanche_size": var(mean_aval, (), "1", "mean exits per complete avalanche"),
        "mean_avalanche_size_stderr": var(aval_err, (), "1",
                                          "standard error of mean_avalanche_size"),
        "exits_per_frame": var(exits_per_frame, ("frame",), "1", "exits at the frame"),
        "exit_speed_profile": var(prof[0], ("exit_x",), "m s-1",
                                  "mean downward exit speed across the outlet"),
        "exit_speed_profile_stderr": var(prof[1], ("exit_x",), "m s-1",
                                         "standard error of exit_speed_profile"),
        "exit_count_profile": var(prof[2], ("exit_x",), "1", "exits per bin across the outlet"),
        "avalanche_size": var(aval_size, ("avalanche",), "1",
                              "exits in each complete avalanche"),
        "avalanche_duration": var(aval_dur, ("avalanche",), "s",
                                  "flowing time of each complete avalanche"),
    }, coords={
        "exit_x": var(bin_centres(x_edges), ("exit_x",), "1",
                      "(x - outlet centre) / D across the outlet", bounds="exit_x_bnds"),
        "exit_x_bnds": var(bnds(x_edges), ("exit_x", "nv"), "1", "exit_x bin edges"),
    }, attrs={"n_censored_avalanches": n_censored, "n_removal_exits": n_removal_exits},
        values={"exit_bins": nb})


@dataclass(frozen=True)
class WindowSize:
    """The size that Γ/size, Γ* and T_L* are normalized by.

    Attributes
    ----------
    value : float
        D² in mm² for the paper's window on the outlet; the area of a quasi-2D
        ``--window-box`` in mm², or the volume of a 3D one in mm³.
    unit : {"mm-2", "mm-3"}
        The CF unit of its inverse.
    label : str
        What it is, for the variables' ``long_name``.
    """

    value: float
    unit: str
    label: str

    @property
    def is_d2(self) -> bool:
        """True for the paper's D² normalization."""
        return self.label == "D^2"


def window_size(window: Any, box: WindowBox, geo: RunGeometry) -> WindowSize:
    """The normalization of `window` (a :class:`~collisio.observables.window.Window`).

    D² (D in mm) for a window on the outlet, as the paper; for an absolute
    ``box`` (a run without an outlet) its area (mm², quasi-2D) or volume (mm³, 3D).
    """
    if window.box is None:
        return WindowSize((geo.outlet_width / MM) ** 2, "mm-2", "D^2")
    if box.is_3d:
        return WindowSize(box.volume / MM**3, "mm-3", "the box volume V (mm^3)")
    return WindowSize(box.area / MM**2, "mm-2", "the window area A (mm^2)")


def sample_family(tables: dict[str, Table], box: WindowBox, rec: Record,
                  geo: RunGeometry, band: float, u_edges: np.ndarray,
                  warnings: list[str], has_outlet: bool = True) -> Family:
    """Particle samples (``samples`` table): φ, temperature, velocity PDFs, the cell V_c.

    φ is an area fraction in quasi-2D and a volume fraction in a 3D ``box``.
    Without an outlet (``has_outlet=False``) the cell V_c is NaN.
    ``values``: ``phi``, ``phi_err``.
    """
    intervals = rec.intervals
    samples = tables.get("samples")
    nan3 = (np.nan, np.nan, np.nan)
    sample_steps = np.empty(0, dtype=np.int64)
    phi_series = n_in_window = vz_mean = temp_series = np.empty(0)
    sample_flowing = np.empty(0, dtype=bool)
    phi = phi_err = temp = temp_err = v_cell = v_cell_err = np.nan
    n_cell = 0
    temps = nan3
    pdfs = None
    if samples is not None and n_rows(samples):
        ss = sample_series(samples, box, default_radius=geo.diameter / 2)
        if "radius" not in column_names(samples):
            warnings.append("samples have no radius: phi uses d/2 for every particle")
        if not np.isfinite(column(samples, "vz", np.float64)).all():
            warnings.append("samples without velocities (the dump has no vx vy vz): they "
                            "are left out of the granular temperature, the velocity PDFs "
                            "and V_c")
        sample_steps, phi_series = ss.steps, ss.phi
        n_in_window, vz_mean = ss.n_in_window, ss.vz_mean
        sample_flowing = intervals.is_flowing(sample_steps)
        if sample_flowing.any():
            res = block_average(phi_series[sample_flowing])
            phi, phi_err = res.mean, res.stderr
            if not box.is_3d and phi > 1:  # disks of a monolayer cannot cover more
                warnings.append(
                    f"phi = {phi:.3g} > 1: the grains' disks overlap in the window (x-z), so "
                    "this run is not a quasi-2D monolayer (grains stacked in depth, or "
                    "overlapping) and phi and Gamma* mean little; for a 3D packing give a "
                    "volume with --window-box XLO:XHI,YLO:YHI,ZLO:ZHI (m)")
        temps, temp, temp_err, temp_series = _temperature(ss, sample_flowing)
        pdfs = velocity_pdfs(ss, sample_flowing, u_edges)
        if has_outlet:
            cell_steps, cell_speed = outlet_cell_speeds(
                samples, geo.outlet_center_x, geo.base_z, band
            )
            cell_speed = cell_speed[intervals.is_flowing(cell_steps) & np.isfinite(cell_speed)]
        else:
            cell_speed = np.empty(0)
        n_cell = int(cell_speed.size)
        if n_cell:
            res = block_average(cell_speed)
            v_cell, v_cell_err = res.mean, res.stderr
    elif samples is not None:
        warnings.append("table 'samples' is empty: phi, temperature and PDFs are NaN")
    data: dict[str, Any] = {
        "phi": var(phi, (), "1", "mean volume packing fraction in the box" if box.is_3d
                   else "mean area packing fraction in the window"),
        "phi_stderr": var(phi_err, (), "1", "standard error of phi"),
        "v_c_cell_m_per_s": var(v_cell, (), "m s-1", "mean downward speed of the sampled "
                                "particles in the cell at the outlet centre (volume-weighted "
                                "V_c)", band_m=band),
        "v_c_cell_m_per_s_stderr": var(v_cell_err, (), "m s-1",
                                       "standard error of v_c_cell_m_per_s"),
        "n_samples_vc_cell": var(n_cell, (), "1", "particle samples used for v_c_cell_m_per_s"),
        "granular_temperature": var(temp, (), "m2 s-2",
                                    "granular temperature (T_x + T_z) / 2 in the window"),
        "granular_temperature_stderr": var(temp_err, (), "m2 s-2",
                                           "standard error of granular_temperature"),
        "temperature_x": var(temps[0], (), "m2 s-2", "variance of vx in the window"),
        "temperature_y": var(temps[1], (), "m2 s-2", "variance of vy in the window"),
        "temperature_z": var(temps[2], (), "m2 s-2", "variance of vz in the window"),
        "phi_series": var(phi_series, ("sample",), "1", "area packing fraction in the window"),
        "n_in_window": var(np.asarray(n_in_window, dtype=np.int64), ("sample",), "1",
                           "particles with centre in the window"),
        "vz_window_mean": var(vz_mean, ("sample",), "m s-1",
                              "mean vz of the particles in the window"),
        "temperature_series": var(temp_series, ("sample",), "m2 s-2",
                                  "(T_x + T_z)/2 at the sampled frame, about the pooled mean"),
        "sample_flowing": var(sample_flowing.astype(np.int8), ("sample",), "1",
                              "1 if the sampled frame is in flowing time"),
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
        data[f"pdf_{key}"] = var(dens, ("u",), "1", f"PDF of {label}")
        for stat, attr, unit in (("kurtosis", "excess_kurtosis", "excess kurtosis"),
                                 ("skewness", "skewness", "skewness"),
                                 ("ks", "ks_distance", "Kolmogorov-Smirnov distance to N(0,1)")):
            value = getattr(res, attr) if res is not None else np.nan
            data[f"{stat}_{key}"] = var(value, (), "1", f"{unit} of {label}")
    data["gaussian"] = var(np.exp(-0.5 * u * u) / np.sqrt(2 * np.pi), ("u",), "1",
                           "standard normal density")
    return Family(data=data, coords={
        "sample_time": var(sample_steps * geo.dt, ("sample",), "s", "time of the sampled frame"),
        "u": var(u, ("u",), "1", "normalized velocity", bounds="u_bnds"),
        "u_bnds": var(bnds(u_edges), ("u", "nv"), "1", "normalized velocity bin edges"),
    }, values={"phi": phi, "phi_err": phi_err})


def lag_family(tables: dict[str, Table], collisions: Family, rec: Record,
               geo: RunGeometry, lag_edges: np.ndarray, duration_edges: np.ndarray,
               warnings: list[str]) -> Family:
    """Time lags between the counted collisions, and the durations of their contacts.

    ``values``: ``tl``, ``tl_err`` (the window-wide mean lag, s).
    """
    ev_steps = collisions.values["steps"]
    events = collisions.values["events"]
    lags_w = window_time_lags(ev_steps, geo.dt, rec.intervals)
    lags_p = particle_time_lags(
        ev_steps, column(events, "i"), column(events, "j"), geo.dt, rec.intervals
    )
    tl, tl_err = _mean_err(lags_w)
    tlp, tlp_err = _mean_err(lags_p)
    zero_frac = float(np.mean(lags_w == 0)) if lags_w.size else np.nan
    pdf_w, cnt_w, out_w = pdf(lags_w[lags_w > 0], lag_edges)
    pdf_p, cnt_p, out_p = pdf(lags_p[lags_p > 0], lag_edges)
    durations, n_unfinished = window_contact_durations(tables.get("contact_end"), events)
    pdf_d, _, out_d = pdf(durations, duration_edges)
    for label, n_out in (("window lag", out_w), ("particle lag", out_p), ("duration", out_d)):
        if n_out:
            warnings.append(f"{n_out} {label} values fall outside the bins")
    return Family(data={
        "mean_time_lag_s": var(tl, (), "s", "window-wide mean time lag between successive "
                               "collisions"),
        "mean_time_lag_s_stderr": var(tl_err, (), "s", "standard error of mean_time_lag_s"),
        "mean_time_lag_particle_s": var(tlp, (), "s", "per-particle mean time lag between "
                                        "successive collisions"),
        "mean_time_lag_particle_s_stderr": var(tlp_err, (), "s",
                                               "standard error of mean_time_lag_particle_s"),
        "mean_contact_duration_s": var(float(durations.mean()) if durations.size else np.nan,
                                       (), "s", "mean duration of contacts begun in the window"),
        "pdf_lag_window": var(pdf_w, ("lag",), "s-1",
                              "PDF of window-wide time lags between successive collisions"),
        "pdf_lag_particle": var(pdf_p, ("lag",), "s-1",
                                "PDF of per-particle time lags between successive collisions"),
        "count_lag_window": var(cnt_w, ("lag",), "1", "window-wide time lags per bin"),
        "count_lag_particle": var(cnt_p, ("lag",), "1", "per-particle time lags per bin"),
        "time_lags_window": var(lags_w, ("window_lag",), "s",
                                "window-wide time lags in time order (input of tail fits)"),
        "time_lags_particle": var(lags_p, ("particle_lag",), "s",
                                  "per-particle time lags in time order (input of tail fits)"),
        "pdf_contact_duration": var(pdf_d, ("duration",), "s-1",
                                    "PDF of durations of contacts begun in the window"),
    }, coords={
        "lag": var(bin_centres(lag_edges, geometric=True), ("lag",), "s",
                   "time lag (geometric bin centre)", bounds="lag_bnds"),
        "lag_bnds": var(bnds(lag_edges), ("lag", "nv"), "s", "time lag bin edges"),
        "duration": var(bin_centres(duration_edges, geometric=True), ("duration",), "s",
                        "contact duration (geometric bin centre)", bounds="duration_bnds"),
        "duration_bnds": var(bnds(duration_edges), ("duration", "nv"), "s",
                             "contact duration bin edges"),
    }, attrs={"zero_lag_fraction": zero_frac, "n_unfinished_contacts": n_unfinished},
        values={"tl": tl, "tl_err": tl_err})


def derived_family(size: WindowSize, collisions: Family, samples: Family,
                   lags: Family) -> Family:
    """Γ* = Γ / (D² φ) and T_L* = T_L D² φ (D in mm), with stderrs in quadrature.

    For a ``--window-box`` the box's area (mm²) or volume (mm³) replaces D².
    """
    gamma, gamma_err = collisions.values["gamma"], collisions.values["gamma_err"]
    phi, phi_err = samples.values["phi"], samples.values["phi_err"]
    tl, tl_err = lags.values["tl"], lags.values["tl_err"]
    d_mm2 = size.value
    gamma_star = gamma / (d_mm2 * phi) if phi > 0 else np.nan
    gamma_star_err = _ratio_stderr(gamma_star, [(gamma, gamma_err), (phi, phi_err)])
    t_l_star = tl * d_mm2 * phi
    t_l_star_err = _ratio_stderr(t_l_star, [(tl, tl_err), (phi, phi_err)])
    if size.is_d2:
        g_name = "normalized collision frequency Gamma / (D^2 phi), D in mm"
        t_name = "normalized mean time lag T_L D^2 phi, D in mm"
    else:
        g_name = f"normalized collision frequency Gamma / (phi {size.label})"
        t_name = f"normalized mean time lag T_L phi {size.label}"
    t_unit = "s " + size.unit.replace("-", "")
    return Family(data={
        "gamma_star_per_s_mm2": var(gamma_star, (), f"s-1 {size.unit}", g_name),
        "gamma_star_per_s_mm2_stderr": var(gamma_star_err, (), f"s-1 {size.unit}",
                                           "standard error of gamma_star_per_s_mm2"),
        "t_l_star": var(t_l_star, (), t_unit, t_name),
        "t_l_star_stderr": var(t_l_star_err, (), t_unit, "standard error of t_l_star"),
    })


def janssen_family(tables: dict[str, Table], geo: RunGeometry,
                   janssen_bin: float | None, warnings: list[str]) -> Family:
    """The Janssen profile of the side-wall forces (``wall_forces`` table), if given."""
    wall = tables.get("wall_forces")
    if wall is None or not n_rows(wall):
        warnings.append("no wall-force data: no Janssen profile")
        return Family()
    step = geo.diameter if janssen_bin is None else float(janssen_bin)
    height = column(wall, "z") - geo.base_z
    height = height[~np.isnan(height)]  # Series.max skips NaN
    top = float(height.max()) if height.size else np.nan
    z_edges = np.arange(0.0, top + step, step)
    jf, jerr, jn = janssen_profile(wall, z_edges, base_z=geo.base_z)
    return Family(data={
        "janssen_force": var(jf, ("janssen_z",), "N",
                             "mean horizontal force on the side walls per height bin"),
        "janssen_force_stderr": var(jerr, ("janssen_z",), "N",
                                    "standard error of janssen_force"),
        "janssen_n_frames": var(jn, (), "1", "frames in the Janssen average"),
    }, coords={"janssen_z": var(bin_centres(z_edges), ("janssen_z",), "m",
                                "height above the base")})
