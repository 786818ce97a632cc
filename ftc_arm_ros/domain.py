"""Who else is on a ROS domain of this host, and which domain is free: RTPS port probing.

DDS participants of one domain on one host each bind a unicast discovery port the RTPS
standard fixes: 7400 + 250 * domain + 10 + 2 * participant (Fast DDS and Cyclone DDS both
follow it). A port this process cannot bind is a live participant there, so a bring-up can
tell in microseconds whether it must wait for discovery before it looks for a second graph,
and suggest a domain nobody on this host uses. Participants on other hosts and RMWs that do
not speak RTPS (e.g. Zenoh) are not seen; ``ftc_arm run --network`` therefore always waits
for discovery instead.

Every domain id this package uses, from ``ROS_DOMAIN_ID`` or ``--domain-id``, passes
:func:`check_domain_id` first (:data:`DOMAIN_IDS`, 0-231): rcl and Fast DDS answer a bad one
with a traceback or a log line and no exit, and this module's probes with an OverflowError.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterable, Mapping

from .errors import DomainIdError

PORT_BASE = 7400
DOMAIN_GAIN = 250
UNICAST_DISCOVERY_OFFSET = 10
PARTICIPANT_GAIN = 2
MAX_PARTICIPANTS = 120
"""Participant ids whose ports fall inside one domain's 250-port block."""
SAFE_DOMAINS = range(0, 102)
"""Domain ids whose ports stay clear of Linux's ephemeral range (ROS 2 docs, "The ROS_DOMAIN_ID")."""
RESERVATION_OFFSET = 5
"""A port of each domain's block that no RTPS participant binds (multicast uses +0 and +1,
unicast +10 and up): a process holding it says it means to use the domain."""
PORT_LIMIT = 65535
USER_UNICAST_OFFSET = 11
"""A participant's user-data unicast port, one above its discovery port: the highest port of its block."""
MAX_DOMAIN_ID = (PORT_LIMIT - PORT_BASE - USER_UNICAST_OFFSET
                 - PARTICIPANT_GAIN * (MAX_PARTICIPANTS - 1)) // DOMAIN_GAIN
"""231: the highest domain all of whose ports (participants 0-119, probed by :func:`participants_on`)
are <= 65535. ROS allows 232, but there only participants 0-62 have ports, and the probe of the
others could not bind."""
DOMAIN_IDS = range(0, MAX_DOMAIN_ID + 1)
"""The domain ids this package accepts; :data:`SAFE_DOMAINS` is the part it suggests."""
ENV_VAR = "ROS_DOMAIN_ID"
FROM_ENV = f"the {ENV_VAR} environment variable"
FROM_OPTION = "--domain-id"


def check_domain_id(text: str, source: str) -> int:
    """The domain ``text`` names, or :class:`DomainIdError` naming ``source`` and what would be right.

    The one rule for a domain id, wherever it comes from: a plain decimal in :data:`DOMAIN_IDS`.
    A sign or a leading zero is refused too: rcl reads ``-1`` as domain 0 and ``010`` as octal 8,
    not the domain this package would probe and record.
    """
    given = text.strip()
    if given.isascii() and given.isdigit() and (given == "0" or not given.startswith("0")):
        if int(given) in DOMAIN_IDS:
            return int(given)
        why = "out of range"
    elif given.startswith("0") and given.isascii() and given.isdigit():
        octal = f": rcl reads it as octal, domain {int(given, 8)}" if set(given) <= set("01234567") else ""
        why = f"a leading zero{octal}"
    elif given[1:].isascii() and given[1:].isdigit() and given[:1] in "+-":
        why = "negative" if given[0] == "-" else "a sign"
    else:
        why = "not a whole number" if given else "empty"
    shown = text if text and text == given and text.isprintable() else repr(text)
    right = (f"a whole number in 0-{MAX_DOMAIN_ID} (a higher one puts RTPS ports past {PORT_LIMIT}; "
             f"0-{SAFE_DOMAINS[-1]} also keep clear of Linux's ephemeral ports)")
    if source == FROM_ENV:
        raise DomainIdError(f"{source} is {shown}: {why}; set it to {right}, or unset it for domain 0")
    raise DomainIdError(f"{source} {shown}: {why}; give {right}")


def domain_of(env: Mapping[str, str]) -> int:
    """The domain an environment names (ROS_DOMAIN_ID; 0 when unset or empty, as rcl reads it), checked.

    Call it before rclpy.init, also in a node executable: rcl refuses a bad one with a traceback,
    Fast DDS one above 232 with a log line only.
    """
    text = env.get(ENV_VAR, "")
    return check_domain_id(text, FROM_ENV) if text.strip() else 0


def domain_for(option: str | None, env: Mapping[str, str]) -> int:
    """The domain a verb's ROS nodes use: ``--domain-id`` if given, else the environment's; checked."""
    return domain_of(env) if option is None else check_domain_id(option, FROM_OPTION)


def _usable(domain_id: int) -> int:
    """``domain_id`` itself if :data:`DOMAIN_IDS` holds it (the ports of the others would not bind)."""
    return check_domain_id(str(domain_id), "domain id")


def discovery_port(domain_id: int, participant: int) -> int:
    """The RTPS unicast discovery port of one participant of a domain."""
    return PORT_BASE + DOMAIN_GAIN * domain_id + UNICAST_DISCOVERY_OFFSET + PARTICIPANT_GAIN * participant


def _bound(port: int) -> bool:
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind(("0.0.0.0", port))
    except OSError:
        return True
    finally:
        probe.close()
    return False


def participants_on(domain_id: int) -> int:
    """How many DDS participants of this host are on the domain now (a participant is a ROS context)."""
    _usable(domain_id)
    return sum(_bound(discovery_port(domain_id, p)) for p in range(MAX_PARTICIPANTS))


def reservation_port(domain_id: int) -> int:
    """The port whose holder has reserved ``domain_id`` on this host (see :func:`reserve`)."""
    return PORT_BASE + DOMAIN_GAIN * domain_id + RESERVATION_OFFSET


def reserve(domain_id: int) -> socket.socket | None:
    """Hold ``domain_id`` for this process, so :func:`free_domain` elsewhere does not hand it out.

    The reservation lasts while the returned socket is open (and ends with the process);
    None if another process holds it. Participants do not see it: it only steers the choice
    of a free domain (test sessions on one host each reserve theirs).
    """
    port = reservation_port(_usable(domain_id))
    held = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        held.bind(("0.0.0.0", port))
    except OSError:
        held.close()
        return None
    return held


def free_domain(avoid: Iterable[int] = (), start: int | None = None) -> int | None:
    """A domain id in :data:`SAFE_DOMAINS` no participant of this host uses, trying from ``start`` on.

    None when every one is taken. A domain someone has reserved (:func:`reserve`) is taken.
    The answer is a suggestion: another process may take the domain before the user does.
    """
    skip = set(avoid)
    first = (os.getpid() % len(SAFE_DOMAINS)) if start is None else start % len(SAFE_DOMAINS)
    for i in range(len(SAFE_DOMAINS)):
        d = SAFE_DOMAINS[(first + i) % len(SAFE_DOMAINS)]
        if d not in skip and not _bound(reservation_port(d)) and participants_on(d) == 0:
            return d
    return None


def same_graph(seen: Iterable[tuple[str, str]], ours: Iterable[str], namespace: str,
               own: Mapping[str, int] | None = None) -> list[str]:
    """Fully qualified names of the nodes in ``seen`` a bring-up of ``ours`` in ``namespace`` would clash with.

    ``seen`` is (name, namespace) as rclpy's graph lists it; ``own`` counts the nodes of
    this process that the list includes (the bring-up's watcher), which are not a clash.
    """
    names = set(ours)
    left = dict(own or {})
    out = []
    for name, ns in seen:
        if name not in names or ns != namespace:
            continue
        if left.get(name, 0) > 0:
            left[name] -= 1
            continue
        out.append(f"{ns.rstrip('/')}/{name}")
    return sorted(out)
