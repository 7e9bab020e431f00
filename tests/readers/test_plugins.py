"""The MDAnalysis format "LIGGGHTS" and the xarray engine "liggghts"."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from datafiles import LAMMPS_FEATURES

from collisio.errors import DumpFormatError
from collisio.readers import open_dump, open_local_dump, write_dump

from ._data import COLS, reference_frames

DATA = Path(__file__).parent / "data" / "liggghts_small"
SERIES = str(DATA / "dump.*.liggghts")


@pytest.fixture(scope="module")
def mda():
    import MDAnalysis

    import collisio.readers.mda  # noqa: F401  registers format="LIGGGHTS"

    return MDAnalysis


def test_universe_from_a_dump(mda):
    from collisio.readers.mda import ANGSTROM_PER_M, FORCE_FACTOR, VELOCITY_FACTOR

    assert ANGSTROM_PER_M == 1e10 and VELOCITY_FACTOR == 1e-2
    assert FORCE_FACTOR == pytest.approx(6.02214076e10, rel=1e-15)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no guessing warnings with to_guess=()
        u = mda.Universe(SERIES, format="LIGGGHTS", to_guess=())
    ref = open_dump(SERIES)
    assert len(u.atoms) == 30 and len(u.trajectory) == 30
    np.testing.assert_array_equal(u.atoms.ids, np.arange(1, 31))
    assert list(u.atoms.types[:2]) == ["1", "1"]
    np.testing.assert_allclose(u.atoms.radii, 0.0005 * 1e10)
    for k in (0, 7, 29, 3):  # random access, backwards too
        ts = u.trajectory[k]
        f = ref[k]
        assert ts.frame == k and ts.data["step"] == f.step
        origin = f.box[:, 0]
        np.testing.assert_allclose(ts.positions, (f.positions - origin) * 1e10, rtol=1e-7)
        np.testing.assert_allclose(ts.velocities, f.velocities * 1e-2, rtol=1e-7)
        forces = np.column_stack([f.columns[c] for c in ("fx", "fy", "fz")]) * FORCE_FACTOR
        np.testing.assert_allclose(ts.forces, forces, rtol=1e-6)
        np.testing.assert_array_equal(ts.dimensions, [1e8, 1e8, 1e8, 90, 90, 90])
        np.testing.assert_array_equal(ts.data["origin"], origin * 1e10)
        np.testing.assert_array_equal(ts.data["x"], f.columns["x"])  # SI, float64
    assert [ts.data["step"] for ts in u.trajectory[::10]] == [100, 1100, 2100]


def test_mdanalysis_refuses_changing_atom_counts(mda, tmp_path):
    path = tmp_path / "var.dump"
    write_dump(path, reference_frames(n_frames=3, seed=1), fmt="%.17g", columns=COLS)
    with pytest.raises(DumpFormatError) as e:
        mda.Universe(str(path), format="LIGGGHTS", to_guess=())
    assert (
        "MDAnalysis needs the same atoms in every frame; read this dump with "
        "collisio.readers.open_dump" in e.value.reason
    )


def test_xarray_engine(tmp_path):
    import xarray as xr

    frames = reference_frames(n_frames=4, seed=2)
    path = tmp_path / "d.dump.gz"
    write_dump(path, frames, fmt="%.17g", columns=COLS)
    ds = xr.open_dataset(str(path), engine="liggghts")
    union = np.unique(np.concatenate([f.ids for f in frames]))
    np.testing.assert_array_equal(ds["id"], union)
    np.testing.assert_array_equal(ds["step"], [f.step for f in frames])
    assert ds.attrs["precision"] == 17 and ds.attrs["step_interval"] == 100
    assert ds["x"].attrs["units"] == "m" and ds["vx"].attrs["units"] == "m/s"
    assert ds["type"].dtype == np.int64 and ds["type"].attrs["missing_value"] == -1
    for k, f in enumerate(frames):
        present = ds["present"].isel(step=k).values
        np.testing.assert_array_equal(union[present], f.ids)
        np.testing.assert_array_equal(ds["x"].isel(step=k).values[present], f.columns["x"])
        assert np.all(np.isnan(ds["x"].isel(step=k).values[~present]))
        assert np.all(ds["type"].isel(step=k).values[~present] == -1)
        np.testing.assert_array_equal(ds["box_lo"].isel(step=k), f.box[:, 0])
    ds2 = xr.open_dataset(str(path), engine="liggghts", drop_variables=["vx"])
    assert "vx" not in ds2 and "vy" in ds2


def test_xarray_guess_can_open(tmp_path):
    from collisio.readers.xarray_backend import LiggghtsBackendEntrypoint

    be = LiggghtsBackendEntrypoint()
    assert be.guess_can_open(str(DATA / "dump.100.liggghts"))
    assert not be.guess_can_open(str(DATA / "in.deck"))
    assert not be.guess_can_open(str(tmp_path / "missing"))
    # dump_modify units yes time yes: ITEM: UNITS and ITEM: TIME come first
    assert be.guess_can_open(str(LAMMPS_FEATURES / "si_units_time.dump"))


def test_local_names_override_and_wrong_kind(tmp_path):
    p = tmp_path / "c.local"
    p.write_text(
        "ITEM: TIMESTEP\n5\nITEM: NUMBER OF ENTRIES\n2\nITEM: BOX BOUNDS ff ff pp\n0 1\n0 1\n0 1\n"
        "ITEM: ENTRIES c_a[1] c_a[2]\n1 2.5\n3 4.25\n"
    )
    t = open_local_dump(str(p))
    assert t.columns == ("c_a[1]", "c_a[2]")
    lf = t[0]
    assert lf.step == 5 and len(lf) == 2
    np.testing.assert_array_equal(lf.columns["c_a[2]"], [2.5, 4.25])
    t2 = open_local_dump(str(p), names=["id_i", "delta"])
    np.testing.assert_array_equal(t2[0].columns["id_i"], np.array([1, 3], dtype=np.int64))
    with pytest.raises(DumpFormatError, match="names= gives 3 columns but ITEM: ENTRIES has 2"):
        open_local_dump(str(p), names=["a", "b", "c"])
    with pytest.raises(DumpFormatError, match="read it with collisio.readers.open_dump"):
        open_local_dump(str(DATA / "dump.100.liggghts"))
