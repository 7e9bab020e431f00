"""Observables of a real (small) LIGGGHTS silo discharge fall in the physical ranges.

The run is simulated once per module with the bundled deck: W = 20 d, H = 40 d,
D = 6 d (continuous flow), mu = 0.5, 1000 frames one step apart.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

pytestmark = [pytest.mark.liggghts, pytest.mark.slow]

D_OUT = 6e-3


@pytest.fixture(scope="module")
def real(tmp_path_factory, liggghts_bin):
    from collisio.decks.params import SiloParams
    from collisio.decks.simulate import simulate
    from collisio.events.runner import run
    from collisio.observables import analyze
    from collisio.store import EventStore

    root = tmp_path_factory.mktemp("silo6")
    params = SiloParams(outlet_width_d=6.0, silo_width_d=20.0, silo_height_d=40.0,
                        flow_steps=40_000, record_steps=1000, contacts=False, seed=1)
    simulate(params, root / "run", liggghts=liggghts_bin)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run([root / "run" / "traj.dump.gz"], root / "store", sample_every=2)
    with EventStore.open(root / "store") as st:
        ds = analyze(st)
    return ds, root


def test_physical_ranges(real):
    ds, _ = real
    assert int(ds.n_clogs) == 0
    assert float(ds.flowing_time_s) == pytest.approx((int(ds.n_frames) - 1) * 1e-5, rel=1e-9)
    assert 0.3 < float(ds.phi) < 0.85
    vc = float(ds.v_c_m_per_s)
    ref = np.sqrt(9.81 * D_OUT)
    assert ref / 2 < vc < 2 * ref
    assert abs(float(ds.kurtosis_vx)) < 1.0
    assert int(ds.collisions_in_window) > 20
    # Gamma* of the paper at D = 6 mm, mu = 0.5 is a few hundred s^-1 mm^-2.
    assert 100 < float(ds.gamma_star_per_s_mm2) < 3000
    assert float(ds.granular_temperature) > 0
    assert float(ds.t_l_star) > 0
    assert 1e-4 < float(ds.mean_contact_duration_s) < 1e-1


def test_summary_and_netcdf_of_a_real_run(real, tmp_path):
    import xarray as xr

    from collisio.observables import summary

    ds, _ = real
    out = summary(ds)
    json.dumps(out)
    assert out["gamma_per_s"] == pytest.approx(float(ds.gamma_per_s))
    path = tmp_path / "real.nc"
    ds.to_netcdf(path)
    with xr.open_dataset(path) as back:
        assert float(back.phi) == float(ds.phi)


def test_janssen_profile_from_the_wall_dump(real):
    from collisio.observables.janssen import janssen_profile, wall_forces_from_frames
    from collisio.readers import open_dump

    ds, root = real
    sidecar = json.loads((root / "run" / "run.json").read_text())
    frames = open_dump([str(root / "run" / "walls.dump.gz")])
    wall = wall_forces_from_frames(frames, first_step=sidecar["stages"]["open_step"])
    assert {"step", "z", "fx"} <= set(wall.columns)
    edges = np.arange(0.0, 40e-3, 2e-3)
    force, err, n = janssen_profile(wall, edges, base_z=float(json.loads(
        ds.attrs["store_attrs"])["geometry"]["base_z"]))
    assert n >= 1
    # Pressure on the walls grows with depth: the lowest bins carry more than the top ones.
    assert force[:5].mean() > force[-5:].mean()
    assert np.all(force >= 0)
