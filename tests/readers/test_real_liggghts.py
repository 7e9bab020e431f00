"""Real LIGGGHTS 3.8 output: the small run in tests/readers/data/liggghts_small (deck
``in.deck`` there: 30 grains settling, dumps every 100 steps as a series with %g, as one
multi-frame file with xs/ys/zs at %.15g, and a dump local of compute pair/gran/local),
and the bundled fixtures named in tests/datafiles.py."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from collisio.readers import open_dump, open_local_dump

DATA = Path(__file__).parent / "data" / "liggghts_small"
SERIES = str(DATA / "dump.*.liggghts")  # 30 files dump.100 .. dump.3000: letters != steps
SCALED = str(DATA / "multi_scaled_15g.liggghts")
LOCAL = str(DATA / "dump.local")

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import datafiles as D  # noqa: E402


def test_series_is_ordered_by_timestep_not_letters():
    t = open_dump(SERIES)
    np.testing.assert_array_equal(t.steps, np.arange(100, 3001, 100))
    assert [Path(f).name for f in t.files[:3]] == [
        "dump.100.liggghts",
        "dump.200.liggghts",
        "dump.300.liggghts",
    ]
    assert t.step_interval == 100
    assert t.precision == 6  # LIGGGHTS's default %g
    assert t.columns == ("id", "type", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz", "radius")
    f = t[0]
    np.testing.assert_array_equal(f.ids, np.arange(1, 31))  # LIGGGHTS wrote them unsorted
    np.testing.assert_array_equal(f.radius, np.full(30, 0.0005))
    np.testing.assert_array_equal(f.box, [[0, 0.01], [0, 0.01], [0, 0.01]])
    assert f.periodic == (False, False, True)
    # first line written by LIGGGHTS for id 17 at step 100
    k = int(np.flatnonzero(f.ids == 17)[0])
    assert f.positions[k].tolist() == [0.00653583, 0.00171881, 0.00289012]
    assert f.columns["fz"][k] == -1.28413e-05


def test_scaled_15g_matches_the_g_series():
    scaled, series = open_dump(SCALED), open_dump(SERIES)
    assert scaled.precision == 15
    np.testing.assert_array_equal(scaled.steps, series.steps)
    for a, b in zip(scaled, series, strict=True):
        np.testing.assert_array_equal(a.ids, b.ids)
        # x = xlo + xs * (xhi - xlo); %g keeps 6 significant digits of x (< 1e-8 m here)
        assert np.max(np.abs(a.positions - b.positions)) < 5e-9 + 1e-18


def test_dump_local_columns_and_pairs_match_the_positions():
    c = open_local_dump(LOCAL)
    assert c.columns == tuple(
        "x_i y_i z_i x_j y_j z_j id_i id_j periodic_flag fx fy fz delta cp_x cp_y cp_z".split()
    )
    np.testing.assert_array_equal(c.steps, np.arange(100, 3001, 100))
    series = open_dump(SERIES)
    n_contacts = 0
    for lf, f in zip(c, series, strict=True):
        assert lf.step == f.step
        assert lf.columns["id_i"].dtype == np.int64
        for i, j, xi, xj in zip(
            lf.columns["id_i"],
            lf.columns["id_j"],
            lf.columns["x_i"],
            lf.columns["x_j"],
            strict=True,
        ):
            # both files print the same doubles with %g: identical text, identical values
            assert xi == f.columns["x"][f.ids == i][0]
            assert xj == f.columns["x"][f.ids == j][0]
            n_contacts += 1
        assert np.all(lf.columns["delta"] > 0)
    assert n_contacts > 0


def _need(path: Path) -> str:
    if not path.exists():
        pytest.skip(f"fixture {path} is not there yet")
    return str(path)


@pytest.mark.parametrize(
    ("traj", "first", "n", "natoms"),
    [(D.D6_FLOW_TRAJ, 119000, 1501, (60, 80)), (D.D3_CLOG_TRAJ, 157500, 8501, (10, 30))],
)
def test_fixture_trajectories(traj, first, n, natoms):
    t = open_dump(_need(traj), require=("x", "y", "z", "radius"))
    assert len(t) == n
    np.testing.assert_array_equal(t.steps, np.arange(first, first + n))
    assert t.step_interval == 1
    assert t.precision == 15  # positions at %.15g
    counts = t.natoms
    assert natoms[0] <= counts.min() and counts.max() <= natoms[1]
    assert len(np.unique(counts)) > 1  # a region dump: the particle count changes
    for f in t[:: n // 7]:
        assert np.all(np.diff(f.ids) > 0)
        np.testing.assert_array_equal(f.radius, np.full(f.natoms, 0.0005))


def test_fixture_contacts_agree_with_the_trajectory():
    c = open_local_dump(_need(D.D6_FLOW_CONTACTS))
    t = open_dump(_need(D.D6_FLOW_TRAJ))
    assert c.steps[0] == t.steps[0]
    lf, f = c[0], t[0]
    ids = set(f.ids.tolist())
    assert set(lf.columns["id_i"].tolist()) <= ids and set(lf.columns["id_j"].tolist()) <= ids
    # LIGGGHTS's overlap equals the one rebuilt from the %.15g positions (DOMAIN: within 1e-13 m)
    pos = dict(zip(f.ids.tolist(), f.positions, strict=True))
    rad = dict(zip(f.ids.tolist(), f.radius, strict=True))
    for i, j, delta in zip(
        lf.columns["id_i"], lf.columns["id_j"], lf.columns["delta"], strict=True
    ):
        rebuilt = rad[i] + rad[j] - np.linalg.norm(pos[i] - pos[j])
        assert abs(rebuilt - delta) < 1e-12
