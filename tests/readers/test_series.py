"""The fix-print series reader (the deck's energy.txt)."""

from __future__ import annotations

import numpy as np
import pytest

from collisio.errors import DumpFormatError
from collisio.readers import read_print_series

TITLE = "# step natoms ke_translational_J ke_rotational_J n_below_base n_exited\n"


def test_columns_by_title_names_with_int_counts(tmp_path) -> None:
    p = tmp_path / "energy.txt"
    p.write_text(TITLE + "100 280 5.5e-05 8.4e-08 0 0\n200 280 5.6e-05 1.6e-07 3 7\n")
    s = read_print_series(p)
    assert list(s) == ["step", "natoms", "ke_translational_J", "ke_rotational_J",
                       "n_below_base", "n_exited"]
    assert s["step"].tolist() == [100, 200] and s["step"].dtype == np.int64
    assert s["n_exited"].tolist() == [0, 7] and s["n_exited"].dtype == np.int64
    assert s["ke_translational_J"].tolist() == [5.5e-05, 5.6e-05]


def test_older_deck_without_counter_reads_its_own_columns(tmp_path) -> None:
    p = tmp_path / "energy.txt"
    p.write_text("# step natoms ke_translational_J ke_rotational_J n_below_base\n1 2 3 4 5\n")
    assert "n_exited" not in read_print_series(p)


def test_last_line_cut_by_an_interrupted_run_is_dropped(tmp_path) -> None:
    p = tmp_path / "energy.txt"
    p.write_text(TITLE + "100 280 5.5e-05 8.4e-08 0 0\n200 280 5.6e")
    assert read_print_series(p)["step"].tolist() == [100]


@pytest.mark.parametrize(("body", "line", "what"), [
    ("100 280 5.5e-05 8.4e-08 0 0\n200 280 x 1 3 7\n300 1 1 1 1 1\n", 3, "got '200 280 x"),
    ("100 280 5.5e-05 8.4e-08 0\n300 1 1 1 1 1\n", 2, "expected 6 finite numbers"),
    ("100 280 nan 8.4e-08 0 0\n", 2, "finite"),
])
def test_bad_rows_name_file_and_line(tmp_path, body, line, what) -> None:
    p = tmp_path / "energy.txt"
    p.write_text(TITLE + body)
    with pytest.raises(DumpFormatError, match=what) as err:
        read_print_series(p)
    assert err.value.line == line and err.value.path == str(p)


def test_rows_without_a_title_are_refused(tmp_path) -> None:
    p = tmp_path / "energy.txt"
    p.write_text("100 280 5.5e-05\n")
    with pytest.raises(DumpFormatError, match="title line"):
        read_print_series(p)
