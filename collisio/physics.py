"""Contact physics shared by the decks (parameter checks) and the events (data-quality guards).

The collision duration of two equal spheres under Hertz contact is

    t_c = 2.87 * (m*^2 / (R* Y*^2 v))^(1/5)

with the effective mass ``m* = m/2``, radius ``R* = R/2`` and modulus
``Y* = Y / (2 (1 - nu^2))`` (``v`` the normal impact speed).  With the paper's
values (d = 1 mm, rho = 2500 kg/m^3, Y = 5e6 Pa, nu = 0.45) it is about
2.0e-4 s at 0.1 m/s.
"""

from __future__ import annotations

import math

__all__ = ["CLOG_ENERGY", "REFERENCE_SPEED", "STANDARD_GRAVITY", "hertz_contact_time"]

#: Impact speed used for t_c when none is given, m/s (typical near the outlet).
REFERENCE_SPEED = 0.1

#: Standard gravity, m/s^2 (the decks' g along -z; used where a run records none).
STANDARD_GRAVITY = 9.81

#: The paper's clog threshold on the kinetic energy of the dumped grains, J.
CLOG_ENERGY = 1e-10


def hertz_contact_time(diameter: float, density: float, youngs_modulus: float,
                       poisson_ratio: float, speed: float = REFERENCE_SPEED) -> float:
    """Hertz contact duration of two equal spheres, s.

    Parameters
    ----------
    diameter : float
        Sphere diameter, m.
    density : float
        kg/m^3.
    youngs_modulus : float
        Pa.
    poisson_ratio : float
        Dimensionless.
    speed : float
        Normal impact speed, m/s.
    """
    from collisio.errors import ParameterError

    for name, v in (("diameter", diameter), ("density", density),
                    ("youngs_modulus", youngs_modulus), ("speed", speed)):
        if not (v > 0 and math.isfinite(v)):
            raise ParameterError(f"{name} must be positive and finite, got {v}")
    if not (-1 < poisson_ratio < 0.5):
        raise ParameterError(f"poisson_ratio must lie in (-1, 0.5), got {poisson_ratio}")
    r = diameter / 2
    m = density * 4.0 / 3.0 * math.pi * r**3
    m_eff = m / 2
    r_eff = r / 2
    y_eff = youngs_modulus / (2 * (1 - poisson_ratio**2))
    return 2.87 * (m_eff**2 / (r_eff * y_eff**2 * speed)) ** 0.2
