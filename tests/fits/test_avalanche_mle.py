"""The censored avalanche-size likelihood against an independent scipy.stats twin,
exact per-width answers, and recovery of known laws from sampled avalanches."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize, stats

from collisio.errors import ParameterError
from collisio.fits import fit_avalanche_growth_censored
from collisio.fits.avalanche_mle import _fit, _linear_log_mean, avalanche_nll


def twin_nll(mean: np.ndarray, size: np.ndarray, complete: np.ndarray) -> float:
    """-ln L written with scipy.stats: density for complete avalanches, survival for running."""
    return -float(np.sum(stats.expon.logpdf(size[complete], scale=mean[complete]))
                  + np.sum(stats.expon.logsf(size[~complete], scale=mean[~complete])))


def sample(law, d_values, n_each, rng, running_after=None):
    """Complete avalanches at each D; where the mean exceeds `running_after`, a single
    run of that many grains that did not clog (as a finite discharge would see it)."""
    x, s, c = [], [], []
    for d in d_values:
        m = law(d)
        if running_after is not None and (not np.isfinite(m) or m > running_after):
            x.append(d)
            s.append(running_after)
            c.append(False)
            continue
        x += [d] * n_each
        s += list(rng.exponential(m, n_each))
        c += [True] * n_each
    return np.array(x), np.array(s), np.array(c)


def test_nll_matches_the_scipy_stats_twin_and_its_derivatives() -> None:
    rng = np.random.default_rng(0)
    eta = rng.normal(3.0, 1.0, 40)
    size = rng.exponential(20.0, 40) + 1.0
    complete = rng.random(40) < 0.7
    nll, d1, d2 = avalanche_nll(eta, size, complete)
    assert nll == pytest.approx(twin_nll(np.exp(eta), size, complete), rel=1e-12)
    h = 1e-6
    for i in (0, 7, 31):
        e = eta.copy()
        e[i] += h
        up = avalanche_nll(e, size, complete)
        e[i] -= 2 * h
        down = avalanche_nll(e, size, complete)
        assert d1[i] == pytest.approx((up[0] - down[0]) / (2 * h), rel=1e-6, abs=1e-9)
        assert d2[i] == pytest.approx((up[1][i] - down[1][i]) / (2 * h), rel=1e-6, abs=1e-9)


def test_two_widths_give_the_exact_censored_means() -> None:
    # Two parameters, two widths: the law passes through the per-width MLE,
    # (sum of all grains, running included) / (complete avalanches).
    x = np.array([3.0, 3.0, 3.0, 3.0, 4.0, 4.0, 4.0])
    s = np.array([10.0, 30.0, 20.0, 15.0, 100.0, 60.0, 500.0])
    c = np.array([True, True, True, False, True, True, False])
    lm = _linear_log_mean(lambda v: np.column_stack([np.ones_like(v), v]))
    th, nll, _ = _fit(lm, np.array([3.0, 0.0]), x, s, c)
    m3, m4 = 75.0 / 3, 660.0 / 2
    assert np.exp(th[0] + 3 * th[1]) == pytest.approx(m3, rel=1e-8)
    assert np.exp(th[0] + 4 * th[1]) == pytest.approx(m4, rel=1e-8)
    mean = np.where(x == 3, m3, m4)
    assert nll == pytest.approx(twin_nll(mean, s, c), rel=1e-10)


@pytest.mark.parametrize("law", ["exponential", "gaussian", "critical"])
def test_every_law_is_the_twin_optimum(law) -> None:
    rng = np.random.default_rng(1)
    x, s, c = sample(lambda d: 15 * np.exp((d - 3) / 0.6), [3, 3.5, 4, 4.5, 5], 12, rng,
                     running_after=3000)
    res = fit_avalanche_growth_censored(x, s, c)
    f = res.fits[law]
    p = np.array(list(f.params.values()))
    got = twin_nll(f.predict(x) if law != "critical" else np.nan_to_num(f.predict(x),
                                                                        nan=np.inf), s, c)
    assert f.aic == pytest.approx(2 * got + 2 * p.size, rel=1e-9)

    def twin(q):
        m = f.function(x, *q)
        m = np.where(np.isfinite(m), m, np.inf)
        return twin_nll(m, s, c) if np.all(m > 0) else np.inf

    # Nelder-Mead on the twin, started at the fit, finds nothing better.
    nm = optimize.minimize(twin, p, method="Nelder-Mead",
                           options={"xatol": 1e-10, "fatol": 1e-12, "maxiter": 4000})
    assert nm.fun >= got - 1e-6 * abs(got)
    assert f.n == x.size and f.extra["n_running"] == int((~c).sum())


def test_a_divergence_with_clog_free_runs_beyond_it_is_found() -> None:
    rng = np.random.default_rng(2)
    law = lambda d: 40 * (6.0 - d) ** -1.5 if d < 6.0 else np.inf  # noqa: E731
    x, s, c = sample(law, [3, 3.5, 4, 4.5, 5, 5.5, 6, 7, 8], 60, rng, running_after=5000)
    res = fit_avalanche_growth_censored(x, s, c)
    crit = res.fits["critical"]
    assert res.best == "critical"
    # Within half a diameter (the Hessian's standard error, about 0.1 d here, is too
    # narrow for the skewed profile in x_c: it rises steeply below the largest clogging D).
    assert crit.params["x_c"] == pytest.approx(6.0, abs=0.5)
    assert crit.params["x_c"] > 5.5
    lo, hi = crit.extra["x_c_interval"]
    assert lo <= crit.params["x_c"] <= hi and crit.stderr["x_c"] >= hi - crit.params["x_c"]
    assert all(v > 2 for k, v in res.delta_aic.items() if k != "critical")


def test_gaussian_growth_is_not_taken_for_a_divergence() -> None:
    rng = np.random.default_rng(3)
    law = lambda d: 2.0 * np.exp(0.3 * d * d)  # noqa: E731
    x, s, c = sample(law, [3, 3.5, 4, 4.5, 5, 6, 8], 40, rng, running_after=5000)
    res = fit_avalanche_growth_censored(x, s, c)
    assert res.best in ("gaussian", "exponential")
    g = res.fits["gaussian"]
    assert g.params["c"] == pytest.approx(0.3, abs=3 * g.stderr["c"])


def test_bad_input_is_refused() -> None:
    with pytest.raises(ParameterError, match="4 needed"):
        fit_avalanche_growth_censored([3, 3, 4], [10, 20, 30], [True, True, True])
    with pytest.raises(ParameterError, match="sizes > 0"):
        fit_avalanche_growth_censored([3, 4, 5, 6], [10, 0, 30, 40], [True] * 4)
    with pytest.raises(ParameterError, match="same non-zero length"):
        fit_avalanche_growth_censored([3, 4], [10], [True])
