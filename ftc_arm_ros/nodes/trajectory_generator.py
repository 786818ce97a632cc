"""trajectory_generator: the sinusoidal reference as a JointTrajectory the controller follows.

At start-up it publishes the whole scenario, t = 0 ... duration, with points every
``point_period`` s carrying analytic positions, velocities and accelerations (latched, so
a controller that starts later still gets it). A parameter change publishes a new
trajectory from the current sim time on; the controller switches to it from its start,
as joint_trajectory_controller replaces a trajectory.
"""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Duration
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .. import topics
from ..core.config import check_trajectory, trajectory_config_from
from ..core.params import TRAJECTORY_PARAMS
from ..core.trajectory import sample_points
from .lifecycle import run_node
from .parameters import SchemaParameters
from .qos import LATCHED_QOS
from .stamps import to_stamp


def trajectory_message(values: dict[str, Any], start: float) -> JointTrajectory:
    """Points of the configured sinusoid from ``start`` to ``duration``."""
    config = trajectory_config_from(values)
    times, refs = sample_points(config.source, start, config.duration, config.point_period)
    msg = JointTrajectory()
    msg.header.stamp = to_stamp(start)
    msg.joint_names = list(topics.JOINT_NAMES)
    for t, r in zip(times, refs, strict=True):
        rel = to_stamp(t - start)
        msg.points.append(JointTrajectoryPoint(
            positions=[r[0], r[1]], velocities=[r[2], r[3]], accelerations=[r[4], r[5]],
            time_from_start=Duration(sec=rel.sec, nanosec=rel.nanosec),
        ))
    return msg


class TrajectoryGenerator(Node):
    """Publishes the reference; republishes from now on after a parameter change."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("trajectory_generator", **kwargs)
        self.params = SchemaParameters(self, TRAJECTORY_PARAMS, check=check_trajectory)
        self.params.on_change = self._republish
        self._pub = self.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, LATCHED_QOS)
        self.published = 0
        self._publish_from(0.0)

    def _publish_from(self, start: float) -> None:
        self._pub.publish(trajectory_message(self.params.values, start))
        self.published += 1

    def _republish(self, changed: set[str]) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        duration = trajectory_config_from(self.params.values).duration
        if now >= duration:
            self.get_logger().warning(
                f"{sorted(changed)} changed at t = {now:.3f} s, after the end ({duration:g} s): nothing to publish")
            return
        self._publish_from(now)
        self.get_logger().info(f"new trajectory from t = {now:.3f} s ({sorted(changed)} changed)")


def main(args: list[str] | None = None) -> int:
    """Console script ``trajectory_generator``."""
    return run_node(TrajectoryGenerator, args)


if __name__ == "__main__":
    raise SystemExit(main())
