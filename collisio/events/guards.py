"""Data-quality guards: the Hertz contact time against the dump interval.

The collision duration of two equal spheres under Hertz contact is

    t_c = 2.87 * (m*^2 / (R* Y*^2 v))^(1/5)

with the effective mass ``m* = m/2``, radius ``R* = R/2`` and modulus
``Y* = Y / (2 (1 - nu^2))`` (``v`` the normal impact speed).  With the paper's
values (d = 1 mm, rho = 2500 kg/m^3, Y = 5e6 Pa, nu = 0.45) it is about
2.0e-4 s at 0.1 m/s.

A contact lasting ``t_c`` is seen by frames ``Delta = interval * dt`` apart
only if a frame falls inside it.  For a contact whose start is uniform
relative to the frame grid, the probability of falling between two frames is
``max(0, 1 - t_c / Delta)``: that is the missed fraction reported.  The guard
warns whenever ``Delta > t_c / 10`` (frames not much shorter than a contact:
durations and peak overlaps are then coarse even if no contact is missed).
"""

from __future__ import annotations

import warnings

from collisio.physics import REFERENCE_SPEED, hertz_contact_time

__all__ = ["DataQualityWarning", "REFERENCE_SPEED", "check_dump_interval",
           "hertz_contact_time", "missed_fraction"]


class DataQualityWarning(UserWarning):
    """The dumps limit what can be measured (interval, precision, gaps)."""


def missed_fraction(frame_spacing: float, contact_time: float) -> float:
    """Fraction of contacts of duration ``contact_time`` that fall between two frames."""
    if frame_spacing <= 0:
        return 0.0
    return max(0.0, 1.0 - contact_time / frame_spacing)


def check_dump_interval(dump_interval: int, dt: float, material: dict | None,
                        speed: float = REFERENCE_SPEED) -> dict:
    """Compare the frame spacing with t_c and warn when it is not much shorter.

    Parameters
    ----------
    dump_interval : int
        Steps between frames.
    dt : float
        Time step, s.
    material : dict or None
        Sidecar ``material`` (``diameter``, ``density``, ``youngs_modulus``,
        ``poisson_ratio``); None skips the check.
    speed : float
        Impact speed for t_c, m/s.

    Returns
    -------
    dict
        ``{"contact_time": t_c or None, "frame_spacing": s, "missed_fraction": f or None}``.
    """
    spacing = dump_interval * dt
    out: dict = {"contact_time": None, "frame_spacing": spacing, "missed_fraction": None,
                 "reference_speed": speed}
    keys = ("diameter", "density", "youngs_modulus", "poisson_ratio")
    if not material or any(material.get(k) is None for k in keys):
        return out
    tc = hertz_contact_time(*(float(material[k]) for k in keys), speed=speed)
    f = missed_fraction(spacing, tc)
    out["contact_time"] = tc
    out["missed_fraction"] = f
    if spacing > tc / 10:
        warnings.warn(
            f"frames are {dump_interval} steps x {dt:g} s = {spacing:.3g} s apart, not much "
            f"shorter than the Hertz contact time t_c = {tc:.3g} s (at {speed:g} m/s): about "
            f"{100 * f:.0f} % of collisions fall between frames and are missed, and durations "
            "and peak overlaps are coarse; dump every step (or at most t_c/10) to resolve them",
            DataQualityWarning, stacklevel=3)
    return out
