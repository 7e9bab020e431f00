"""Suite-wide test policy.

Tests marked ``liggghts`` need the real LIGGGHTS binary.  Outside CI they skip
when it is missing; under ``CI=true`` a skip of such a test is turned into a
failure, so CI can never pass without running them.
"""

from __future__ import annotations

import os
import shutil

import pytest


def _in_ci() -> bool:
    return os.environ.get("CI", "").lower() in {"1", "true", "yes"}


@pytest.fixture(scope="session")
def liggghts_bin() -> str:
    """Path of the LIGGGHTS executable; skips (fails under CI) when it is absent."""
    path = shutil.which("liggghts")
    if path is None:
        pytest.skip("liggghts is not installed (apt-get install -y liggghts)")
    return path


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]):
    outcome = yield
    report = outcome.get_result()
    if _in_ci() and report.skipped and item.get_closest_marker("liggghts") is not None:
        report.outcome = "failed"
        report.longrepr = (
            f"{item.nodeid}: a LIGGGHTS test skipped under CI=true; LIGGGHTS tests must run in CI"
        )
