"""The campaign machinery on a tiny real silo: run, skip, clean restart, lock, dask."""

from __future__ import annotations

import json
import math

import pytest
import xarray as xr

from collisio.workflows import campaign as cp

pytestmark = pytest.mark.liggghts

#: A tiny silo (the decks' test silo): ~150 grains, a few seconds of LIGGGHTS.
TINY = dict(silo_width_d=12.0, silo_height_d=24.0, fill_fraction=0.5, fill_slab_d=6.0,
            fill_batch_steps=2500, flow_steps=10_000, record_steps=1000, sparse_every=250,
            energy_every=50, check_every=500, seed=3)


def test_paper_grid_is_the_papers() -> None:
    grid = cp.paper_grid()
    main = [c for c in grid if c.dt == 1e-5]
    assert len(main) == 33 and len(set(main)) == 33
    assert sorted({c.outlet_width_d for c in main}) == [3, 3.5, 4, 4.5, 5, 6, 7, 8, 10, 12, 15]
    assert sorted({c.friction for c in main}) == [0.25, 0.5, 0.75]
    assert [c for c in grid if c.dt == 5e-6] == [cp.Case(d, 0.5, 5e-6) for d in (4, 6, 10)]
    assert grid[0] == cp.Case(3, 0.5, 1e-5)  # mu = 0.5 first


def test_case_params_paper_size() -> None:
    p = cp.case_params(cp.Case(15, 0.25, 1e-5))
    assert (p.silo_width_d, p.silo_height_d) == (50.0, 220.0)
    assert (p.flow_steps, p.record_steps) == (300_000, 20_000)
    small_dt = cp.case_params(cp.Case(4, 0.5, 5e-6))
    # the same recorded *time* at half the time step, as in the paper
    assert small_dt.record_steps * small_dt.dt == pytest.approx(20_000 * 1e-5)
    assert math.isclose(small_dt.dt, 5e-6)


def test_avalanche_grid_discharges_ten_seconds_with_the_paper_deck() -> None:
    grid = cp.avalanche_grid()
    assert [c.name for c in grid] == [f"D{d}_mu{mu}_dt1e-05_avalanche"
                                      for mu in ("0.5", "0.25", "0.75")
                                      for d in ("3", "3.5", "4", "4.5", "5")]
    a, p = cp.case_params(grid[2]), cp.case_params(cp.Case(4, 0.5, 1e-5))
    assert a.flow_steps * a.dt == pytest.approx(10.0) and a.record_steps == 2000
    # the same silo, material and seed as the paper case: its first 3 s are that run
    same = ("silo_width_d", "silo_height_d", "outlet_width_d", "friction", "dt", "seed",
            "check_every", "clog_kinetic_energy", "energy_every")
    assert all(getattr(a, k) == getattr(p, k) for k in same)
    with pytest.raises(cp.ParameterError, match="kind"):
        cp.case_params(cp.Case(4, 0.5, 1e-5, "long"))


def test_run_case_then_skip_then_clean_restart(tmp_path, liggghts_bin) -> None:
    case = cp.Case(4, 0.5, 1e-5)
    root, work = tmp_path / "camp", tmp_path / "work"
    rec = cp.run_case(case, root, work=work, size="small", overrides=TINY)
    assert rec["status"] == "done"
    result = root / "results" / f"{case.name}.nc"
    ds = xr.open_dataset(result)
    assert ds.attrs["campaign_case"] == case.name
    assert int(ds["n_frames"]) == 1001  # every step of the 1000-step record
    assert 0.3 < float(ds["phi"]) < 0.85
    # avalanches over the whole discharge, from the deck's exact exit counter
    assert float(ds["discharge_time"]) == pytest.approx(11_000 * 1e-5)
    n_out = float(ds["discharge_n_exited"])
    assert n_out >= float(ds["n_exits_vc"]) > 0  # the record is part of the discharge
    sizes = ds["discharge_avalanche_size"].values
    assert sizes.size == max(int(ds["discharge_n_clogs"]) - 1, 0)
    assert float(ds["discharge_initial_size"]) + sizes.sum() <= n_out
    ds.close()
    meta = json.loads((root / "results" / f"{case.name}.json").read_text())
    assert meta["summary"]["n_frames"] == 1001
    assert not (work / case.name).exists()  # dumps dropped by default
    # done cases are skipped
    assert cp.run_case(case, root, work=work, size="small", overrides=TINY)["status"] == "skipped"
    # an interrupted case (scratch folder without a finished run) restarts cleanly
    other = cp.Case(4, 0.25, 1e-5)
    stale = work / other.name / "run"
    stale.mkdir(parents=True)
    (stale / "traj.dump").write_text("ITEM: TIMESTEP\n12")  # half a dump left by a kill
    rec2 = cp.run_case(other, root, work=work, size="small", overrides=TINY, keep_dumps=True)
    assert rec2["status"] == "done"
    assert (work / other.name / "run" / "run.json").is_file()
    first = xr.open_dataset(root / "results" / f"{other.name}.nc")
    n_first = int(first["collisions_in_window"])
    first.close()
    # a kept simulation is re-analyzed, never re-simulated, and gives the same answer
    rec3 = cp.run_case(other, root, work=work, size="small", overrides=TINY, reanalyze=True)
    assert rec3["status"] == "analyzed"
    again = xr.open_dataset(root / "results" / f"{other.name}.nc")
    assert int(again["collisions_in_window"]) == n_first
    again.close()
    # the write-up combines the finished cases and says what is left
    from collisio.report.reproduction import write_reproduction

    page = write_reproduction(root, tmp_path / "docs" / "repro.md", tmp_path / "docs" / "fig",
                              planned=[case.name, other.name, "D5_mu0.5_dt1e-05"])
    text = page.read_text()
    assert "## Cases finished: 2 of 3" in text
    assert case.name in text and other.name in text
    assert "Still to run (1): `D5_mu0.5_dt1e-05`" in text
    assert "| φ(D): a | 0.25 | — (no fit from 1 run(s)" in text  # one D per mu: no Eq. 12
    assert (root / "combined.nc").is_file() and (root / "table1.json").is_file()
    assert sorted(p.name for p in (tmp_path / "docs" / "fig").glob("*.png")) == [
        "fig4.png", "fig5.png", "fig6.png", "fig7.png"]


def test_case_lock_refuses_a_second_process(tmp_path) -> None:
    lock = tmp_path / "x.lock"
    with cp._case_lock(lock) as first:
        assert first
        # flock locks belong to the open file description: a second open is refused
        with cp._case_lock(lock) as second:
            assert not second
    with cp._case_lock(lock) as again:
        assert again


def test_run_campaign_on_dask_skips_done(tmp_path, liggghts_bin) -> None:
    root = tmp_path / "camp"
    cases = [cp.Case(4, 0.5, 1e-5)]
    recs = cp.run_campaign(cases, root, size="small", workers=1, overrides=TINY)
    assert [r["status"] for r in recs] == ["done"]
    recs2 = cp.run_campaign(cases, root, size="small", workers=1, overrides=TINY)
    assert [r["status"] for r in recs2] == ["skipped"]
