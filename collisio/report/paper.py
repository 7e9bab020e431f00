"""The published values of R. Arévalo, PRE 105, 044901 (2022), for comparison.

Table I gives the parameters of Eq. (12), ``f(D) = a (1 + b exp(-x / c))``,
fitted to φ(D) (Fig. 4 inset), Γ*(D) (Fig. 5a) and Γ*(V_c) (Fig. 5b), and γ of
``V_c = sqrt(γ g D)`` (Fig. 5c), for three friction coefficients.  The values
are kept in the paper's units (mm, s⁻¹ mm⁻², m/s) and labelled with them.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TableRow", "TABLE_I", "FRICTIONS", "PAPER_CITATION", "PAPER_SETUP"]

PAPER_CITATION = (
    "R. Arévalo, Collisional regime during the discharge of a two-dimensional silo, "
    "Phys. Rev. E 105, 044901 (2022)"
)

#: The paper's set-up, in the paper's words and units.
PAPER_SETUP = (
    "quasi-2D silo W = 50 d, H = 100 d (200 d for large D), depth 1.1 d, d = 1 mm, "
    "ρ = 2500 kg/m³, Hertz + tangential history, Y = 5e6 Pa, ν = 0.45, e = 0.3, dt = 1e-5 s; "
    "collisions over 20,000 consecutive frames"
)

#: Friction coefficients of Table I's columns.
FRICTIONS: tuple[float, ...] = (0.25, 0.5, 0.75)


@dataclass(frozen=True)
class TableRow:
    """One row of Table I.

    Attributes
    ----------
    key : str
        Machine name, ``"<fit>.<parameter>"`` (e.g. ``"phi_D.a"``).
    fit : str
        Which fit: ``"phi_D"`` (Eq. 12 on φ(D)), ``"gamma_star_D"`` (Γ*(D)),
        ``"gamma_star_vc"`` (Γ*(V_c)), ``"vc_D"`` (V_c = √(γ g D)).
    parameter : str
        ``"a"``, ``"c"`` or ``"gamma"``.
    label : str
        Human label (Unicode).
    units : str
        The paper's units for the value (``"1"`` for dimensionless).
    values : tuple of float
        The published values for μ = 0.25, 0.5, 0.75.
    """

    key: str
    fit: str
    parameter: str
    label: str
    units: str
    values: tuple[float, float, float]


TABLE_I: tuple[TableRow, ...] = (
    TableRow("phi_D.a", "phi_D", "a", "φ(D): a", "1", (0.758, 0.725, 0.714)),
    TableRow("phi_D.c", "phi_D", "c", "φ(D): c", "mm", (2.74, 2.14, 2.32)),
    TableRow("gamma_star_D.a", "gamma_star_D", "a", "Γ*(D): a", "s⁻¹ mm⁻²",
             (759.8, 698.7, 670.5)),
    TableRow("gamma_star_D.c", "gamma_star_D", "c", "Γ*(D): c", "mm", (1.85, 2.65, 2.15)),
    TableRow("gamma_star_vc.a", "gamma_star_vc", "a", "Γ*(V_c): a", "s⁻¹ mm⁻²",
             (783.2, 726.9, 697.3)),
    TableRow("gamma_star_vc.c", "gamma_star_vc", "c", "Γ*(V_c): c", "m/s", (0.073, 0.075, 0.053)),
    TableRow("vc_D.gamma", "vc_D", "gamma", "V_c = √(γ g D): γ", "1", (1.097, 0.993, 0.871)),
)
