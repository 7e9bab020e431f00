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

__all__ = ["OUTLET_FIELDS", "RunGeometry", "Window", "WindowBox", "parse_window_box",
           "resolve_geometry"]

#: Geometry fields a run without an outlet (a hopper, a chute, a vibrated bed) lacks.
OUTLET_FIELDS = ("outlet_width", "outlet_center_x", "base_z")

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


def resolve_geometry(
    attrs: dict[str, Any], *, outlet: bool = True, **overrides: float | None
) -> RunGeometry:
    """Build a :class:`RunGeometry` from store attrs and explicit values.

    Parameters
    ----------
    attrs : dict
        The store's attrs: ``dt``, ``gravity``, ``geometry`` {``outlet_width``,
        ``outlet_center_x``, ``base_z``}, ``material`` {``diameter``,
        ``density``, ``friction``}.
    outlet : bool
        False for a run analysed in an absolute window box (no outlet): the
        :data:`OUTLET_FIELDS` not given are NaN instead of an error.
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
    if not outlet:
        for key in OUTLET_FIELDS:
            if found[key] is None:
                found[key] = float("nan")
    missing = [k for k, v in found.items() if v is None]
    if missing:
        flags = ", ".join(f"{k}=" for k in missing)
        raise ParameterError(
            f"the store attrs (sidecar) give no {', '.join(missing)}; pass {flags} explicitly "
            "(SI units: m, kg m-3, s)"
        )
    values = {k: float(v) for k, v in found.items()}
    for key in ("outlet_width", "diameter", "density", "dt", "gravity"):
        if key in ("density", "outlet_width") and np.isnan(values[key]):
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
    box : WindowBox, optional
        Absolute bounds (m), for runs without an outlet (``--window-box``):
        they replace the outlet-relative ones, and the outlet-only
        observables (V_c, exits, flow rate, clogs) are not computed.
    """

    width: float | None = None
    height: float | None = None
    offset_x: float = 0.0
    offset_z: float = 0.0
    rule: Literal["contact", "centre"] = "contact"
    box: WindowBox | None = None

    def __post_init__(self) -> None:
        if self.rule not in ("contact", "centre"):
            raise ParameterError(f"window rule must be 'contact' or 'centre', got {self.rule!r}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ParameterError(f"window {name} must be > 0 m, got {value!r}")

    def resolve(self, geometry: RunGeometry) -> WindowBox:
        """The window's bounds in the run's coordinates."""
        if self.box is not None:
            b = self.box
            return WindowBox(b.xlo, b.xhi, b.zlo, b.zhi, self.rule, b.ylo, b.yhi)
        width = geometry.outlet_width if self.width is None else float(self.width)
        height = geometry.outlet_width if self.height is None else float(self.height)
        xmid = geometry.outlet_center_x + self.offset_x
        zlo = geometry.base_z + self.offset_z
        return WindowBox(xmid - width / 2, xmid + width / 2, zlo, zlo + height, self.rule)


@dataclass(frozen=True)
class WindowBox:
    """Window bounds (m): ``xlo < x < xhi`` and ``zlo <= z < zhi`` (and, for a 3D
    box, ``ylo <= y < yhi``); and the rule.

    A quasi-2D window (``ylo``/``yhi`` None) spans the cell's depth: its
    packing fraction is an area fraction; a 3D box's is a volume fraction.
    """

    xlo: float
    xhi: float
    zlo: float
    zhi: float
    rule: str = "contact"
    ylo: float | None = None
    yhi: float | None = None

    def __post_init__(self) -> None:
        pairs = [("x", self.xlo, self.xhi), ("z", self.zlo, self.zhi)]
        if (self.ylo is None) != (self.yhi is None):
            raise ParameterError("a window box needs both y bounds or neither")
        if self.ylo is not None:
            pairs.append(("y", self.ylo, self.yhi))
        for axis, lo, hi in pairs:
            if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
                raise ParameterError(
                    f"window box: {axis} bounds {lo!r}:{hi!r} must be finite with lo < hi (m)"
                )

    @property
    def is_3d(self) -> bool:
        """True when the box also bounds y."""
        return self.ylo is not None

    @property
    def area(self) -> float:
        """Window area in the x-z plane (m^2)."""
        return (self.xhi - self.xlo) * (self.zhi - self.zlo)

    @property
    def volume(self) -> float:
        """Box volume (m^3); NaN for a quasi-2D window."""
        if self.ylo is None or self.yhi is None:
            return float("nan")
        return self.area * (self.yhi - self.ylo)

    def contains(self, x: np.ndarray, z: np.ndarray, y: np.ndarray | None = None) -> np.ndarray:
        """Boolean mask, shape of ``x``: which points ``(x, [y,] z)`` (m) are inside.

        For a 3D box `y` is required."""
        x = np.asarray(x, dtype=np.float64)
        z = np.asarray(z, dtype=np.float64)
        inside = (x > self.xlo) & (x < self.xhi) & (z >= self.zlo) & (z < self.zhi)
        if self.ylo is not None:
            if y is None:
                raise ParameterError("a 3D window box needs the y coordinates")
            y = np.asarray(y, dtype=np.float64)
            inside &= (y >= self.ylo) & (y < self.yhi)
        return inside

    def to_dict(self) -> dict[str, Any]:
        """Plain dict, for provenance attrs."""
        return asdict(self)


def parse_window_box(text: str, rule: str = "contact") -> WindowBox:
    """A :class:`WindowBox` from ``"XLO:XHI,ZLO:ZHI"`` (quasi-2D) or
    ``"XLO:XHI,YLO:YHI,ZLO:ZHI"`` (3D), absolute, m.

    Raises
    ------
    ParameterError
        In one line, for any other form.
    """
    parts = [p.strip() for p in str(text).split(",")]
    if len(parts) not in (2, 3):
        raise ParameterError(
            f"window box {text!r}: expected XLO:XHI,ZLO:ZHI or XLO:XHI,YLO:YHI,ZLO:ZHI (m)"
        )
    ranges = []
    for p in parts:
        lo_hi = p.split(":")
        try:
            lo, hi = (float(v) for v in lo_hi)
        except ValueError:
            raise ParameterError(
                f"window box {text!r}: {p!r} is not LO:HI with two numbers (m)"
            ) from None
        ranges.append((lo, hi))
    if len(ranges) == 2:
        (xlo, xhi), (zlo, zhi) = ranges
        return WindowBox(xlo, xhi, zlo, zhi, rule)
    (xlo, xhi), (ylo, yhi), (zlo, zhi) = ranges
    return WindowBox(xlo, xhi, zlo, zhi, rule, ylo, yhi)
