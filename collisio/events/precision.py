"""Printed position precision and the hysteresis correction of contact flips.

A dump written with ``%g`` keeps 6 significant digits: a coordinate near
0.025 m is known to about 1e-7 m, the size of a fresh contact's overlap.
Rounding noise then switches near-touching pairs on and off from frame to
frame, and every switch-on counts as a collision (+25 to +60 % on real runs).

The correction is a hysteresis on the overlap, scaled to the printed
precision.  For a pair whose printed coordinates have rounding quanta
``q_i[a]`` and ``q_j[a]`` (``q = 10**(floor(log10|v|) - p + 1)`` for ``p``
significant digits), the rounding error of the centre distance is bounded by

    tol = sqrt(sum_a ((q_i[a] + q_j[a]) / 2)**2)

and the pair state follows

* a contact **begins** when ``overlap > +k * tol``;
* an open contact **continues** while ``overlap > -k * tol``;

with ``k = width`` (default :data:`DEFAULT_WIDTH`; at the first frame a pair
counts as open only above ``+k tol``).  Noise alone can never
switch a contact on and off again, since that needs a change of the measured
overlap by more than ``2 k tol >= 2 tol``.  The price: collisions whose true
peak overlap stays below about ``(k + 1) tol`` are not counted, and begin and
end times shift by at most the frames the overlap takes to cross ``k tol``.

Measured on the two real LIGGGHTS fixtures (``%.15g``) re-printed with ``%g``
through the readers' writer (collision counts over the recorded frames):

==============  ==========  ============  =========================
run             full        raw ``%g``    hysteresis, k = 1 (default)
==============  ==========  ============  =========================
D = 3 d, clog   28          34 (+21 %)    27 (-3.6 %)
D = 6 d, flow   397         469 (+18 %)   390 (-1.8 %)
==============  ==========  ============  =========================

Event by event (same pair, begin within 3 frames), the corrected D = 6 d
collisions recover 97.5 % of the full-precision ones and 99.2 % of them are
real (D = 3 d: 89 % and 93 % of 28).  Wider bands lose more real collisions
(k = 2: -10.7 % and -3.8 %).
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
