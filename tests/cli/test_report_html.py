"""The HTML report: self-contained, Table I beside the paper's, opens in headless chromium."""

from __future__ import annotations

import re

import numpy as np
from browser import open_page
from matplotlib.image import imread
from synthetic import sweep_dataset

from collisio.report.html import FitValue, ReportContent, render_report, write_report
from collisio.report.paper import TABLE_I
from collisio.report.plots import figure_png, make_figures
from collisio.report.summary import format_summary_table, summary_rows

SUMMARY = {"n_frames": 1001, "flowing_time_s": 0.01, "collisions_in_window": 523,
           "gamma_per_s": 52300.0, "gamma_per_s_stderr": 1234.0, "phi": 0.6512,
           "phi_stderr": 0.0123, "gamma_star_per_s_mm2": None,
           "gamma_star_per_s_mm2_stderr": None, "n_clogs": 1, "warnings": ["precision: %g"]}


def test_summary_table_text():
    text = format_summary_table(SUMMARY)
    lines = text.splitlines()
    assert lines[0].split() == ["frames", "analysed", "1001"]
    assert "collision frequency Γ" in lines[3] and "52300 ± 1200" in lines[3]
    assert lines[3].endswith("s⁻¹")
    assert "0.651 ± 0.012" in lines[4]
    assert "n/a" in lines[5] and lines[5].endswith("s⁻¹ mm⁻²")
    assert lines[-1] == "warning: precision: %g"


def test_table1_has_paper_values_and_ours():
    content = ReportContent(title="t", table1={("phi_D.a", 0.5): FitValue(0.7311, 0.0042)})
    page = render_report(content)
    table = page[page.index('<table id="table1">'):]
    table = table[:table.index("</table>")]
    assert table.count("<tr>") == 2 + len(TABLE_I)
    for row in TABLE_I:
        for v in row.values:
            assert f'<td class="paper">{v:g}</td>' in table
    assert '<td class="ours">0.7311 ± 0.0042</td>' in table
    assert table.count('<td class="ours">—</td>') == 3 * len(TABLE_I) - 1


def test_report_opens_in_headless_chromium(tmp_path):
    ds = sweep_dataset()
    figs = make_figures(ds)
    from collisio.report.html import EmbeddedFigure

    content = ReportContent(
        title="collisio report (test)",
        figures=[EmbeddedFigure(n, f"caption {n}", figure_png(f, dpi=60)) for n, f in figs.items()],
        summary=summary_rows(SUMMARY), provenance={"inputs": "synthetic"})
    page = write_report(content, tmp_path / "report.html")
    text = page.read_text()
    assert not re.search(r"""(src|href)=["'](https?:|//)""", text)  # self-contained
    load = open_page(page, tmp_path)
    assert load.console == []
    m = re.search(r'data-images-loaded="(\d+)" data-images-total="(\d+)"', load.dom)
    assert m and m.group(1) == m.group(2) == "4"
    assert 'id="table1"' in load.dom
    img = imread(load.screenshot)
    assert img.shape[0] >= 1000 and img.shape[1] >= 1000
    gray = img[..., :3].mean(axis=2)
    assert gray.std() > 0.05  # not blank
    assert np.mean(gray < 0.5) > 0.005  # some dark text/lines drawn
