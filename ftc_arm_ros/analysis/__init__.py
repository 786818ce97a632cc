"""Offline analysis: the paper's reference rows and text tables (plots live in their own module).

The names below are its public API. They load on first use, so that importing one (say the
tables, for the CLI) does not import rosbags; :mod:`.plots` (matplotlib) is not among them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import exports

if TYPE_CHECKING:
    from .analyse import BagAnalysis, analyse_bag
    from .bag import BagData, JointStates, ReferenceSeries, Series, read_bag
    from .errors import BagError, PlotError
    from .recover import Recovery, needs_recovery, recover_bag
    from .runs import RunSeries, series_from_bag, series_from_trace
    from .tables import detection_table, table2, table3

_HOME = {
    "BagAnalysis": "analyse", "analyse_bag": "analyse",
    "BagData": "bag", "JointStates": "bag", "ReferenceSeries": "bag", "Series": "bag", "read_bag": "bag",
    "BagError": "errors", "PlotError": "errors",
    "Recovery": "recover", "needs_recovery": "recover", "recover_bag": "recover",
    "RunSeries": "runs", "series_from_bag": "runs", "series_from_trace": "runs",
    "table2": "tables", "table3": "tables", "detection_table": "tables",
}
"""The module each public name lives in."""

__all__ = [
    "BagAnalysis",
    "BagData",
    "BagError",
    "JointStates",
    "PlotError",
    "Recovery",
    "ReferenceSeries",
    "RunSeries",
    "Series",
    "analyse_bag",
    "detection_table",
    "needs_recovery",
    "read_bag",
    "recover_bag",
    "series_from_bag",
    "series_from_trace",
    "table2",
    "table3",
]

__getattr__ = exports(__name__, _HOME)
