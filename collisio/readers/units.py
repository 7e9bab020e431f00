"""LAMMPS ``units`` styles and their SI factors, for dumps that declare them.

LAMMPS writes ``ITEM: UNITS`` (``dump_modify units yes``) once, before the
first frame of a file, with the style of the ``units`` command.  The readers
convert the columns whose dimension is known from their LAMMPS name to SI;
``lj`` (reduced, dimensionless) and ``electron`` dumps are refused: collisio
would need the run's own scales to give them physical values.

======== ============ =================== ========== =================================
style    length (m)   mass (kg)           time (s)   force (N)
======== ============ =================== ========== =================================
si       1            1                   1          1
cgs      1e-2         1e-3                1          1e-5 (dyne)
micro    1e-6         1e-15 (picogram)    1e-6       1e-9 (picogram-micrometer/us^2)
nano     1e-9         1e-21 (attogram)    1e-9       1e-12 (attogram-nanometer/ns^2)
real     1e-10        1e-3 / N_A          1e-15      4184 / N_A / 1e-10 (kcal/mol/A)
metal    1e-10        1e-3 / N_A          1e-12      1.602176634e-19 / 1e-10 (eV/A)
======== ============ =================== ========== =================================

(LAMMPS's ``units`` documentation; N_A = 6.02214076e23 /mol.)
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DIMENSIONS", "STYLES", "UnitStyle", "refusal", "unit_style"]

_NA = 6.02214076e23


@dataclass(frozen=True, slots=True)
class UnitStyle:
    """SI value of one unit of length, mass, time and force of a LAMMPS style."""

    name: str
    length: float
    mass: float
    time: float
    force: float

    def factor(self, dimension: str) -> float:
        """SI value of one unit of `dimension` (a key of :data:`DIMENSIONS` values)."""
        L, M, T, F = self.length, self.mass, self.time, self.force
        return {
            "1": 1.0,
            "length": L,
            "velocity": L / T,
            "force": F,
            "mass": M,
            "1/time": 1.0 / T,
            "torque": F * L,
            "angmom": F * L * T,
        }[dimension]

    @property
    def is_si(self) -> bool:
        """True when every factor is 1."""
        return self.name == "si"


STYLES: dict[str, UnitStyle] = {
    s.name: s
    for s in (
        UnitStyle("si", 1.0, 1.0, 1.0, 1.0),
        UnitStyle("cgs", 1e-2, 1e-3, 1.0, 1e-5),
        UnitStyle("micro", 1e-6, 1e-15, 1e-6, 1e-9),
        UnitStyle("nano", 1e-9, 1e-21, 1e-9, 1e-12),
        UnitStyle("real", 1e-10, 1e-3 / _NA, 1e-15, 4184.0 / _NA / 1e-10),
        UnitStyle("metal", 1e-10, 1e-3 / _NA, 1e-12, 1.602176634e-19 / 1e-10),
    )
}
"""The styles collisio converts."""

#: Dimension of the ``dump custom`` columns collisio converts (by LAMMPS name).
DIMENSIONS: dict[str, str] = {
    **dict.fromkeys("id type mol proc procp1 ix iy iz xs ys zs xsu ysu zsu".split(), "1"),
    **dict.fromkeys("x y z xu yu zu radius diameter".split(), "length"),
    **dict.fromkeys("vx vy vz".split(), "velocity"),
    **dict.fromkeys("fx fy fz".split(), "force"),
    "mass": "mass",
    **dict.fromkeys("omegax omegay omegaz".split(), "1/time"),
    **dict.fromkeys("tqx tqy tqz".split(), "torque"),
    **dict.fromkeys("angmomx angmomy angmomz".split(), "angmom"),
}

_REFUSED = {
    "lj": "reduced (dimensionless) Lennard-Jones units",
    "electron": "atomic (Hartree) units",
}


def refusal(style: str) -> str | None:
    """Why a style cannot be converted (one line), or None when it can."""
    if style in STYLES:
        return None
    what = _REFUSED.get(style)
    known = ", ".join(STYLES)
    if what is not None:
        return (
            f"the dump is in LAMMPS 'units {style}' ({what}); collisio needs physical "
            f"units: rerun with one of {known}"
        )
    return f"unknown LAMMPS units style {style!r} (collisio converts {known})"


def unit_style(style: str) -> UnitStyle:
    """The :class:`UnitStyle` of a LAMMPS style name.

    Raises
    ------
    KeyError
        With the one-line :func:`refusal` when the style is not converted.
    """
    why = refusal(style)
    if why is not None:
        raise KeyError(why)
    return STYLES[style]
