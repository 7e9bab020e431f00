"""The %g precision correction measured on a real LIGGGHTS run re-printed with %g.

The D = 6 d fixture is printed at %.15g (the reference count); re-printing the
same frames with LIGGGHTS's default %g (6 digits) inflates the collision count
by rounding flips, and the default hysteresis correction brings it back.
Measured here: full 397, raw %g 469 (+18.1 %), corrected 390 (-1.8 %); event by
event (same pair, begin within 3 frames) the corrected collisions recover 97.5 % of
the full-precision ones and 99.2 % of them are real.
"""

from __future__ import annotations

import warnings

import pytest
from datafiles import D6_FLOW_SIDECAR, D6_FLOW_TRAJ

from collisio.events import DataQualityWarning
from collisio.store import EventStore
from collisio.workflows.extraction import extract


def _matched(full, other, frames: int = 3) -> int:
    """Collisions of ``other`` that match one of ``full`` (same pair, begin within frames)."""
    by_pair: dict[tuple[int, int], list[int]] = {}
    for r in full.itertuples():
        by_pair.setdefault((r.i, r.j), []).append(r.step)
    used, n = set(), 0
    for r in other.itertuples():
        for s in by_pair.get((r.i, r.j), []):
            if abs(s - r.step) <= frames and (r.i, r.j, s) not in used:
                used.add((r.i, r.j, s))
                n += 1
                break
    return n


def _count(frames, path, sidecar, **kw) -> int:
    extract(frames, path, sidecar=sidecar, sample_every=0, **kw)
    return len(EventStore.open(path).table("contact_begin"))


@pytest.mark.slow
def test_g_reprint_inflation_and_correction(tmp_path):
    if not D6_FLOW_TRAJ.exists():
        pytest.skip("fixture silo_D6_flow is not built")
    from collisio.readers import open_dump, write_dump
    from collisio.sidecar import load_sidecar

    sc = load_sidecar(D6_FLOW_SIDECAR)
    g = tmp_path / "traj_g.dump"
    write_dump(g, open_dump(D6_FLOW_TRAJ), fmt="%g")
    assert open_dump(g).precision == 6
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataQualityWarning)
        full = _count(open_dump(D6_FLOW_TRAJ), tmp_path / "full", sc)
    with pytest.warns(DataQualityWarning, match="precision"):
        raw = _count(open_dump(g), tmp_path / "raw", sc, correction="none")
    with pytest.warns(DataQualityWarning, match="precision"):
        fixed = _count(open_dump(g), tmp_path / "fixed", sc)  # correction="auto"
    assert EventStore.open(tmp_path / "fixed").attrs["correction"] == "hysteresis"
    assert full > 300  # 397 on the fixture as built
    assert raw / full - 1 > 0.10  # measured +18.1 %
    assert abs(fixed / full - 1) < 0.05  # measured -1.8 %
    f = EventStore.open(tmp_path / "full").table("contact_begin")
    c = EventStore.open(tmp_path / "fixed").table("contact_begin")
    m = _matched(f, c)
    assert m / full > 0.95 and m / fixed > 0.95  # measured recall 0.975, precision 0.992
