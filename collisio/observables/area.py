"""Exact area of intersection of disks with an axis-aligned rectangle.

The packing fraction of the paper is an *area* fraction: a sphere of radius
``r`` whose centre lies in the plane of the window cuts it in a disk of radius
``r``.  :func:`disk_rectangle_area` gives the exact area of that disk inside the
window (closed form, vectorized, no sampling).
"""

from __future__ import annotations

import numpy as np

__all__ = ["disk_rectangle_area", "sphere_box_volume"]


def _half_chord(x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``sqrt(r^2 - x^2)`` as ``sqrt((r - x)(r + x))``: accurate near ``|x| = r``."""
    return np.sqrt(np.maximum((r - x) * (r + x), 0.0))


def _antiderivative(x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``G(x) = int_0^x sqrt(r^2 - t^2) dt`` for ``|x| <= r`` (m^2).

    ``arcsin(x/r)`` is written ``arctan2(x, h)``, which stays accurate where
    ``arcsin`` loses digits (``|x|`` close to ``r``).
    """
    h = _half_chord(x, r)
    return 0.5 * (x * h + r * r * np.arctan2(x, h))


def _quadrant_area(xq: np.ndarray, yq: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Area of the disk of radius ``r`` at the origin inside ``{x < xq, y < yq}`` (m^2).

    Integrates the chord length over ``x``: for ``|x| < s = sqrt(r^2 - yq^2)``
    the chord is ``yq + h(x)`` with ``h = sqrt(r^2 - x^2)``; outside it the
    chord is ``2 h(x)`` when ``yq >= 0`` and zero when ``yq < 0``.
    """
    xc = np.clip(xq, -r, r)
    s = _half_chord(np.abs(yq), r)
    b1 = np.clip(xc, -r, -s)
    b2 = np.clip(xc, -s, s)
    b3 = np.clip(xc, s, r)
    g = _antiderivative
    middle = yq * (b2 + s) + (g(b2, r) - g(-s, r))
    outer = 2.0 * ((g(b1, r) - g(-r, r)) + (g(b3, r) - g(s, r)))
    return middle + np.where(yq >= 0, outer, 0.0)


def disk_rectangle_area(
    cx: np.ndarray,
    cy: np.ndarray,
    r: np.ndarray,
    xlo: float,
    xhi: float,
    ylo: float,
    yhi: float,
) -> np.ndarray:
    """Exact areas of disks inside the rectangle ``[xlo, xhi] x [ylo, yhi]``.

    Parameters
    ----------
    cx, cy : array_like, shape (N,)
        Disk centres (m), in the plane of the rectangle.
    r : array_like, shape (N,) or scalar
        Disk radii (m), >= 0.
    xlo, xhi, ylo, yhi : float
        Rectangle bounds (m), ``xlo <= xhi`` and ``ylo <= yhi``.

    Returns
    -------
    ndarray, shape (N,), float64
        Area of each disk inside the rectangle (m^2), between 0 and ``pi r^2``.
    """
    cx = np.asarray(cx, dtype=np.float64)
    cy = np.asarray(cy, dtype=np.float64)
    shape = np.broadcast_shapes(cx.shape, cy.shape, np.shape(r))
    cx = np.broadcast_to(cx, shape)
    cy = np.broadcast_to(cy, shape)
    r = np.broadcast_to(np.asarray(r, dtype=np.float64), shape)
    if np.any(r < 0):
        raise ValueError("disk radii must be >= 0")
    full = np.pi * r * r
    inside = (cx - r >= xlo) & (cx + r <= xhi) & (cy - r >= ylo) & (cy + r <= yhi)
    outside = (cx + r <= xlo) | (cx - r >= xhi) | (cy + r <= ylo) | (cy - r >= yhi)
    area = np.where(inside, full, 0.0)
    # Only the disks cut by the boundary need the closed form.
    cut = ~(inside | outside)
    if np.any(cut):
        bx, by, br = cx[cut], cy[cut], r[cut]
        x0, x1 = xlo - bx, xhi - bx
        y0, y1 = ylo - by, yhi - by
        f = _quadrant_area
        part = f(x1, y1, br) - f(x0, y1, br) - f(x1, y0, br) + f(x0, y0, br)
        area[cut] = np.clip(part, 0.0, full[cut])
    return area


#: Gauss-Legendre nodes and weights on [-1, 1] for :func:`sphere_box_volume`.
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(24)


def sphere_box_volume(
    x: np.ndarray, y: np.ndarray, z: np.ndarray, r: np.ndarray,
    xlo: float, xhi: float, ylo: float, yhi: float, zlo: float, zhi: float,
) -> np.ndarray:
    """Volume (m^3), shape of `x`, of each sphere inside an axis-aligned box.

    The sphere's cut at height ``z'`` is a disk of radius ``sqrt(r^2 - (z' - z)^2)``;
    its exact area in the x-y rectangle (:func:`disk_rectangle_area`) is
    integrated over the part of ``[z - r, z + r]`` inside ``[zlo, zhi]`` by
    24-point Gauss-Legendre quadrature in the angle ``z' = z + r sin(t)``
    (smooth integrand; relative error below 1e-9 for a sphere cut by the box).
    A sphere wholly inside gets exactly ``4/3 pi r^3``.
    """
    x, y, z, r = (np.asarray(a, dtype=np.float64) for a in (x, y, z, r))
    out = np.zeros(x.shape)
    whole = (x - r >= xlo) & (x + r <= xhi) & (y - r >= ylo) & (y + r <= yhi) & \
        (z - r >= zlo) & (z + r <= zhi)
    out[whole] = 4.0 / 3.0 * np.pi * r[whole] ** 3
    cut = ~whole & (x + r > xlo) & (x - r < xhi) & (y + r > ylo) & (y - r < yhi) & \
        (z + r > zlo) & (z - r < zhi)
    if not cut.any():
        return out
    xc, yc, zc, rc = x[cut], y[cut], z[cut], r[cut]
    # angles of the z limits: z' = zc + rc sin(t), t in [t0, t1] within [-pi/2, pi/2]
    t0 = np.arcsin(np.clip((zlo - zc) / rc, -1.0, 1.0))
    t1 = np.arcsin(np.clip((zhi - zc) / rc, -1.0, 1.0))
    half, mid = 0.5 * (t1 - t0), 0.5 * (t1 + t0)
    total = np.zeros(xc.shape)
    for node, weight in zip(_GL_NODES, _GL_WEIGHTS, strict=True):
        t = mid + half * node
        rho = rc * np.cos(t)  # the cut disk's radius
        area = disk_rectangle_area(xc, yc, rho, xlo, xhi, ylo, yhi)
        total += weight * area * rc * np.cos(t)  # dz' = r cos(t) dt
    out[cut] = total * half
    return out
