"""Options shared by ``analyze`` and ``sweep``: geometry flags (SI) and window/binning."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import click

from collisio.workflows.run import AnalysisSettings

__all__ = ["geometry_options", "analysis_options", "extraction_options", "settings_from_kwargs",
           "extraction_from_kwargs"]

F = Callable[..., Any]


def _stack(*decorators: F) -> F:
    def apply(func: F) -> F:
        for dec in reversed(decorators):
            func = dec(func)
        return func
    return apply


#: Flags for dumps without a sidecar; each overrides the sidecar when given.
geometry_options = _stack(
    click.option("--dt", type=float, default=None,
                 help="Time step, s (default: the sidecar, else the log's 'timestep')."),
    click.option("--outlet-width", type=float, default=None, help="Outlet width D, m."),
    click.option("--outlet-center", type=float, default=None, help="x of the outlet centre, m."),
    click.option("--base-z", type=float, default=None, help="z of the silo base, m."),
    click.option("--diameter", type=float, default=None,
                 help="Particle diameter, m (default: the sidecar, else the dump's radius x 2)."),
    click.option("--density", type=float, default=None, help="Particle density, kg/m3."),
    click.option("--friction", type=float, default=None,
                 help="Friction coefficient (labels the run for sweeps and Table I)."),
)

#: Window and binning: changing them replays the stored events (no dump is parsed).
analysis_options = _stack(
    click.option("--window-width", type=float, default=None,
                 help="Window width, m (default D)."),
    click.option("--window-height", type=float, default=None,
                 help="Window height, m (default D)."),
    click.option("--window-offset-x", type=float, default=0.0, show_default=True,
                 help="Shift of the window centre from the outlet centre, m."),
    click.option("--window-offset-z", type=float, default=0.0, show_default=True,
                 help="Height of the window bottom above the base, m."),
    click.option("--window-rule", type=click.Choice(["contact", "centre"]), default="contact",
                 show_default=True,
                 help="A collision is in the window by its contact point, or by either centre."),
    click.option("--vc-band", type=float, default=None,
                 help="Band about the outlet centre for V_c, m (default one diameter)."),
    click.option("--lag-bins-per-decade", type=int, default=10, show_default=True,
                 help="Log bins per decade of the time-lag PDFs (1e-6..1e2 s)."),
    click.option("--u-bin-width", type=float, default=0.25, show_default=True,
                 help="Bin width of the normalized velocity PDFs."),
    click.option("--include-flagged", is_flag=True,
                 help="Also count collisions of particles entering/leaving the dumped set."),
)

#: Options of the event extraction; changing them later needs --rebuild.
extraction_options = _stack(
    click.option("--sample-every", type=click.IntRange(min=0), default=None,
                 help="Store all particle states every this many frames (for φ, temperature "
                      "and PDFs; the events layer's default is 100)."),
    click.option("--correction", type=click.Choice(["auto", "hysteresis", "none"]),
                 default="auto", show_default=True,
                 help="Precision correction of contacts (auto: below 10 digits)."),
    click.option("--rebuild", is_flag=True,
                 help="Rebuild an event store made from other inputs or options."),
)


def extraction_from_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
    """Pop the extraction options into keywords of :func:`collisio.workflows.extraction.run`."""
    out: dict[str, Any] = {"correction": kwargs.pop("correction"),
                           "rebuild": kwargs.pop("rebuild")}
    every = kwargs.pop("sample_every")
    if every is not None:
        out["sample_every"] = every
    return out


_SETTING_KEYS = ("window_width", "window_height", "window_offset_x", "window_offset_z",
                 "window_rule", "vc_band", "lag_bins_per_decade", "u_bin_width",
                 "include_flagged")


def settings_from_kwargs(kwargs: dict[str, Any]) -> AnalysisSettings:
    """Pop the analysis options out of a command's keyword arguments."""
    return AnalysisSettings(**{k: kwargs.pop(k) for k in _SETTING_KEYS})
