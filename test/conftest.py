"""Shared fixtures: the paper scenario and variations of it."""

from __future__ import annotations

import contextlib
import copy
import os
import signal
import socket
import subprocess
import threading
import time
import types
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import pytest
import yaml

from ftc_arm_ros import domain, topics
from ftc_arm_ros.core.config import Scenario, scenario_from_mapping, section_node

DOMAINS_PER_SESSION = 14
"""The session's own domain and those of the tests that need one more (crash, isolation)."""


def _reserve_domains(count: int) -> list[tuple[int, socket.socket]]:
    """Domains nobody on this host uses or has reserved, held for the whole session."""
    held: list[tuple[int, socket.socket]] = []
    start = 10 + os.getpid() % 90
    while len(held) < count:
        d = domain.free_domain(avoid={0, *(h[0] for h in held)}, start=start)
        if d is None:
            raise RuntimeError(f"no free ROS domain for the tests on this host ({len(held)} of {count} found)")
        sock = domain.reserve(d)
        if sock is not None:
            held.append((d, sock))
        start = d + 1
    return held


# Every test run gets ROS domains of its own, with discovery on this host only, so parallel runs
# on a shared machine cannot hear each other (set before any test imports rclpy).
SESSION_DOMAINS = _reserve_domains(DOMAINS_PER_SESSION)
os.environ["ROS_DOMAIN_ID"] = str(SESSION_DOMAINS[0][0])
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def spare_domain(index: int) -> int:
    """The session's extra domain ``index`` (1 .. DOMAINS_PER_SESSION - 1), reserved for it alone."""
    return SESSION_DOMAINS[index][0]

REPO = Path(__file__).resolve().parents[1]

root_topics: Any = types.SimpleNamespace(
    **{k: topics.qualify(v) for k, v in vars(topics).items() if k.isupper() and isinstance(v, str)},
    JOINT_NAMES=topics.JOINT_NAMES,
    RECORDED={topics.qualify(k): v for k, v in topics.RECORDED.items()},
)
"""The package's names as a node at the root namespace resolves them: what a bag recorded there
holds. Bag tests import it as ``topics``."""
PAPER_YAML = REPO / "config" / "paper.yaml"

CATEGORIES = ("unit", "bench", "graph", "colcon", "crash")
"""The test categories (markers registered in setup.cfg): every test carries exactly one."""


def pytest_configure(config: pytest.Config) -> None:
    registered = {line.split(":", 1)[0].strip() for line in config.getini("markers")}
    missing = [c for c in CATEGORIES if c not in registered]
    if missing:
        raise pytest.UsageError(f"markers {missing} are not registered in setup.cfg [tool:pytest] markers")


@pytest.hookimpl(tryfirst=True)  # before -m deselects: `pytest -m unit` fails on an unmarked module too
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Refuse a test without exactly one category marker, so a new module cannot slip through unmarked."""
    wrong: dict[str, list[str]] = {}
    for item in items:
        found = sorted({m.name for m in item.iter_markers() if m.name in CATEGORIES})
        if len(found) != 1:
            wrong.setdefault(item.nodeid.split("::", 1)[0], found)
    if wrong:
        lines = [f"  {path}: {', '.join(found) or 'none'}" for path, found in sorted(wrong.items())]
        raise pytest.UsageError(
            f"every test needs exactly one of the markers {', '.join(CATEGORIES)}, usually a module-level "
            "`pytestmark = pytest.mark.<marker>` (`pytest --markers` says which is which); these have:\n"
            + "\n".join(lines))


def stop_processes(procs: Mapping[str, subprocess.Popen[Any]], grace_s: float = 15.0) -> dict[str, int]:
    """SIGINT (a node's clean shutdown) to each, then SIGKILL what lingers: no process outlives its test.

    Returns the exit codes by name; a killed one shows as -9.
    """
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    codes = {}
    for name, p in procs.items():
        try:
            codes[name] = p.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            p.kill()
            codes[name] = p.wait()
    return codes


def pids_of(name: str, config: Path) -> list[int]:
    """Processes of executable ``name`` started with ``config`` (a path unique to one test identifies its run)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmd = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if any(c.endswith(name.encode()) for c in cmd[:2]) and str(config).encode() in cmd:
                pids.append(int(entry.name))
    return pids


def signal_at(sim_time: Callable[[], float], at: float, name: str, config: Path, sig: int,
              wait_s: float) -> tuple[threading.Thread, list[int]]:
    """A started thread that sends ``sig`` to ``name``'s processes of the run on ``config`` once
    ``sim_time()`` reaches ``at`` (or after ``wait_s``), and the pids it signalled."""
    hit: list[int] = []

    def act() -> None:
        deadline = time.monotonic() + wait_s
        while sim_time() < at and time.monotonic() < deadline:
            time.sleep(0.005)
        for pid in pids_of(name, config):
            os.kill(pid, sig)
            hit.append(pid)

    thread = threading.Thread(target=act)
    thread.start()
    return thread, hit


def paper_document() -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load(PAPER_YAML.read_text())
    return doc


def params(doc: dict[str, Any], node: str) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node`` in a parameter document, whatever form its key takes."""
    found: dict[str, Any] = next(body["ros__parameters"] for key, body in doc.items() if section_node(key) == node)
    return found


def scenario_with(**overrides: Any) -> Scenario:
    """The paper scenario with ``node__key=value`` overrides (e.g. ftc_controller__gamma=[1, 1])."""
    doc = copy.deepcopy(paper_document())
    for name, value in overrides.items():
        node, key = name.split("__")
        params(doc, node)[key] = value
    return scenario_from_mapping(doc, "test")


@pytest.fixture(scope="session")
def paper() -> Scenario:
    return scenario_with()


@pytest.fixture
def context() -> Iterator[Any]:
    """An rclpy Context of its own for one test, shut down after it (rclpy imported here, after
    the environment above is set).

    Every node made during the test is destroyed afterwards, also when the test failed before
    destroying its own: a live node keeps its DDS participant, whose latched writers would go
    on serving later tests on this domain (a stale trajectory once stalled a later run).
    """
    import rclpy
    from rclpy.node import Node

    made: list[Node] = []
    original = Node.__init__

    def tracked(self: Node, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        made.append(self)

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    Node.__init__ = tracked  # type: ignore[method-assign]
    try:
        yield ctx
    finally:
        Node.__init__ = original  # type: ignore[method-assign]
        for node in made:
            with contextlib.suppress(Exception):  # destroyed by the test already
                node.destroy_node()  # type: ignore[no-untyped-call]
        rclpy.try_shutdown(context=ctx)
