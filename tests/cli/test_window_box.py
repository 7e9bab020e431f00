"""``analyze --window-box``: the paper's D x D window given as an absolute box gives the
same numbers; a run without an outlet gets null outlet values, not errors."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner
from datafiles import D6_FLOW_SIDECAR, D6_FLOW_TRAJ

from collisio.cli.main import cli, main
from collisio.observables.dataset import SUMMARY_KEYS
from collisio.observables.window import Window, resolve_geometry

pytestmark = pytest.mark.slow


def test_the_default_window_as_a_box_gives_the_same_summary(tmp_path):
    side = json.loads(D6_FLOW_SIDECAR.read_text())
    geo = resolve_geometry({"dt": side["dt"], "geometry": side["geometry"],
                            "material": side["material"]})
    b = Window().resolve(geo)
    spec = f"{b.xlo!r}:{b.xhi!r},{b.zlo!r}:{b.zhi!r}"
    out = tmp_path / "o"
    runs = []
    for extra in ([], ["--window-box", spec]):
        res = CliRunner().invoke(cli, ["analyze", str(D6_FLOW_TRAJ), "-o", str(out), "--json",
                                       *extra])
        assert res.exit_code == 0, (res.output, res.exception)
        runs.append(json.loads(res.stdout))
    plain, boxed = runs
    assert boxed["collisions_in_window"] > 0 and boxed["v_c_m_per_s"] is not None  # has outlet
    # the counts, phi, rates and lags are identical; Gamma* and T_L* divide by the box's
    # area (xhi - xlo)(zhi - zlo) instead of D^2: equal to the last bit or two
    normalized = {"gamma_star_per_s_mm2", "gamma_star_per_s_mm2_stderr", "t_l_star",
                  "t_l_star_stderr"}
    for k in SUMMARY_KEYS:
        if k in normalized:
            assert boxed[k] == pytest.approx(plain[k], rel=1e-14), k
        else:
            assert boxed[k] == plain[k], k


@pytest.mark.parametrize(("spec", "why"), [("1:2", "expected XLO:XHI,ZLO:ZHI"),
                                           ("0:1,1:0", "z bounds 1.0:0.0")])
def test_bad_window_box_is_one_line_exit_2(tmp_path, capsys, spec, why):
    code = main(["analyze", str(D6_FLOW_TRAJ), "-o", str(tmp_path / "o"), "--window-box", spec])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--window-box" in err[0] and why in err[0]


@pytest.mark.parametrize("where", [["--window-box", "0:0.01,0:0.01"],
                                   ["--outlet-width", "0.003", "--outlet-center", "0.005",
                                    "--base-z", "0.001"]])
def test_a_dump_without_velocities_gives_null_temperature_not_a_traceback(tmp_path, where):
    """LAMMPS's ``unwrapped.dump`` (21 frames, no vx vy vz): phi from the positions, the
    granular temperature and V_c NaN with one warning (block_average refused the NaN)."""
    from datafiles import LAMMPS_FEATURES

    res = CliRunner().invoke(cli, ["analyze", str(LAMMPS_FEATURES / "unwrapped.dump"), "-o",
                                   str(tmp_path / "o"), "--dt", "1e-5", "--density", "2500",
                                   "--json", *where])
    assert res.exit_code == 0, (res.output, res.exception)
    out = json.loads(res.stdout)
    assert out["n_frames"] == 21 and 0 < out["phi"] < 1
    assert out["granular_temperature"] is None and out["v_c_m_per_s"] is None
    assert any("without velocities" in w for w in out["warnings"])
