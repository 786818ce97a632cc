"""A second live publisher on a node's input topic: noticed, reported, and not mixed in.

Two graphs in one namespace of one domain (a second bring-up, a stray ``ros2 topic pub``)
feed a plant two command streams, or a controller two plants' states. The graph alone
cannot tell at once: DDS keeps a killed publisher's endpoint until its lease ends (20 s
measured here with Fast DDS), so a respawned controller shows as two publishers for a while.
So the guard raises its alarm when the graph lists more than one publisher and either what
arrives shows two streams (a controller's states going back in time: one plant's stamps
only go forward) or the second publisher outlives any lease (:data:`PERSISTENT_S`).
Commands carry no stamp, so for the plant only the second rule can tell; until then its
status is a WARN naming both publishers. While the alarm stands the node holds (steps
nothing, answers nothing) and says so on the log and on /diagnostics at ERROR, with the
publishers' nodes; it clears once one publisher is left.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Sequence

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rclpy.topic_endpoint_info import TopicEndpointInfo

from .diagnostics import diagnostic

SUSPICIOUS_EVENTS = 5
"""Events one publisher cannot produce, within :data:`WINDOW_S`, that raise the alarm."""
WINDOW_S = 2.0
PERSISTENT_S = 30.0
"""Seconds two publishers must be listed without a break before they count as two live ones:
longer than the 20-s DDS lease a killed publisher's endpoint outlives its process by."""
ALARM_KEY = "second_publishers"
"""Key of the publishers' node names in the ERROR status; the bring-up watches for it."""


class StreamGuard:
    """Watches one input topic of ``node`` for a second live publisher (module docstring)."""

    def __init__(self, node: Node, topic: str, what: str, evidence: str = "") -> None:
        self._node = node
        self.topic = node.resolve_topic_name(topic)
        self._what = what
        self._evidence = evidence
        self._events: deque[float] = deque()
        self.alarm: str | None = None
        """The ERROR message while two streams are seen, else None."""
        self.alarms = 0
        """How often the alarm was raised in this run."""
        self.held = 0
        """Inputs set aside while the alarm stood."""
        self._names: list[str] = []
        self._several_since: float | None = None

    def suspicious(self) -> None:
        """Note one event a single publisher cannot produce (e.g. a state answered twice)."""
        now = time.monotonic()
        self._events.append(now)
        while self._events and now - self._events[0] > WINDOW_S:
            self._events.popleft()

    def check(self, infos: Sequence[TopicEndpointInfo] | None = None) -> None:
        """Raise or clear the alarm (from a steady timer; a graph query, not per message).

        ``infos``: the topic's publishers, when the caller has just queried them anyway.
        """
        now = time.monotonic()
        while self._events and now - self._events[0] > WINDOW_S:
            self._events.popleft()
        if infos is None:
            infos = self._node.get_publishers_info_by_topic(self.topic)
        publishers = sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos)
        if len(publishers) <= 1:
            self._several_since = None
        elif self._several_since is None:
            self._several_since = now
            self._node.get_logger().warning(
                f"{len(publishers)} publishers on {self.topic} ({', '.join(publishers)}): a killed one stays "
                f"listed for a DDS lease; if they are still there in {PERSISTENT_S:g} s, {self._what} holds")
        self._names = publishers
        persistent = self._several_since is not None and now - self._several_since >= PERSISTENT_S
        if self.alarm is None and len(publishers) > 1 and (len(self._events) >= SUSPICIOUS_EVENTS or persistent):
            self.alarms += 1
            evidence = self._evidence if len(self._events) >= SUSPICIOUS_EVENTS else \
                f"both listed for {now - self._several_since:.0f} s" if self._several_since is not None else ""
            self.alarm = (f"{len(publishers)} live publishers on {self.topic} ({', '.join(publishers)}): "
                          f"{evidence}; {self._what} holds until one is left "
                          "(another graph on this domain and namespace? give it its own ROS_DOMAIN_ID)")
            self._node.get_logger().error(self.alarm)
        elif self.alarm is not None and len(publishers) <= 1:
            self._node.get_logger().warning(f"one publisher left on {self.topic}: going on")
            self.alarm = None
            self._events.clear()

    def hold(self) -> bool:
        """True while the alarm stands: the caller sets the input aside (counted)."""
        if self.alarm is None:
            return False
        self.held += 1
        return True

    def status(self) -> DiagnosticStatus:
        """ERROR while two streams are seen, else OK; for the node's /diagnostics report."""
        if self.alarm is not None:
            return diagnostic(self._node, f"publishers of {self.topic}", "ERROR", self.alarm,
                              {ALARM_KEY: ", ".join(self._names), "held": self.held})
        if len(self._names) > 1:
            return diagnostic(self._node, f"publishers of {self.topic}", "WARN",
                              f"{len(self._names)} publishers listed ({', '.join(self._names)}): a killed one "
                              "stays listed for a DDS lease; two live ones would mix",
                              {"publishers": ", ".join(self._names), "alarms": self.alarms, "held": self.held})
        return diagnostic(self._node, f"publishers of {self.topic}", "OK", "one stream",
                          {"alarms": self.alarms, "held": self.held})
