"""The nodes' /diagnostics statuses: naming, levels and the periodic publisher."""

from __future__ import annotations

from collections.abc import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from .. import topics
from .stamps import steady_clock

DIAGNOSTICS_PERIOD_S = 1.0
"""Steady seconds between /diagnostics reports (diagnostic_updater's usual rate)."""
LAW_FAILED_KEY = "law_failed"
"""The key of ftc_controller's ERROR once its law's step failed: ftc_arm run ends the run on it."""
LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR}


def diagnostic(node: Node, what: str, level: str, message: str, values: dict[str, object]) -> DiagnosticStatus:
    """One status of ``node`` for /diagnostics; ``level`` is OK, WARN or ERROR.

    Named after the node, with its namespace when it has one (``arm1/ftc_controller: ...``),
    since /diagnostics is shared by every arm on the domain.
    """
    return DiagnosticStatus(
        level=LEVELS[level], name=f"{status_prefix(node)}: {what}", message=message, hardware_id="ftc_arm",
        values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
    )


def status_prefix(node: Node) -> str:
    """The node's name as its statuses give it: ``ftc_controller``, or ``arm1/ftc_controller``."""
    return node.get_fully_qualified_name().lstrip("/")


def diagnostics_publisher(node: Node, report: Callable[[], list[DiagnosticStatus]]) -> None:
    """Publish ``report()`` on /diagnostics every DIAGNOSTICS_PERIOD_S of steady time."""
    pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)

    def tick() -> None:
        if node.context.ok():
            msg = DiagnosticArray(status=report())
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)

    node.create_timer(DIAGNOSTICS_PERIOD_S, tick, clock=steady_clock())
