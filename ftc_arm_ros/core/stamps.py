"""The stamp codec: sim seconds <-> ROS stamps (``sec``, ``nanosec``), rounded to the nanosecond.

The one definition of how the package turns sim time into a stamp and back. It works on
anything with ``sec`` and ``nanosec`` (builtin_interfaces/Time from rclpy or from rosbags), so
it needs no ROS here; :func:`ftc_arm_ros.nodes.stamps.to_stamp` builds the ROS message from it.
"""

from __future__ import annotations

from typing import Protocol

NS_PER_S = 1_000_000_000
"""Nanoseconds per second: a stamp's ``nanosec`` is below this."""


class Stamp(Protocol):
    """A builtin_interfaces/Time as any message library gives it."""

    @property
    def sec(self) -> int:
        """Whole seconds."""

    @property
    def nanosec(self) -> int:
        """Nanoseconds past ``sec``, below :data:`NS_PER_S`."""


def to_ns(t: float) -> int:
    """Sim time in seconds as whole nanoseconds, the resolution of a stamp (rounded)."""
    return round(t * 1e9)


def split_ns(ns: int) -> tuple[int, int]:
    """Whole nanoseconds as a stamp's (sec, nanosec)."""
    sec, nanosec = divmod(ns, NS_PER_S)
    return sec, nanosec


def stamp_ns(stamp: Stamp) -> int:
    """A stamp as whole nanoseconds (exact, unlike :func:`from_stamp`)."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def from_stamp(stamp: Stamp) -> float:
    """A stamp as seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9
