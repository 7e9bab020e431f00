"""The campaign's avalanche rows, growth points, fits and verdict, on hand-built datasets."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from collisio.report.avalanches import (
    avalanche_rows,
    fit_growth,
    fit_growth_censored,
    growth_points,
    likelihood_data,
    verdict,
)


def _ds(durations, sizes, *, q=100.0, q_se=0.0, time=3.2, clogs=None):
    dim = ("discharge_avalanche",)
    return xr.Dataset({
        "discharge_avalanche_duration": (dim, np.asarray(durations, float)),
        "discharge_avalanche_size": (dim, np.asarray(sizes, float)),
        "discharge_time": ((), time),
        "discharge_n_clogs": ((), len(durations) + 1 if clogs is None else clogs),
        "flow_rate_per_s": ((), q), "flow_rate_per_s_stderr": ((), q_se),
    })


def _meta(d, mu=0.5, kind="paper"):
    return {"name": f"D{d:g}_mu{mu:g}_{kind}", "kind": kind, "friction": mu,
            "outlet_width_d": d}


def test_rows_give_exact_and_estimated_means() -> None:
    rows = avalanche_rows([(_meta(3), _ds([0.1, 0.3], [10, 30], q=100.0))])
    (r,) = rows
    assert (r.n_clogs, r.n_complete) == (3, 2)
    assert r.mean_duration == pytest.approx(0.2)
    assert r.mean_duration_stderr == pytest.approx(0.1)  # std 0.1414 / sqrt(2)
    assert r.mean_size == pytest.approx(20.0) and r.mean_size_stderr == pytest.approx(10.0)
    assert r.estimated_size == pytest.approx(20.0)  # 100 /s x 0.2 s
    assert r.estimated_size_stderr == pytest.approx(10.0)
    assert r.has_exact


def test_a_removal_that_lets_out_only_its_arch_is_not_an_avalanche() -> None:
    ds = _ds([0.2, 0.4, 0.3], [3, 40, 20]).assign(
        discharge_avalanche_arch_size=("discharge_avalanche", np.array([3, 4, 2])))
    (r,) = avalanche_rows([(_meta(3), ds)])
    assert (r.n_complete, r.n_failed_removals) == (2, 1)
    assert r.mean_size == pytest.approx(30.0) and r.mean_duration == pytest.approx(0.35)


def test_old_cases_have_only_the_estimate_and_fits_take_exact_sizes_only() -> None:
    rows = avalanche_rows([
        (_meta(3), _ds([0.1, 0.3], [np.nan, np.nan], q=50.0)),
        (_meta(3, kind="avalanche"), _ds([0.2, 0.2, 0.5], [15, 25, 50], time=10.0)),
        (_meta(4), _ds([0.5, 0.7], [np.nan, np.nan], q=200.0)),
        (_meta(5), _ds([0.9], [90])),  # one complete avalanche: no point
        (_meta(3, mu=0.25), _ds([1.0, 1.0], [5, 5])),
    ])
    by = {r.case: r for r in rows}
    old = by["D3_mu0.5_paper"]
    assert not old.has_exact and old.estimated_size == pytest.approx(10.0)  # 50 /s x 0.2 s
    assert old.exact_source == ""  # no start steps: no twin can be matched
    pts = growth_points(rows, 0.5)
    assert [(p[0].case, p[1], p[3]) for p in pts] == [
        ("D3_mu0.5_avalanche", pytest.approx(30.0), True)]  # D4 has only an estimate
    assert fit_growth(pts).startswith("1 outlet width(s)")


def test_a_case_without_counter_takes_exact_sizes_from_its_twin_trajectory() -> None:
    def with_starts(ds, starts):
        return ds.assign(discharge_avalanche_start_step=("discharge_avalanche",
                                                         np.asarray(starts)))
    paper = with_starts(_ds([0.2, 0.3], [np.nan, np.nan], q=50.0), [1000, 21000])
    twin = with_starts(_ds([0.2, 0.3, 0.4], [12, 18, 40], time=10.0), [1000, 21000, 51000])
    other = with_starts(_ds([0.2, 0.3], [np.nan, np.nan]), [1000, 22000])  # not the same run
    rows = avalanche_rows([(_meta(3), paper), (_meta(3, kind="avalanche"), twin),
                           (_meta(3, mu=0.75), other)])
    by = {r.case: r for r in rows}
    r = by["D3_mu0.5_paper"]
    assert r.has_exact and r.mean_size == pytest.approx(15.0)
    assert r.exact_source == "same trajectory in D3_mu0.5_avalanche"
    assert r.estimated_size == pytest.approx(12.5)  # the estimate stays beside it
    assert not by["D3_mu0.75_paper"].has_exact  # other friction: never a twin


def test_exponential_growth_gets_no_critical_verdict() -> None:
    d = np.array([3.0, 3.5, 4.0, 4.5, 5.0])
    rows = avalanche_rows([(_meta(x), _ds([1.0, 1.0], [s * 0.9, s * 1.1]))
                           for x, s in zip(d, 20 * np.exp(d / 0.7), strict=True)])
    cmp_ = fit_growth(growth_points(rows, 0.5))
    assert cmp_.best in ("exponential", "gaussian")
    assert verdict(cmp_, 5.0).startswith("no evidence of a critical outlet size")


def test_a_divergence_close_to_the_data_is_recognized() -> None:
    d = np.array([3.0, 3.5, 4.0, 4.5, 5.0, 5.5])
    mean = 500 * (6.0 - d) ** -2.5
    rows = avalanche_rows([(_meta(x), _ds([1.0, 1.0], [s * 0.99, s * 1.01]))
                           for x, s in zip(d, mean, strict=True)])
    cmp_ = fit_growth(growth_points(rows, 0.5))
    assert cmp_.best == "critical"
    assert cmp_.fits["critical"].params["x_c"] == pytest.approx(6.0, rel=0.02)
    assert verdict(cmp_, 5.5).startswith("the data favour a divergence at D_c = 6")


def _counted(ds, total, first):
    return ds.assign(discharge_n_exited=((), float(total)),
                     discharge_initial_size=((), float(first)))


def test_running_avalanches_enter_the_likelihood_data() -> None:
    rows = avalanche_rows([
        # 3 clogs: 5 grains before the first, 10 and 30 between, 100 after the last
        (_meta(3), _counted(_ds([0.1, 0.3], [10, 30]), 145, 5)),
        # the same D, shorter: not pooled
        (_meta(3, kind="short"), _counted(_ds([0.1], [12], time=1.0), 40, 3)),
        # no clog: the whole discharge is one running avalanche
        (_meta(6), _counted(_ds([], [], clogs=0), 2400, 2400)),
        # one clog: nothing complete, the rest is running
        (_meta(5), _counted(_ds([], [], clogs=1), 1500, 10)),
        # no counter: not exact, left out
        (_meta(4), _ds([0.5, 0.7], [np.nan, np.nan])),
    ])
    by = {r.case: r for r in rows}
    assert by["D3_mu0.5_paper"].sizes == (10.0, 30.0)
    assert by["D3_mu0.5_paper"].running_size == 100.0
    assert by["D6_mu0.5_paper"].running_size == 2400.0
    assert by["D5_mu0.5_paper"].running_size == 1490.0
    assert np.isnan(by["D4_mu0.5_paper"].running_size)
    x, size, complete, used = likelihood_data(rows, 0.5)
    assert [r.case for r in used] == ["D3_mu0.5_paper", "D5_mu0.5_paper", "D6_mu0.5_paper"]
    assert x.tolist() == [3, 3, 3, 5, 6]
    assert size.tolist() == [10, 30, 100, 1490, 2400]
    assert complete.tolist() == [True, True, False, False, False]
    assert fit_growth_censored((x, size, complete, used)).startswith(
        "avalanche-size likelihood: 1 outlet width(s)")


def test_a_best_critical_law_within_two_of_another_is_no_divergence() -> None:
    from collisio.fits import AvalancheComparison, FitResult

    crit = FitResult(model="critical", params={"amp": 200.0, "gamma": 2.5, "x_c": 5.1},
                     stderr={"amp": 100.0, "gamma": 0.8, "x_c": 0.3}, cov=np.eye(3), n=60,
                     dof=57, chi2=np.nan, chi2_dof=np.nan, r2=np.nan, aic=10.0)
    delta = {"critical": 0.0, "exponential": 4.5, "gaussian": 1.5}
    cmp_ = AvalancheComparison({"critical": crit}, {k: 10 + v for k, v in delta.items()},
                               "critical", delta, {})
    assert verdict(cmp_, 4.5) == (
        "no evidence of a critical outlet size: it fits best, but the gaussian law is within "
        "ΔAIC = 1.5 (< 2) of it (critical fit: D_c = 5.1 ± 0.3 d, ΔAIC = 0)")
    cmp_.delta_aic["gaussian"] = 2.5  # now best by more than 2 over each, D_c pinned near
    assert verdict(cmp_, 4.5) == "the data favour a divergence at D_c = 5.1 ± 0.3 d"
