"""The result of a fit: parameters, standard errors, goodness of fit."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["FitResult"]


@dataclass(frozen=True)
class FitResult:
    """Outcome of one fit.

    Attributes
    ----------
    model : str
        The fitted formula, e.g. ``"a*(1 + b*exp(-x/c))"``.
    params : dict of str to float
        Best-fit parameters (units of the data they were fitted to).
    stderr : dict of str to float
        One-sigma standard errors of ``params``.  With ``sigma`` given they
        are absolute; without, the covariance is scaled by ``chi2/dof``.
    cov : ndarray, shape (k, k)
        Parameter covariance, in the order of ``params``.
    n : int
        Data points used.
    dof : int
        ``n - k``.
    chi2 : float
        Sum of squared (weighted) residuals; NaN for likelihood fits.
    chi2_dof : float
        ``chi2 / dof``; about 1 for a good fit with correct ``sigma``.
    r2 : float
        Coefficient of determination of the (unweighted) data; NaN for
        likelihood fits.
    aic : float
        Akaike information criterion: ``chi2 + 2k`` with known sigma,
        ``n ln(RSS/n) + 2k`` without, ``-2 ln L + 2k`` for likelihood fits.
        Only differences between fits of the same data mean anything.
    space : str
        ``"linear"`` or ``"log"``: where the residuals were taken.
    extra : dict
        Fit-specific values (e.g. the KS distance of a tail fit).
    """

    model: str
    params: dict[str, float]
    stderr: dict[str, float]
    cov: np.ndarray
    n: int
    dof: int
    chi2: float
    chi2_dof: float
    r2: float
    aic: float
    space: str = "linear"
    extra: dict[str, Any] = field(default_factory=dict)
    function: Callable[..., np.ndarray] | None = field(default=None, repr=False, compare=False)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """The fitted curve at ``x`` (in the data's units)."""
        if self.function is None:
            raise TypeError(f"fit {self.model!r} has no curve to evaluate")
        return self.function(np.asarray(x, dtype=np.float64), *self.params.values())

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (no covariance matrix object, no function)."""
        return {
            "model": self.model,
            "params": dict(self.params),
            "stderr": dict(self.stderr),
            "cov": np.asarray(self.cov).tolist(),
            "n": self.n,
            "dof": self.dof,
            "chi2": self.chi2,
            "chi2_dof": self.chi2_dof,
            "r2": self.r2,
            "aic": self.aic,
            "space": self.space,
            "extra": dict(self.extra),
        }
