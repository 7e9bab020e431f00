"""Fits recover known parameters from noisy synthetic data (seeded)."""

import json

import numpy as np
import pytest

from collisio.errors import ParameterError
from collisio.fits import (
    beverloo_2d,
    broken_power_law,
    eq12,
    exit_velocity,
    fit_avalanche_growth,
    fit_beverloo_2d,
    fit_eq12,
    fit_exit_velocity,
    fit_power_crossover,
    fit_powerlaw_tail,
)

D_MM = np.array([3.0, 3.5, 4.0, 4.5, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 12.0, 15.0])


def within(value, true, err, k=4.0):
    """|value - true| <= k standard errors."""
    return abs(value - true) <= k * err


def test_eq12_recovers_table_one_phi_parameters():
    rng = np.random.default_rng(11)
    a, b, c = 0.725, -0.6, 2.14  # Table I, mu = 0.5 (b chosen: phi(3 mm) ~ 0.6 a)
    sigma = np.full(D_MM.size, 0.004)
    y = eq12(D_MM, a, b, c) + rng.normal(0, sigma)
    res = fit_eq12(D_MM, y, sigma)
    for name, true in (("a", a), ("b", b), ("c", c)):
        assert within(res.params[name], true, res.stderr[name]), (name, res.params)
    assert res.stderr["a"] < 0.01
    assert 0.2 < res.chi2_dof < 3.0
    assert res.r2 > 0.98
    assert res.dof == D_MM.size - 3
    assert res.aic == pytest.approx(res.chi2 + 6)
    np.testing.assert_allclose(res.predict(D_MM), eq12(D_MM, *res.params.values()))
    json.dumps(res.to_dict())


def test_eq12_without_sigma_scales_the_errors():
    rng = np.random.default_rng(12)
    y = eq12(D_MM, 760.0, -0.9, 1.85) * (1 + rng.normal(0, 0.01, D_MM.size))
    res = fit_eq12(D_MM, y)
    assert within(res.params["a"], 760.0, res.stderr["a"])
    assert within(res.params["c"], 1.85, res.stderr["c"])
    assert np.isfinite(res.aic)


def test_power_crossover_finds_alpha_3_then_2():
    rng = np.random.default_rng(13)
    d = np.geomspace(2.5, 20.0, 25)
    true = broken_power_law(d, 5000.0, 3.0, 2.0, 7.0)
    sigma = 0.03 * true
    y = true + rng.normal(0, sigma)
    res = fit_power_crossover(d, y, sigma)
    assert within(res.params["alpha1"], 3.0, res.stderr["alpha1"])
    assert within(res.params["alpha2"], 2.0, res.stderr["alpha2"])
    assert within(res.params["x_cross"], 7.0, res.stderr["x_cross"])
    assert res.space == "log"
    xc = res.params["x_cross"]
    np.testing.assert_allclose(res.predict(np.array([xc])), res.params["amp"], rtol=1e-12)


def test_exit_velocity_gamma():
    rng = np.random.default_rng(14)
    d = D_MM * 1e-3
    v = exit_velocity(d, 0.993) * (1 + rng.normal(0, 0.02, d.size))
    res = fit_exit_velocity(d, v, 0.02 * exit_velocity(d, 0.993))
    assert within(res.params["gamma"], 0.993, res.stderr["gamma"])
    assert res.stderr["gamma"] < 0.02
    assert res.extra == {"weighted": True, "g": 9.81}
    # Without standard errors the fit says so: its chi2/dof is not a test of the model.
    assert fit_exit_velocity(d, v).extra["weighted"] is False


def test_beverloo_2d():
    rng = np.random.default_rng(15)
    d = 1e-3
    dd = D_MM * 1e-3
    w = beverloo_2d(dd, 0.6, 1.5, 2500.0 * 1.1e-3, d)
    sigma = 0.02 * w
    res = fit_beverloo_2d(dd, w + rng.normal(0, sigma), density=2500.0 * 1.1e-3, diameter=d,
                          sigma=sigma)
    assert within(res.params["C"], 0.6, res.stderr["C"])
    assert within(res.params["k"], 1.5, res.stderr["k"])
    assert res.extra["weighted"] is True and res.extra["density"] == 2500.0 * 1.1e-3


def test_powerlaw_tail_with_clauset_xmin():
    rng = np.random.default_rng(16)
    alpha, x_min = 2.0, 1e-3
    # Body below x_min: uniform; tail: Pareto (inverse-CDF sampling).
    tail = x_min * (1 - rng.random(4000)) ** (-1 / (alpha - 1))
    body = rng.uniform(1e-5, x_min, 3000)
    res = fit_powerlaw_tail(np.concatenate([body, tail]))
    assert within(res.params["alpha"], alpha, res.stderr["alpha"])
    # The KS choice of x_min is never below the true start, and near it.
    assert 0.9 * x_min <= res.params["x_min"] <= 3 * x_min
    assert res.extra["ks"] < 0.03
    fixed = fit_powerlaw_tail(tail, x_min=x_min)
    assert fixed.params["alpha"] == pytest.approx(1 + tail.size / np.log(tail / x_min).sum())
    assert fixed.stderr["alpha"] == pytest.approx((fixed.params["alpha"] - 1) / np.sqrt(4000))


def test_avalanche_exponential_data_prefers_no_divergence():
    rng = np.random.default_rng(17)
    d = np.array([3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0])
    true = 2.0 * np.exp(d / 0.6)
    sigma = 0.05 * true
    cmp_ = fit_avalanche_growth(d, true + rng.normal(0, sigma), sigma)
    # The critical law can only mimic the exponential with D_c far beyond the data.
    assert cmp_.delta_aic["exponential"] < 2.5
    assert cmp_.fits["critical"].params["x_c"] > 2 * d.max()
    assert cmp_.delta_aic["gaussian"] > 10
    exp_fit = cmp_.fits["exponential"]
    assert within(exp_fit.params["length"], 0.6, exp_fit.stderr["length"])
    assert min(cmp_.delta_aic.values()) == 0.0
    assert sum(cmp_.weights.values()) == pytest.approx(1.0)


def test_avalanche_critical_data_prefers_divergence():
    rng = np.random.default_rng(18)
    d = np.array([3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0, 7.5])
    true = 30.0 * (8.5 - d) ** -3.0
    sigma = 0.03 * true
    cmp_ = fit_avalanche_growth(d, true + rng.normal(0, sigma), sigma)
    assert cmp_.best == "critical"
    crit = cmp_.fits["critical"]
    assert within(crit.params["x_c"], 8.5, crit.stderr["x_c"])
    assert within(crit.params["gamma"], 3.0, crit.stderr["gamma"])
    assert cmp_.delta_aic["exponential"] > 10


def test_too_few_points_is_a_user_error():
    with pytest.raises(ParameterError, match="need at least 4"):
        fit_eq12([1.0, 2.0, 3.0], [0.5, 0.6, 0.7])
    with pytest.raises(ParameterError, match="sigma must be > 0"):
        fit_eq12(D_MM, D_MM, np.zeros(D_MM.size))
    with pytest.raises(ParameterError, match="positive values"):
        fit_powerlaw_tail(np.ones(10))


def test_a_failing_fit_is_a_user_error():
    from collisio.fits import fit_curve

    x = np.linspace(0, 1, 10)
    with pytest.raises(ParameterError, match="not finite"):
        fit_curve(lambda xx, a: np.full_like(xx, np.nan), x, x, (1.0,), ("a",))


def test_an_undetermined_parameter_is_reported():
    from collisio.fits import fit_curve

    x = np.linspace(0, 1, 10)
    # a and b enter only as a + b: their individual errors are undetermined.
    res = fit_curve(lambda xx, a, b: (a + b) * xx, x, 2 * x + 0.01 * np.sin(7 * x), (1.0, 1.0),
                    ("a", "b"))
    assert res.params["a"] + res.params["b"] == pytest.approx(2.0, abs=0.02)
    assert any("fully correlated" in w for w in res.extra["warnings"])
