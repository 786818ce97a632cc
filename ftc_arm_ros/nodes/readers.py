"""Start gates: wait until the nodes a run needs read a publisher's topic, by name.

A count of matched subscribers cannot tell the controller from the recorder: a plant that
starts once "one reader" matched may step before the recorder is there, and the bag then
lacks the first steps. Waiting by name says what is missing, so a node started by hand in
any order waits for exactly the readers its parameter file names, and can tell the user.

A reader counts once the graph lists a subscription of that node on the topic and the
publisher has matched at least as many subscriptions as the graph lists there: the graph
view (discovery) and the DDS match of one reader arrive separately, and a message published
between the two is lost to a volatile reader.
"""

from __future__ import annotations

from collections.abc import Sequence

from rclpy.node import Node
from rclpy.publisher import Publisher

from .. import topics

WAITING_LOG_PERIOD_S = 5.0
"""Steady seconds between the log lines that say what a start gate still waits for."""


def full_node_name(name: str, namespace: str) -> str:
    """``name`` as a fully qualified node name: relative names live in ``namespace``."""
    return name if name.startswith("/") else topics.qualify(name, namespace)


def missing_readers(node: Node, publisher: Publisher, names: Sequence[str], at_least: int = 1) -> list[str]:
    """What ``publisher`` still waits for: named nodes not reading it, or matches not made yet.

    ``at_least``: subscriptions that must be matched whatever their names (the lockstep
    partner, say). Empty once every named node reads the topic and every listed reader matched.
    """
    infos = node.get_subscriptions_info_by_topic(publisher.topic_name)
    present = {full_node_name(i.node_name, i.node_namespace) for i in infos}
    missing = [n for n in names if full_node_name(n, node.get_namespace()) not in present]
    if missing:
        return missing
    needed = max(len(infos), at_least)
    matched = publisher.get_subscription_count()
    if matched < needed:
        return [f"{needed - matched} reader(s) still matching"]
    return []
