"""Avalanches over the whole discharge: exact answers on hand-built series."""

from __future__ import annotations

import numpy as np
import pytest

from collisio.errors import ParameterError
from collisio.observables.discharge import discharge_avalanches


def _counter(open_step: int, end_step: int, exits: list[int], every: int = 100):
    """A cumulative exit counter sampled every ``every`` steps, one exit at each listed step."""
    steps = np.arange(open_step - every, end_step + every, every)
    return steps, np.searchsorted(np.sort(exits), steps, side="right")


def test_sizes_durations_and_censoring_are_exact() -> None:
    exits = [1050, 1060, 1400, 2100, 2200, 2300, 3600, 4200]
    steps, n = _counter(1000, 5000, exits)
    av = discharge_avalanches(1000, 5000, 1e-5, [1500, 2500, 4000], [2, 3, 4], steps, n)
    # complete avalanches: (1500, 2500] holds 3 exits, (2500, 4000] holds 1
    assert av["size"].tolist() == [3.0, 1.0]
    assert av["duration"] == pytest.approx([0.01, 0.015])
    assert av["arch_size"].tolist() == [2, 3]
    assert av["start_step"].tolist() == [1500, 2500]
    assert av["n_clogs"] == 3 and av["n_censored"] == 2
    assert av["initial_size"] == 3.0 and av["n_exited_total"] == 8.0
    assert av["discharge_time"] == pytest.approx(0.04)
    assert av["has_counter"]


def test_counter_between_samples_uses_the_latest_one_before() -> None:
    # detections at steps that are not samples: the count at or before them is used
    steps = np.array([0, 100, 200, 300, 400])
    n = np.array([0, 1, 5, 5, 9])
    av = discharge_avalanches(0, 400, 1e-5, [150, 350], None, steps, n)
    assert av["size"].tolist() == [4.0]
    assert av["arch_size"].tolist() == [0]


def test_without_a_counter_sizes_are_nan_and_durations_stay() -> None:
    av = discharge_avalanches(0, 1000, 2e-5, [100, 400, 900])
    assert np.isnan(av["size"]).all() and av["size"].shape == (2,)
    assert av["duration"] == pytest.approx([0.006, 0.01])
    assert np.isnan(av["n_exited_total"]) and not av["has_counter"]


def test_a_counter_ending_before_the_run_serves_the_censored_end_with_its_last_sample() -> None:
    steps, n = np.array([0, 100, 200, 300]), np.array([0, 2, 4, 6])
    av = discharge_avalanches(0, 350, 1e-5, [100, 250], None, steps, n)
    assert av["size"].tolist() == [2.0] and av["n_exited_total"] == 6.0


def test_no_clog_leaves_only_the_censored_discharge() -> None:
    steps, n = _counter(0, 1000, [10, 20, 30])
    av = discharge_avalanches(0, 1000, 1e-5, [], None, steps, n)
    assert av["size"].size == 0 and av["duration"].size == 0
    assert av["n_clogs"] == 0 and av["n_censored"] == 1
    assert av["initial_size"] == 3.0 == av["n_exited_total"]


@pytest.mark.parametrize(("clogs", "counter", "what"), [
    ([0, 50], None, "within"),
    ([60, 50], None, "increase"),
    ([50], (np.array([100, 200]), np.array([0, 1])), "covering"),
    ([500], (np.array([0, 100, 200]), np.array([0, 1, 2])), "last clog at 500"),
])
def test_inconsistent_inputs_are_refused(clogs, counter, what) -> None:
    steps, n = counter if counter else (None, None)
    with pytest.raises(ParameterError, match=what):
        discharge_avalanches(0, 1000, 1e-5, clogs, None, steps, n)
