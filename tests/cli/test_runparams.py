"""Where dt and the geometry come from: flags, sidecar, or the LIGGGHTS/LAMMPS log."""

from __future__ import annotations

import json

import numpy as np
import pytest

from collisio.errors import ParameterError
from collisio.readers import Frame, write_dump
from collisio.readers.log import find_log, timestep_from_log
from collisio.workflows.parameters import resolve_run_parameters

# The echo LIGGGHTS 3.8 writes for `variable dt equal 2.5e-6` + `timestep ${dt}`
# (captured from /usr/bin/liggghts on this machine).
LIGGGHTS_LOG = """LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2022-01-26-19:42:32 by buildd)
variable dt equal 2.5e-6
atom_style sphere
region box block 0 1 0 1 0 1
create_box 1 box
Created orthogonal box = (0 0 0) to (1 1 1)
timestep ${dt}
timestep 2.5e-06
"""


def _dump(folder, radius=5e-4):
    """A real one-frame dump (two particles of the given radius) via collisio's writer."""
    ids = np.array([1, 2], dtype=np.int64)
    cols = {"id": ids, "type": np.ones(2, dtype=np.int64),
            "x": np.array([1.1e-3, 3.3e-3]), "y": np.array([5.5e-4, 5.5e-4]),
            "z": np.array([2.2e-3, 2.2e-3]), "radius": np.asarray(radius) * np.ones(2)}
    frame = Frame(step=0, box=np.array([[0, 0.02], [0, 0.0011], [-0.004, 0.04]]),
                  periodic=(False, False, True), ids=ids, columns=cols)
    p = folder / "dump.liggghts"
    write_dump(p, frame)
    return p


def test_timestep_from_liggghts_echo(tmp_path):
    (tmp_path / "log.liggghts").write_text(LIGGGHTS_LOG)
    assert timestep_from_log(tmp_path / "log.liggghts") == 2.5e-6


def test_timestep_with_comment_and_repeat(tmp_path):
    p = tmp_path / "log.liggghts"
    p.write_text("LIGGGHTS (3.8)\ntimestep 1e-5  # paper\nrun 10\ntimestep 1e-05\n")
    assert timestep_from_log(p) == 1e-5


def test_two_timesteps_is_an_error(tmp_path):
    p = tmp_path / "log.liggghts"
    p.write_text("LIGGGHTS (3.8)\ntimestep 1e-5\ntimestep 5e-6\n")
    with pytest.raises(ParameterError, match=r"several time steps .*line 2.*line 3.*--dt"):
        timestep_from_log(p)


def test_lammps_default_units_are_not_si(tmp_path):
    p = tmp_path / "log.lammps"
    p.write_text("LAMMPS (2 Aug 2023)\ntimestep 0.005\n")
    with pytest.raises(ParameterError, match="units lj"):
        timestep_from_log(p)


def test_lammps_si_units_accepted(tmp_path):
    p = tmp_path / "log.lammps"
    p.write_text("LAMMPS (2 Aug 2023)\nunits si\ntimestep 1e-6\n")
    assert timestep_from_log(p) == 1e-6


def test_log_without_timestep(tmp_path):
    p = tmp_path / "log.liggghts"
    p.write_text("LIGGGHTS (3.8)\nrun 10\n")
    with pytest.raises(ParameterError, match="no numeric 'timestep'.*--dt"):
        timestep_from_log(p)


def test_find_log_order(tmp_path):
    d = _dump(tmp_path)
    assert find_log([d]) is None
    (tmp_path / "run.log").write_text("x")
    assert find_log([d]) == (tmp_path / "run.log").resolve()
    (tmp_path / "other.log").write_text("x")
    assert find_log([d]) is None  # two *.log: ambiguous
    (tmp_path / "log.lammps").write_text("x")
    assert find_log([d]).name == "log.lammps"
    (tmp_path / "log.liggghts").write_text("x")
    assert find_log([d]).name == "log.liggghts"


def test_flags_only(tmp_path):
    d = _dump(tmp_path)
    p = resolve_run_parameters([d], dt=1e-5, outlet_width=0.003, outlet_center=0.01, base_z=0.0,
                               density=2500.0)
    assert (p.dt, p.outlet_width, p.outlet_center_x, p.base_z) == (1e-5, 0.003, 0.01, 0.0)
    assert (p.diameter, p.density, p.sources["diameter"]) == (1e-3, 2500.0, "dump radius")
    assert p.friction != p.friction  # NaN: unknown
    assert {k: v for k, v in p.sources.items() if k != "diameter"} == dict.fromkeys(
        ("outlet_width", "outlet_center_x", "base_z", "density", "dt"), "flag")
    assert p.overrides() == {"dt": 1e-5, "outlet_width": 0.003, "outlet_center_x": 0.01,
                             "base_z": 0.0, "diameter": 1e-3, "density": 2500.0}


def test_polydisperse_dump_needs_diameter(tmp_path):
    d = _dump(tmp_path, radius=np.array([5e-4, 6e-4]))
    with pytest.raises(ParameterError, match=r"no run.json sidecar beside .*; pass --diameter"):
        resolve_run_parameters([d], dt=1e-5, outlet_width=0.003, outlet_center=0.01,
                               base_z=0.0, density=2500.0)


def test_dt_from_log_beside_dumps(tmp_path):
    d = _dump(tmp_path)
    (tmp_path / "log.liggghts").write_text(LIGGGHTS_LOG)
    p = resolve_run_parameters([d], outlet_width=0.003, outlet_center=0.01, base_z=0.0,
                               density=2500.0)
    assert p.dt == 2.5e-6
    assert p.sources["dt"].startswith("log ")


def test_missing_everything_names_the_flags(tmp_path):
    d = _dump(tmp_path)
    with pytest.raises(ParameterError) as info:
        resolve_run_parameters([d], outlet_width=0.003)
    msg = str(info.value)
    assert "no run.json sidecar" in msg
    for flag in ("--dt (s)", "--outlet-center (m)", "--base-z (m)"):
        assert flag in msg
    assert "--outlet-width" not in msg and "--diameter" not in msg  # given / from the dump
    assert "--density" not in msg  # only the mass needs it: never asked for up front


def test_negative_dt_rejected(tmp_path):
    with pytest.raises(ParameterError, match="--dt must be positive"):
        resolve_run_parameters([_dump(tmp_path)], dt=-1.0)


def _sidecar(folder, **geometry):
    geo = {"silo_width": 0.02, "depth": 0.0011, "outlet_width": 0.003,
           "outlet_center_x": 0.01, "base_z": 0.0}
    geo.update(geometry)
    info = {
        "sidecar_version": 1, "geometry": geo,
        "material": {"diameter": 1e-3, "density": 2500.0, "youngs_modulus": 5e6,
                     "poisson_ratio": 0.45, "restitution": 0.3, "friction": 0.5},
        "dt": 1e-5, "gravity": 9.81, "dumps": {"trajectory": {"interval": 1}}, "clogs": [],
        "liggghts": {"version": "3.8.0", "command": ["liggghts"]},
    }
    (folder / "run.json").write_text(json.dumps(info))


def test_sidecar_then_flag_override(tmp_path):
    d = _dump(tmp_path)
    _sidecar(tmp_path)
    p = resolve_run_parameters([d])
    assert (p.dt, p.outlet_width, p.outlet_center_x, p.base_z) == (1e-5, 0.003, 0.01, 0.0)
    assert set(p.sources.values()) == {"sidecar"} and len(p.sources) == 8  # gravity too
    assert (p.diameter, p.density, p.friction) == (1e-3, 2500.0, 0.5)
    assert p.material()["youngs_modulus"] == 5e6 and p.geometry()["silo_width"] == 0.02
    q = resolve_run_parameters([d], dt=5e-6, base_z=0.001)
    assert (q.dt, q.base_z, q.sources["dt"], q.sources["outlet_width"]) == (
        5e-6, 0.001, "flag", "sidecar")
    assert q.geometry()["base_z"] == 0.001


def test_provenance_names_the_source_and_file(tmp_path):
    d = _dump(tmp_path)
    (tmp_path / "log.liggghts").write_text(LIGGGHTS_LOG)
    p = resolve_run_parameters([d], outlet_width=0.003, outlet_center=0.01, base_z=0.0,
                               density=2500.0)
    prov = p.provenance
    assert prov["dt"] == {"value": 2.5e-6, "source": "log",
                          "file": str((tmp_path / "log.liggghts").resolve())}
    assert prov["outlet_width"] == {"value": 0.003, "source": "flag", "file": None}
    assert prov["diameter"] == {"value": 1e-3, "source": "dump", "file": None}
    _sidecar(tmp_path)
    q = resolve_run_parameters([d], base_z=0.001)
    assert q.provenance["dt"] == {"value": 1e-5, "source": "sidecar",
                                  "file": str(tmp_path / "run.json")}
    assert q.provenance["base_z"]["source"] == "flag"


def test_moved_names_resolve_with_a_deprecation_warning():
    import collisio.cli.runparams as old
    from collisio.readers.log import find_log
    from collisio.workflows.parameters import RunParameters

    with pytest.warns(DeprecationWarning, match="collisio.workflows.parameters"):
        assert old.RunParameters is RunParameters
    with pytest.warns(DeprecationWarning, match="collisio.readers.log"):
        assert old.find_log is find_log
    with pytest.raises(AttributeError):
        old.no_such_name  # noqa: B018
    import collisio.events
    from collisio.workflows import extraction

    with pytest.warns(DeprecationWarning, match="collisio.workflows.extraction"):
        assert collisio.events.run is extraction.run
