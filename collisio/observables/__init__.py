"""collisio.observables: pure projections of the event tables onto the paper's observables.

Every function takes tables (DataFrames, or mappings of column name -> numpy
array: pandas is imported only for DataFrames) and arrays, and returns arrays or an
``xarray.Dataset`` whose variables carry ``units`` and ``long_name``.  The
schema is ``docs/observables.md``.
"""

from collisio.observables.area import disk_rectangle_area
from collisio.observables.blocking import BlockingResult, block_average
from collisio.observables.dataset import (
    SUMMARY_KEYS,
    analyze,
    analyze_plain,
    analyze_tables,
    analyze_tables_plain,
)
from collisio.observables.flow import FlowIntervals, clog_intervals
from collisio.observables.janssen import (
    janssen_profile,
    wall_force_columns,
    wall_forces_from_frames,
)
from collisio.observables.plain import PlainDataset
from collisio.observables.sweep import combine, summary
from collisio.observables.window import RunGeometry, Window, WindowBox, resolve_geometry

__all__ = [
    "SUMMARY_KEYS",
    "BlockingResult",
    "FlowIntervals",
    "PlainDataset",
    "RunGeometry",
    "Window",
    "WindowBox",
    "analyze",
    "analyze_plain",
    "analyze_tables",
    "analyze_tables_plain",
    "block_average",
    "clog_intervals",
    "combine",
    "disk_rectangle_area",
    "janssen_profile",
    "resolve_geometry",
    "summary",
    "wall_force_columns",
    "wall_forces_from_frames",
]


def __getattr__(name: str):
    """``TABLES`` (the table names read) is now :data:`collisio.schema.TABLE_NAMES`."""
    if name == "TABLES":
        from collisio.deprecation import moved_attribute

        return moved_attribute(__name__, name, "collisio.schema", new_name="TABLE_NAMES")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
