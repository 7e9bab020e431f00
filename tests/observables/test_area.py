"""Exact disk-rectangle areas against a brute-force quadrature twin."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from collisio.observables.area import disk_rectangle_area


def brute_area(cx, cy, r, xlo, xhi, ylo, yhi):
    """Chord length integrated numerically: the obviously correct twin."""

    def chord(x):
        h = np.sqrt(max(r * r - (x - cx) ** 2, 0.0))
        return max(0.0, min(yhi, cy + h) - max(ylo, cy - h))

    a, b = max(xlo, cx - r), min(xhi, cx + r)
    if b <= a:
        return 0.0
    kinks = [cx]
    for y in (ylo, yhi):
        if abs(y - cy) < r:
            w = np.sqrt(r * r - (y - cy) ** 2)
            kinks += [cx - w, cx + w]
    kinks = sorted(k for k in kinks if a < k < b)
    return quad(chord, a, b, points=kinks or None, limit=200, epsabs=0, epsrel=1e-12)[0]


R = 0.5e-3
FULL = np.pi * R * R


@pytest.mark.parametrize(
    ("cx", "cy", "expected"),
    [
        (0.0, 2e-3, FULL / 2),  # centre on the left edge
        (1e-3, 0.0, FULL / 2),  # centre on the bottom edge
        (0.0, 0.0, FULL / 4),  # centre on the corner
        (1e-3, 1e-3, FULL),  # fully inside
        (-1e-3, 1e-3, 0.0),  # fully outside
        (4e-3, 4e-3, FULL / 4),  # opposite corner
    ],
)
def test_known_areas(cx, cy, expected):
    got = disk_rectangle_area([cx], [cy], [R], 0.0, 4e-3, 0.0, 4e-3)
    assert got[0] == pytest.approx(expected, rel=1e-12, abs=1e-24)


def test_disk_larger_than_rectangle_is_the_rectangle():
    got = disk_rectangle_area([0.5], [0.5], [10.0], 0.0, 1.0, 0.0, 1.0)
    assert got[0] == pytest.approx(1.0, rel=1e-12)


def test_against_quadrature_twin():
    rng = np.random.default_rng(7)
    n = 300
    cx = rng.uniform(-1.5e-3, 5.5e-3, n)
    cy = rng.uniform(-1.5e-3, 5.5e-3, n)
    r = rng.uniform(0.1e-3, 2.5e-3, n)
    got = disk_rectangle_area(cx, cy, r, 0.0, 4e-3, 0.0, 3e-3)
    # The twin works in mm (scale-free problem) so quad's absolute tolerances are sane.
    want = 1e-6 * np.array(
        [brute_area(1e3 * cx[k], 1e3 * cy[k], 1e3 * r[k], 0.0, 4.0, 0.0, 3.0) for k in range(n)]
    )
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-18)


def test_zero_radius_and_negative_radius():
    assert disk_rectangle_area([1.0], [1.0], [0.0], 0, 2, 0, 2)[0] == 0.0
    with pytest.raises(ValueError, match=">= 0"):
        disk_rectangle_area([1.0], [1.0], [-1.0], 0, 2, 0, 2)


# --- properties (hypothesis) ----------------------------------------------------------

coord = st.floats(-3.0, 3.0, allow_nan=False)


@settings(max_examples=300, deadline=None)
@given(cx=coord, cy=coord, r=st.floats(0.01, 2.0), split=st.floats(0.0, 1.0),
       x0=st.floats(-2.0, 0.0), w=st.floats(0.1, 3.0), y0=st.floats(-2.0, 0.0),
       h=st.floats(0.1, 3.0))
def test_area_is_additive_and_symmetric(cx, cy, r, split, x0, w, y0, h):
    xm = x0 + split * w
    whole = disk_rectangle_area([cx], [cy], [r], x0, x0 + w, y0, y0 + h)[0]
    left = disk_rectangle_area([cx], [cy], [r], x0, xm, y0, y0 + h)[0]
    right = disk_rectangle_area([cx], [cy], [r], xm, x0 + w, y0, y0 + h)[0]
    assert whole == pytest.approx(left + right, rel=1e-12, abs=1e-14)
    swapped = disk_rectangle_area([cy], [cx], [r], y0, y0 + h, x0, x0 + w)[0]
    assert whole == pytest.approx(swapped, rel=1e-12, abs=1e-14)
    assert 0.0 <= whole <= min(np.pi * r * r, w * h) * (1 + 1e-12)
