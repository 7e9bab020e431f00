"""Maximum-likelihood power-law tail of a distribution (Clauset, Shalizi & Newman 2009)."""

from __future__ import annotations

import numpy as np

from collisio.errors import ParameterError
from collisio.fits.result import FitResult

__all__ = ["fit_powerlaw_tail", "powerlaw_pdf"]


def powerlaw_pdf(x: np.ndarray, alpha: float, x_min: float) -> np.ndarray:
    """Continuous power-law density ``(alpha - 1)/x_min (x/x_min)^-alpha`` for ``x >= x_min``."""
    x = np.asarray(x, dtype=np.float64)
    return np.where(x >= x_min, (alpha - 1) / x_min * (x / x_min) ** (-alpha), 0.0)


def _mle(tail: np.ndarray, x_min: float) -> float:
    return 1.0 + tail.size / float(np.sum(np.log(tail / x_min)))


def _ks(tail: np.ndarray, alpha: float, x_min: float) -> float:
    """Largest distance between the empirical and the model CDF of the sorted tail."""
    n = tail.size
    model = 1.0 - (tail / x_min) ** (1.0 - alpha)
    hi = np.arange(1, n + 1) / n
    lo = np.arange(0, n) / n
    return float(max(np.max(np.abs(hi - model)), np.max(np.abs(model - lo))))


def fit_powerlaw_tail(
    values: np.ndarray,
    *,
    x_min: float | None = None,
    min_tail: int = 50,
    max_candidates: int = 200,
) -> FitResult:
    """Exponent of a power-law tail ``p(x) ∝ x^-alpha`` for ``x >= x_min``, by maximum likelihood.

    ``alpha = 1 + n / sum(ln(x_i / x_min))`` with standard error
    ``(alpha - 1) / sqrt(n)``.  Without ``x_min`` it is chosen, as Clauset et
    al. do, to minimize the Kolmogorov-Smirnov distance between the tail and
    the fitted law, over up to ``max_candidates`` quantiles of the data that
    leave at least ``min_tail`` points.  For the time-lag PDF of Fig. 7 the
    paper sees alpha ≈ 2.

    Parameters
    ----------
    values : array_like, shape (n,)
        Samples (e.g. time lags, s); values <= 0 are ignored.
    x_min : float, optional
        Fix the start of the tail (units of ``values``).
    min_tail : int
        Fewest tail points allowed when ``x_min`` is chosen.
    max_candidates : int
        Candidate ``x_min`` values tried.

    Returns
    -------
    FitResult
        ``alpha`` (1) and ``x_min`` (units of values, stderr NaN); ``extra``
        holds ``ks`` and ``n_tail``; ``aic = -2 ln L + 2`` over the tail.
    """
    v = np.asarray(values, dtype=np.float64)
    v = np.sort(v[np.isfinite(v) & (v > 0)])
    if x_min is None:
        if v.size < min_tail:
            raise ParameterError(
                f"power-law tail fit: {v.size} positive values, need at least {min_tail}"
            )
        top = v[: v.size - min_tail + 1]
        cand = np.unique(np.quantile(top, np.linspace(0, 1, max_candidates)))
        cand = np.unique(v[np.searchsorted(v, cand)])
        best = (np.inf, np.nan, np.nan)
        for xm in cand:
            tail = v[v >= xm]
            if tail.size < min_tail or tail[-1] == xm:
                continue
            a = _mle(tail, xm)
            d = _ks(tail, a, xm)
            if d < best[0]:
                best = (d, a, xm)
        if not np.isfinite(best[0]):
            raise ParameterError("power-law tail fit: no x_min leaves a usable tail")
        x_min = float(best[2])
    tail = v[v >= x_min]
    if tail.size < 2 or np.all(tail == x_min):
        raise ParameterError(f"power-law tail fit: fewer than 2 distinct values >= x_min={x_min}")
    n = tail.size
    alpha = _mle(tail, x_min)
    err = (alpha - 1.0) / np.sqrt(n)
    loglik = float(n * np.log((alpha - 1.0) / x_min) - alpha * np.sum(np.log(tail / x_min)))
    return FitResult(
        model="p(x) = (alpha-1)/x_min (x/x_min)^-alpha, x >= x_min",
        params={"alpha": float(alpha), "x_min": float(x_min)},
        stderr={"alpha": float(err), "x_min": float("nan")},
        cov=np.array([[err**2, 0.0], [0.0, np.nan]]),
        n=int(n),
        dof=int(n - 1),
        chi2=float("nan"),
        chi2_dof=float("nan"),
        r2=float("nan"),
        aic=float(-2 * loglik + 2),
        space="likelihood",
        extra={"ks": _ks(tail, alpha, x_min), "n_tail": int(n), "log_likelihood": loglik},
        function=powerlaw_pdf,
    )
