"""Standard error of the mean of a time-correlated series by block averaging.

Flyvbjerg & Petersen, J. Chem. Phys. 91, 461 (1989): average neighbouring
pairs repeatedly; at the level where the blocks are uncorrelated, the naive
error of the blocked series is the error of the mean.  The level is chosen
automatically with the test of M. Jonsson, Phys. Rev. E 98, 043304 (2018): the
smallest level ``j`` at which ``M_j = sum_{k >= j} n_k (gamma_k / s_k^2)^2``,
a sum of ``L - j`` approximately chi-square(1) terms when blocks ``>= j`` are
uncorrelated, is below the 99 % quantile of chi-square(``L - j``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from collisio.observables._special import chi2_upper_quantile

__all__ = ["BlockingResult", "block_average"]

#: Fewest samples for which a blocking estimate is attempted.
MIN_SAMPLES = 8


@dataclass(frozen=True)
class BlockingResult:
    """Outcome of :func:`block_average`.

    Attributes
    ----------
    mean : float
        Mean of the series (units of the series).
    stderr : float
        Standard error of the mean (units of the series); NaN for fewer than
        ``MIN_SAMPLES`` values.
    block_size : int
        Number of original samples per block at the chosen level.
    converged : bool
        False when no level passed the test (the last level is used, and the
        error is probably underestimated: the series is too short).
    naive_stderr : float
        ``std / sqrt(n)``, as if the samples were independent.
    """

    mean: float
    stderr: float
    block_size: int
    converged: bool
    naive_stderr: float


def block_average(series: np.ndarray) -> BlockingResult:
    """Mean and block-averaging standard error of a 1-D series.

    Parameters
    ----------
    series : array_like, shape (n,)
        Equally spaced, time-ordered samples; NaNs are not allowed.

    Returns
    -------
    BlockingResult
    """
    x = np.asarray(series, dtype=np.float64).ravel()
    n = x.size
    if n == 0:
        return BlockingResult(np.nan, np.nan, 0, False, np.nan)
    if not np.all(np.isfinite(x)):
        raise ValueError("block_average: the series holds NaN or inf")
    mean = float(x.mean())
    naive = float(x.std() / np.sqrt(n - 1)) if n > 1 else np.nan
    if n < MIN_SAMPLES:
        return BlockingResult(mean, np.nan, 1, False, naive)
    sizes, var, autocov = [], [], []
    cur = x
    while cur.size >= 2:
        m = cur.size
        dev = cur - cur.mean()
        sizes.append(m)
        var.append(float(np.mean(dev * dev)))
        autocov.append(float(np.sum(dev[:-1] * dev[1:]) / m))
        half = m // 2
        cur = 0.5 * (cur[0 : 2 * half : 2] + cur[1 : 2 * half : 2])
    sizes_a = np.asarray(sizes, dtype=np.float64)
    var_a = np.asarray(var)
    if var_a[0] == 0.0:
        return BlockingResult(mean, 0.0, 1, True, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(var_a > 0, sizes_a * (np.asarray(autocov) / var_a) ** 2, 0.0)
    levels = len(sizes)
    tail = np.cumsum(terms[::-1])[::-1]
    chosen, converged = levels - 1, False
    for j in range(levels):
        if tail[j] < chi2_upper_quantile(0.99, levels - j):
            chosen, converged = j, True
            break
    stderr = float(np.sqrt(var_a[chosen] / sizes_a[chosen]))
    return BlockingResult(mean, stderr, 2**chosen, converged, naive)
