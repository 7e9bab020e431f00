"""table_one recovers Table I parameters from a synthetic sweep."""

import numpy as np
import pytest
import xarray as xr

from collisio.fits import TABLE_ONE_ROWS, eq12, exit_velocity, table_one

D_MM = np.array([3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0, 12.0, 15.0])
TRUE = {  # mu: (phi a, phi c, Gamma*(D) a, Gamma*(D) c, gamma)
    0.25: (0.758, 2.74, 759.8, 1.85, 1.097),
    0.5: (0.725, 2.14, 698.7, 2.65, 0.993),
}


def sweep(rng):
    mus = sorted(TRUE)
    dts = [5e-6, 1e-5]
    shape = (D_MM.size, len(mus), len(dts))
    phi = np.full(shape, np.nan)
    gs = np.full(shape, np.nan)
    vc = np.full(shape, np.nan)
    for m, mu in enumerate(mus):
        pa, pc, ga, gc, gamma = TRUE[mu]
        phi[:, m, 1] = eq12(D_MM, pa, -0.5, pc) * (1 + rng.normal(0, 0.002, D_MM.size))
        gs[:, m, 1] = eq12(D_MM, ga, -0.8, gc) * (1 + rng.normal(0, 0.003, D_MM.size))
        vc[:, m, 1] = exit_velocity(D_MM * 1e-3, gamma) * (1 + rng.normal(0, 0.003, D_MM.size))
    phi[2, 1, 0] = 0.6  # one check run at the small dt
    dims = ("outlet_width", "friction", "dt")
    return xr.Dataset(
        {"phi": (dims, phi), "phi_stderr": (dims, 0.002 * np.nan_to_num(phi, nan=1.0)),
         "gamma_star_per_s_mm2": (dims, gs),
         "gamma_star_per_s_mm2_stderr": (dims, 0.003 * np.nan_to_num(gs, nan=1.0)),
         "v_c_m_per_s": (dims, vc),
         "v_c_m_per_s_stderr": (dims, 0.003 * np.nan_to_num(vc, nan=1.0))},
        coords={"outlet_width": D_MM * 1e-3, "friction": mus, "dt": dts},
    )


def test_table_one_recovers_parameters():
    table, fits = table_one(sweep(np.random.default_rng(21)))
    assert list(table.index) == list(TABLE_ONE_ROWS)
    for mu, (pa, pc, ga, gc, gamma) in TRUE.items():
        val, err = table[(mu, "value")], table[(mu, "stderr")]
        for row, true in ((0, pa), (1, pc), (2, ga), (3, gc), (6, gamma)):
            assert abs(val.iloc[row] - true) <= 4 * err.iloc[row], (mu, row, val.iloc[row])
        assert fits[mu]["gamma_star_vc"] is not None
        assert fits[mu]["phi"].chi2_dof == pytest.approx(1.0, abs=1.5)


def test_table_one_with_a_sparse_dt_gives_nan():
    table, fits = table_one(sweep(np.random.default_rng(22)), dt=5e-6)
    assert np.isnan(table[(0.5, "value")].iloc[0])
    assert fits[0.5]["phi"] is None
