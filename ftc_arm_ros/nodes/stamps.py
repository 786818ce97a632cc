"""ROS time for the nodes: sim time as a builtin_interfaces/Time, and the steady clock.

The rule (seconds <-> sec, nanosec, rounded to the ns) is :mod:`ftc_arm_ros.core.stamps`;
this only builds the ROS message from it.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from rclpy.clock import Clock, ClockType

from ..core.stamps import split_ns, to_ns


def to_stamp(t: float) -> Time:
    """Sim time in seconds as a ROS stamp, rounded to the nanosecond."""
    sec, nanosec = split_ns(to_ns(t))
    return Time(sec=sec, nanosec=nanosec)


def steady_clock() -> Clock:
    """A clock that runs without /clock: timers that pace or start the graph need it."""
    return Clock(clock_type=ClockType.STEADY_TIME)
