"""``search_left`` is ``np.searchsorted`` (side left), and the kernels that search load
from a warm cache without numba's ``arraymath`` (and scipy with it)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from collisio.events.kernels.sorted_search import search_left
from collisio.jit import njit

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures"


@njit(cache=False)
def _all_left(a, v):  # pragma: no cover - compiled
    out = np.empty(v.shape[0], dtype=np.int64)
    for k in range(v.shape[0]):
        out[k] = search_left(a, v[k])
    return out


@pytest.mark.parametrize("seed", range(5))
def test_search_left_is_numpys_searchsorted(seed):
    rng = np.random.default_rng(seed)
    a = np.sort(rng.integers(-50, 50, size=int(rng.integers(0, 60))))  # ties included
    v = np.arange(-55, 56, dtype=np.int64)
    np.testing.assert_array_equal(_all_left(a, v), np.searchsorted(a, v))
    keys = np.sort(rng.integers(0, 2**62, size=200))
    probes = np.concatenate([keys, keys + 1, keys - 1, [0, 2**62]])
    np.testing.assert_array_equal(_all_left(keys, probes), np.searchsorted(keys, probes))


def test_empty_and_single():
    assert _all_left(np.empty(0, dtype=np.int64), np.array([3]))[0] == 0
    np.testing.assert_array_equal(_all_left(np.array([5]), np.array([4, 5, 6])), [0, 0, 1])


_CODE = """
import json, sys
from collisio.workflows.extraction import run
run([sys.argv[1]], sys.argv[2], sidecar=sys.argv[3], threads=1, prefetch=0,
    background_commits=False, correction=sys.argv[4], rebuild=True)
print(json.dumps({"arraymath": "numba.np.arraymath" in sys.modules,
                  "scipy.linalg": "scipy.linalg" in sys.modules}))
"""


@pytest.mark.filterwarnings("ignore::collisio.events.guards.DataQualityWarning")
@pytest.mark.parametrize("correction", ["none", "kinematic"])
def test_a_warm_extraction_loads_no_arraymath(tmp_path, correction):
    """The block kernel (correction none) and the kinematic contact step each searched
    with ``np.searchsorted``, whose module (with scipy) was imported at every warm load:
    0.13-0.15 s of a fresh ``collisio analyze``."""
    run = FIXTURES / "silo_D6_flow"

    def once() -> dict:
        out = subprocess.run(
            [sys.executable, "-W", "ignore", "-c", _CODE, str(run / "traj.dump.gz"),
             str(tmp_path / "store"), str(run / "run.json"), correction],
            capture_output=True, text=True, check=True, cwd=tmp_path)
        return json.loads(out.stdout.strip().splitlines()[-1])

    once()  # warms the cache if it was cold
    # (numba's own import checks scipy's version: the top package only)
    assert once() == {"arraymath": False, "scipy.linalg": False}
