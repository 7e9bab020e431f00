"""The absolute window box (``--window-box``): parsing, 3D membership, sphere volumes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from collisio.errors import ParameterError
from collisio.observables.area import sphere_box_volume
from collisio.observables.window import Window, parse_window_box, resolve_geometry


def test_parse_quasi_2d_and_3d():
    b = parse_window_box("0.001:0.005,-0.002:0.004")
    assert (b.xlo, b.xhi, b.zlo, b.zhi, b.ylo, b.yhi) == (0.001, 0.005, -0.002, 0.004, None, None)
    assert not b.is_3d and b.area == pytest.approx(0.004 * 0.006) and math.isnan(b.volume)
    b = parse_window_box("0:1, 2:4, 5:8", rule="centre")
    assert (b.xlo, b.xhi, b.ylo, b.yhi, b.zlo, b.zhi, b.rule) == (0, 1, 2, 4, 5, 8, "centre")
    assert b.is_3d and b.volume == 6.0


@pytest.mark.parametrize("text", ["", "1:2", "1:2,3:4,5:6,7:8", "a:b,1:2", "1:2:3,4:5",
                                  "2:1,0:1", "0:1,1:1", "0:inf,0:1", "0:nan,0:1"])
def test_bad_boxes_are_one_line_parameter_errors(text):
    with pytest.raises(ParameterError) as e:
        parse_window_box(text)
    assert "\n" not in str(e.value)


def test_membership_in_3d_needs_y():
    b = parse_window_box("0:1,0:1,0:1")
    x = np.array([0.5, 0.5, 0.5])
    z = np.array([0.5, 0.5, 1.0])
    y = np.array([0.5, 1.5, 0.5])
    assert b.contains(x, z, y).tolist() == [True, False, False]  # z = zhi is outside
    with pytest.raises(ParameterError, match="needs the y coordinates"):
        b.contains(x, z)


def test_window_with_a_box_ignores_the_outlet():
    geo = resolve_geometry({"dt": 1e-5, "material": {"diameter": 1e-3}}, outlet=False)
    assert math.isnan(geo.outlet_width) and math.isnan(geo.base_z)
    box = Window(box=parse_window_box("0:1,0:2,0:3"), rule="centre").resolve(geo)
    assert (box.xlo, box.yhi, box.zhi, box.rule) == (0, 2, 3, "centre")
    with pytest.raises(ParameterError, match="outlet_width"):
        resolve_geometry({"dt": 1e-5, "material": {"diameter": 1e-3}})  # outlet needed


@pytest.mark.parametrize(
    ("centre", "box", "want"),
    [
        ((0, 0, 0), (-5, 5, -5, 5, -5, 5), 4 / 3 * math.pi),  # whole
        ((0, 0, 0), (0, 5, -5, 5, -5, 5), 2 / 3 * math.pi),  # half
        ((0, 0, 0), (0, 5, 0, 5, 0, 5), math.pi / 6),  # octant
        ((0, 0, 0.3), (-5, 5, -5, 5, 0, 5), math.pi * 1.3**2 * (3 - 1.3) / 3),  # a cap
        ((0, 0, 0), (2, 3, -5, 5, -5, 5), 0.0),  # outside
        ((0, 0, 0), (-5, 5, -5, 5, -0.2, 0.2), math.pi * (0.4 - (0.2**3 - (-0.2) ** 3) / 3)),
    ],
)
def test_sphere_box_volume_exact_cases(centre, box, want):
    got = sphere_box_volume([centre[0]], [centre[1]], [centre[2]], [1.0], *box)[0]
    assert got == pytest.approx(want, rel=1e-10, abs=1e-15)


def test_sphere_box_volume_against_a_brute_force_grid():
    # a sphere cut by a corner of the box in all three axes: count grid cells
    c, r, box = (0.3, -0.2, 0.1), 1.0, (0.0, 2.0, 0.0, 2.0, 0.0, 2.0)
    n = 400
    g = (np.arange(n) + 0.5) / n * 2 - 1  # cell centres over [-1, 1]^3 around the centre
    X, Y, Z = np.meshgrid(g + c[0], g + c[1], g + c[2], indexing="ij", sparse=True)
    inside = ((X - c[0]) ** 2 + (Y - c[1]) ** 2 + (Z - c[2]) ** 2 < r * r) & (X > box[0]) & \
        (Y > box[2]) & (Z > box[4])
    brute = inside.sum() * (2 / n) ** 3
    got = sphere_box_volume([c[0]], [c[1]], [c[2]], [r], *box)[0]
    assert got == pytest.approx(brute, rel=2e-3)
