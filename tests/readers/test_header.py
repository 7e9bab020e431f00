"""The frame-header parser on hand-built headers: values, text columns, box checks, limits."""

from __future__ import annotations

import numpy as np
import pytest

from collisio.readers._header import HeaderError, parse_header

HEAD = (b"ITEM: TIMESTEP\n1000\nITEM: NUMBER OF ATOMS\n2\n"
        b"ITEM: BOX BOUNDS ff pp ff\n-0.5 0.5\n0 1e-3\n-4e-3 0.04\n")


def header(columns: bytes, rows: bytes, head: bytes = HEAD):
    return parse_header(head + b"ITEM: ATOMS " + columns + b"\n" + rows)


def test_values_and_offsets() -> None:
    h = header(b"id type x y z radius", b"1 1 0 0 0 5e-4\n2 1 1e-3 0 0 5e-4\n")
    assert (h.step, h.count, h.kind, h.body_line) == (1000, 2, "ATOMS", 9)
    assert h.periodic == (False, True, False)
    np.testing.assert_array_equal(h.box, [[-0.5, 0.5], [0, 1e-3], [-4e-3, 0.04]])
    assert h.box.dtype == np.float64 and h.box.shape == (3, 2) and h.tilt is None
    assert h.body == len(HEAD) + len(b"ITEM: ATOMS id type x y z radius\n")
    assert h.count_pos == len(b"ITEM: TIMESTEP\n1000\nITEM: NUMBER OF ATOMS\n")
    assert h.columns == ("id", "type", "x", "y", "z", "radius") and h.text == ()


@pytest.mark.parametrize(("first", "text"), [
    (b"1 Ar 0 0 0 element_x", (1, 5)),  # a type label, and a named text column
    (b"1 1 0 0 0 C", (5,)),             # numeric type: only the named column
    (b"1 nan 0 0 0 C", (5,)),           # nan is a number, not a label
    (b"1 Inf 0 0 0 C", (5,)),
])
def test_text_columns_from_the_first_line(first: bytes, text: tuple[int, ...]) -> None:
    h = header(b"id type x y z element", first + b"\n2 1 0 0 0 C\n")
    assert h.text == text


def test_letter_in_a_numeric_column_is_not_text() -> None:
    assert header(b"id type x y z", b"1 1 abc 0 0\n2 1 0 0 0\n").text == ()


def test_triclinic_box_is_the_origin_cell() -> None:
    head = (b"ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n1\n"
            b"ITEM: BOX BOUNDS xy xz yz pp pp pp\n-1 3 0.5\n0 2 -0.25\n0 1 0.125\n")
    h = header(b"id x y z", b"1 0 0 0\n", head)
    np.testing.assert_array_equal(h.tilt, [0.5, -0.25, 0.125])
    # xlo - min(0, xy, xz, xy + xz), xhi - max(...); ylo - min(0, yz), yhi - max(0, yz)
    np.testing.assert_array_equal(h.box, [[-1 + 0.25, 3 - 0.5], [0.0, 2 - 0.125], [0, 1]])


@pytest.mark.parametrize(("bounds", "line", "words"), [
    (b"-1e308 1.7e308", 5, "overflow"),      # the extent overflows to inf
    (b"nan 1", 5, "NaN or inf"),
    (b"0 inf", 5, "NaN or inf"),
    (b"1 0", 5, "upper bound 0 is below the lower bound 1"),
])
def test_bad_box(bounds: bytes, line: int, words: str) -> None:
    head = (b"ITEM: TIMESTEP\n1\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n"
            + bounds + b"\n0 1\n0 1\n")
    with pytest.raises(HeaderError) as err:
        header(b"id x y z", b"1 0 0 0\n", head)
    assert words in err.value.message and err.value.rel_line == line


def test_wrong_boundary_flags_and_general_triclinic() -> None:
    with pytest.raises(HeaderError, match="expected 3 boundary flags"):
        header(b"id x y z", b"1 0 0 0\n", HEAD.replace(b"ff pp ff", b"ff pp"))
    with pytest.raises(HeaderError, match="general triclinic"):
        header(b"id x y z", b"1 0 0 0\n", HEAD.replace(b"ff pp ff", b"abc origin ff pp ff"))


def test_cut_short_header_is_truncated() -> None:
    for cut in (5, len(HEAD) - 3, len(HEAD) + 10):
        data = (HEAD + b"ITEM: ATOMS id x y z\n1 0 0 0\n")[:cut]
        with pytest.raises(HeaderError) as err:
            parse_header(data)
        assert err.value.truncated, cut


def test_first_data_line_must_end_within_a_short_frame() -> None:
    with pytest.raises(HeaderError) as err:
        header(b"id x y z", b"1 0 0 0")  # no newline: the frame was cut
    assert err.value.truncated
    # a first line longer than the bytes looked at: its first tokens decide
    long_line = b"1 Ar " + b"0 " * 9000 + b"\n"
    assert header(b"id type x", long_line).text == (1,)


def test_no_atoms_item_within_64_lines() -> None:
    data = b"ITEM: TIMESTEP\n1\n" + b"ITEM: OTHER\nvalue\n" * 40
    with pytest.raises(HeaderError, match="first 64 lines") as err:
        parse_header(data)
    assert not err.value.truncated
