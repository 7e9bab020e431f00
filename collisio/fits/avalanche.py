"""Mean avalanche size against outlet width: critical divergence or exponential growth?

Janda et al. (2008) fit ``<s> = A (D_c - D)^-gamma`` and find D_c ≈ 8.5 d in
2-D; the alternative (Thomas & Durian 2015, and the paper's conclusion) is
growth without a divergence.  Both are fitted in log space and compared by AIC
(lower is better; a difference below about 2 does not discriminate).  On data
that grow exponentially the critical law degenerates towards it (``D_c`` and
``gamma`` run away together, with huge standard errors): its AIC is then about
2 above the exponential's, the price of the extra parameter, and ``D_c`` lies
far beyond the data (the fit bounds it at 50 data spans beyond the largest D,
and gamma at 1000, so that a runaway stops there instead of spending the
evaluation budget).  That is the paper's point that both forms fit.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from collisio.errors import ParameterError
from collisio.fits.least_squares import clean_xy, fit_curve
from collisio.fits.result import FitResult

__all__ = ["AvalancheComparison", "fit_avalanche_growth", "critical_growth",
           "exponential_growth", "gaussian_growth"]


def critical_growth(x: np.ndarray, amp: float, gamma: float, x_c: float) -> np.ndarray:
    """``amp (x_c - x)^-gamma`` (NaN for ``x >= x_c``)."""
    gap = x_c - x
    return np.where(gap > 0, amp * np.abs(gap) ** (-gamma), np.nan)


def exponential_growth(x: np.ndarray, amp: float, length: float) -> np.ndarray:
    """``amp exp(x / length)``."""
    return amp * np.exp(x / length)


def gaussian_growth(x: np.ndarray, amp: float, c: float) -> np.ndarray:
    """``amp exp(c x^2)``: the inverse of Thomas & Durian's clogging probability."""
    return amp * np.exp(c * x * x)


@dataclass(frozen=True)
class AvalancheComparison:
    """Fits of ``<s>(D)`` and their AIC ranking.

    Attributes
    ----------
    fits : dict of str to FitResult
        ``"critical"``, ``"exponential"``, ``"gaussian"`` (whichever converged).
    aic : dict of str to float
    best : str
        Model with the lowest AIC.
    delta_aic : dict of str to float
        AIC minus the best AIC.
    weights : dict of str to float
        Akaike weights ``exp(-delta/2)``, normalized.
    """

    fits: dict[str, FitResult]
    aic: dict[str, float]
    best: str
    delta_aic: dict[str, float]
    weights: dict[str, float]

    @classmethod
    def rank(cls, fits: dict[str, FitResult]) -> AvalancheComparison:
        """Rank fits of the same data by their AIC."""
        aic = {k: f.aic for k, f in fits.items()}
        best = min(aic, key=aic.get)
        delta = {k: a - aic[best] for k, a in aic.items()}
        w = {k: float(np.exp(-d / 2)) for k, d in delta.items()}
        total = sum(w.values())
        return cls(fits, aic, best, delta, {k: v / total for k, v in w.items()})


def fit_avalanche_growth(
    outlet_width: np.ndarray, mean_size: np.ndarray, sigma: np.ndarray | None = None
) -> AvalancheComparison:
    """Fit the critical and the exponential laws to mean avalanche sizes.

    Parameters
    ----------
    outlet_width : array_like, shape (n,)
        D (any unit, e.g. d), at least 4 points.
    mean_size : array_like, shape (n,)
        Mean avalanche size (particles), > 0.
    sigma : array_like, shape (n,), optional
        Standard errors of ``mean_size``; used as relative errors in log space.

    Returns
    -------
    AvalancheComparison
    """
    x, y, sigma = clean_xy(outlet_width, mean_size, sigma, k=3, what="avalanche-size fit")
    if np.any(y <= 0):
        raise ParameterError("avalanche-size fit: mean sizes must be > 0")
    ly = np.log(y)
    ls = None if sigma is None else sigma / y
    fits: dict[str, FitResult] = {}
    span = float(np.ptp(x)) or 1.0

    def log_exp(xx, log_amp, length):
        return log_amp + xx / length

    def log_gauss(xx, log_amp, c):
        return log_amp + c * xx * xx

    slope = np.polyfit(x, ly, 1)
    try:
        r = fit_curve(log_exp, x, ly, (slope[1], 1.0 / slope[0] if slope[0] else span),
                      ("log_amp", "length"), sigma=ls, model="amp*exp(D/length)", space="log")
        fits["exponential"] = _to_linear(r, exponential_growth, ("amp", "length"))
    except ParameterError:
        pass
    q = np.polyfit(x * x, ly, 1)
    try:
        r = fit_curve(log_gauss, x, ly, (q[1], q[0]), ("log_amp", "c"), sigma=ls,
                      model="amp*exp(c*D^2)", space="log")
        fits["gaussian"] = _to_linear(r, gaussian_growth, ("amp", "c"))
    except ParameterError:
        pass

    def log_crit(xx, log_amp, gamma, x_c):
        return log_amp - gamma * np.log(np.clip(x_c - xx, 1e-300, None))

    xmax = float(x.max())
    lo_xc, hi_xc = xmax * (1 + 1e-9) + 1e-12, xmax + 50 * span
    best_crit: FitResult | None = None
    start = _critical_start(x, ly, None if ls is None else 1.0 / ls, lo_xc, hi_xc)
    if start is not None:
        try:
            best_crit = fit_curve(log_crit, x, ly, start, ("log_amp", "gamma", "x_c"),
                                  sigma=ls, bounds=([-np.inf, 0.0, lo_xc], [np.inf, 1e3, hi_xc]),
                                  model="amp*(D_c - D)^-gamma", space="log")
        except ParameterError:
            best_crit = None
    if best_crit is not None:
        fits["critical"] = _to_linear(best_crit, critical_growth, ("amp", "gamma", "x_c"))
    if not fits:
        raise ParameterError("avalanche-size fit: no model converged")
    return AvalancheComparison.rank(fits)


def _critical_start(x: np.ndarray, ly: np.ndarray, w: np.ndarray | None, lo: float,
                    hi: float) -> tuple[float, float, float] | None:
    """Best (log_amp, gamma, x_c) of the critical law by profiling over x_c.

    For a fixed ``x_c`` the law is linear in (log_amp, gamma) in log space, so
    the exact least-squares optimum is found on a geometric grid of ``x_c - x_max``
    and refined by a bounded 1-D search.  Started there, the full fit needs a
    few evaluations instead of thousands (log_amp and gamma are nearly
    degenerate when the data grow exponentially).
    """
    wt = np.ones_like(x) if w is None else w

    def solve(xc: float) -> tuple[np.ndarray, float]:
        a = np.column_stack([np.ones_like(x), -np.log(xc - x)])
        coef, *_ = np.linalg.lstsq(a * wt[:, None], ly * wt, rcond=None)
        if coef[1] < 0:  # gamma >= 0: the best non-negative gamma is 0, a constant
            coef = np.array([np.average(ly, weights=wt * wt), 0.0])
        r = (ly - a @ coef) * wt
        return coef, float(r @ r)

    found = profile_minimum(lambda v: solve(v)[1], lo, hi)
    if found is None:
        return None
    xc = found[0]
    coef, _ = solve(xc)
    return float(coef[0]), float(min(max(coef[1], 1e-6), 1e3)), xc


def profile_minimum(objective: Callable[[float], float], lo: float, hi: float
                    ) -> tuple[float, np.ndarray, np.ndarray] | None:
    """Minimum over ``x_c`` in ``(lo, hi]`` of a profiled objective.

    A geometric grid of ``x_c - lo`` (121 points from ``1e-6 (hi - lo)`` to
    ``hi - lo``: the objective changes fastest next to the data) and a bounded
    1-D refinement between the grid's neighbours of its best point.

    Returns
    -------
    (x_c, grid, values) or None
        The minimizer, and the grid with the objective on it (for intervals);
        None when the objective is not finite on the whole grid.
    """
    from scipy.optimize import minimize_scalar

    grid = lo + (hi - lo) * np.geomspace(1e-6, 1.0, 121)
    values = np.array([objective(float(g)) for g in grid])
    if not np.all(np.isfinite(values)):
        return None
    k = int(np.argmin(values))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    xc = float(grid[k])
    if b > a:
        res = minimize_scalar(objective, bounds=(a, b), method="bounded",
                              options={"xatol": 1e-10 * (hi - lo)})
        if res.success and res.fun <= values[k]:
            xc = float(res.x)
    return xc, grid, values


def _to_linear(res: FitResult, function, names: tuple[str, ...]) -> FitResult:
    """Turn ``log_amp`` into ``amp`` (with its stderr) and attach the linear-space curve."""
    p = dict(res.params)
    e = dict(res.stderr)
    log_amp, log_amp_err = p.pop("log_amp"), e.pop("log_amp")
    with np.errstate(over="ignore"):
        amp = float(np.exp(log_amp))
    amp_err = amp * log_amp_err if np.isfinite(amp) else np.inf
    params = {"amp": amp, **p}
    stderr = {"amp": amp_err, **e}
    return dataclasses.replace(res, params={k: params[k] for k in names},
                               stderr={k: stderr[k] for k in names}, function=function,
                               extra={**res.extra, "log_amp": log_amp,
                                      "log_amp_stderr": log_amp_err})
