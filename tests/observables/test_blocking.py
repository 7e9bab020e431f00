"""Block-averaging standard errors on series with known answers (seeded)."""

import numpy as np
import pytest

from collisio.observables.blocking import block_average


def naive_twin(x, block):
    """Standard error from explicit blocks of a given size: the brute-force twin."""
    n = (x.size // block) * block
    means = x[:n].reshape(-1, block).mean(axis=1)
    return means.std() / np.sqrt(means.size)


def ar1(n, phi, rng):
    e = rng.normal(size=n)
    y = np.empty(n)
    y[0] = e[0] / np.sqrt(1 - phi**2)
    for k in range(1, n):
        y[k] = phi * y[k - 1] + e[k]
    return y


def test_independent_samples_give_naive_error():
    x = np.random.default_rng(1).normal(size=2**14)
    res = block_average(x)
    assert res.converged
    assert res.stderr == pytest.approx(1 / np.sqrt(x.size), rel=0.1)
    assert res.mean == pytest.approx(x.mean(), rel=0, abs=0)


def test_correlated_series_recovers_the_true_error():
    phi = 0.9
    y = ar1(2**17, phi, np.random.default_rng(2))
    true = np.sqrt((1 + phi) / (1 - phi) / y.size) / np.sqrt(1 - phi**2)
    res = block_average(y)
    assert res.converged
    assert res.block_size > 8
    assert res.stderr == pytest.approx(true, rel=0.2)
    assert res.naive_stderr < 0.5 * res.stderr
    assert res.stderr == pytest.approx(naive_twin(y, res.block_size), rel=0.05)


def test_edge_cases():
    assert np.isnan(block_average(np.arange(5.0)).stderr)
    assert block_average(np.full(64, 3.0)).stderr == 0.0
    with pytest.raises(ValueError, match="NaN"):
        block_average(np.array([1.0, np.nan] * 8))
    assert np.isnan(block_average(np.empty(0)).mean)
