"""The %g precision corrections measured on real LIGGGHTS runs re-printed with %g.

The fixtures are printed at %.15g (the reference); re-printing the same frames
with LIGGGHTS's default %g (6 digits) inflates the collision count by rounding
flips.  Measured (benchmarks/bench_precision.py, docs/precision.md):

=========  ====  ==============  ===========================  ==========================
fixture    full  raw %g          hysteresis (begins <= 1 st)  kinematic (begins <= 1 st)
=========  ====  ==============  ===========================  ==========================
D = 6 d    397   469 (+18.1 %)   390 (-1.8 %, 91.2 %)         396 (-0.3 %, 99.7 %)
D = 3 d    243   322 (+32.5 %)   237 (-2.5 %, 88.5 %)         243 (0.0 %, 100 %)
=========  ====  ==============  ===========================  ==========================
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from datafiles import D3_CLOG_SIDECAR, D3_CLOG_TRAJ, D6_FLOW_SIDECAR, D6_FLOW_TRAJ

from collisio.events import DataQualityWarning
from collisio.store import EventStore
from collisio.workflows.extraction import extract

CASES = [(D6_FLOW_TRAJ, D6_FLOW_SIDECAR, 300), (D3_CLOG_TRAJ, D3_CLOG_SIDECAR, 200)]


def within(full, other, steps: int) -> int:
    """Begins of ``full`` with a begin of the same pair in ``other`` within ``steps``."""
    by_pair: dict[tuple[int, int], list[int]] = {}
    for r in other.itertuples():
        by_pair.setdefault((r.i, r.j), []).append(r.step)
    return sum(any(abs(s - r.step) <= steps for s in by_pair.get((r.i, r.j), []))
               for r in full.itertuples())


def _begins(frames, path, sidecar, **kw):
    extract(frames, path, sidecar=sidecar, sample_every=0, **kw)
    return EventStore.open(path).table("contact_begin")


@pytest.mark.slow
@pytest.mark.parametrize(("traj", "side", "least"), CASES, ids=["D6_flow", "D3_clog"])
def test_g_reprint_inflation_and_corrections(tmp_path, traj, side, least):
    if not traj.exists():
        pytest.skip(f"fixture {traj.parent.name} is not built")
    from collisio.readers import open_dump, write_dump
    from collisio.sidecar import load_sidecar

    sc = load_sidecar(side)
    g = tmp_path / "traj_g.dump"
    write_dump(g, open_dump(traj), fmt="%g")
    assert open_dump(g).precision == 6
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataQualityWarning)
        full = _begins(open_dump(traj), tmp_path / "full", sc)
    res = {}
    for c in ("none", "hysteresis", "auto"):
        with pytest.warns(DataQualityWarning, match="precision"):
            res[c] = _begins(open_dump(g), tmp_path / c, sc, correction=c)
    assert EventStore.open(tmp_path / "auto").attrs["correction"] == "kinematic"
    n = len(full)
    assert n > least
    assert len(res["none"]) / n - 1 > 0.10  # measured +18 % and +32 %
    assert abs(len(res["hysteresis"]) / n - 1) < 0.05  # measured -1.8 % and -2.5 %
    kin = res["auto"]
    assert abs(len(kin) / n - 1) < 0.02  # measured -0.3 % and 0.0 %
    assert within(full, kin, 1) / n >= 0.95  # measured 99.7 % and 100 %
    assert within(full, kin, 0) / n >= 0.90  # measured 99.2 % and 100 %
    assert within(full, res["hysteresis"], 0) / n < 0.8  # the late begins: 67 % and 66 %
    # every kinematic begin is a real one (a full-precision begin of the pair within 1 step)
    assert within(kin, full, 1) / len(kin) >= 0.98
    assert np.all(np.diff(kin["step"].to_numpy()) >= -1)  # moved back one step at most
