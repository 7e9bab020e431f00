"""The two special functions the observables need, from ``scipy.special``.

``scipy.special`` is imported on first use only; it costs about 0.15 s here,
while ``scipy.stats`` (which the statistics used to come from) costs seconds,
more than the whole projection of a stored run.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

__all__ = ["chi2_upper_quantile", "normal_cdf"]


def normal_cdf(x: np.ndarray) -> np.ndarray:
    """Standard normal CDF (``scipy.special.ndtr``), elementwise.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Points (1).

    Returns
    -------
    ndarray, shape (n,), float64
    """
    from scipy.special import ndtr

    return ndtr(np.asarray(x, dtype=np.float64))


@lru_cache(maxsize=256)
def chi2_upper_quantile(p: float, k: int) -> float:
    """The x with ``P(chi2_k <= x) = p``, i.e. ``scipy.stats.chi2.ppf(p, k)``.

    Computed as ``scipy.special.chdtri(k, 1 - p)``, the inverse of the
    chi-square survival function.

    Parameters
    ----------
    p : float
        Probability, 0 < p < 1.
    k : int
        Degrees of freedom, >= 1.

    Returns
    -------
    float
        The quantile (1).
    """
    if not (0.0 < p < 1.0) or k < 1:
        raise ValueError(f"chi2_upper_quantile needs 0 < p < 1 and k >= 1, got {p}, {k}")
    from scipy.special import chdtri

    return float(chdtri(k, 1.0 - p))
