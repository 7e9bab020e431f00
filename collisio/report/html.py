"""One self-contained HTML page: figures as base64 PNG, a summary, Table I beside the paper's.

The page has no external resource (no CDN, no font, no script source): it
opens offline, and can be mailed or archived as one file.  A few lines of
inline JavaScript record, on ``<body data-images-loaded=...>``, how many of
the embedded images decoded, so a headless browser can check the page.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from collisio.atomic import write_text
from collisio.report.paper import FRICTIONS, PAPER_CITATION, PAPER_SETUP, TABLE_I

__all__ = ["EmbeddedFigure", "SummaryRow", "FitValue", "render_report", "write_report",
           "format_value"]


@dataclass(frozen=True)
class EmbeddedFigure:
    """A figure for the page.

    Attributes
    ----------
    name : str
        Short id (``"fig4"``), used as the HTML anchor.
    caption : str
        Caption under the figure.
    png : bytes
        The PNG file's bytes.
    """

    name: str
    caption: str
    png: bytes


@dataclass(frozen=True)
class SummaryRow:
    """One line of the summary table: label, value ± error, units."""

    label: str
    value: float
    error: float | None
    units: str


@dataclass(frozen=True)
class FitValue:
    """A fitted Table-I parameter of collisio's runs, in the paper's units."""

    value: float
    error: float | None = None


@dataclass
class ReportContent:
    """Everything :func:`render_report` puts on the page.

    ``runs`` is an optional table of the runs of a sweep: ``(headers, rows)``
    where each row is a list of already formatted cells.
    """

    title: str
    figures: Sequence[EmbeddedFigure] = ()
    summary: Sequence[SummaryRow] = ()
    runs: tuple[Sequence[str], Sequence[Sequence[str]]] | None = None
    table1: dict[tuple[str, float], FitValue] = field(default_factory=dict)
    notes: Sequence[str] = ()
    provenance: dict[str, str] = field(default_factory=dict)


def format_value(value: float, error: float | None = None) -> str:
    """``value ± error`` with the error to 2 significant digits and the value to match.

    >>> format_value(698.734, 12.3)
    '699 ± 12'
    >>> format_value(52300.0, 1234.0)
    '52300 ± 1200'
    >>> format_value(0.72512, None)
    '0.7251'
    """
    if value is None or not math.isfinite(value):
        return "n/a"
    if error is None or not math.isfinite(error) or error <= 0:
        return f"{value:.4g}"
    e_err = math.floor(math.log10(error)) - 1  # keep 2 significant digits of the error
    mag = math.floor(math.log10(abs(value))) if value != 0 else e_err
    if -3 <= mag < 5:
        if e_err > 0:  # round both to the error's second significant digit
            return f"{round(value, -e_err):.0f} ± {round(error, -e_err):.0f}"
        return f"{value:.{-e_err}f} ± {error:.{-e_err}f}"
    d = max(0, mag - e_err)
    return f"({value / 10**mag:.{d}f} ± {error / 10**mag:.{d}f})e{mag}"


_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 70em; color: #222;
       background: #fff; line-height: 1.4; }
h1 { font-size: 1.6em; border-bottom: 2px solid #345; padding-bottom: .2em; }
h2 { font-size: 1.25em; margin-top: 1.6em; color: #234; }
table { border-collapse: collapse; margin: .5em 0 1em; }
th, td { border: 1px solid #bbb; padding: .25em .6em; text-align: right; }
th { background: #e8eef4; } td.l, th.l { text-align: left; }
td.paper { background: #f6f6f6; } td.ours { background: #eef7ee; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .92em; color: #444; }
.meta { font-size: .85em; color: #555; } code { background: #f2f2f2; padding: 0 .2em; }
"""

_SCRIPT = """
window.addEventListener('load', function () {
  var imgs = document.querySelectorAll('img');
  var ok = 0;
  imgs.forEach(function (im) { if (im.complete && im.naturalWidth > 0) { ok += 1; } });
  document.body.setAttribute('data-images-loaded', String(ok));
  document.body.setAttribute('data-images-total', String(imgs.length));
});
"""


def _esc(text: object) -> str:
    return html.escape(str(text), quote=True)


def _summary_table(rows: Sequence[SummaryRow]) -> str:
    out = ['<table id="summary"><tr><th class="l">quantity</th><th>value</th>'
           '<th class="l">units</th></tr>']
    for r in rows:
        value = _esc(format_value(r.value, r.error))
        out.append(f'<tr><td class="l">{_esc(r.label)}</td><td>{value}</td>'
                   f'<td class="l">{_esc("–" if r.units == "1" else r.units)}</td></tr>')
    out.append("</table>")
    return "\n".join(out)


def _table1(fits: dict[tuple[str, float], FitValue]) -> str:
    head = "".join(f'<th colspan="2">μ = {mu:g}</th>' for mu in FRICTIONS)
    sub = "".join('<th>paper</th><th>collisio</th>' for _ in FRICTIONS)
    out = ['<table id="table1">',
           f'<tr><th class="l" rowspan="2">parameter</th><th class="l" rowspan="2">units</th>'
           f'{head}</tr>', f"<tr>{sub}</tr>"]
    for row in TABLE_I:
        cells = []
        for mu, paper in zip(FRICTIONS, row.values, strict=True):
            ours = fits.get((row.key, mu))
            text = format_value(ours.value, ours.error) if ours is not None else "—"
            cells.append(f'<td class="paper">{paper:g}</td><td class="ours">{_esc(text)}</td>')
        units = "–" if row.units == "1" else row.units
        out.append(f'<tr><td class="l">{_esc(row.label)}</td><td class="l">{_esc(units)}</td>'
                   f'{"".join(cells)}</tr>')
    out.append("</table>")
    return "\n".join(out)


def render_report(content: ReportContent) -> str:
    """Render the page.

    Parameters
    ----------
    content : ReportContent
        Figures, summary rows, collisio's Table-I fits keyed by
        ``(TableRow.key, mu)``, free-text notes and provenance.

    Returns
    -------
    str
        The complete HTML document (UTF-8).
    """
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{_esc(content.title)}</title>",
        f"<style>{_CSS}</style><script>{_SCRIPT}</script></head><body>",
        f"<h1>{_esc(content.title)}</h1>",
    ]
    if content.provenance:
        items = "".join(f"<li><b>{_esc(k)}</b>: <code>{_esc(v)}</code></li>"
                        for k, v in content.provenance.items())
        parts.append(f'<ul class="meta">{items}</ul>')
    if content.summary:
        parts += ["<h2>Summary</h2>", _summary_table(content.summary)]
    if content.runs is not None:
        headers, rows = content.runs
        head = "".join(f"<th>{_esc(h)}</th>" for h in headers)
        body = "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in row) + "</tr>"
                       for row in rows)
        parts += ["<h2>Runs</h2>", f'<table id="runs"><tr>{head}</tr>{body}</table>']
    parts += ["<h2>Table I beside the paper</h2>",
              f'<p class="meta">Paper: {_esc(PAPER_CITATION)}. Its set-up: {_esc(PAPER_SETUP)}. '
              "Fits of Eq. (12), f = a(1 + b e<sup>−x/c</sup>); “—” where collisio has no fit "
              "for that friction (too few outlet sizes).</p>",
              _table1(content.table1)]
    for note in content.notes:
        parts.append(f'<p class="meta">{_esc(note)}</p>')
    if content.figures:
        parts.append("<h2>Figures</h2>")
    for fig in content.figures:
        data = base64.b64encode(fig.png).decode("ascii")
        parts.append(f'<figure id="{_esc(fig.name)}"><img alt="{_esc(fig.caption)}" '
                     f'src="data:image/png;base64,{data}"><figcaption>{_esc(fig.caption)}'
                     "</figcaption></figure>")
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts.append(f'<p class="meta">Written by collisio on {stamp}.</p></body></html>')
    return "\n".join(parts) + "\n"


def write_report(content: ReportContent, path: str | os.PathLike[str]) -> Path:
    """Render and write the page atomically; return its path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    write_text(p, render_report(content), encoding="utf-8")
    return p
