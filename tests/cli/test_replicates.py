"""Replicates of one run point: ``collisio sweep`` stacks them and Table I fits their means.

Two replicates made from the real D = 6 d fixture: its every-step record split into its two
halves (steps 119000..119750 and 119750..120500, two real stretches of one run point), each in
a run folder with the fixture's sidecar, the second with another seed.  The campaign's
committed per-case results are used for Table I.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from collisio.cli.main import cli
from collisio.fits import fit_eq12, table_one
from collisio.observables import combine
from collisio.readers import open_dump, write_dump
from tests.datafiles import D6_FLOW_SIDECAR, D6_FLOW_TRAJ

CAMPAIGN = Path(__file__).resolve().parents[2] / "results" / "campaign" / "results"
SCALARS = ("phi", "gamma_per_s", "gamma_star_per_s_mm2", "granular_temperature")


@pytest.fixture(scope="module")
def swept(tmp_path_factory) -> tuple[Path, list[Path]]:
    root = tmp_path_factory.mktemp("replicates")
    traj = open_dump([str(D6_FLOW_TRAJ)])
    half = len(traj) // 2
    runs = []
    for k, frames in enumerate((traj[: half + 1], traj[half:])):
        run = root / f"seed{k + 1}"
        run.mkdir()
        write_dump(run / "traj.dump.gz", frames, "%.15g")
        info = json.loads(D6_FLOW_SIDECAR.read_text())
        info["parameters"]["seed"] = k + 1
        (run / "run.json").write_text(json.dumps(info))
        runs.append(run)
    out = root / "sweep"
    res = CliRunner().invoke(cli, ["sweep", *map(str, runs), "-o", str(out), "--workers", "2",
                                   "--json"])
    assert res.exit_code == 0, (res.output, res.exception)
    assert json.loads(res.stdout)["failed"] == {}
    return out, runs


def test_sweep_stacks_two_replicates_with_their_spread(swept):
    out, runs = swept
    one = [xr.load_dataset(out / "runs" / r.name / "observables.nc") for r in runs]
    with xr.open_dataset(out / "combined.nc") as comb:
        assert comb.sizes["run"] == 2 and comb.sizes["outlet_width"] == 1
        point = comb.isel(outlet_width=0, friction=0, dt=0)
        assert int(point["n_replicates"]) == 2
        for name in SCALARS:
            a, b = (float(ds[name]) for ds in one)
            assert a != b  # two real stretches: the replicates differ
            assert float(point[name]) == pytest.approx((a + b) / 2, rel=1e-12)
            # std(ddof=1) / sqrt(2) of two values is |a - b| / 2
            assert float(point[f"{name}_stderr"]) == pytest.approx(abs(a - b) / 2, rel=1e-9)
            assert point[f"{name}_replicates"].values.tolist() == pytest.approx([a, b])
    rows = json.loads((out / "table1.json").read_text())["rows"]
    assert rows and all(r["friction"] == 0.5 for r in rows)  # one D: no fit, but no stop


def test_table_one_fits_the_replicate_means():
    cases = sorted(CAMPAIGN.glob("D*_mu0.5_dt1e-05.nc"))
    assert len(cases) >= 8
    runs = [xr.load_dataset(p) for p in cases]
    # the same cases again, as copies of each run made with another seed
    both = combine(runs + [ds.copy(deep=True) for ds in runs])
    single = combine(runs)
    assert (both["n_replicates"].values == 2).all()
    table, fits = table_one(both)
    d_mm = both["outlet_width"].values * 1e3
    phi = both["phi"].sel(friction=0.5, dt=1e-5).values
    np.testing.assert_allclose(phi, single["phi"].sel(friction=0.5, dt=1e-5).values)
    # identical copies have no spread: the fit is the unweighted fit of the means
    assert (both["phi_stderr"].sel(friction=0.5, dt=1e-5).values == 0).all()
    ref = fit_eq12(d_mm, phi, None)
    assert fits[0.5]["phi"].params["a"] == pytest.approx(ref.params["a"], rel=1e-12)
    assert table.loc["phi(D): c [mm]", (0.5, "value")] == pytest.approx(ref.params["c"],
                                                                      rel=1e-12)
