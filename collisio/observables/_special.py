"""The two special functions the observables need, without importing scipy.

``scipy.special`` costs about 0.4 s to import (its array-API machinery), more
than the whole projection of a stored run; a re-run of ``collisio analyze``
needs only the standard normal CDF (for the Kolmogorov-Smirnov distance of the
velocity PDFs) and upper quantiles of the chi-square law (for the blocking
criterion).  Both are computed here to double precision; the tests compare
them with ``scipy.special`` / ``scipy.stats``.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

__all__ = ["chi2_upper_quantile", "normal_cdf"]

_EPS = 1e-16
_TINY = 1e-300


def normal_cdf(x: np.ndarray) -> np.ndarray:
    """Standard normal CDF, ``0.5 * erfc(-x / sqrt(2))``, elementwise.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Points (1).

    Returns
    -------
    ndarray, shape (n,), float64
    """
    erfc = np.frompyfunc(math.erfc, 1, 1)
    return 0.5 * erfc(-np.asarray(x, dtype=np.float64) / math.sqrt(2.0)).astype(np.float64)


def _upper_gamma(a: float, x: float) -> float:
    """Regularized upper incomplete gamma ``Q(a, x)`` (series below a + 1, else Lentz)."""
    if x <= 0:
        return 1.0
    log_pref = -x + a * math.log(x) - math.lgamma(a)
    if x < a + 1.0:
        term = total = 1.0 / a
        n = a
        while abs(term) > abs(total) * _EPS:
            n += 1.0
            term *= x / n
            total += term
        return 1.0 - total * math.exp(log_pref)
    b = x + 1.0 - a
    c = 1.0 / _TINY
    d = 1.0 / b
    h = d
    i = 0
    while True:
        i += 1
        an = -i * (i - a)
        b += 2.0
        d = an * d + b
        d = _TINY if abs(d) < _TINY else d
        c = b + an / c
        c = _TINY if abs(c) < _TINY else c
        d = 1.0 / d
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < _EPS or i > 10_000:
            return math.exp(log_pref) * h


@lru_cache(maxsize=256)
def chi2_upper_quantile(p: float, k: int) -> float:
    """The x with ``P(chi2_k > x) = 1 - p``: ``scipy.stats.chi2.ppf(p, k)``.

    Parameters
    ----------
    p : float
        Probability, 0 < p < 1.
    k : int
        Degrees of freedom, >= 1.

    Returns
    -------
    float
        The quantile (1), to about 1e-14 relative.
    """
    if not (0.0 < p < 1.0) or k < 1:
        raise ValueError(f"chi2_upper_quantile needs 0 < p < 1 and k >= 1, got {p}, {k}")
    a, target = 0.5 * k, 1.0 - p
    # Bracket the root of Q(a, x/2) = 1 - p (Q falls with x), then Newton with bisection.
    lo, hi = 0.0, max(1.0, float(k))
    while _upper_gamma(a, 0.5 * hi) > target:
        lo, hi = hi, 2.0 * hi
    x = 0.5 * (lo + hi)
    for _ in range(200):
        f = _upper_gamma(a, 0.5 * x) - target
        if f > 0:
            lo = x
        else:
            hi = x
        # dQ(a, x/2)/dx = -(x/2)^(a-1) e^(-x/2) / (2 Gamma(a))
        dens = math.exp((a - 1.0) * math.log(0.5 * x) - 0.5 * x - math.lgamma(a)) * 0.5
        step = f / dens if dens > 0 else 0.0
        new = x + step
        if not lo < new < hi:
            new = 0.5 * (lo + hi)
        if abs(new - x) <= 4 * _EPS * abs(x):
            return new
        x = new
    return x
