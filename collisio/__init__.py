"""collisio: event-sourced collision statistics for granular (DEM) dump trajectories.

Data flows one way: decks -> dumps -> readers -> frames -> events -> store ->
observables -> fits -> cli/report.  See ``docs/ARCHITECTURE.md``.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("collisio")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
