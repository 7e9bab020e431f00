"""Schema-conformant observables datasets for testing plot/report mechanics only.

These follow docs/observables.md (names, dims, units) with smooth made-up
numbers; they are NOT results and no test asserts physics on them.
"""

from __future__ import annotations

import numpy as np
import xarray as xr


def run_dataset(outlet_width: float, friction: float, dt: float = 1e-5,
                diameter: float = 1e-3) -> xr.Dataset:
    """One run's dataset with every variable the figures use."""
    dd = outlet_width / diameter
    phi = 0.72 * (1 + -0.6 * np.exp(-dd / 2.5))
    gamma = 600.0 * dd**2 * phi
    u_edges = np.linspace(-5, 5, 41)
    u = 0.5 * (u_edges[1:] + u_edges[:-1])
    gauss = np.exp(-0.5 * u**2) / np.sqrt(2 * np.pi)
    lag_edges = 10.0 ** np.arange(-6, 2.01, 0.1)
    lag = np.sqrt(lag_edges[1:] * lag_edges[:-1])
    pdf_lag = np.where(lag > 1e-4, 1e-8 * lag**-2.0, 1e0)
    ds = xr.Dataset(
        {
            "gamma_per_s": ((), gamma, {"units": "s-1"}),
            "gamma_per_s_stderr": ((), 0.03 * gamma),
            "phi": ((), phi), "phi_stderr": ((), 0.01),
            "gamma_star_per_s_mm2": ((), gamma / (dd**2 * phi)),
            "gamma_star_per_s_mm2_stderr": ((), 20.0),
            "v_c_m_per_s": ((), np.sqrt(9.81 * outlet_width)),
            "v_c_m_per_s_stderr": ((), 0.005),
            "granular_temperature": ((), 1e-4 * dd), "granular_temperature_stderr": ((), 1e-5),
            "t_l_star": ((), 1.0 / (gamma / (dd**2 * phi)) * 1.2),
            "t_l_star_stderr": ((), 1e-4),
            "pdf_vx": (("u",), gauss), "pdf_vz": (("u",), gauss * (1 + 0.1 * u)),
            "pdf_vz_mean": (("u",), gauss), "gaussian": (("u",), gauss),
            "pdf_lag_window": (("lag",), pdf_lag), "pdf_lag_particle": (("lag",), pdf_lag / 2),
        },
        coords={"u": u, "lag": lag, "outlet_width": outlet_width, "friction": friction,
                "dt": dt, "diameter": diameter},
    )
    return ds


def sweep_dataset(widths=(3e-3, 4e-3, 6e-3, 10e-3), frictions=(0.25, 0.5),
                  dts=(1e-5,)) -> xr.Dataset:
    """Runs stacked along outlet_width, friction, dt (as combine() does)."""
    parts = [run_dataset(w, m, t).expand_dims(["outlet_width", "friction", "dt"])
             for w in widths for m in frictions for t in dts]
    ds = xr.combine_by_coords(parts, combine_attrs="drop_conflicts")
    return ds.assign_coords(diameter=1e-3)
