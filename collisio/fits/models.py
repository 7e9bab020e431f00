"""The paper's fits: Eq. 12, the Gamma(D) crossover, V_c(D) and 2-D Beverloo.

All functions take plain arrays in consistent units and return a
:class:`~collisio.fits.result.FitResult`; the parameters come out in the units
of the data (e.g. ``c`` in mm when ``x`` is D in mm, as in Table I).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from collisio.errors import ParameterError
from collisio.fits.least_squares import clean_xy, fit_curve
from collisio.fits.result import FitResult
from collisio.physics import STANDARD_GRAVITY

__all__ = [
    "eq12",
    "fit_eq12",
    "broken_power_law",
    "fit_power_crossover",
    "exit_velocity",
    "fit_exit_velocity",
    "beverloo_2d",
    "fit_beverloo_2d",
]

def eq12(x: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    """Eq. 12 of the paper: ``a (1 + b exp(-x / c))``."""
    return a * (1.0 + b * np.exp(-x / c))


def fit_eq12(
    x: np.ndarray,
    y: np.ndarray,
    sigma: np.ndarray | None = None,
    *,
    p0: tuple[float, float, float] | None = None,
) -> FitResult:
    """Fit ``y = a (1 + b exp(-x/c))`` (phi(D), Gamma*(D) or Gamma*(V_c)).

    Parameters
    ----------
    x : array_like, shape (n,)
        D (mm, as in Table I) or V_c (m/s).
    y : array_like, shape (n,)
        phi (1) or Gamma* (s^-1 mm^-2).
    sigma : array_like, shape (n,), optional
        Standard errors of ``y``.
    p0 : (a, b, c), optional
        Starting values; by default ``a`` from the largest ``x``, ``c`` a third
        of the ``x`` range, ``b`` from the smallest ``x``.

    Returns
    -------
    FitResult
        Parameters ``a`` (units of y), ``b`` (1), ``c`` (units of x).
    """
    x, y, sigma = clean_xy(x, y, sigma, k=3, what="Eq. 12 fit")
    if p0 is None:
        order = np.argsort(x)
        a0 = float(y[order[-1]])
        c0 = float(np.ptp(x) / 3) or 1.0
        b0 = (float(y[order[0]]) / a0 - 1.0) * np.exp(float(x[order[0]]) / c0) if a0 else -1.0
        p0 = (a0, b0, c0)
    return fit_curve(eq12, x, y, p0, ("a", "b", "c"), sigma=sigma,
                     model="a*(1 + b*exp(-x/c))")


def broken_power_law(x: np.ndarray, amp: float, alpha1: float, alpha2: float,
                     x_cross: float) -> np.ndarray:
    """``amp (x/x_cross)^alpha1`` below ``x_cross``, ``amp (x/x_cross)^alpha2`` above."""
    t = np.log(x / x_cross)
    return amp * np.exp(np.where(t < 0, alpha1 * t, alpha2 * t))


def _log_broken(x: np.ndarray, log_amp: float, alpha1: float, alpha2: float,
                log_xc: float) -> np.ndarray:
    t = np.log(x) - log_xc
    return log_amp + np.where(t < 0, alpha1 * t, alpha2 * t)


def fit_power_crossover(
    x: np.ndarray, y: np.ndarray, sigma: np.ndarray | None = None
) -> FitResult:
    """Fit ``y ∝ x^alpha1`` below a crossover ``x_cross`` and ``∝ x^alpha2`` above.

    The fit is continuous at the crossover and done in log space (relative
    errors ``sigma / y``), starting from the best of a grid of crossovers
    between the data points.  The paper finds alpha1 ≈ 3 and alpha2 ≈ 2 with
    the crossover near 7 d.

    Parameters
    ----------
    x : array_like, shape (n,)
        D (any length unit), > 0; at least 5 points.
    y : array_like, shape (n,)
        Gamma (s^-1), > 0.
    sigma : array_like, shape (n,), optional
        Standard errors of ``y``.

    Returns
    -------
    FitResult
        ``amp`` (units of y, the value at the crossover), ``alpha1``, ``alpha2``
        (1), ``x_cross`` (units of x); ``space="log"``; ``predict`` gives y.
    """
    x, y, sigma = clean_xy(x, y, sigma, k=4, what="power-law crossover fit")
    if np.any(x <= 0) or np.any(y <= 0):
        raise ParameterError("power-law crossover fit: x and y must be > 0")
    ly = np.log(y)
    ls = None if sigma is None else sigma / y
    lx = np.log(x)
    xs = np.sort(np.unique(x))
    if xs.size < 4:
        raise ParameterError("power-law crossover fit needs at least 4 distinct x values")
    best: FitResult | None = None
    for lxc in np.log(np.sqrt(xs[1:-2] * xs[2:-1])):
        lo, hi = lx < lxc, lx >= lxc
        a1 = np.polyfit(lx[lo] - lxc, ly[lo], 1)[0] if lo.sum() >= 2 else 1.0
        a2 = np.polyfit(lx[hi] - lxc, ly[hi], 1)[0] if hi.sum() >= 2 else 1.0
        la = float(np.interp(lxc, lx[np.argsort(lx)], ly[np.argsort(lx)]))
        bounds = ([-np.inf, -np.inf, -np.inf, np.log(xs[0])], [np.inf, np.inf, np.inf,
                                                                np.log(xs[-1])])
        try:
            res = fit_curve(_log_broken, x, ly, (la, a1, a2, lxc),
                            ("log_amp", "alpha1", "alpha2", "log_x_cross"), sigma=ls,
                            bounds=bounds, model="amp*(x/x_cross)^alpha(1|2)", space="log")
        except ParameterError:
            continue
        if best is None or res.chi2 < best.chi2:
            best = res
    if best is None:
        raise ParameterError("power-law crossover fit did not converge for any start")
    p, e = best.params, best.stderr
    amp, xc = float(np.exp(p["log_amp"])), float(np.exp(p["log_x_cross"]))
    return dataclasses.replace(
        best,
        params={"amp": amp, "alpha1": p["alpha1"], "alpha2": p["alpha2"], "x_cross": xc},
        stderr={"amp": amp * e["log_amp"], "alpha1": e["alpha1"], "alpha2": e["alpha2"],
                "x_cross": xc * e["log_x_cross"]},
        function=broken_power_law,
    )


def exit_velocity(x: np.ndarray, gamma: float, g: float = STANDARD_GRAVITY) -> np.ndarray:
    """``sqrt(gamma g D)`` (m/s) for D in m."""
    return np.sqrt(gamma * g * x)


def fit_exit_velocity(
    outlet_width: np.ndarray,
    v_c: np.ndarray,
    sigma: np.ndarray | None = None,
    *,
    g: float = STANDARD_GRAVITY,
) -> FitResult:
    """Fit ``V_c = sqrt(gamma g D)`` (Fig. 5c).

    Parameters
    ----------
    outlet_width : array_like, shape (n,)
        D (m).
    v_c : array_like, shape (n,)
        Exit speed at the outlet centre (m/s).
    sigma : array_like, shape (n,), optional
        Standard errors of ``v_c`` (m/s).
    g : float
        Gravity (m s^-2).

    Returns
    -------
    FitResult
        ``gamma`` (1).
    """
    x, y, sigma = clean_xy(outlet_width, v_c, sigma, k=1, what="exit-velocity fit")
    if np.any(x <= 0):
        raise ParameterError("exit-velocity fit: D must be > 0 m")
    g0 = float(np.mean(y**2 / (g * x)))

    def model(xx: np.ndarray, gamma: float) -> np.ndarray:
        return exit_velocity(xx, gamma, g)

    res = fit_curve(model, x, y, (g0,), ("gamma",), sigma=sigma, model="sqrt(gamma*g*D)")
    return dataclasses.replace(res, extra={**res.extra, "g": g})


def beverloo_2d(x: np.ndarray, c: float, k: float, rho: float, d: float,
                g: float = STANDARD_GRAVITY) -> np.ndarray:
    """2-D Beverloo law ``C rho sqrt(g) (D - k d)^{3/2}`` (0 where ``D <= k d``)."""
    return c * rho * np.sqrt(g) * np.clip(x - k * d, 0.0, None) ** 1.5


def fit_beverloo_2d(
    outlet_width: np.ndarray,
    flow_rate: np.ndarray,
    *,
    density: float,
    diameter: float,
    sigma: np.ndarray | None = None,
    g: float = STANDARD_GRAVITY,
) -> FitResult:
    """Fit the 2-D Beverloo law ``W = C rho sqrt(g) (D - k d)^{3/2}``.

    Parameters
    ----------
    outlet_width : array_like, shape (n,)
        D (m).
    flow_rate : array_like, shape (n,)
        W in units consistent with ``density``: with ``density`` a mass per
        area (kg m^-2, 2-D) W is in kg s^-1 per unit depth; with a volumetric
        density (kg m^-3) and W in kg/s, C absorbs the depth (m).
    density : float
        rho.
    diameter : float
        d (m).
    sigma : array_like, optional
        Standard errors of W.
    g : float
        Gravity (m s^-2).

    Returns
    -------
    FitResult
        ``C`` and ``k`` (1; k ≈ 1.5 is usual).
    """
    x, y, sigma = clean_xy(outlet_width, flow_rate, sigma, k=2, what="Beverloo fit")

    def model(xx: np.ndarray, c: float, k: float) -> np.ndarray:
        return beverloo_2d(xx, c, k, density, diameter, g)

    k_max = float(x.min() / diameter) - 1e-9
    k0 = min(1.5, 0.5 * k_max)
    c0 = float(np.median(y / (density * np.sqrt(g) * np.clip(x - k0 * diameter, 1e-12, None)
                              ** 1.5)))
    res = fit_curve(model, x, y, (c0, k0), ("C", "k"), sigma=sigma,
                    bounds=([0.0, -np.inf], [np.inf, k_max]), model="C*rho*sqrt(g)*(D-k*d)^1.5")
    return dataclasses.replace(res, extra={**res.extra, "density": density, "diameter": diameter,
                                           "g": g})
