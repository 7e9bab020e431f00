"""The human summary table of one run: each value ± its standard error, with units.

The keys are those of :func:`collisio.observables.summary` (the ``--json``
keys, SI).  For display a few values are rescaled to the units the paper uses
(collision frequency per mm², D in mm), and the scale is written in the units
column, so nothing is shown without its unit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from collisio.report.html import SummaryRow, format_value

__all__ = ["SummaryField", "SUMMARY_FIELDS", "summary_rows", "format_summary_table"]


@dataclass(frozen=True)
class SummaryField:
    """How one ``--json`` key is displayed: label, units, and a display scale."""

    key: str
    label: str
    units: str
    scale: float = 1.0


#: Displayed fields in order (keys from ``collisio.observables.summary``; SI values).
SUMMARY_FIELDS: tuple[SummaryField, ...] = (
    SummaryField("n_frames", "frames analysed", "1"),
    SummaryField("flowing_time_s", "flowing time", "s"),
    SummaryField("collisions_in_window", "collisions in the window", "1"),
    SummaryField("gamma_per_s", "collision frequency Γ", "s⁻¹"),
    SummaryField("phi", "packing fraction φ", "1"),
    SummaryField("gamma_star_per_s_mm2", "Γ* = Γ/(D²φ)", "s⁻¹ mm⁻²"),
    SummaryField("v_c_m_per_s", "exit velocity V_c", "m/s"),
    SummaryField("granular_temperature", "granular temperature", "m²/s²"),
    SummaryField("mean_time_lag_s", "mean time lag T_L", "s"),
    SummaryField("t_l_star", "T_L* = T_L D² φ", "s mm²"),
    SummaryField("n_clogs", "clogs", "1"),
    SummaryField("flow_rate_per_s", "flow rate", "particles/s"),
)


def summary_rows(summary: Mapping[str, Any]) -> list[SummaryRow]:
    """Rows for :func:`format_summary_table` and the HTML report.

    Parameters
    ----------
    summary : mapping
        The dict of :func:`collisio.observables.summary`: value keys, their
        ``<key>_stderr`` and ``warnings``.  Missing keys are skipped; ``None``
        (NaN in the dataset) is shown as ``n/a``.
    """
    rows = []
    for f in SUMMARY_FIELDS:
        if f.key not in summary:
            continue
        value = summary[f.key]
        err = summary.get(f"{f.key}_stderr")
        v = math.nan if value is None else float(value) * f.scale
        e = None if err is None else float(err) * f.scale
        rows.append(SummaryRow(f.label, v, e, f.units))
    return rows


def format_summary_table(summary: Mapping[str, Any]) -> str:
    """A plain-text table: ``label  value ± error  units``, then the warnings."""
    rows = summary_rows(summary)
    texts = []
    for r in rows:
        is_count = r.units == "1" and r.error is None and math.isfinite(r.value)
        if is_count and r.value == int(r.value):
            texts.append(str(int(r.value)))
        else:
            texts.append(format_value(r.value, r.error))
    wl = max((len(r.label) for r in rows), default=0)
    wv = max((len(t) for t in texts), default=0)
    lines = [f"{r.label:<{wl}}  {t:>{wv}}  {'' if r.units == '1' else r.units}".rstrip()
             for r, t in zip(rows, texts, strict=True)]
    for w in summary.get("warnings") or ():
        lines.append(f"warning: {w}")
    return "\n".join(lines)
