"""Weighted nonlinear least squares with standard errors and goodness of fit."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from collisio.errors import ParameterError
from collisio.fits.result import FitResult

__all__ = ["fit_curve", "clean_xy"]


def clean_xy(
    x: np.ndarray, y: np.ndarray, sigma: np.ndarray | None, *, k: int, what: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Drop non-finite points and check there are more points than parameters.

    Returns
    -------
    x, y : ndarray, shape (n,)
    sigma : ndarray, shape (n,), or None
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    if x.shape != y.shape:
        raise ParameterError(f"{what}: x has {x.size} values but y has {y.size}")
    ok = np.isfinite(x) & np.isfinite(y)
    if sigma is not None:
        sigma = np.broadcast_to(np.asarray(sigma, dtype=np.float64), x.shape).copy()
        ok &= np.isfinite(sigma)
        if np.any(sigma[ok] <= 0):
            raise ParameterError(f"{what}: every sigma must be > 0 (drop or fix the points)")
        sigma = sigma[ok]
    x, y = x[ok], y[ok]
    if x.size <= k:
        raise ParameterError(
            f"{what}: {x.size} finite points for {k} parameters; need at least {k + 1}"
        )
    return x, y, sigma


def fit_curve(
    function: Callable[..., np.ndarray],
    x: np.ndarray,
    y: np.ndarray,
    p0: Sequence[float],
    names: Sequence[str],
    *,
    sigma: np.ndarray | None = None,
    bounds: tuple[Sequence[float], Sequence[float]] | None = None,
    model: str = "",
    space: str = "linear",
) -> FitResult:
    """Fit ``y = function(x, *p)`` by (weighted) least squares.

    Parameters
    ----------
    function : callable
        ``function(x, *params) -> y``, vectorized over ``x``.
    x, y : ndarray, shape (n,)
        Data (already cleaned by :func:`clean_xy`).
    p0 : sequence of float, length k
        Starting values.
    names : sequence of str, length k
        Parameter names.
    sigma : ndarray, shape (n,), optional
        One-sigma errors of ``y``; with them the errors are absolute and
        ``chi2/dof`` tests the fit.
    bounds : (lower, upper), optional
        Parameter bounds.
    model : str
        Formula, for the result.
    space : str
        Where the residuals live (``"linear"`` or ``"log"``), for the result.

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError
        The fit did not converge (pass better starting values) or the
        parameters are not determined by the data.
    """
    from scipy.optimize import curve_fit

    k = len(p0)
    kwargs = {}
    if bounds is not None:
        kwargs["bounds"] = bounds
    import warnings

    from scipy.optimize import OptimizeWarning

    notes: list[str] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", OptimizeWarning)
            popt, pcov = curve_fit(
                function, x, y, p0=list(p0), sigma=sigma, absolute_sigma=sigma is not None,
                maxfev=20000, **kwargs,
            )
        notes = [str(w.message) for w in caught if issubclass(w.category, OptimizeWarning)]
    except (RuntimeError, ValueError) as exc:
        raise ParameterError(
            f"fit of {model or function.__name__} failed ({exc}); check the data or pass "
            "starting values"
        ) from None
    resid = y - function(x, *popt)
    if not np.all(np.isfinite(resid)):
        raise ParameterError(
            f"fit of {model or function.__name__} failed: the model is not finite at the data "
            "(check the data range or pass starting values)"
        )
    rss = float(np.sum(resid**2))
    chi2 = float(np.sum((resid / sigma) ** 2)) if sigma is not None else rss
    n = int(x.size)
    dof = n - k
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - rss / ss_tot if ss_tot > 0 else np.nan
    if sigma is not None:
        aic = chi2 + 2 * k
    else:
        aic = n * np.log(max(rss, np.finfo(float).tiny) / n) + 2 * k
    errs = np.sqrt(np.clip(np.diag(pcov), 0, None))
    if not np.all(np.isfinite(errs)):
        notes.append("parameters not determined by the data: infinite or NaN standard errors")
    elif k > 1 and np.all(errs > 0):
        corr = pcov / np.outer(errs, errs)
        for a in range(k):
            for b in range(a + 1, k):
                if abs(corr[a, b]) > 1 - 1e-6:
                    notes.append(f"parameters {names[a]} and {names[b]} are fully correlated "
                                 f"(r = {corr[a, b]:+.7f}): not determined separately")
    return FitResult(
        model=model,
        params={nm: float(v) for nm, v in zip(names, popt, strict=True)},
        stderr={nm: float(e) for nm, e in zip(names, errs, strict=True)},
        cov=np.asarray(pcov),
        n=n,
        dof=dof,
        chi2=chi2,
        chi2_dof=chi2 / dof if dof > 0 else np.nan,
        r2=r2,
        aic=float(aic),
        space=space,
        extra={"weighted": sigma is not None, **({"warnings": notes} if notes else {})},
        function=function,
    )
