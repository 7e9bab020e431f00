"""Run geometry and the observation window.

The geometry comes from the store's attrs (the sidecar's ``geometry`` and
``material``), and any value can be given explicitly for dumps without one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from collisio.errors import ParameterError
from collisio.physics import STANDARD_GRAVITY

__all__ = ["RunGeometry", "Window", "WindowBox", "resolve_geometry"]

@dataclass(frozen=True)
class RunGeometry:
    """The numbers of one run that the observables need, all SI.

    Attributes
    ----------
    outlet_width : float
        Outlet width D (m).
    outlet_center_x : float
        x of the outlet centre (m).
    base_z : float
        z of the silo base (m).
    diameter : float
        Particle diameter d (m).
    density : float
        Particle material density rho (kg m^-3); NaN when unknown (then the
        mass flow rate is NaN).
    dt : float
        Integration time step (s).
    friction : float
        Particle friction coefficient mu (1); NaN when unknown.
    gravity : float
        Gravitational acceleration g (m s^-2).
    """

    outlet_width: float
    outlet_center_x: float
    base_z: float
    diameter: float
    density: float
    dt: float
    friction: float = float("nan")
    gravity: float = STANDARD_GRAVITY

    @property
    def particle_mass(self) -> float:
        """Mass of one sphere, ``rho pi d^3 / 6`` (kg)."""
        return float(self.density * np.pi * self.diameter**3 / 6.0)


def resolve_geometry(attrs: dict[str, Any], **overrides: float | None) -> RunGeometry:
    """Build a :class:`RunGeometry` from store attrs and explicit values.

    Parameters
    ----------
    attrs : dict
        The store's attrs: ``dt``, ``gravity``, ``geometry`` {``outlet_width``,
        ``outlet_center_x``, ``base_z``}, ``material`` {``diameter``,
        ``density``, ``friction``}.
    **overrides : float or None
        Any field of :class:`RunGeometry`; a value that is not None wins over
        the attrs.

    Returns
    -------
    RunGeometry

    Raises
    ------
    ParameterError
        A required value is in neither, or a value is not positive.
    """
    geom = attrs.get("geometry") or {}
    mat = attrs.get("material") or {}
    found: dict[str, Any] = {
        "outlet_width": geom.get("outlet_width"),
        "outlet_center_x": geom.get("outlet_center_x"),
        "base_z": geom.get("base_z"),
        "diameter": mat.get("diameter"),
        "density": mat.get("density"),
        "dt": attrs.get("dt"),
        "friction": mat.get("friction"),
        "gravity": attrs.get("gravity"),
    }
    unknown = set(overrides) - set(found)
    if unknown:
        raise ParameterError(f"unknown geometry keyword(s) {sorted(unknown)}")
    for key, value in overrides.items():
        if value is not None:
            found[key] = value
    if found["friction"] is None:
        found["friction"] = float("nan")
    if found["density"] is None:
        # Only the mass flow rate needs it: NaN there, said in the warnings.
        found["density"] = float("nan")
    if found["gravity"] is None:
        found["gravity"] = STANDARD_GRAVITY
    missing = [k for k, v in found.items() if v is None]
    if missing:
        flags = ", ".join(f"{k}=" for k in missing)
        raise ParameterError(
            f"the store attrs (sidecar) give no {', '.join(missing)}; pass {flags} explicitly "
            "(SI units: m, kg m-3, s)"
        )
    values = {k: float(v) for k, v in found.items()}
    for key in ("outlet_width", "diameter", "density", "dt", "gravity"):
        if key == "density" and np.isnan(values[key]):
            continue
        if not values[key] > 0:
            raise ParameterError(f"{key} must be > 0, got {values[key]!r}")
    return RunGeometry(**values)


@dataclass(frozen=True)
class Window:
    """The observation window, relative to the outlet.

    Parameters
    ----------
    width, height : float or None
        Window size (m); None means the outlet width D (the paper's D x D).
    offset_x : float
        Shift of the window centre from the outlet centre along x (m).
    offset_z : float
        Shift of the window bottom above the base (m).
    rule : {"contact", "centre"}
        A collision is in the window when its contact point is inside
        (``"contact"``, the default) or when at least one of the two centres
        is inside (``"centre"``).
    """

    width: float | None = None
    height: float | None = None
    offset_x: float = 0.0
    offset_z: float = 0.0
    rule: Literal["contact", "centre"] = "contact"

    def __post_init__(self) -> None:
        if self.rule not in ("contact", "centre"):
            raise ParameterError(f"window rule must be 'contact' or 'centre', got {self.rule!r}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ParameterError(f"window {name} must be > 0 m, got {value!r}")

    def resolve(self, geometry: RunGeometry) -> WindowBox:
        """The window's bounds in the run's coordinates."""
        width = geometry.outlet_width if self.width is None else float(self.width)
        height = geometry.outlet_width if self.height is None else float(self.height)
        xmid = geometry.outlet_center_x + self.offset_x
        zlo = geometry.base_z + self.offset_z
        return WindowBox(xmid - width / 2, xmid + width / 2, zlo, zlo + height, self.rule)


@dataclass(frozen=True)
class WindowBox:
    """Window bounds (m): ``xlo < x < xhi`` and ``zlo <= z < zhi``; and the rule."""

    xlo: float
    xhi: float
    zlo: float
    zhi: float
    rule: str = "contact"

    @property
    def area(self) -> float:
        """Window area (m^2)."""
        return (self.xhi - self.xlo) * (self.zhi - self.zlo)

    def contains(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Boolean mask, shape of ``x``: which points ``(x, z)`` (m) are inside."""
        x = np.asarray(x, dtype=np.float64)
        z = np.asarray(z, dtype=np.float64)
        return (x > self.xlo) & (x < self.xhi) & (z >= self.zlo) & (z < self.zhi)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict, for provenance attrs."""
        return asdict(self)
