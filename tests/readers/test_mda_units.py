"""The MDAnalysis plug-in's units (lengthunit/timeunit, defaults from ITEM: UNITS) and errors."""

from __future__ import annotations

import numpy as np
import pytest
from datafiles import LAMMPS_FEATURES as F

from collisio.errors import DumpFormatError, ParameterError
from collisio.readers import open_dump

mda = pytest.importorskip("MDAnalysis")
from collisio.readers.mda import FORCE_FACTOR, LiggghtsReader  # noqa: E402


def _universe(path, **kw):
    return mda.Universe(str(path), format="LIGGGHTS", to_guess=(), **kw)


def test_real_dump_defaults_to_angstrom_and_femtoseconds():
    path = F / "real.dump"
    raw = open_dump(str(path), to_si=False)
    u = _universe(path)
    for k, ts in enumerate(u.trajectory):
        f = raw[k]
        origin = f.box[:, 0]
        assert np.allclose(ts.positions, f.positions - origin, atol=1e-5)  # float32
        assert np.allclose(ts.velocities, f.velocities * 1000.0, rtol=1e-6)  # A/fs -> A/ps
        assert ts.time == pytest.approx(f.time / 1000.0)  # ITEM: TIME in fs -> ps
    na = 6.02214076e23
    kcal = 4184.0 / na / 1e-10  # kcal/(mol A) in N
    ts = u.trajectory[0]
    assert np.allclose(ts.forces[:, 0], raw[0].columns["fx"] * kcal * FORCE_FACTOR,
                       rtol=1e-5, atol=1e-6)
    assert np.array_equal(u.atoms.masses, np.full(32, 39.948))  # g/mol is MDAnalysis's u


def test_si_dump_defaults_to_metres_and_seconds():
    path = F / "si_units_time.dump"
    u = _universe(path)
    f = open_dump(str(path))[3]
    ts = u.trajectory[3]
    assert np.allclose(ts.positions, (f.positions - f.box[:, 0]) * 1e10, rtol=1e-6)
    assert ts.time == pytest.approx(f.time * 1e12)  # s -> ps
    assert np.allclose(u.atoms.radii, 0.0005e10)


def test_lengthunit_and_timeunit_override_the_defaults():
    path = F / "real.dump"
    u = _universe(path, lengthunit="nm", timeunit="ps")
    f = open_dump(str(path), to_si=False)[0]
    ts = u.trajectory[0]
    assert np.allclose(ts.positions, (f.positions - f.box[:, 0]) * 10.0, rtol=1e-6)
    assert np.allclose(ts.velocities, f.velocities * 10.0, rtol=1e-6)  # nm/ps -> A/ps


def test_a_dump_without_units_is_read_as_liggghts_si():
    u = _universe(F / "one_frame.dump")
    f = open_dump(str(F / "one_frame.dump"))[0]
    assert np.allclose(u.atoms.positions, (f.positions - f.box[:, 0]) * 1e10, rtol=1e-6)
    assert u.trajectory.ts.time == 0.0


def test_lj_needs_both_units():
    with pytest.raises(DumpFormatError, match="pass lengthunit= and timeunit="):
        LiggghtsReader(str(F / "lj.dump"))
    r = LiggghtsReader(str(F / "lj.dump"), lengthunit="Angstrom", timeunit="ps")
    f = open_dump(str(F / "lj.dump"), to_si=False)[0]
    assert np.allclose(r.ts.positions, f.positions - f.box[:, 0], atol=1e-6)


@pytest.mark.parametrize(("kw", "what"), [({"lengthunit": "furlong"}, "lengthunit='furlong'"),
                                          ({"timeunit": "m"}, "timeunit='m'")])
def test_bad_units_are_a_parameter_error(kw, what):
    with pytest.raises(ParameterError, match=what):
        LiggghtsReader(str(F / "real.dump"), **kw)


@pytest.mark.parametrize(
    ("name", "text", "match"),
    [
        ("empty.dump", "", "the file is empty"),
        ("nox.dump",
         "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n"
         "0 1\nITEM: ATOMS id vx\n1 0.5\n", "missing required column"),
        ("cut.dump", "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n5\nITEM: BOX BOUNDS pp pp pp\n"
         "0 1\n0 1\n0 1\nITEM: ATOMS id x y z\n1 0.5 0.5 0.5\n", "no complete frame"),
    ],
)
def test_file_problems_are_dump_format_errors(tmp_path, name, text, match):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(DumpFormatError, match=match):
        LiggghtsReader(str(path))
    with pytest.raises(ValueError) as e:  # MDAnalysis wraps its topology parser's errors
        _universe(path)
    assert isinstance(e.value, DumpFormatError) or isinstance(e.value.__context__,
                                                              DumpFormatError)


def test_general_triclinic_through_mdanalysis():
    with pytest.raises(DumpFormatError, match="general triclinic"):
        LiggghtsReader(str(F / "general.dump"))
