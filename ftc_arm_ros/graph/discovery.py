"""Who else runs this arm's nodes on the domain: a bring-up looks before it starts its own."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from rclpy.node import Node

from .. import domain, topics
from ..bringup import WATCHER
from .errors import DomainTakenError

DISCOVERY_WAIT_S = 2.0
"""With discovery beyond this host, how long a bring-up looks for another graph (no port shows remote ones)."""
DISCOVERY_LIMIT_S = 20.0
"""The longest a bring-up waits for the participants this host's ports show to name their nodes."""
CLASH_SETTLE_S = 1.0
"""Once one node of another graph is seen, how long to go on listing the others for the message."""


@dataclass(frozen=True)
class DomainLook:
    """What a bring-up must wait to see on its domain before it creates its own nodes.

    ``participants`` is how many DDS participants this host's ports showed before the
    bring-up's own (each ROS context is one, and holds at least one node); ``beyond_host``
    is set when discovery reaches other hosts, whose participants no port shows.
    """

    participants: int
    beyond_host: bool

    @property
    def needed(self) -> bool:
        """Whether anyone could be there: with nobody on this host's ports and no network, start at once."""
        return self.beyond_host or self.participants > 0


def others_on_domain(env: dict[str, str]) -> DomainLook:
    """Count who is on the domain before this process creates its own participant."""
    beyond = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").upper() not in ("LOCALHOST", "OFF")
    return DomainLook(domain.participants_on(domain.domain_of(env)), beyond)


def refuse_shared_domain(watcher: Node, env: dict[str, str], names: Sequence[str], namespace: str,
                         look: DomainLook) -> None:
    """Raise :class:`DomainTakenError` if nodes of ``names`` already run in ``namespace`` on this domain.

    Two graphs in one namespace of one domain take each other's commands and states; both
    then freeze, and each bag mixes the two. Discovery takes a moment, and on a busy host
    many: the look goes on until at least one node per participant the ports showed is
    listed (so every local participant has named its nodes), and with discovery beyond this
    host for at least :data:`DISCOVERY_WAIT_S` more; never past :data:`DISCOVERY_LIMIT_S`.
    """
    ns = topics.normalize_namespace(namespace)
    start = time.monotonic()
    limit = start + DISCOVERY_LIMIT_S
    settled = limit
    while True:
        seen = watcher.get_node_names_and_namespaces()
        clash = domain.same_graph(seen, names, ns, own={WATCHER: 1})
        now = time.monotonic()
        if clash and len(clash) < len(names):  # one seen: the rest of that graph is a moment behind
            settled = min(settled, now + CLASH_SETTLE_S)
        all_local = len(seen) - 1 >= look.participants  # every node but the watcher is another's
        remote_done = not look.beyond_host or now - start >= DISCOVERY_WAIT_S
        if len(clash) >= len(names) or (not clash and all_local and remote_done) or now > min(limit, settled):
            break
        time.sleep(0.1)
    if not clash:
        return
    d = domain.domain_of(env)
    free = domain.free_domain(avoid={d})
    where = f"--domain-id {free} (no participant on this host uses it)" if free is not None else "another --domain-id"
    raise DomainTakenError(
        f"ROS_DOMAIN_ID {d} already runs {', '.join(clash)}: a second graph in namespace {ns} would take its "
        f"commands and mix the bags; run this one with {where}, or give it another --namespace")
