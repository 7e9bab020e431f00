"""Histogram helpers: log bins and normalized PDFs."""

from __future__ import annotations

import numpy as np

__all__ = ["DEFAULT_LOG_EDGES", "DEFAULT_U_EDGES", "log_edges", "pdf", "bin_centres"]


def log_edges(lo: float, hi: float, per_decade: int = 10) -> np.ndarray:
    """Logarithmically spaced bin edges from ``lo`` to ``hi``.

    Returns
    -------
    ndarray, shape (round(per_decade * log10(hi / lo)) + 1,)
    """
    if not (0 < lo < hi):
        raise ValueError("log_edges needs 0 < lo < hi")
    n = int(round(per_decade * np.log10(hi / lo)))
    return np.logspace(np.log10(lo), np.log10(hi), n + 1)


#: Time bins of the lag and contact-duration PDFs: 1e-6 s .. 1e2 s, 10 per decade.
DEFAULT_LOG_EDGES = log_edges(1e-6, 1e2, 10)
#: Normalized-velocity bins of the Fig. 6 PDFs: -5 .. 5, width 0.25.
DEFAULT_U_EDGES = np.linspace(-5.0, 5.0, 41)


def bin_centres(edges: np.ndarray, *, geometric: bool = False) -> np.ndarray:
    """Centres of bins, shape (len(edges) - 1,): arithmetic, or geometric for log bins."""
    e = np.asarray(edges, dtype=np.float64)
    return np.sqrt(e[:-1] * e[1:]) if geometric else 0.5 * (e[:-1] + e[1:])


def pdf(values: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Probability density of ``values`` on ``edges``.

    The density is normalized by the number of *all* finite values, so values
    outside the edges lower it rather than being silently renormalized away.

    Returns
    -------
    density : ndarray, shape (len(edges) - 1,)
        Units of 1 / units of ``values``; NaN everywhere when there are no values.
    counts : ndarray, shape (len(edges) - 1,), int64
    n_outside : int
        Finite values outside ``[edges[0], edges[-1]]``.
    """
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    e = np.asarray(edges, dtype=np.float64)
    counts, _ = np.histogram(v, bins=e)
    n_outside = int(v.size - counts.sum())
    if v.size == 0:
        return np.full(e.size - 1, np.nan), counts.astype(np.int64), 0
    return counts / (v.size * np.diff(e)), counts.astype(np.int64), n_outside
