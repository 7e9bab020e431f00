"""Table I of a sweep: the paper's fits per friction, as rows and as curves for the figures.

For each friction μ of a combined dataset (main time step only), this fits

- Eq. 12, ``a (1 + b e^{-x/c})``, to φ(D) and Γ*(D) with D in mm, and to
  Γ*(V_c) with V_c in m/s (Figs. 4 inset, 5a, 5b);
- ``V_c = sqrt(γ g D)`` (Fig. 5c),

with :func:`collisio.fits.table_one`, weighting by the runs' standard errors.  A fit that
cannot be made (fewer points than it needs) gives a row with ``value`` None
and the reason; nothing is extrapolated.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from collisio.report.paper import FRICTIONS, TABLE_I

__all__ = ["fit_sweep", "table1_rows", "plot_fits", "format_table1", "SICurve"]


@dataclass(frozen=True)
class SICurve:
    """A fitted curve evaluated at SI abscissae (D in m, V_c in m/s)."""

    fit: Any
    x_scale: float

    def predict(self, x: np.ndarray) -> np.ndarray:
        return self.fit.predict(np.asarray(x, dtype=float) * self.x_scale)


def _main_dt(ds: Any) -> float:
    from collisio.report.stack import _main_dt as main_dt

    return main_dt(ds)


#: collisio.fits.table_one's fit names -> the fit keys of :data:`collisio.report.paper.TABLE_I`.
_TABLE_ONE_KEYS = {"phi": "phi_D", "gamma_star_d": "gamma_star_D",
                   "gamma_star_vc": "gamma_star_vc", "v_c": "vc_D"}


def fit_sweep(ds: Any) -> dict[tuple[str, float], Any]:
    """Table I's fits for each friction: ``{(fit key, μ): FitResult or str}``.

    Delegates to :func:`collisio.fits.table_one` at the main time step (the
    one the figures use).  A ``str`` value says why there is no fit.  Fits are
    in the paper's units: x = D in mm for ``phi_D`` / ``gamma_star_D``, V_c in
    m/s for ``gamma_star_vc``, and D in m for ``vc_D``.
    """
    from collisio.fits import table_one
    from collisio.report.stack import as_stacked

    ds = as_stacked(ds)
    _, fits = table_one(ds, dt=_main_dt(ds))
    out: dict[tuple[str, float], Any] = {}
    for mu, by_name in fits.items():
        n = int(np.isfinite(np.asarray(ds["phi"].sel(friction=mu, dt=_main_dt(ds)).values,
                                       dtype=float)).sum())
        for name, key in _TABLE_ONE_KEYS.items():
            fit = by_name.get(name)
            out[(key, float(mu))] = fit if fit is not None else (
                f"no fit from {n} run(s): Eq. 12 needs at least 4 outlet widths, "
                "V_c(D) at least 2, each with finite values")
    return out


def table1_rows(ds: Any) -> list[dict[str, Any]]:
    """collisio's Table I: one dict per (row, friction) with value, stderr and fit quality.

    Keys: ``key`` (e.g. ``"phi_D.a"``), ``friction``, ``value``, ``stderr``
    (paper's units; None when no fit), ``units``, ``n`` (runs fitted),
    ``chi2_dof``, ``paper`` (the published value for that μ, or None),
    ``reason`` (why there is no value).
    """
    fits = fit_sweep(ds)
    rows = []
    mus = sorted({mu for _, mu in fits})
    for row in TABLE_I:
        for mu in mus:
            fit = fits.get((row.fit, mu))
            paper = next((v for m, v in zip(FRICTIONS, row.values, strict=True)
                          if np.isclose(m, mu)), None)
            rec: dict[str, Any] = {"key": row.key, "friction": mu, "units": row.units,
                                   "paper": paper, "value": None, "stderr": None, "n": None,
                                   "chi2_dof": None, "reason": None}
            if isinstance(fit, str) or fit is None:
                rec["reason"] = fit or "not fitted"
            else:
                # chi2/dof tests a fit only when it is weighted by the runs' standard errors
                weighted = fit.extra.get("weighted", True)
                rec.update(value=float(fit.params[row.parameter]),
                           stderr=float(fit.stderr[row.parameter]), n=int(fit.n),
                           chi2_dof=float(fit.chi2_dof) if weighted else None)
            rows.append(rec)
    return rows


def crossover_fits(ds: Any) -> dict[tuple[str, float], Any]:
    """Γ ∝ D^α1 below a crossover and D^α2 above (Fig. 4), per friction, D in mm.

    ``{("gamma_D", μ): FitResult or str}`` (the str says why there is no fit:
    it needs at least 5 outlet widths with Γ > 0).
    """
    from collisio.errors import CollisioError
    from collisio.fits import fit_power_crossover
    from collisio.report.stack import as_stacked

    ds = as_stacked(ds)
    dt = _main_dt(ds)
    out: dict[tuple[str, float], Any] = {}
    for mu in np.asarray(ds["friction"].values, dtype=float):
        sel = ds.sel(friction=mu, dt=dt)
        d_mm = np.asarray(sel["outlet_width"].values, dtype=float) * 1e3
        y, e = _column(sel, "gamma_per_s")
        keep = np.isfinite(y) & (y > 0)
        try:
            out[("gamma_D", float(mu))] = fit_power_crossover(
                d_mm[keep], y[keep], None if e is None else e[keep])
        except CollisioError as exc:
            out[("gamma_D", float(mu))] = f"{type(exc).__name__}: {exc}"
    return out


def _column(sel: Any, name: str) -> tuple[np.ndarray, np.ndarray | None]:
    """(values, stderr or None); the errors are used only if every point has a positive one."""
    y = np.asarray(sel[name].values, dtype=float)
    err = f"{name}_stderr"
    e = np.asarray(sel[err].values, dtype=float) if err in sel else None
    ok = np.isfinite(y)
    if e is not None and not np.all(np.isfinite(e[ok]) & (e[ok] > 0)):
        e = None
    return y, e


def plot_fits(ds: Any) -> dict[tuple[str, float], SICurve]:
    """The successful fits as curves taking SI abscissae, for :mod:`collisio.report.plots`."""
    scale = {"phi_D": 1e3, "gamma_star_D": 1e3, "gamma_star_vc": 1.0, "vc_D": 1.0,
             "gamma_D": 1e3}
    fits = {**fit_sweep(ds), **crossover_fits(ds)}
    return {k: SICurve(f, scale[k[0]]) for k, f in fits.items() if not isinstance(f, str)}


def format_table1(rows: list[dict[str, Any]]) -> str:
    """Plain-text Table I: ``parameter  μ  collisio  paper``."""
    from collisio.report.html import format_value

    lines = [f"{'Table I':<22}{'μ':>6}  {'collisio':>22}  {'paper':>8}"]
    labels = {r.key: r.label + (f" ({r.units})" if r.units != "1" else "") for r in TABLE_I}
    for r in rows:
        ours = (format_value(r["value"], r["stderr"]) if r["value"] is not None
                else "— (too few runs)")
        paper = "" if r["paper"] is None else f"{r['paper']:g}"
        lines.append(f"{labels[r['key']]:<22}{r['friction']:>6g}  {ours:>22}  {paper:>8}")
    return "\n".join(lines)
