"""Errors raised by the offline analysis (the core's own are in :mod:`ftc_arm_ros.core.errors`)."""

from __future__ import annotations

from ..core import FtcArmError


class BagError(FtcArmError, ValueError):
    """A rosbag2 cannot be read for the analysis: missing, not a bag, or lacking a topic.

    The message names the bag's path (and the topic, when one is missing or malformed).
    """


class PlotError(FtcArmError, ValueError):
    """Run records handed to the plots do not fit: none given, mismatched lengths, no estimate.

    The message names the argument (or the RunSeries field) at fault.
    """
