"""Packing fraction, granular temperature and velocity PDFs from ``samples``;
exit velocities from ``exit``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collisio.errors import ParameterError
from collisio.observables._special import normal_cdf
from collisio.observables._tables import Table, column, column_names, columns_of, like, take
from collisio.observables.area import disk_rectangle_area, sphere_box_volume
from collisio.observables.binning import pdf
from collisio.observables.window import WindowBox

__all__ = [
    "SampleSeries",
    "sample_series",
    "velocity_pdfs",
    "VelocityPDF",
    "exit_speed_profile",
    "outlet_cell_speeds",
]


@dataclass(frozen=True)
class SampleSeries:
    """Per sampled frame quantities in the window.

    All arrays have shape (K,), one value per sampled frame, in step order.

    Attributes
    ----------
    steps : ndarray, int64
    phi : ndarray
        Area packing fraction (1).
    n_in_window : ndarray, int64
        Particles whose centre is in the window.
    vz_mean : ndarray
        Mean vz of those particles (m/s); NaN when there are none.
    in_window : DataFrame or dict of str to ndarray
        The centre-in-window sample rows (``step``, ``vx``, ``vy``, ``vz``), the
        kind of table the samples were.
    """

    steps: np.ndarray
    phi: np.ndarray
    n_in_window: np.ndarray
    vz_mean: np.ndarray
    in_window: Table


def sample_series(
    samples: Table, box: WindowBox, *, default_radius: float | None = None
) -> SampleSeries:
    """Packing fraction and window membership at every sampled frame.

    Parameters
    ----------
    samples : DataFrame or mapping of str to ndarray
        ``samples`` (``step``, ``x``, ``z``, ``vx``, ``vy``, ``vz``, and ``radius``).
    box : WindowBox
        The window.
    default_radius : float, optional
        Radius (m) used when ``samples`` has no ``radius`` column.

    Returns
    -------
    SampleSeries
    """
    need = ["step", "x", "z", "vx", "vy", "vz"]
    have = column_names(samples)
    missing = [c for c in need if c not in have]
    if missing:
        raise ParameterError(f"table 'samples' lacks column(s) {missing}")
    steps_all = column(samples, "step", np.int64)
    uniq, inv = np.unique(steps_all, return_inverse=True)
    if "radius" in have:
        r = column(samples, "radius", np.float64)
    elif default_radius is not None:
        r = np.full(steps_all.size, float(default_radius))
    else:
        raise ParameterError("table 'samples' has no radius column; pass diameter=")
    x = column(samples, "x", np.float64)
    z = column(samples, "z", np.float64)
    if box.is_3d:  # a volume fraction
        if "y" not in have:
            raise ParameterError("table 'samples' lacks column 'y' for a 3D window box")
        y = column(samples, "y", np.float64)
        vol = sphere_box_volume(x, y, z, r, box.xlo, box.xhi, box.ylo, box.yhi,
                                box.zlo, box.zhi)
        phi = np.bincount(inv, weights=vol, minlength=uniq.size) / box.volume
        inside = box.contains(x, z, y)
    else:  # the paper's area fraction in the window plane
        area = disk_rectangle_area(x, z, r, box.xlo, box.xhi, box.zlo, box.zhi)
        phi = np.bincount(inv, weights=area, minlength=uniq.size) / box.area
        inside = box.contains(x, z)
    n_in = np.bincount(inv[inside], minlength=uniq.size).astype(np.int64)
    vz = column(samples, "vz", np.float64)
    sum_vz = np.bincount(inv[inside], weights=vz[inside], minlength=uniq.size)
    with np.errstate(invalid="ignore", divide="ignore"):
        vz_mean = np.where(n_in > 0, sum_vz / np.maximum(n_in, 1), np.nan)
    rows = take(columns_of(samples, ["step", "vx", "vy", "vz"]), inside)
    return SampleSeries(uniq, phi, n_in, vz_mean, like(samples, rows))


@dataclass(frozen=True)
class VelocityPDF:
    """One normalized-velocity PDF and its distance to N(0, 1).

    Attributes
    ----------
    density : ndarray, shape (n_bins,)
    values : ndarray, shape (n,)
        The normalized values (1).
    excess_kurtosis, skewness, ks_distance : float
        NaN for fewer than 4 values.
    n_outside : int
        Values beyond the bin edges.
    """

    density: np.ndarray
    values: np.ndarray
    excess_kurtosis: float
    skewness: float
    ks_distance: float
    n_outside: int


def _moment_shape(u: np.ndarray) -> tuple[float, float]:
    """Skewness and excess kurtosis (biased, Fisher), as ``scipy.stats`` computes them.

    ``scipy.stats.skew(u)`` is ``m3 / m2**1.5`` and ``scipy.stats.kurtosis(u)``
    is ``m4 / m2**2 - 3``, with the central moments ``m_k = mean((u - mean(u))**k)``;
    NaN when ``m2`` is zero.  Computed here so that the observables do not
    import ``scipy.stats`` (seconds on a loaded machine).
    """
    dev = u - u.mean()
    dev2 = dev * dev
    m2 = float(np.mean(dev2))
    if m2 == 0:
        return np.nan, np.nan
    m3 = float(np.mean(dev2 * dev))
    m4 = float(np.mean(dev2 * dev2))
    return m3 / m2**1.5, m4 / m2**2 - 3.0


def _ks_normal(u: np.ndarray) -> float:
    """Kolmogorov-Smirnov distance of the sample ``u`` from the standard normal (1).

    ``max(max(i/n - F(u_(i))), max(F(u_(i)) - (i-1)/n))`` over the sorted sample,
    ``F`` the normal CDF: the statistic of ``scipy.stats.kstest(u, "norm")``
    (to about 1e-16 absolute; no scipy import).
    """
    x = np.sort(u)
    n = x.size
    cdf = normal_cdf(x)
    d_plus = float(np.max(np.arange(1.0, n + 1.0) / n - cdf))
    d_minus = float(np.max(cdf - np.arange(0.0, n) / n))
    return max(d_plus, d_minus)


def _normalized_pdf(values: np.ndarray, edges: np.ndarray) -> VelocityPDF:
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    sd = v.std() if v.size else 0.0
    if v.size < 4 or sd == 0:
        dens, _, out = pdf(np.empty(0), edges)
        return VelocityPDF(dens, v, np.nan, np.nan, np.nan, out)
    u = (v - v.mean()) / sd
    dens, _, out = pdf(u, edges)
    skewness, excess_kurtosis = _moment_shape(u)
    return VelocityPDF(dens, u, excess_kurtosis, skewness, _ks_normal(u), out)


def velocity_pdfs(
    series: SampleSeries, flowing: np.ndarray, edges: np.ndarray
) -> tuple[VelocityPDF, VelocityPDF, VelocityPDF]:
    """The three PDFs of Fig. 6.

    Parameters
    ----------
    series : SampleSeries
    flowing : ndarray, shape (K,), bool
        Which sampled frames are in flowing time.
    edges : ndarray, shape (n_bins + 1,)
        Bin edges of the normalized velocity (1).

    Returns
    -------
    (a, b, c) : VelocityPDF
        (a) ``vx`` about its mean over its std; (b) ``vz`` minus the window mean
        of its frame, over its std; (c) the window-mean ``vz`` of each frame
        minus its stationary (time) mean, over its std.
    """
    rows = series.in_window
    frame_index = np.searchsorted(series.steps, column(rows, "step", np.int64))
    use = flowing[frame_index]
    vx = column(rows, "vx", np.float64)[use]
    vz = column(rows, "vz", np.float64)[use]
    vz_rel = vz - series.vz_mean[frame_index[use]]
    mean_series = series.vz_mean[flowing & (series.n_in_window > 0)]
    return (
        _normalized_pdf(vx, edges),
        _normalized_pdf(vz_rel, edges),
        _normalized_pdf(mean_series, edges),
    )


def exit_speed_profile(
    x_rel: np.ndarray, vz: np.ndarray, edges: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean downward exit speed in bins across the outlet.

    Parameters
    ----------
    x_rel : ndarray, shape (n,)
        ``(x - outlet_center_x) / D`` of each exit (1).
    vz : ndarray, shape (n,)
        Vertical exit velocity (m/s, negative downward).
    edges : ndarray, shape (n_bins + 1,)
        Bin edges in ``x_rel``.

    Returns
    -------
    speed, stderr : ndarray, shape (n_bins,)
        Mean of ``-vz`` per bin and its standard error ``std / sqrt(n - 1)``
        (m/s); NaN in bins with fewer than 1 (mean) or 2 (stderr) exits.
    counts : ndarray, shape (n_bins,), int64
    """
    x_rel = np.asarray(x_rel, dtype=np.float64)
    speed = -np.asarray(vz, dtype=np.float64)
    nb = len(edges) - 1
    idx = np.searchsorted(edges, x_rel, side="right") - 1
    ok = (idx >= 0) & (idx < nb)
    idx, speed = idx[ok], speed[ok]
    counts = np.bincount(idx, minlength=nb).astype(np.int64)
    s1 = np.bincount(idx, weights=speed, minlength=nb)
    s2 = np.bincount(idx, weights=speed * speed, minlength=nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(counts > 0, s1 / counts, np.nan)
        var = np.where(counts > 1, (s2 - counts * mean**2) / counts, np.nan)
        err = np.sqrt(np.maximum(var, 0.0) / np.maximum(counts - 1, 1))
    err = np.where(counts > 1, err, np.nan)
    return mean, err, counts


def outlet_cell_speeds(
    samples: Table, x_center: float, base_z: float, band: float
) -> tuple[np.ndarray, np.ndarray]:
    """Downward speeds of the sampled particles in the cell at the outlet centre.

    The cell is ``|x - x_center| < band / 2`` and ``base_z <= z < base_z + band``
    (particle centres): the particles about to leave through the middle of the
    outlet, each sampled frame counting every particle it holds there.  Their
    mean is a *volume-weighted* outlet velocity, while the mean over exit events
    is *flux-weighted* (a faster particle crosses the base more often), so the
    two definitions of the paper's V_c differ by the spread of the speeds.

    Parameters
    ----------
    samples : DataFrame or mapping of str to ndarray
        ``samples`` with ``step``, ``x``, ``z`` and ``vz`` (m, m/s).
    x_center, base_z : float
        Outlet centre and base height (m).
    band : float
        Cell side (m), the V_c band.

    Returns
    -------
    steps : ndarray, shape (n,), int64
        Sampled step of each particle in the cell, in step order.
    speed : ndarray, shape (n,), float64
        Its ``-vz`` (m/s, positive downward).
    """
    have = column_names(samples)
    missing = [c for c in ("step", "x", "z", "vz") if c not in have]
    if missing:
        raise ParameterError(f"table 'samples' lacks column(s) {missing}")
    x = column(samples, "x", np.float64)
    z = column(samples, "z", np.float64)
    cell = (np.abs(x - x_center) < band / 2) & (z >= base_z) & (z < base_z + band)
    steps = column(samples, "step", np.int64)[cell]
    speed = -column(samples, "vz", np.float64)[cell]
    order = np.argsort(steps, kind="stable")
    return steps[order], speed[order]
