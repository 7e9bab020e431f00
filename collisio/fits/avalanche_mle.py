"""Growth of the mean avalanche size by maximum likelihood, with discharges that did not clog.

A discharge that ends without a clog is an avalanche that is still running: it
says that the avalanche at that outlet width is *larger* than the grains that
left.  The least-squares fits of :mod:`collisio.fits.avalanche` cannot use such
a lower bound, and the outlet widths where no clog happened in the run carry
no mean at all, so they drop out of the test exactly where a divergence would
show.  Here every avalanche is one observation:

- avalanche sizes at an outlet width D are exponentially distributed with mean
  ``m(D)`` (Janda et al. 2008; a constant clogging probability ``1/m`` per
  grain), so a complete avalanche of size ``s`` has density ``exp(-s/m)/m``,
  and one still running after ``s`` grains has probability ``exp(-s/m)``;
- ``m(D)`` follows one of three laws: critical, ``A (D_c - D)^-gamma`` (every
  avalanche at ``D >= D_c`` is infinite: a running one costs nothing there, a
  complete one is impossible); exponential, ``A exp(D/length)``; Gaussian,
  ``A exp(c D^2)`` (Thomas & Durian 2015);
- the laws are fitted by maximum likelihood (the log-mean is linear in the
  parameters of the last two, so their likelihood is concave and has one
  maximum; the critical law is profiled over ``D_c``) and compared by AIC,
  ``2 k - 2 ln L``.  Standard errors come from the inverse of the observed
  information (the Hessian of ``-ln L``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from collisio.errors import ParameterError
from collisio.fits.avalanche import (
    AvalancheComparison,
    critical_growth,
    exponential_growth,
    gaussian_growth,
    profile_minimum,
)
from collisio.fits.result import FitResult

__all__ = ["fit_avalanche_growth_censored", "avalanche_nll"]

# (eta, d eta / d theta, d2 eta / d theta2) of the log-mean at D, for parameters theta
LogMean = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def avalanche_nll(eta: np.ndarray, size: np.ndarray, complete: np.ndarray
                  ) -> tuple[float, np.ndarray, np.ndarray]:
    """``-ln L`` of exponential avalanche sizes and its first two derivatives in ``eta``.

    Parameters
    ----------
    eta : ndarray, shape (n,)
        Log of the mean size at each avalanche's outlet width.
    size : ndarray, shape (n,)
        Grains of each avalanche (complete) or that left before the run ended
        (running), > 0.
    complete : ndarray, shape (n,), bool
        True for an avalanche ended by a clog.

    Returns
    -------
    nll : float
        ``sum(eta + s e^-eta)`` over the complete ones plus ``sum(s e^-eta)``
        over the running ones.
    d1, d2 : ndarray, shape (n,)
        Its first and second derivatives with respect to each ``eta``.
    """
    w = size * np.exp(-eta)
    nll = float(np.sum(w) + np.sum(eta[complete]))
    return nll, complete.astype(np.float64) - w, w


def _hessian(log_mean: LogMean, theta: np.ndarray, x: np.ndarray, size: np.ndarray,
             complete: np.ndarray) -> np.ndarray:
    """Hessian of ``-ln L`` in theta (the observed information).

    Avalanches with an infinite mean (the critical law beyond ``x_c``) add
    nothing: their rows of d eta / d theta are zero and so are their weights.
    """
    eta, jac, h2 = log_mean(theta, x)
    _, d1, d2 = avalanche_nll(eta, size, complete)
    return (jac * d2[:, None]).T @ jac + np.einsum("i,ijk->jk", d1, h2)


def _fit(log_mean: LogMean, theta0: np.ndarray, x: np.ndarray, size: np.ndarray,
         complete: np.ndarray, bounds: list[tuple[float, float]] | None = None
         ) -> tuple[np.ndarray, float, np.ndarray]:
    """Minimize ``-ln L`` over theta; return (theta, nll, Hessian at theta)."""
    from scipy.optimize import minimize

    def fun(theta: np.ndarray) -> tuple[float, np.ndarray]:
        eta, jac, _ = log_mean(theta, x)
        nll, d1, _ = avalanche_nll(eta, size, complete)
        return nll, jac.T @ d1

    def hess(theta: np.ndarray) -> np.ndarray:
        return _hessian(log_mean, theta, x, size, complete)

    if bounds is None:
        res = minimize(fun, theta0, jac=True, hess=hess, method="trust-exact",
                       options={"gtol": 1e-10 * max(1.0, float(np.sum(complete)))})
    else:
        res = minimize(fun, theta0, jac=True, method="L-BFGS-B", bounds=bounds)
    return np.asarray(res.x, dtype=np.float64), float(res.fun), hess(res.x)


def _linear_log_mean(features: Callable[[np.ndarray], np.ndarray]) -> LogMean:
    """A log-mean linear in its parameters: ``eta = features(D) @ theta``."""
    def log_mean(theta: np.ndarray, x: np.ndarray):
        f = features(x)
        return f @ theta, f, np.zeros((x.size, theta.size, theta.size))
    return log_mean


def _critical_log_mean(x_c: float | None = None) -> LogMean:
    """``eta = a - gamma ln(x_c - D)``; theta = (a, gamma) for a fixed `x_c`, else
    (a, gamma, x_c).  Avalanches at ``D >= x_c`` get ``eta = +inf`` (infinite mean)."""
    def log_mean(theta: np.ndarray, x: np.ndarray):
        xc = theta[2] if x_c is None else x_c
        gap = xc - x
        ok = gap > 0
        lg = np.log(np.where(ok, gap, 1.0))  # 0 where the mean is infinite
        eta = np.where(ok, theta[0] - theta[1] * lg, np.inf)
        k = theta.size
        jac = np.zeros((x.size, k))
        h2 = np.zeros((x.size, k, k))
        jac[ok, 0] = 1.0
        jac[ok, 1] = -lg[ok]
        if k == 3:
            inv = np.where(ok, 1.0 / np.where(ok, gap, 1.0), 0.0)
            jac[:, 2] = -theta[1] * inv
            h2[:, 1, 2] = h2[:, 2, 1] = -inv
            h2[:, 2, 2] = theta[1] * inv * inv
        return eta, jac, h2
    return log_mean


def _result(model: str, names: tuple[str, ...], params: dict[str, float],
            stderr: dict[str, float], cov: np.ndarray, nll: float, n: int, n_running: int,
            function: Callable[..., np.ndarray]) -> FitResult:
    k = len(names)
    return FitResult(model=model, params={p: params[p] for p in names},
                     stderr={p: stderr[p] for p in names}, cov=cov, n=n, dof=n - k,
                     chi2=np.nan, chi2_dof=np.nan, r2=np.nan, aic=2.0 * nll + 2.0 * k,
                     space="log", extra={"log_likelihood": -nll, "n_running": n_running,
                                         "likelihood": "exponential sizes, censored"},
                     function=function)


def _covariance(h: np.ndarray) -> np.ndarray:
    try:
        cov = np.linalg.inv(h)
    except np.linalg.LinAlgError:
        return np.full_like(h, np.inf)
    if not np.all(np.isfinite(cov)) or np.any(np.diag(cov) < 0):
        return np.full_like(h, np.inf)
    return cov


def fit_avalanche_growth_censored(
    outlet_width: np.ndarray, size: np.ndarray, complete: np.ndarray
) -> AvalancheComparison:
    """Fit the three growth laws to every avalanche, complete or still running.

    Parameters
    ----------
    outlet_width : array_like, shape (n,)
        D of each avalanche (any unit, e.g. d).
    size : array_like, shape (n,)
        Its size (grains), or, for a running one, the grains that left before
        the run ended; > 0.
    complete : array_like, shape (n,), bool
        True for an avalanche ended by a clog.  At least 4 distinct D must have
        a complete one.

    Returns
    -------
    AvalancheComparison
        With the fits ``"critical"`` (``amp``, ``gamma``, ``x_c``),
        ``"exponential"`` (``amp``, ``length``) and ``"gaussian"`` (``amp``,
        ``c``), each a likelihood :class:`~collisio.fits.result.FitResult`
        (``aic = 2k - 2 ln L``; ``n`` the avalanches; ``extra["n_running"]``).
        The critical law's ``x_c`` error is the larger side of its profile-
        likelihood interval, ``extra["x_c_interval"]`` (``-ln L`` within 1/2 of
        its minimum; ``inf`` when it stays flat to 50 data spans beyond the
        data); the other errors are from the observed information.

    Raises
    ------
    ParameterError
        Mismatched or non-finite input, sizes <= 0, or fewer than 4 outlet
        widths with a complete avalanche.
    """
    x = np.asarray(outlet_width, dtype=np.float64).ravel()
    s = np.asarray(size, dtype=np.float64).ravel()
    c = np.asarray(complete, dtype=bool).ravel()
    if not (x.size == s.size == c.size) or x.size == 0:
        raise ParameterError("avalanche-size likelihood: outlet_width, size and complete "
                             "need the same non-zero length")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(s)) and np.all(s > 0)):
        raise ParameterError("avalanche-size likelihood: widths must be finite and sizes > 0")
    xd = np.unique(x[c])
    if xd.size < 4:
        raise ParameterError(f"avalanche-size likelihood: {xd.size} outlet width(s) with a "
                             "complete avalanche; 4 needed")
    n, n_run = int(x.size), int((~c).sum())
    eta0 = np.log(np.mean(s[c]))
    fits: dict[str, FitResult] = {}

    exp_lm = _linear_log_mean(lambda v: np.column_stack([np.ones_like(v), v]))
    th, nll, h = _fit(exp_lm, np.array([eta0, 0.0]), x, s, c)
    cov = _covariance(h)
    se = np.sqrt(np.diag(cov))
    length = 1.0 / th[1] if th[1] != 0 else np.inf
    fits["exponential"] = _result(
        "amp*exp(D/length)", ("amp", "length"),
        {"amp": float(np.exp(th[0])), "length": float(length)},
        {"amp": float(np.exp(th[0]) * se[0]), "length": float(se[1] * length * length)},
        cov, nll, n, n_run, exponential_growth)

    gau_lm = _linear_log_mean(lambda v: np.column_stack([np.ones_like(v), v * v]))
    th, nll, h = _fit(gau_lm, np.array([eta0, 0.0]), x, s, c)
    cov = _covariance(h)
    se = np.sqrt(np.diag(cov))
    fits["gaussian"] = _result(
        "amp*exp(c*D^2)", ("amp", "c"), {"amp": float(np.exp(th[0])), "c": float(th[1])},
        {"amp": float(np.exp(th[0]) * se[0]), "c": float(se[1])}, cov, nll, n, n_run,
        gaussian_growth)

    crit = _fit_critical(x, s, c, eta0)
    if crit is not None:
        *est, interval = crit
        r = _result("amp*(D_c - D)^-gamma", ("amp", "gamma", "x_c"), *est, n, n_run,
                    critical_growth)
        r.extra["x_c_interval"] = interval
        fits["critical"] = r
    return AvalancheComparison.rank(fits)


def _fit_critical(x: np.ndarray, s: np.ndarray, c: np.ndarray, eta0: float):
    """(params, stderr, cov, nll, x_c interval) of the critical law, profiled over x_c,
    or None."""
    xmax = float(x[c].max())
    span = float(np.ptp(x[c])) or 1.0
    lo, hi = xmax * (1 + 1e-9) + 1e-12, xmax + 50 * span
    bounds = [(-np.inf, np.inf), (0.0, 1e3)]

    def profile(xc: float) -> tuple[float, np.ndarray]:
        th, nll, _ = _fit(_critical_log_mean(xc), np.array([eta0, 1.0]), x, s, c, bounds)
        return nll, th

    found = profile_minimum(lambda v: profile(v)[0], lo, hi)
    if found is None:
        return None
    xc, grid, prof = found
    nll, th = profile(xc)
    full = np.array([th[0], th[1], xc])
    cov = _covariance(_hessian(_critical_log_mean(), full, x, s, c))
    se = np.sqrt(np.diag(cov))
    amp = float(np.exp(full[0]))
    # The profile in x_c is skewed (steep towards the largest clogging D, flat beyond):
    # its standard error is the larger side of the profile-likelihood interval
    # (-ln L within 1/2 of its minimum), never less than the Hessian's.
    inside = grid[prof <= nll + 0.5]
    lo_i = float(min(inside.min(), xc)) if inside.size else xc
    hi_i = float(max(inside.max(), xc)) if inside.size else xc
    if inside.size and hi_i >= grid[-1]:
        hi_i = np.inf
    xc_se = float(max(se[2], xc - lo_i, hi_i - xc))
    params = {"amp": amp, "gamma": float(full[1]), "x_c": xc}
    stderr = {"amp": float(amp * se[0]), "gamma": float(se[1]), "x_c": xc_se}
    return params, stderr, cov, nll, (lo_i, hi_i)
