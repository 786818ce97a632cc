"""Throttled counting of rejected inputs, and the "inputs" status it reports."""

from __future__ import annotations

from collections import Counter

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node

from .diagnostics import diagnostic


class DropCounter:
    """Counts rejected inputs by reason and warns at most once a second per reason."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self.counts: Counter[str] = Counter()
        self.received: Counter[str] = Counter()
        """Messages taken per topic, valid or not (drops are a part of them)."""
        self._reported = 0

    def took(self, topic: str) -> None:
        """Count one message taken on ``topic``."""
        self.received[topic] += 1

    @property
    def total(self) -> int:
        """All inputs dropped so far."""
        return sum(self.counts.values())

    def drop(self, topic: str, reason: str) -> None:
        """Record one dropped message on ``topic`` and why."""
        self.counts[topic] += 1
        self._node.get_logger().warning(
            f"dropped a message on {topic}: {reason} ({self.counts[topic]} dropped there so far)",
            throttle_duration_sec=1.0,
        )

    def status(self, values: dict[str, object] | None = None) -> DiagnosticStatus:
        """The node's "inputs" status for /diagnostics, shared by the nodes that report one.

        WARN when inputs were dropped since the previous one; ``values`` go before the counts.
        """
        new = self.total - self._reported
        self._reported = self.total
        return diagnostic(self._node, "inputs", "WARN" if new else "OK",
                          f"{new} inputs dropped since the last report" if new else "no bad input",
                          {**(values or {}), "dropped": dict(self.counts)})
