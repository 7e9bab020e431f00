"""Printed position precision and the corrections of contact flips.

A dump written with ``%g`` keeps 6 significant digits: a coordinate near
0.025 m is known to about 1e-7 m, the size of a fresh contact's overlap.
Rounding noise then switches near-touching pairs on and off from frame to
frame, and every switch-on counts as a collision (+18 to +60 % on real runs).
Two corrections are offered (``correction=``); ``"auto"`` applies the
kinematic one below :data:`FULL_PRECISION_DIGITS` digits and none above, so
the full-precision path is unchanged.

**Hysteresis** (``"hysteresis"``).  For a pair whose printed coordinates have
rounding quanta ``q_i[a]`` and ``q_j[a]`` (``q = 10**(floor(log10|v|) - p + 1)``
for ``p`` significant digits), the rounding error of the centre distance is
bounded by

    tol = sqrt(sum_a ((q_i[a] + q_j[a]) / 2)**2)

and a contact **begins** when ``overlap > +k tol`` and **continues** while
``overlap > -k tol`` (``k = width``, default :data:`DEFAULT_WIDTH`).  Noise
alone can never switch a contact on and off again; the price is that contacts
whose overlap stays below ``tol`` are missed and begins and ends come late by
the frames the overlap takes to cross ``k tol`` (about 1e-7 m: 1-10 steps for a
slow approach).

**Kinematic** (``"kinematic"``, the default below full precision).  The dump
also holds each grain's velocity and force, and LIGGGHTS (and LAMMPS)
integrate with velocity Verlet, so one step moves a grain by exactly

    x(t + dt) - x(t) = dt v(t) + dt**2 f(t) / (2 m)

(measured on the fixtures at full precision: residual below 5e-16 m).  Each
coordinate is kept as an interval that certainly holds its true value: the
printed value +- half a quantum, intersected with the previous frame's interval
carried forward by that step (widened by the rounding of the printed ``v`` and
``f``, relative ``10**(1 - p)``).  A grain that moves sees its rounding offset
change from frame to frame, so the interval shrinks: on the fixtures the
median half-width falls from 5e-8 m to 2e-10 m.  Contacts are searched on the
intervals' midpoints, and the pair bound ``B`` is ``tol`` with the
half-widths in place of the half quanta.  A pair with ``|overlap| <= B`` cannot
be decided by the positions; it takes the most probable state, the sign of its
estimated overlap, when its motion agrees with the change (approaching: it may
begin at ``overlap > 0``; receding: it ends at ``overlap <= 0``), and keeps its
state otherwise (the hysteresis with ``B``).  A begin then moves back one step
when the pair, carried one step back by its motion, already overlapped (the
step at which the gap most probably closed).  At the first frame the open
contacts are the most probable ones.  An interval that the motion cannot carry
(a grain moved by hand, wrapped through a periodic boundary, absent from the
previous frame, or frames more than one step apart) restarts from the printed
value; without velocities the correction is exactly the hysteresis.  Without
forces (or masses) the step is the trapezoid of the two frames' velocities,
with its error bounded by half the velocity change.

Measured on real every-step LIGGGHTS dumps re-printed with ``%g``
(``benchmarks/bench_precision.py``, ``docs/precision.md``; two fixtures and five
held-out paper-size runs): the kinematic count is within 0.3 % of full
precision, and 98.9-100 % of the begins fall within one step of the
full-precision ones (hysteresis: -1.8 to -10.2 %, 9-67 % on the step).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "CORRECTIONS",
    "DEFAULT_WIDTH",
    "FULL_PRECISION_DIGITS",
    "coordinate_quantum",
    "max_quantum",
    "pair_tolerance",
    "resolve_correction",
]

#: Accepted values of ``correction`` (``"auto"`` resolves to one of the others).
CORRECTIONS = ("auto", "kinematic", "hysteresis", "none")

#: Hysteresis half-width in units of the pair's rounding bound ``tol``.
DEFAULT_WIDTH = 1.0

#: At or above this many significant digits no correction is applied by ``"auto"``
#: (``%.10g`` of 0.05 m is 1e-11 m, far below any physical overlap).
FULL_PRECISION_DIGITS = 10


def coordinate_quantum(values: np.ndarray, digits: int) -> np.ndarray:
    """Rounding quantum of values printed with ``digits`` significant digits.

    Parameters
    ----------
    values : ndarray, any shape, float64
        Printed values (m).
    digits : int
        Significant digits (6 for ``%g``).

    Returns
    -------
    ndarray, same shape, float64
        ``10**(floor(log10|v|) - digits + 1)``, m; for ``v == 0`` the quantum of
        the smallest normal double (effectively 0).
    """
    a = np.abs(np.asarray(values, dtype=np.float64))
    a = np.where(a > 0, a, np.finfo(np.float64).tiny)
    return 10.0 ** (np.floor(np.log10(a)) - (digits - 1))


def max_quantum(positions: np.ndarray, box: np.ndarray, digits: int) -> float:
    """Largest rounding quantum of any coordinate of a frame or its box, m."""
    pos = np.asarray(positions)
    # max |v| as max(|max v|, |min v|): the same number without an |v| temporary
    extent = max(max(abs(float(pos.max())), abs(float(pos.min()))) if pos.size else 0.0,
                 float(np.max(np.abs(box))))
    return float(coordinate_quantum(np.array([extent]), digits)[0])


def pair_tolerance(positions: np.ndarray, i: np.ndarray, j: np.ndarray, digits: int) -> np.ndarray:
    """Bound of the rounding error of each pair's centre distance.

    Parameters
    ----------
    positions : ndarray, shape (N, 3), float64
        Printed positions, m.
    i, j : ndarray, shape (M,), int64
        Row indices of the pairs.
    digits : int
        Significant digits of the printed positions.

    Returns
    -------
    ndarray, shape (M,), float64
        ``sqrt(sum_a ((q_i[a] + q_j[a]) / 2)**2)``, m, with ``q`` as in
        :func:`coordinate_quantum` (computed by a numba kernel).
    """
    from collisio.events.kernels import pair_tolerance_kernel

    pos = np.ascontiguousarray(positions, dtype=np.float64)
    return pair_tolerance_kernel(pos, np.ascontiguousarray(i, dtype=np.int64),
                                 np.ascontiguousarray(j, dtype=np.int64), int(digits))


def resolve_correction(correction: str | None, digits: int | None) -> str:
    """Turn ``"auto"`` into ``"hysteresis"`` or ``"none"`` from the printed precision.

    Parameters
    ----------
    correction : {"auto", "hysteresis", "none"} or None
        Requested correction (None means ``"none"``).
    digits : int or None
        Significant digits of the positions, None when unknown.

    Returns
    -------
    str
        ``"hysteresis"`` or ``"none"``.
    """
    from collisio.errors import ParameterError

    c = "none" if correction is None else str(correction)
    if c not in CORRECTIONS:
        raise ParameterError(
            "correction must be 'auto', 'kinematic', 'hysteresis' or 'none', "
            f"got {correction!r}"
        )
    if c in ("hysteresis", "kinematic") and digits is None:
        raise ParameterError(
            f"correction={c!r} needs the printed precision of the positions, which the "
            "frames do not report; pass precision=<significant digits> (6 for %g)"
        )
    if c == "auto":
        return "kinematic" if digits is not None and digits < FULL_PRECISION_DIGITS else "none"
    return c
