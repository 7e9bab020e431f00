"""``collisio.readers.log.read_log``: units, timestep, density and gravity from a run's log."""

from __future__ import annotations

import pytest

from collisio.errors import ParameterError
from collisio.readers.log import read_log
from tests.datafiles import D3_CLOG_RUN


def test_the_fixtures_liggghts_log():
    log = read_log(D3_CLOG_RUN / "log.liggghts")
    assert log.units == "si"
    assert (log.timestep(), log.density(), log.gravity()) == (1e-5, 2500.0, 9.81)
    assert log.densities == {2500.0: 58}  # the particletemplate/sphere line


def _variant(tmp_path, old: str, new: str):
    text = (D3_CLOG_RUN / "log.liggghts").read_text()
    assert old in text
    path = tmp_path / "log.liggghts"
    path.write_text(text.replace(old, new))
    return read_log(path)


@pytest.mark.parametrize("line", [
    "set type 1 density 2600.0",  # LAMMPS granular
    "set group all density ${rho}\nset group all density 2600.0",  # echo, then substituted
    "fix dens all property/global density peratomtype 2600.0",
])
def test_other_ways_of_setting_the_density(tmp_path, line):
    log = _variant(tmp_path, "density constant 2500.0", "density uniform 0 1\n" + line)
    assert log.density() == 2600.0


def test_several_densities_give_none_and_lj_units_an_error(tmp_path):
    log = _variant(tmp_path, "radius constant 0.0005", "radius constant 0.0005\n"
                   "fix pts2 all particletemplate/sphere 1 atom_type 1 density constant 1000 "
                   "radius constant 0.0005")
    assert log.density() is None  # a mixture: pass --density
    log = _variant(tmp_path, "units           si", "units           lj")
    with pytest.raises(ParameterError, match="units lj"):
        log.density()
    with pytest.raises(ParameterError, match="pass --dt"):
        log.timestep()
