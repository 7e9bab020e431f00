"""Table I of the paper from a sweep of runs."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from collisio.errors import ParameterError
from collisio.fits.models import fit_eq12, fit_exit_velocity
from collisio.fits.result import FitResult
from collisio.physics import STANDARD_GRAVITY

if TYPE_CHECKING:
    import pandas as pd
    import xarray as xr

__all__ = ["table_one", "TABLE_ONE_ROWS"]

#: Row labels, in the paper's order.
TABLE_ONE_ROWS = (
    "phi(D): a [-]",
    "phi(D): c [mm]",
    "Gamma*(D): a [s^-1 mm^-2]",
    "Gamma*(D): c [mm]",
    "Gamma*(V_c): a [s^-1 mm^-2]",
    "Gamma*(V_c): c [m/s]",
    "V_c(D): gamma [-]",
)


def _series(ds: Any, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    y = np.asarray(ds[name].values, dtype=np.float64)
    err_name = f"{name}_stderr"
    if err_name in ds:
        err = np.asarray(ds[err_name].values, dtype=np.float64)
        if np.all(np.isfinite(err[np.isfinite(y)])) and np.all(err[np.isfinite(y)] > 0):
            return y, err
    return y, None


def _try(fn, *args, **kwargs) -> FitResult | None:
    try:
        return fn(*args, **kwargs)
    except ParameterError:
        return None


def table_one(
    combined: xr.Dataset, *, dt: float | None = None
) -> tuple[pd.DataFrame, dict[float, dict[str, FitResult | None]]]:
    """Fit Eq. 12 and V_c = sqrt(gamma g D) per friction coefficient, as in Table I.

    Parameters
    ----------
    combined : xarray.Dataset
        From :func:`collisio.observables.combine`: dims ``outlet_width`` (m),
        ``friction``, ``dt``; variables ``phi``, ``gamma_star_per_s_mm2``,
        ``v_c_m_per_s`` (and their ``_stderr``, used as weights when all > 0).
    dt : float, optional
        Which time step to use; default the one with the most runs (the
        paper's main runs; its 5e-6 s runs are a check).

    Returns
    -------
    table : pandas.DataFrame
        Index ``TABLE_ONE_ROWS``; columns a MultiIndex (``mu``, ``value`` |
        ``stderr``).  D enters in mm, as in the paper.  A fit that cannot be
        made (too few runs) is NaN.
    fits : dict
        ``{mu: {"phi": FitResult, "gamma_star_d": ..., "gamma_star_vc": ...,
        "v_c": ...}}`` (None where the fit failed).
    """
    import pandas as pd

    for dim in ("outlet_width", "friction", "dt"):
        if dim not in combined.dims:
            raise ParameterError(f"table_one needs a combined dataset with dim {dim!r}")
    if dt is None:
        counts = combined["phi"].notnull().sum(dim=("outlet_width", "friction"))
        dt = float(combined["dt"].values[int(np.argmax(counts.values))])
    sub = combined.sel(dt=dt)
    g = STANDARD_GRAVITY
    cols: dict[tuple[float, str], list[float]] = {}
    fits: dict[float, dict[str, FitResult | None]] = {}
    d_mm = np.asarray(sub["outlet_width"].values, dtype=np.float64) * 1e3
    for mu in np.asarray(sub["friction"].values, dtype=np.float64):
        one = sub.sel(friction=mu)
        phi, phi_e = _series(one, "phi")
        gs, gs_e = _series(one, "gamma_star_per_s_mm2")
        vc, vc_e = _series(one, "v_c_m_per_s")
        f = {
            "phi": _try(fit_eq12, d_mm, phi, phi_e),
            "gamma_star_d": _try(fit_eq12, d_mm, gs, gs_e),
            "gamma_star_vc": _try(fit_eq12, vc, gs, gs_e),
            "v_c": _try(fit_exit_velocity, d_mm * 1e-3, vc, vc_e, g=g),
        }
        fits[float(mu)] = f
        picks = [("phi", "a"), ("phi", "c"), ("gamma_star_d", "a"), ("gamma_star_d", "c"),
                 ("gamma_star_vc", "a"), ("gamma_star_vc", "c"), ("v_c", "gamma")]
        cols[(float(mu), "value")] = [f[k].params[p] if f[k] else np.nan for k, p in picks]
        cols[(float(mu), "stderr")] = [f[k].stderr[p] if f[k] else np.nan for k, p in picks]
    table = pd.DataFrame(cols, index=list(TABLE_ONE_ROWS))
    table.columns = pd.MultiIndex.from_tuples(table.columns, names=["mu", ""])
    return table, fits
