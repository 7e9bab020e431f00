"""Projections of hand-built tables with exactly known answers."""

import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from conftest import DT, XC, D, begin_table, d, flow_table, frames_table, make_attrs

from collisio.errors import ParameterError
from collisio.observables import (
    SUMMARY_KEYS,
    Window,
    analyze,
    analyze_tables,
    clog_intervals,
    combine,
    summary,
)
from collisio.observables.collisions import particle_time_lags, window_time_lags

R = d / 2


def samples_table(rows):
    """rows: (step, id, x, z, vx, vz)."""
    df = pd.DataFrame(rows, columns=["step", "id", "x", "z", "vx", "vz"])
    df["y"] = 0.55e-3
    df["vy"] = 0.0
    df["radius"] = R
    df["time"] = df["step"] * DT
    return df.astype({"step": np.int64, "id": np.int64})


def exit_table(rows):
    """rows: (step, id, x, vz)."""
    df = pd.DataFrame(rows, columns=["step", "id", "x", "vz"])
    for c in ("y", "z", "vx", "vy"):
        df[c] = 0.0
    df["time"] = df["step"] * DT
    return df.astype({"step": np.int64, "id": np.int64})


# --- clogs and flowing time ---------------------------------------------------------


def test_clog_intervals_merge_sources_and_open_end():
    flow = flow_table([(3000, "clog_start", "trajectory"), (3010, "clog_start", "sidecar"),
                       (5000, "arch_removal", "sidecar"), (5020, "clog_end", "trajectory"),
                       (8000, "clog_start", "trajectory")])
    iv = clog_intervals(flow, 0, 10000)
    assert iv.starts.tolist() == [3000, 8000]
    assert iv.ends.tolist() == [5000, 10000]
    assert iv.open_end
    assert iv.flowing_steps() == 10000 - 2000 - 2000
    mask = iv.is_flowing(np.array([0, 2999, 3000, 4999, 5000, 7999, 8000, 10000, 10001]))
    assert mask.tolist() == [True, True, False, False, True, True, False, False, False]


def test_zero_length_sidecar_clogs_and_clogs_outside_the_record():
    # The sidecar logs detection and removal at the same step; the store gives int8 codes
    # (0 clog_start, 1 clog_end, 2 arch_removal).
    flow = pd.DataFrame({"step": [500, 500, 500, 2000, 2000, 2000, 4000, 4000, 4000, 9000],
                         "kind": np.array([0, 2, 1, 0, 2, 1, 0, 2, 1, 0], dtype=np.int8),
                         "source": np.int8(1)})
    iv = clog_intervals(flow, 1000, 10000)
    assert iv.starts.tolist() == [2000, 4000, 9000]  # the clog at 500 precedes the record
    assert iv.ends.tolist() == [2000, 4000, 10000]
    assert iv.n_clogs == 3 and iv.open_end
    assert iv.flowing_steps() == 9000 - 1000
    assert iv.is_flowing(np.array([2000, 8999, 9000])).tolist() == [True, True, False]
    # Trajectory start, then the sidecar's same-step record, then the trajectory end: one clog.
    flow = flow_table([(3000, "clog_start", "trajectory"), (3010, "clog_start", "sidecar"),
                       (3010, "arch_removal", "sidecar"), (3010, "clog_end", "sidecar"),
                       (3020, "arch_removal", "trajectory"), (3020, "clog_end", "trajectory")])
    iv = clog_intervals(flow, 0, 10000)
    assert iv.starts.tolist() == [3000] and iv.ends.tolist() == [3010]


def test_avalanches_between_zero_length_clogs():
    flow = flow_table([(s, k, "sidecar") for s in (2000, 5000)
                       for k in ("clog_start", "arch_removal", "clog_end")])
    exits = exit_table([(1000, 1, XC, -0.2), (3000, 2, XC, -0.2), (4000, 3, XC, -0.2),
                        (6000, 4, XC, -0.2)])
    ds = analyze_tables({"frames": frames_table(), "flow": flow, "exit": exits}, make_attrs())
    assert ds.avalanche_size.values.tolist() == [2]
    assert float(ds.flowing_time_s) == pytest.approx(0.1)
    assert int(ds.n_clogs) == 2


def test_unknown_flow_kind_is_a_user_error():
    with pytest.raises(ParameterError, match="unknown kind"):
        clog_intervals(flow_table([(10, "jam", "trajectory")]), 0, 100)


# --- Gamma with a clog interval -----------------------------------------------------


def test_gamma_with_a_clog_interval(scripted):
    tables, attrs = scripted
    ds = analyze_tables(tables, attrs)
    # Flowing: 10000 steps minus the clog [3000, 5000) -> 8000 steps = 0.08 s.
    assert float(ds.flowing_time_s) == pytest.approx(0.08, rel=1e-12)
    # Counted: steps 100, 150, 150, 6000, 9000 (outside, clogged and flag-2 events dropped).
    assert int(ds.collisions_in_window) == 5
    assert float(ds.gamma_per_s) == pytest.approx(5 / 0.08, rel=1e-12)
    assert float(ds.gamma_over_d2_per_s_mm2) == pytest.approx(5 / 0.08 / 16.0, rel=1e-12)
    assert int(ds.n_clogs) == 1
    assert ds.attrs["n_clogged_collisions"] == 1
    assert ds.attrs["n_flagged_excluded"] == 1
    assert ds.attrs["n_after_gap"] == 1
    assert int(ds.collisions_per_frame.sum()) == 5
    assert int(ds.collisions_per_frame.sel(frame=15)) == 2  # step 150
    assert ds.frame_flowing.values[300] == 0 and ds.frame_flowing.values[500] == 1
    warnings = json.loads(ds.attrs["warnings"])
    assert any("flags & 2" in w for w in warnings)
    assert any("gap" in w for w in warnings)


def test_include_flagged_counts_flag_two(scripted):
    tables, attrs = scripted
    ds = analyze_tables(tables, attrs, include_flagged=True)
    assert int(ds.collisions_in_window) == 6
    assert float(ds.gamma_per_s) == pytest.approx(6 / 0.08, rel=1e-12)
    assert ds.attrs["flagged_events_counted"] == 1


def test_window_settable_height_width_offset(scripted):
    tables, attrs = scripted
    # A window shifted right by D holds only the event at x = XC + D.
    ds = analyze_tables(tables, attrs, window=Window(offset_x=D))
    assert int(ds.collisions_in_window) == 1
    box = json.loads(ds.attrs["window"])
    assert box["xlo"] == pytest.approx(XC + D / 2) and box["xhi"] == pytest.approx(XC + 1.5 * D)
    # A window 0.5 mm high above the base excludes contact points at z = 1 mm.
    ds = analyze_tables(tables, attrs, window=Window(height=0.5e-3))
    assert int(ds.collisions_in_window) == 0


def test_centre_rule_uses_particle_centres():
    # Contact point outside the window, but the centre of particle 1 inside.
    tables = {
        "contact_begin": begin_table([(100, 1, 2, XC + D / 2 + 1e-4, 1e-3, 0)]),
        "frames": frames_table(),
        "samples": samples_table([(100, 1, XC + D / 2 - 3e-4, 1e-3, 0, 0),
                                  (100, 2, XC + D / 2 + 5e-4, 1e-3, 0, 0)]),
    }
    assert int(analyze_tables(tables, make_attrs()).collisions_in_window) == 0
    ds = analyze_tables(tables, make_attrs(), window=Window(rule="centre"))
    assert int(ds.collisions_in_window) == 1
    assert ds.attrs["window_rule"] == "centre"


def test_centre_rule_without_samples_is_a_user_error(scripted):
    tables, attrs = scripted
    with pytest.raises(ParameterError, match="samples"):
        analyze_tables(tables, attrs, window=Window(rule="centre"))


# --- time lags of a scripted sequence -----------------------------------------------


def test_time_lags_of_a_scripted_sequence(scripted):
    tables, attrs = scripted
    ds = analyze_tables(tables, attrs)
    # Window-wide: counted steps 100, 150, 150 | clog | 6000, 9000 -> 50, 0, 3000 steps.
    lags = np.array([50, 0, 3000]) * DT
    assert float(ds.mean_time_lag_s) == pytest.approx(lags.mean(), rel=1e-12)
    assert ds.attrs["zero_lag_fraction"] == pytest.approx(1 / 3)
    np.testing.assert_allclose(ds.time_lags_window.values, lags, rtol=1e-12)
    np.testing.assert_allclose(ds.time_lags_particle.values, [50 * DT], rtol=1e-12)
    assert int(ds.count_lag_window.sum()) == 2  # the zero lag is not log-binned
    # Per particle: only particle 1 has two collisions (100, 150) in one flowing interval.
    assert float(ds.mean_time_lag_particle_s) == pytest.approx(50 * DT, rel=1e-12)
    assert int(ds.count_lag_particle.sum()) == 1
    # T_L* needs phi; no samples here.
    assert np.isnan(float(ds.t_l_star))
    # The PDFs integrate to 1 over the positive lags.
    width = ds.lag_bnds[:, 1] - ds.lag_bnds[:, 0]
    assert float((ds.pdf_lag_window * width).sum()) == pytest.approx(1.0, rel=1e-12)


def test_lag_functions_directly():
    iv = clog_intervals(None, 0, 1000)
    steps = np.array([10, 30, 30, 70])
    i = np.array([1, 2, 1, 3])
    j = np.array([2, 3, 3, 4])
    np.testing.assert_allclose(window_time_lags(steps, 1.0, iv), [20, 0, 40])
    # particle 1: 10, 30 -> 20; particle 2: 10, 30 -> 20; particle 3: 30, 30, 70 -> 0, 40.
    np.testing.assert_allclose(np.sort(particle_time_lags(steps, i, j, 1.0, iv)), [0, 20, 20, 40])


# --- phi, temperature, PDFs ---------------------------------------------------------


def test_phi_of_one_disk_half_inside_the_window():
    tables = {
        "frames": frames_table(0, 100, 10),
        # Centre on the left edge of the window: half the disk inside.
        "samples": samples_table([(0, 1, XC - D / 2, 2e-3, 0.0, -0.1),
                                  (10, 1, XC - D / 2, 2e-3, 0.0, -0.1)]),
    }
    ds = analyze_tables(tables, make_attrs())
    expected = 0.5 * np.pi * R**2 / D**2
    np.testing.assert_allclose(ds.phi_series.values, [expected, expected], rtol=1e-12)
    assert float(ds.phi) == pytest.approx(expected, rel=1e-12)
    assert ds.n_in_window.values.tolist() == [0, 0]  # its centre is on the edge, not inside


def test_an_area_fraction_above_one_warns_that_the_run_is_not_a_monolayer():
    """Disks stacked at one spot in x-z (a 3D bed seen as quasi-2D): phi > 1 is no area
    fraction of a monolayer, and the summary says so; one disk does not warn."""
    def phi_and_warnings(n):
        rows = [(step, k + 1, XC, 2e-3, 0.0, -0.1) for step in (0, 10) for k in range(n)]
        ds = analyze_tables({"frames": frames_table(0, 100, 10),
                             "samples": samples_table(rows)}, make_attrs())
        return float(ds.phi), [w for w in summary(ds)["warnings"] if "monolayer" in w]

    phi, said = phi_and_warnings(25)  # 25 whole disks on one centre
    assert phi == pytest.approx(25 * np.pi * R**2 / D**2, rel=1e-12) and phi > 1
    assert len(said) == 1 and said[0].startswith(f"phi = {phi:.3g} > 1")
    assert phi_and_warnings(1)[1] == []


def test_temperature_and_gamma_star():
    v = 0.1
    rows = []
    for step in (0, 10):
        for k, (vx, vz) in enumerate([(v, -1.0), (-v, -1.0), (v, -1.2), (-v, -1.2)]):
            rows.append((step, k + 1, XC - 1.5e-3 + k * 1e-3, 2e-3, vx, vz))
    tables = {
        "frames": frames_table(0, 100, 10),
        "samples": samples_table(rows),
        "contact_begin": begin_table([(10, 1, 2, XC, 1e-3, 0)]),
    }
    ds = analyze_tables(tables, make_attrs())
    assert float(ds.temperature_x) == pytest.approx(v * v, rel=1e-12)
    assert float(ds.temperature_z) == pytest.approx(0.01, rel=1e-9)  # vz = -1.1 +- 0.1
    assert float(ds.granular_temperature) == pytest.approx(0.01, rel=1e-9)
    phi = 4 * np.pi * R**2 / D**2  # four whole disks inside
    assert float(ds.phi) == pytest.approx(phi, rel=1e-12)
    gamma = 1 / (100 * DT)
    assert float(ds.gamma_per_s) == pytest.approx(gamma, rel=1e-12)
    assert float(ds.gamma_star_per_s_mm2) == pytest.approx(gamma / (16 * phi), rel=1e-12)


def test_velocity_pdfs_of_gaussian_velocities_are_gaussian():
    rng = np.random.default_rng(3)
    n_frames, n = 200, 50
    rows = []
    for f in range(n_frames):
        x = rng.uniform(XC - D / 2 + 1e-4, XC + D / 2 - 1e-4, n)
        z = rng.uniform(1e-4, D - 1e-4, n)
        vx = rng.normal(0, 0.05, n)
        vz = -0.3 + rng.normal(0, 0.05, n)
        rows += [(10 * f, k, x[k], z[k], vx[k], vz[k]) for k in range(n)]
    tables = {"frames": frames_table(0, 10 * (n_frames - 1), 10), "samples": samples_table(rows)}
    ds = analyze_tables(tables, make_attrs(last_step=10 * (n_frames - 1)))
    assert abs(float(ds.kurtosis_vx)) < 0.1
    assert float(ds.ks_vx) < 0.02
    assert abs(float(ds.kurtosis_vz)) < 0.1
    width = ds.u_bnds[:, 1] - ds.u_bnds[:, 0]
    assert float((ds.pdf_vx * width).sum()) == pytest.approx(1.0, abs=1e-3)
    assert float(ds.granular_temperature) == pytest.approx(0.05**2, rel=0.05)


# --- exits: V_c, profile, flow rate, avalanches -------------------------------------


def test_vc_flow_rate_and_avalanches():
    flow = flow_table([(2000, "clog_start", "trajectory"), (3000, "arch_removal", "sidecar"),
                       (6000, "clog_start", "trajectory"), (7000, "clog_end", "trajectory")])
    exits = exit_table([
        (500, 1, XC, -0.20),           # first (censored) avalanche
        (2500, 2, XC, 0.0),            # during the clog: not flow
        (3000, 3, XC + 1e-4, -0.01),   # the arch removal frame: not flow
        (3500, 4, XC + 1e-4, -0.30),   # avalanche 1, in the V_c band
        (4000, 5, XC - 1.4e-3, -0.10), # avalanche 1, outside the band
        (5000, 6, XC - 4e-4, -0.40),   # avalanche 1, in the band
        (8000, 7, XC + 1.9e-3, -0.05), # last (censored) avalanche
    ])
    tables = {"frames": frames_table(), "flow": flow, "exit": exits}
    ds = analyze_tables(tables, make_attrs())
    t_flow = (10000 - 1000 - 1000) * DT
    assert float(ds.flowing_time_s) == pytest.approx(t_flow)
    assert float(ds.flow_rate_per_s) == pytest.approx(5 / t_flow, rel=1e-12)
    mass = 2500 * np.pi * d**3 / 6
    assert float(ds.flow_rate_kg_per_s) == pytest.approx(5 / t_flow * mass, rel=1e-12)
    # Band |x - xc| < d/2: exits 1, 4, 6.
    assert int(ds.n_exits_vc) == 3
    assert float(ds.v_c_m_per_s) == pytest.approx((0.2 + 0.3 + 0.4) / 3, rel=1e-12)
    assert ds.avalanche_size.values.tolist() == [3]
    assert ds.avalanche_duration.values.tolist() == pytest.approx([3000 * DT])
    assert ds.attrs["n_censored_avalanches"] == 2
    assert ds.attrs["n_removal_exits"] == 2
    assert int(ds.exit_count_profile.sum()) == 5
    # Exit 7 at (x - xc)/D = 0.475 is in the last bin.
    assert int(ds.exit_count_profile[-1]) == 1
    assert float(ds.exit_speed_profile[-1]) == pytest.approx(0.05)
    assert ds.clog_start_time.values.tolist() == pytest.approx([0.02, 0.06])
    assert ds.clog_end_time.values.tolist() == pytest.approx([0.03, 0.07])


def test_vc_cell_is_the_mean_speed_of_the_sampled_particles_at_the_outlet_centre():
    flow = flow_table([(2000, "clog_start", "trajectory"), (3000, "clog_end", "trajectory")])
    rows = [
        (100, 1, XC, 0.2e-3, 0.0, -0.30),           # in the cell
        (100, 2, XC + 0.4e-3, 0.9e-3, 0.0, -0.10),  # in the cell (|dx| < d/2, z < d)
        (100, 3, XC + 0.6e-3, 0.5e-3, 0.0, -0.90),  # |dx| > d/2: out
        (100, 4, XC, 1.0e-3, 0.0, -0.90),           # z = base + d: out (half-open)
        (100, 5, XC, -0.1e-3, 0.0, -0.90),          # below the base: out
        (2500, 6, XC, 0.5e-3, 0.0, -0.90),          # in the cell, but during the clog
        (4000, 7, XC - 0.1e-3, 0.5e-3, 0.0, -0.20), # in the cell
    ]
    tables = {"frames": frames_table(), "flow": flow, "samples": samples_table(rows)}
    ds = analyze_tables(tables, make_attrs())
    assert int(ds.n_samples_vc_cell) == 3
    assert float(ds.v_c_cell_m_per_s) == pytest.approx((0.3 + 0.1 + 0.2) / 3, rel=1e-12)
    assert ds.v_c_cell_m_per_s.attrs["band_m"] == d
    ds2 = analyze_tables(tables, make_attrs(), vc_band=2e-3)  # the cell follows the band
    assert int(ds2.n_samples_vc_cell) == 5


def test_vc_band_is_settable():
    exits = exit_table([(100, 1, XC + 1e-3, -0.5), (200, 2, XC, -0.1)])
    tables = {"frames": frames_table(), "exit": exits}
    ds = analyze_tables(tables, make_attrs(), vc_band=2.5e-3)
    assert float(ds.v_c_m_per_s) == pytest.approx(0.3)
    assert ds.v_c_m_per_s.attrs["band_m"] == 2.5e-3


def test_exits_and_samples_without_velocities_count_but_give_no_speeds():
    """A dump without vx vy vz: its exits count in the flow rate, V_c and the temperature
    are NaN (block_average refused the NaN speeds: a traceback)."""
    nan = float("nan")
    exits = exit_table([(100, 1, XC, nan), (200, 2, XC, nan)])
    samples = samples_table([(100, k, XC + (k - 2) * 1e-3, 0.5e-3, nan, nan) for k in range(4)])
    tables = {"frames": frames_table(), "exit": exits, "samples": samples}
    ds = analyze_tables(tables, make_attrs())
    assert float(ds.flow_rate_per_s) == pytest.approx(2 / float(ds.flowing_time_s))
    assert int(ds.n_exits_vc) == 0 and np.isnan(float(ds.v_c_m_per_s))
    assert int(ds.n_samples_vc_cell) == 0 and np.isnan(float(ds.granular_temperature))
    assert float(ds.phi) > 0
    assert any("without velocities" in w for w in json.loads(ds.attrs["warnings"]))


def test_contact_durations_join_on_begin():
    begin = begin_table([(100, 1, 2, XC, 1e-3, 0), (200, 3, 4, XC, 1e-3, 0),
                         (300, 5, 6, XC + D, 1e-3, 0)])
    end = pd.DataFrame({"step": [130, 260, 400], "i": [1, 3, 5], "j": [2, 4, 6],
                        "begin_step": [100, 200, 300], "duration": [3e-4, 6e-4, 1e-3],
                        "peak_overlap": 1e-6, "flags": 0})
    ds = analyze_tables({"frames": frames_table(), "contact_begin": begin, "contact_end": end},
                        make_attrs())
    assert float(ds.mean_contact_duration_s) == pytest.approx(4.5e-4, rel=1e-12)
    assert ds.attrs["n_unfinished_contacts"] == 0


# --- geometry, output, summary, combine ---------------------------------------------


def test_missing_geometry_names_the_keyword(scripted):
    tables, attrs = scripted
    attrs = dict(attrs, geometry={})
    with pytest.raises(ParameterError, match="outlet_width="):
        analyze_tables(tables, attrs)
    ds = analyze_tables(tables, attrs, outlet_width=D, outlet_center_x=XC, base_z=0.0)
    assert int(ds.collisions_in_window) == 5


def test_density_and_diameter_are_optional():
    attrs = make_attrs(material={})
    smp = samples_table([(0, 1, XC, 1e-3, 0.0, -0.1)])
    exits = exit_table([(100, 1, XC, -0.2)])
    ds = analyze_tables({"frames": frames_table(), "samples": smp, "exit": exits}, attrs)
    assert float(ds.diameter) == pytest.approx(2 * R)
    assert float(ds.flow_rate_per_s) == pytest.approx(1 / 0.1)
    assert np.isnan(float(ds.flow_rate_kg_per_s))
    warnings = summary(ds)["warnings"]
    assert any("density" in w for w in warnings) and any("median sample radius" in w
                                                        for w in warnings)


def test_bad_window_is_a_user_error():
    with pytest.raises(ParameterError, match="rule"):
        Window(rule="middle")
    with pytest.raises(ParameterError, match="height"):
        Window(height=-1.0)


def test_units_on_every_variable_and_netcdf_round_trip(scripted, tmp_path):
    tables, attrs = scripted
    ds = analyze_tables(tables, attrs)
    for name, var in ds.variables.items():
        assert "units" in var.attrs and "long_name" in var.attrs, name
    path = tmp_path / "run.nc"
    ds.to_netcdf(path, engine="netcdf4")
    with xr.open_dataset(path, engine="netcdf4") as back:
        assert float(back.gamma_per_s) == float(ds.gamma_per_s)
        assert back.gamma_star_per_s_mm2.attrs["units"] == "s-1 mm-2"
        assert json.loads(back.attrs["window"])["rule"] == "contact"
        assert back.attrs["collisio_version"] == ds.attrs["collisio_version"]
    with xr.open_dataset(path, engine="h5netcdf") as back:
        np.testing.assert_array_equal(back.collisions_per_frame, ds.collisions_per_frame)


def test_summary_has_exactly_the_cli_keys(scripted):
    tables, attrs = scripted
    out = summary(analyze_tables(tables, attrs))
    assert list(out) == [*SUMMARY_KEYS, "warnings"]
    assert out["collisions_in_window"] == 5 and isinstance(out["n_clogs"], int)
    assert out["phi"] is None  # no samples: NaN -> None
    assert out["gamma_per_s"] == pytest.approx(62.5)
    json.dumps(out)  # valid JSON


def test_combine_stacks_runs(scripted):
    tables, attrs = scripted
    a = analyze_tables(tables, attrs)
    b = analyze_tables(tables, attrs, outlet_width=5e-3)
    c = analyze_tables(tables, attrs, friction=0.25)
    sweep = combine([b, a, c])
    assert dict(sweep.sizes)["outlet_width"] == 2 and dict(sweep.sizes)["friction"] == 2
    assert sweep.outlet_width.values.tolist() == [4e-3, 5e-3]
    assert sweep.outlet_width.attrs["units"] == "m"
    g = sweep.gamma_per_s.sel(outlet_width=4e-3, friction=0.5, dt=DT)
    assert float(g) == pytest.approx(62.5)
    assert np.isnan(float(sweep.gamma_per_s.sel(outlet_width=5e-3, friction=0.25, dt=DT)))
    assert "frame" not in sweep.dims
    assert len(json.loads(sweep.attrs["runs"])) == 3
    kept = combine([a, b], series=True)
    assert kept.collisions_per_frame.dims[-1] == "frame"
    # Runs of different lengths: the series are padded, frame_time becomes a variable.
    short = analyze_tables(dict(tables, frames=frames_table(0, 5000, 10)), attrs,
                           outlet_width=7e-3)
    padded = combine([a, short], series=True)
    assert padded.sizes["frame"] == 1001
    ft = padded.frame_time.sel(outlet_width=7e-3, friction=0.5, dt=DT).values
    assert np.isnan(ft[501:]).all() and ft[500] == pytest.approx(0.05)
    # two replicates of one point: averaged, their spread the error, kept along "run"
    twice = combine([a, a, b])
    assert twice.sizes["run"] == 2
    assert twice.n_replicates.sel(outlet_width=4e-3, friction=0.5, dt=DT) == 2
    assert twice.n_replicates.sel(outlet_width=5e-3, friction=0.5, dt=DT) == 1
    assert float(twice.gamma_per_s.sel(outlet_width=4e-3, friction=0.5, dt=DT)) == \
        pytest.approx(62.5)
    assert float(twice.gamma_per_s_stderr.sel(outlet_width=4e-3, friction=0.5, dt=DT)) == 0
    assert twice.gamma_per_s_replicates.sel(outlet_width=4e-3, friction=0.5,
                                            dt=DT).values.tolist() == [62.5, 62.5]
    other_bins = analyze_tables(tables, attrs, outlet_width=6e-3, u_edges=np.linspace(-4, 4, 9))
    with pytest.raises(ParameterError, match="same bins"):
        combine([a, other_bins])


def test_analyze_reads_a_store_like_object(scripted):
    tables, attrs = scripted

    class FakeStore:
        def __init__(self):
            self.attrs = attrs

        def table(self, name):
            if name not in tables:
                raise KeyError(name)
            return tables[name]

    assert summary(analyze(FakeStore())) == summary(analyze_tables(tables, attrs))


def test_janssen_profile_from_a_wall_force_table(scripted):
    tables, attrs = scripted
    wall = pd.DataFrame({"step": [0, 0, 0, 10, 10], "z": [0.2e-3, 0.7e-3, 1.5e-3, 0.5e-3, 1.2e-3],
                         "fx": [1.0, -2.0, 4.0, 3.0, -1.0]})
    ds = analyze_tables(dict(tables, wall_forces=wall), attrs)
    # Bins of d = 1 mm: frame 0 -> [3, 4], frame 10 -> [3, 1]; mean over frames [3, 2.5].
    np.testing.assert_allclose(ds.janssen_force.values, [3.0, 2.5])
    np.testing.assert_allclose(ds.janssen_z.values, [0.5e-3, 1.5e-3])
    assert ds.janssen_force.attrs["units"] == "N"
    assert not any("Janssen" in w for w in summary(ds)["warnings"])


def test_velocity_pdfs_of_a_scripted_two_point_distribution():
    from scipy.stats import norm

    rows = []
    for f in range(4):
        base = -2.0 if f % 2 == 0 else -3.0  # window mean of vz alternates -2, -3
        rows += [(10 * f, 1, XC - 1e-3, 1e-3, 0.1, base + 1.0),
                 (10 * f, 2, XC + 1e-3, 1e-3, -0.1, base - 1.0)]
    ds = analyze_tables({"frames": frames_table(0, 30, 10), "samples": samples_table(rows)},
                        make_attrs(last_step=30))
    ks_two_point = 0.5 - norm.cdf(-1.0)  # distance of {-1, +1} to N(0, 1)
    for key in ("vx", "vz", "vz_mean"):
        # Every normalized value is -1 or +1: excess kurtosis -2, skewness 0.
        assert float(ds[f"kurtosis_{key}"]) == pytest.approx(-2.0, rel=1e-12), key
        assert float(ds[f"skewness_{key}"]) == pytest.approx(0.0, abs=1e-12), key
        assert float(ds[f"ks_{key}"]) == pytest.approx(ks_two_point, rel=1e-12), key
        # Half the mass in the bin holding -1 (edges are multiples of 0.25: [-1, -0.75)).
        k = int(np.searchsorted(ds.u_bnds[:, 0].values, -1.0))
        assert float(ds[f"pdf_{key}"][k]) == pytest.approx(0.5 / 0.25, rel=1e-12), key
    np.testing.assert_allclose(ds.vz_window_mean.values, [-2, -3, -2, -3])
