"""Observables of the bundled real LIGGGHTS fixtures (tests/datafiles.py).

D = 6 d flows steadily: the values must fall in the physical ranges.  D = 3 d
holds an arrested silo, the arch removal at step 162000 and the restart: the
clog bookkeeping must follow it.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import datafiles  # noqa: E402

pytestmark = pytest.mark.slow


def _analyze(traj, tmp):
    from collisio.observables import analyze
    from collisio.store import EventStore
    from collisio.workflows.extraction import run

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run([traj], tmp / "store", sample_every=1)
    with EventStore.open(tmp / "store") as st:
        return analyze(st)


@pytest.fixture(scope="module")
def d6(tmp_path_factory):
    return _analyze(datafiles.D6_FLOW_TRAJ, tmp_path_factory.mktemp("d6"))


@pytest.fixture(scope="module")
def d3(tmp_path_factory):
    return _analyze(datafiles.D3_CLOG_TRAJ, tmp_path_factory.mktemp("d3"))


def test_d6_physical_ranges(d6):
    ds = d6
    assert float(ds.outlet_width) == pytest.approx(6e-3)
    assert int(ds.n_clogs) == 0
    assert float(ds.flowing_time_s) == pytest.approx((int(ds.n_frames) - 1) * 1e-5, rel=1e-9)
    assert 0.3 < float(ds.phi) < 0.85
    ref = np.sqrt(9.81 * 6e-3)
    assert ref / 2 < float(ds.v_c_m_per_s) < 2 * ref
    assert abs(float(ds.kurtosis_vx)) < 1.5
    assert int(ds.collisions_in_window) > 50
    # The paper's Gamma* at D = 6 mm, mu = 0.5 is several hundred s^-1 mm^-2.
    assert 200 < float(ds.gamma_star_per_s_mm2) < 2000
    assert float(ds.gamma_per_s_stderr) > 0
    assert 0 < float(ds.granular_temperature) < 0.1
    # T_L* ~ 1 / Gamma* for the window-wide lag.
    assert float(ds.t_l_star) * float(ds.gamma_star_per_s_mm2) == pytest.approx(1.0, rel=0.1)


def test_d6_summary_and_netcdf(d6, tmp_path):
    import xarray as xr

    from collisio.observables import summary

    out = summary(d6)
    json.dumps(out)
    assert out["collisions_in_window"] == int(d6.collisions_in_window)
    path = tmp_path / "d6.nc"
    d6.to_netcdf(path)
    with xr.open_dataset(path) as back:
        assert float(back.phi) == float(d6.phi)
        assert back.pdf_lag_window.attrs["units"] == "s-1"


def test_d3_clog_and_arch_removal(d3):
    ds = d3
    sidecar = json.loads(datafiles.D3_CLOG_SIDECAR.read_text())
    steps = ds.frame_step.values
    first, last = int(steps[0]), int(steps[-1])
    removals = [c for c in sidecar["clogs"] if first <= c["removed_step"] <= last]
    assert removals, "the D = 3 d fixture must hold an arch removal"
    removed = removals[0]["removed_step"]
    # A clog ends at the removal, and the frames on either side are clogged / flowing.
    ends = ds.clog_end_time.values
    assert np.any(np.isclose(ends, removed * 1e-5, rtol=0, atol=1e-9))
    k = int(np.searchsorted(steps, removed))
    assert ds.frame_flowing.values[k - 1] == 0
    assert ds.frame_flowing.values[k + 1] == 1
    assert int(ds.n_clogs) >= 1
    assert float(ds.flowing_time_s) < (last - first) * 1e-5
    # The grains moved below the base by the removal are not flow.
    assert ds.attrs["n_removal_exits"] >= 1
    assert int(ds.exits_per_frame.values[k : k + 2].sum()) == 0


def test_janssen_profile_from_the_fixture_wall_dump(d6):
    from collisio.observables import janssen_profile, wall_forces_from_frames
    from collisio.readers import open_dump

    sidecar = json.loads(datafiles.D6_FLOW_SIDECAR.read_text())
    wall = wall_forces_from_frames(open_dump([str(datafiles.D6_FLOW_WALLS)]),
                                   first_step=sidecar["stages"]["open_step"])
    edges = np.arange(0.0, 40e-3 + 1e-9, 4e-3)
    force, err, n = janssen_profile(wall, edges, base_z=sidecar["geometry"]["base_z"])
    assert n >= 2
    assert np.all(force >= 0)
    # Zero above the free surface, larger near the base (Fig. 3).
    assert force[-1] == 0.0
    assert force[:3].mean() > force[-3:].mean()
