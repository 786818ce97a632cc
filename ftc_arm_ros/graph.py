"""Bring-up of the node graph for ``ftc_arm run``: separate processes or one composed process.

Both ways start the nodes :mod:`ftc_arm_ros.bringup` describes with the same parameter file,
keep discovery on localhost unless asked otherwise, wait until the controller's trajectory
status says "ended", then stop every node with SIGINT (or shutdown, when composed).
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from . import domain, topics
from .bringup import (
    CHECKPOINTED,
    CLOCK_REMAP,
    NODE_CLASSES,
    RESPAWNABLE,
    WATCHER,
    NodeStart,
    graph_nodes,
    split_overrides,
)
from .core import FtcArmError, from_stamp
from .nodes import plant_status
from .nodes.lifecycle import PARENT_PID_ENV, make_executor
from .nodes.plant_status import PlantStatus
from .nodes.qos import CLOCK_QOS, STATUS_QOS, STEP_READER_QOS
from .nodes.stamps import steady_clock
from .nodes.streams import ALARM_KEY


class GraphError(FtcArmError, RuntimeError):
    """A node of the graph failed or the run did not finish."""


class DomainTakenError(GraphError):
    """Another graph of this package runs on the domain and namespace a bring-up would use."""


class RunInterrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP reached ``ftc_arm run``; the nodes are being stopped.

    A KeyboardInterrupt, so no ``except Exception`` on the way swallows it.
    """

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.signal_name = signal.Signals(signum).name
        super().__init__(self.signal_name)


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextmanager
def stop_on_signals(again: str = "ftc_arm run: {signal} again: still stopping the nodes") -> Iterator[None]:
    """Turn the first SIGINT, SIGTERM or SIGHUP into :class:`RunInterrupted`; later ones print ``again``.

    Installed explicitly: a run started with ``&`` from a script inherits SIGINT as ignored,
    and SIGTERM would otherwise kill this process and leave its nodes running. A second
    signal while the nodes are being stopped must not cut that short (the bag is closing).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    stopping: list[int] = []

    def handler(signum: int, _frame: object) -> None:
        if stopping:
            print(again.format(signal=signal.Signals(signum).name), file=sys.stderr, flush=True)
            return
        stopping.append(signum)
        raise RunInterrupted(signum)

    old = {s: signal.signal(s, handler) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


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


@dataclass(frozen=True)
class RunStats:
    """How a run went: exit codes and the CPU each process used while the graph stepped.

    ``cpu_s`` counts user + system seconds from the first to the last control step seen by
    the bring-up (``window_s`` wall seconds), so start-up imports and discovery are excluded.
    """

    codes: dict[str, int]
    cpu_s: dict[str, float]
    window_s: float
    respawns: dict[str, int] = field(default_factory=dict)
    """Nodes restarted after dying (``--respawn``), and how often."""

    def cpu_percent(self) -> dict[str, float]:
        """CPU use per process over the stepping window, in percent of one core."""
        return {n: 100.0 * c / self.window_s for n, c in self.cpu_s.items()} if self.window_s > 0 else {}


_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of a live process (Linux /proc; 0 when unavailable)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return 0.0
    return (int(fields[11]) + int(fields[12])) / _TICK


def own_cpu_s() -> float:
    """User + system CPU seconds of this process, all threads."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


class CpuWindow:
    """Samples CPU counters at the first and at the last control step."""

    def __init__(self, sample: Callable[[], dict[str, float]]) -> None:
        self._sample = sample
        self._start: dict[str, float] | None = None
        self._start_wall = 0.0
        self.stats: dict[str, float] = {}
        self.window_s = 0.0

    def update(self, progress: Progress) -> None:
        """Call often: starts at the first step seen, ends once the run is done."""
        if self._start is None and progress.first_wall is not None:
            self._start, self._start_wall = self._sample(), time.monotonic()
        if self._start is not None and progress.done and not self.stats:
            end = self._sample()
            self.window_s = time.monotonic() - self._start_wall
            self.stats = {n: end[n] - self._start.get(n, 0.0) for n in end}


@dataclass
class Progress:
    """Follows a run from its sim clock and the controller's trajectory status, with no per-step topic.

    Progress and the real-time factor come from the clock (every ``clock_period``); the run is
    done when ftc_controller's latched ``trajectory_status`` says "ended", which it publishes on
    the first state past the end, i.e. after answering the last step. Subscribing to a per-step
    topic would cost this process a wake-up per step on the same cores as the graph.
    """

    duration: float
    out: IO[str] | None = sys.stderr
    sim_time: float = -1.0
    finished: bool = False
    started_wall: float = field(default_factory=time.monotonic)
    first_wall: float | None = None
    first_sim: float = 0.0
    """Sim time of the first clock seen."""
    last_wall: float = 0.0
    _last_line: float = -1e9
    collect_states: bool = False
    states: list[tuple[float, float, float, float, float]] = field(default_factory=list)
    collect_diagnostics: bool = False
    diagnostics: dict[str, dict[str, str]] = field(default_factory=dict)
    """Latest key-values of each /diagnostics status seen, by status name."""
    _diagnostics_after_end: bool = False
    answered: int = 0
    """States the controller answered, from its "ended" status."""
    recorded: dict[str, int] = field(default_factory=dict)
    """Messages the recorder has written per topic, from bag_recorder/status."""
    recording_failed: str | None = None
    """The recorder's ERROR status (it could not write): the run cannot go on."""
    alarm: str | None = None
    """A node's ERROR that ends the run: a second publisher on its input (:mod:`~ftc_arm_ros.nodes.streams`),
    or a lockstep plant whose sim time cannot move on (``stalled``)."""
    stall_s: float = 5.0
    """Wall seconds sim time may stand still, once stepping, before the run is ended as hung.

    A lockstep step takes milliseconds even on a loaded host; a few seconds without one means
    a node stopped answering. (The plant says "controller silent" after its lockstep_timeout.)"""
    start_s: float = 180.0
    """Wall seconds from the bring-up to the first step: imports, discovery and the start gates,
    which on a busy 2-CPU host took up to a minute."""
    latest: dict[str, SeenStatus] = field(default_factory=dict)
    """The latest /diagnostics status of each of this arm's nodes, by status name (for a stall's reason)."""
    _held_until: float = 0.0
    _clock: float = -1.0
    _moved_wall: float = 0.0
    _namespace: str = "/"

    @property
    def done(self) -> bool:
        """True once the controller has answered its last step.

        When collecting /diagnostics, also once a plant report sent after that has arrived: it
        is the one that covers the whole run; or once the plant reports a diverged step, after
        which sim time cannot reach the end (the arm's state is kept, the run is over).
        """
        if self.collect_diagnostics and self.diverged:
            return True
        return self.finished and (not self.collect_diagnostics or self._diagnostics_after_end)

    @property
    def plant(self) -> PlantStatus:
        """The figures of the plant's latest "commands" status (defaults before one has come)."""
        return plant_status.parse(self.diagnostics.get(plant_status.status_name(), {}))

    @property
    def diverged(self) -> bool:
        """The plant reported steps it refused because the integration broke down (a runaway arm)."""
        return self.plant.diverged

    def on_clock(self, msg: ClockMsg) -> None:
        """Advance the sim time seen; note any change (a resumed plant replays from its checkpoint)."""
        t = from_stamp(msg.clock)
        if t != self._clock:
            self._clock, self._moved_wall = t, time.monotonic()
        if t > self.sim_time:
            self.sim_time = t
            self.last_wall = time.monotonic()
            if self.first_wall is None:
                self.first_wall, self.first_sim = self.last_wall, t

    def on_status(self, msg: DiagnosticArray) -> None:
        """Notice the controller's "ended" trajectory status, and how many states it answered."""
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.endswith(": trajectory") and values.get("state") == "ended":
                self.answered = int(values.get("answered", "0"))
                self.finished = True

    def on_recorder_status(self, msg: DiagnosticArray) -> None:
        """Keep the recorder's counts of messages written per topic; note a failed recording."""
        for status in msg.status:
            if status.level == DiagnosticStatus.ERROR:
                if self.recording_failed is None:
                    self.recording_failed = status.message
                    if self.out is not None:
                        print(f"ftc_arm run: {status.message}", file=self.out, flush=True)
                continue
            self.recorded = {kv.key: int(kv.value) for kv in status.values if kv.value.isdigit()}

    def recorded_every_step(self) -> bool:
        """True once the recorder has written every answered step's messages.

        Per answered state the controller sends alpha_hat, a command and a reference, and the
        plant had sent the state (plus the one past the end that ended the run); a step
        answered twice (a restart) only adds to the counts. The fault schedule and the
        trajectory (latched, one message each at least) must be there too.
        """
        per_answer = (topics.REFERENCE, topics.ALPHA_HAT, topics.COMMANDS)
        want = {topics.qualify(t, self._namespace): self.answered for t in per_answer}
        want[topics.qualify(topics.JOINT_STATES, self._namespace)] = self.answered + 1
        # the latched inputs too: on a busy host the recorder may find them only late in a short run
        for latched in (topics.FAULT_SCHEDULE, topics.JOINT_TRAJECTORY):
            want[topics.qualify(latched, self._namespace)] = 1
        return all(self.recorded.get(topic, 0) >= n for topic, n in want.items())

    def on_state(self, msg: JointState) -> None:
        """Keep (t, q1, q2, qdot1, qdot2) of each plant state (tests compare them with the core)."""
        self.states.append((from_stamp(msg.header.stamp), *msg.position, *msg.velocity))

    def watcher(self, context: rclpy.Context, namespace: str = "/") -> Node:
        """The bring-up's own node (:data:`WATCHER`), subscribed to what this tracker needs.

        Its context carries the clock remapping of the run, so ``/clock`` is the arm's clock.
        """
        self._namespace = topics.normalize_namespace(namespace)
        node = Node(WATCHER, namespace=self._namespace, context=context)
        node.create_subscription(ClockMsg, topics.CLOCK, self.on_clock, CLOCK_QOS)
        node.create_subscription(DiagnosticArray, topics.TRAJECTORY_STATUS, self.on_status, STATUS_QOS)
        node.create_subscription(DiagnosticArray, topics.RECORDER_STATUS, self.on_recorder_status, STATUS_QOS)
        if self.collect_states:
            node.create_subscription(JointState, topics.JOINT_STATES, self.on_state, STEP_READER_QOS)
        # always: a node's alarm (two streams on its input) must end the run; about 5 messages/s
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.on_diagnostics, 10)
        return node

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        """Note an alarm of this arm's nodes; when collecting, keep the latest values of every status."""
        now = time.monotonic()
        for status in msg.status:
            if self._ours(status.name):
                self.latest[status.name] = SeenStatus(status.level == DiagnosticStatus.OK, status.message, now)
            if status.level == DiagnosticStatus.ERROR and self.alarm is None and self._ours(status.name) \
                    and any(kv.key in (ALARM_KEY, plant_status.STALLED_KEY) for kv in status.values):
                self.alarm = f"{status.name}: {status.message}"
                if self.out is not None:
                    print(f"ftc_arm run: {self.alarm}", file=self.out, flush=True)
        if not self.collect_diagnostics:
            return
        for status in msg.status:
            self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}
        if self.finished and any(s.name.split(": ", 1)[0].endswith(plant_status.PLANT_NODE) for s in msg.status):
            self._diagnostics_after_end = True

    def _ours(self, status_name: str) -> bool:
        """Whether a status comes from a node of this arm (its name starts with the arm's namespace)."""
        node = status_name.split(": ", 1)[0]
        return node.rsplit("/", 1)[0] == self._namespace.strip("/") if "/" in node else self._namespace == "/"

    @property
    def failure(self) -> str | None:
        """Why the run cannot go on: the recorder could not write, or a node saw two streams."""
        return self.recording_failed or self.alarm

    def hold(self, seconds: float) -> None:
        """Allow sim time to stand still ``seconds`` more from now (a respawned node starting up)."""
        self._held_until = max(self._held_until, time.monotonic() + seconds)

    def stalled(self, now: float) -> str | None:
        """How long sim time has stood still past its bound (a sentence), or None while the run moves.

        Not once the trajectory has ended: sim time then stops by design while the last
        messages drain.
        """
        if self.finished or self.done or now < self._held_until:
            return None
        if self.first_wall is None or self.sim_time <= self.first_sim:  # the first state may wait on start gates
            waited = now - max(self.started_wall, self._held_until)
            return f"no step within {waited:.0f} s of the start" if waited > self.start_s else None
        still = now - max(self.last_wall, self._moved_wall, self._held_until)
        if still <= self.stall_s:
            return None
        t = self._clock if self._clock >= 0.0 else self.sim_time
        return f"sim time stopped at t = {t:.3f} s: no step for {still:.1f} s (limit {self.stall_s:g} s)"

    @property
    def real_time_factor(self) -> float:
        """Sim seconds per wall second from the first step to the latest one."""
        if self.first_wall is None or self.sim_time <= self.first_sim:
            return 0.0
        return (self.sim_time - self.first_sim) / max(self.last_wall - self.first_wall, 1e-9)

    def report(self, final: bool = False) -> None:
        """One progress line: overwritten in place on a terminal, a new line every 2 s in a log."""
        if self.out is None:
            return
        t = max(self.sim_time, 0.0)
        line = f"  sim t = {t:6.3f} / {self.duration:g} s   real-time factor {self.real_time_factor:5.2f}"
        if self.out.isatty():
            print(f"\r{line}", end="\n" if final else "", file=self.out, flush=True)
            return
        now = time.monotonic()
        if final or now - self._last_line >= 2.0:
            self._last_line = now
            print(line, file=self.out, flush=True)


@dataclass(frozen=True)
class SeenStatus:
    """A /diagnostics status as last seen: whether it was OK, its message and when (monotonic s)."""

    ok: bool
    message: str
    wall: float


STATUS_STALE_S = 3.0
"""A node's status older than this (it publishes one every second of steady time) says the node is not spinning."""


def why_stalled(progress: Progress, watcher: Node, names: Sequence[str], now: float) -> str:
    """Which node stopped answering, from what the bring-up can see when sim time stands still.

    The plant's "commands" status says whether it waits for a command (the controller is
    silent) or, when it is stale, that the plant itself stopped; the graph says which nodes
    left and whether a topic of the loop has a second publisher (another graph).
    """
    ns = topics.normalize_namespace(progress._namespace)
    prefix = "" if ns == "/" else ns.strip("/") + "/"
    facts: list[str] = []
    present = {n for n, s in watcher.get_node_names_and_namespaces() if s == ns}
    gone = [n for n in names if n not in present]
    if gone:
        facts.append(f"{', '.join(gone)} not on the ROS graph any more")
    for topic, writer in ((topics.JOINT_STATES, "arm_plant"), (topics.COMMANDS, "ftc_controller")):
        name = topics.qualify(topic, ns)
        count = len(watcher.get_publishers_info_by_topic(name))
        if count != 1 and writer in names:
            facts.append(f"{count} publishers on {name} (one expected: {writer})")
    plant = progress.latest.get(f"{prefix}{plant_status.status_name()}")
    if plant is None or now - plant.wall > STATUS_STALE_S:
        heard = "never sent a status" if plant is None else f"sent no status for {now - plant.wall:.0f} s"
        who = f"arm_plant stopped answering: it {heard} (hung, stopped or cut off)"
    elif not plant.ok:
        culprit = "ftc_controller stopped answering" if "controller" in plant.message else "arm_plant cannot step"
        who = f"{culprit}: arm_plant says \"{plant.message}\""
    else:
        who = f"arm_plant says \"{plant.message}\" but publishes no clock"
    others = [f"{name}: {s.message}" for name, s in sorted(progress.latest.items())
              if not s.ok and not name.startswith(f"{prefix}{plant_status.PLANT_NODE}:")][:3]
    if others:
        facts.append("other statuses: " + "; ".join(others))
    return who + ("; " + "; ".join(facts) if facts else "")


def ros_args(config: Path, overrides: Sequence[str], namespace: str = "/") -> list[str]:
    """Command-line ROS arguments of a node of the run.

    The parameter file, sim time, the arm's own clock (:data:`~ftc_arm_ros.bringup.CLOCK_REMAP`),
    the namespace (when not the root), then the ``-p`` overrides (``name:=value`` for the node
    of a one-node process), which win.
    """
    args = ["--ros-args", "--params-file", str(config), "-p", "use_sim_time:=true",
            "-r", f"{CLOCK_REMAP[0]}:={CLOCK_REMAP[1]}"]
    ns = topics.normalize_namespace(namespace)
    if ns != "/":
        args += ["-r", f"__ns:={ns}"]
    for o in overrides:
        args += ["-p", o]
    return args


def parameters_of(overrides: Sequence[str]) -> list[Parameter]:
    """``name:=value`` overrides as rclpy parameters, the values read as YAML as rcl reads ``-p``.

    An empty list can only be a string array here (the reader lists), which rclpy cannot infer.
    """
    out = []
    for text in overrides:
        name, _, literal = text.partition(":=")
        value = yaml.safe_load(literal)
        out.append(Parameter(name, Parameter.Type.STRING_ARRAY, []) if value == [] else Parameter(name, value=value))
    return out


def run_nodes(progress: Progress, controller: str | None, record_to: Path | None, storage: str) -> list[NodeStart]:
    """The nodes of an ``ftc_arm run`` (:func:`~ftc_arm_ros.bringup.graph_nodes`, with the watcher)."""
    return graph_nodes(controller, record_to is not None, str(record_to), storage, watcher=True,
                       watcher_reads_states=progress.collect_states)


def isolated_env(domain_id: int | None, network: bool = False) -> dict[str, str]:
    """Environment with a ROS domain and localhost-only discovery unless ``network``."""
    env = dict(os.environ)
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(domain_id)
    if not network:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def run_composed(
    config: Path,
    overrides: Sequence[str],
    progress: Progress,
    record_to: Path | None,
    storage: str = "mcap",
    timeout_s: float = 600.0,
    quiet: bool = False,
    env: dict[str, str] | None = None,
    controller: str | None = None,
    namespace: str = "/",
) -> RunStats:
    """All nodes in this process on one executor (``quiet``: no node logs on the console).

    ``env`` (from :func:`isolated_env`) sets the ROS domain and discovery range of the run;
    ``controller`` the control law (None: the parameter file's); ``namespace`` the arm's.
    ``overrides`` (``node:name:=value``) come last and win.
    """
    from . import nodes as node_classes
    from .nodes import FtcControllerNode
    from .nodes.param_files import check_node

    factories: dict[str, Callable[..., Node]] = {exe: getattr(node_classes, cls) for exe, cls in NODE_CLASSES.items()}
    nodes = run_nodes(progress, controller, record_to, storage)
    extra = split_overrides(list(overrides))
    look = others_on_domain(dict(os.environ) if env is None else env)
    context = rclpy.Context()
    restore = _apply_ros_env(env)
    # quiet only silences the console: /rosout keeps every record
    quiet_args = ["--disable-stdout-logs"] if quiet else []
    rclpy.init(args=ros_args(config, [], namespace) + quiet_args, context=context)
    built: list[Node] = []
    try:
        watcher = progress.watcher(context, namespace)
        built.append(watcher)
        if look.needed:
            refuse_shared_domain(watcher, dict(os.environ), [s.executable for s in nodes], namespace, look)
        for start in nodes:  # one process, several nodes: each gets its own overrides
            built.append(factories[start.executable](
                context=context, parameter_overrides=parameters_of(start.ros_overrides(extra))))
            check_node(built[-1], [config])  # its keys in the file against what it declares, as run_node does
        controller_node = next(n for n in built if isinstance(n, FtcControllerNode))
        executor = make_executor(context)
        for node in built:
            executor.add_node(node)
        finished: Future = Future()
        deadline = time.monotonic() + timeout_s

        cpu = CpuWindow(lambda: {"composed": own_cpu_s()})

        hung: list[str] = []

        def tick() -> None:
            progress.report()
            cpu.update(progress)
            now = time.monotonic()
            stall = progress.stalled(now)
            if stall is not None and not finished.done():
                hung.append(f"{stall}; {why_stalled(progress, watcher, [s.executable for s in nodes], now)}")
            if (progress.done or progress.failure is not None or hung or now > deadline) and not finished.done():
                finished.set_result(progress.done)

        watcher.create_timer(0.25, tick, clock=steady_clock())
        while not finished.done():  # a finite timeout: EventsExecutor busy-waits without one
            executor.spin_until_future_complete(finished, timeout_sec=1.0)
        cpu.update(progress)
        if progress.failure is not None:
            raise GraphError(progress.failure)
        if hung:
            raise GraphError(hung[0])
        _drain(executor, progress, record_to is not None and progress.finished)
        progress.report(final=True)
        if not progress.done:
            raise GraphError(f"composed run did not finish within {timeout_s:g} s (sim t = {progress.sim_time:g})")
        if controller_node.answered <= 0:
            raise GraphError("ftc_controller answered no state")
        return RunStats(codes={"composed": 0}, cpu_s=cpu.stats, window_s=cpu.window_s)
    finally:
        for node in reversed(built):
            close = getattr(node, "close", None)
            if callable(close):
                close()
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        restore()


_ROS_ENV = ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")


def _apply_ros_env(env: dict[str, str] | None) -> Callable[[], None]:
    """Put the run's domain and discovery range into this environment; returns the undo.

    rclpy.init reads both from the environment, so they must be set before it runs.
    """
    if env is None:
        return lambda: None
    old = {k: os.environ.get(k) for k in _ROS_ENV}
    for k in _ROS_ENV:
        if k in env:
            os.environ[k] = env[k]
        else:
            os.environ.pop(k, None)

    def restore() -> None:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return restore


DRAIN_S = 0.5
"""Once the last step is answered, the graph runs this long more (the plant's step under the
final zero command reaches the recorder) before the nodes are stopped."""
CATCH_UP_S = 20.0
"""How long the bring-up waits, at most, for a recorder that is behind to write every step."""


def _drain(executor: Any, progress: Progress, recording: bool) -> None:
    """Let the last messages arrive: DRAIN_S, and with a recorder until it has written every step.

    A recorder on a busy machine can be a good fraction of a second behind the graph; stopping
    it on a fixed delay would cut the end off the bag.
    """
    start = time.monotonic()
    while True:
        now = time.monotonic()
        if now - start >= DRAIN_S and (not recording or progress.recorded_every_step() or now - start > CATCH_UP_S):
            return
        executor.spin_once(timeout_sec=0.05)


@dataclass
class Proc:
    """One started node process (``argv`` to start it again)."""

    name: str
    popen: subprocess.Popen[str]
    log: Path
    argv: list[str]
    respawns: int = 0


def executable(name: str) -> str:
    """A console script of this install (beside the running interpreter), else from PATH."""
    beside = Path(sys.executable).with_name(name)
    return str(beside) if beside.exists() else name


def run_processes(
    config: Path,
    overrides: Sequence[str],
    progress: Progress,
    record_to: Path | None,
    log_dir: Path,
    env: dict[str, str],
    storage: str = "mcap",
    timeout_s: float = 600.0,
    pin_cpu: int | None = None,
    checkpoint_dir: Path | None = None,
    respawn: int = 0,
    controller: str | None = None,
    namespace: str = "/",
) -> RunStats:
    """Each node as its own process through its console script, as ``ros2 run`` would.

    The nodes start in :data:`~ftc_arm_ros.bringup.NODE_EXECUTABLES` order without waiting on
    each other: the start gates hold the first step until every reader named is there.
    ``pin_cpu``: put the lockstep pair on that CPU and the other nodes on the rest (see :func:`pin`).
    ``checkpoint_dir``: the plant, controller and injector keep a checkpoint there (any left
    from an earlier run is removed first: this is a fresh run). ``respawn``: restart a node of
    :data:`RESPAWNABLE` that dies, up to that many times each, as launch's ``respawn`` does;
    with checkpoints it resumes the run where it stopped. Any other death ends the run with a
    :class:`GraphError` giving the exit status and the last log lines.
    """
    log_dir.mkdir(parents=True, exist_ok=True)
    procs: list[Proc] = []
    env = {**env, PARENT_PID_ENV: str(os.getpid())}  # the nodes stop themselves if this process dies
    look = others_on_domain(env)
    context = rclpy.Context()
    restore = _apply_ros_env(env)
    rclpy.init(args=["--ros-args", "-r", f"{CLOCK_REMAP[0]}:={CLOCK_REMAP[1]}"], context=context)
    watcher = progress.watcher(context, namespace)
    executor = make_executor(context)
    executor.add_node(watcher)
    extra_by_node = split_overrides(list(overrides))
    starts = run_nodes(progress, controller, record_to, storage)
    try:
        if look.needed:
            refuse_shared_domain(watcher, env, [s.executable for s in starts], namespace, look)
        for start in starts:
            name = start.executable
            extra = start.ros_overrides(extra_by_node)
            if checkpoint_dir is not None and name in CHECKPOINTED:
                checkpoint_dir.mkdir(parents=True, exist_ok=True)
                ckpt = checkpoint_dir / f"{name}.ckpt"
                ckpt.unlink(missing_ok=True)
                extra += [f"checkpoint:={ckpt}"]
            log = log_dir / f"{name}.log"
            argv = [executable(name), *ros_args(config, extra, namespace)]
            procs.append(Proc(name, _spawn(argv, log, env, "w"), log, argv))
            if pin_cpu is not None:
                pin(procs[-1].popen.pid, name, pin_cpu)
        cpu = CpuWindow(lambda: {"ftc_arm": own_cpu_s()} | {p.name: process_cpu_s(p.popen.pid) for p in procs})
        deadline = time.monotonic() + timeout_s
        last = 0.0
        while not progress.done:
            executor.spin_once(timeout_sec=0.05)
            cpu.update(progress)
            _supervise(procs, respawn, progress, env, pin_cpu, checkpoint_dir is not None)
            if progress.failure is not None:
                raise GraphError(progress.failure)
            now = time.monotonic()
            stall = progress.stalled(now)
            if stall is not None:
                raise GraphError(f"{stall}; {why_stalled(progress, watcher, [s.executable for s in starts], now)}")
            if time.monotonic() - last > 0.25:
                progress.report()
                last = time.monotonic()
            if time.monotonic() > deadline:
                raise GraphError(f"run did not finish within {timeout_s:g} s (sim t = {progress.sim_time:g})")
        cpu.update(progress)
        _drain(executor, progress, record_to is not None and progress.finished)
        progress.report(final=True)
    finally:
        codes = stop_processes(procs)
        watcher.destroy_node()
        rclpy.try_shutdown(context=context)
        restore()
    failed = {n: c for n, c in codes.items() if c != 0}
    if failed:
        raise GraphError("node(s) exited with an error: " + ", ".join(
            f"{n} (exit {c}; log {log_dir / (n + '.log')})" for n, c in failed.items()))
    return RunStats(codes=codes, cpu_s=cpu.stats, window_s=cpu.window_s,
                    respawns={p.name: p.respawns for p in procs if p.respawns})


def _spawn(argv: list[str], log: Path, env: dict[str, str], mode: str) -> subprocess.Popen[str]:
    with log.open(mode) as handle:  # the child has its own copy of the descriptor
        return subprocess.Popen(argv, env=env, stdout=handle, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True)


def _supervise(procs: list[Proc], respawn: int, progress: Progress, env: dict[str, str], pin_cpu: int | None,
               resumes: bool) -> None:
    """Restart a dead node that may be restarted; for any other, raise with its status and log."""
    for p in procs:
        code = p.popen.poll()
        if code is None:
            continue
        if p.name not in RESPAWNABLE or p.respawns >= respawn:
            hint = ""
            if p.name in RESPAWNABLE and respawn == 0:
                hint = "\n(--respawn N restarts a node that dies; it resumes the run from its checkpoint)"
            raise _died(p, code, hint)
        p.respawns += 1
        progress.hold(RESPAWN_GRACE_S)
        how = "on its checkpoint" if resumes and p.name in CHECKPOINTED else "afresh"
        when = f"at sim t = {progress.sim_time:.3f} s" if progress.sim_time >= 0.0 else "before the first step"
        note = f"{p.name} exited with status {code} {when}; respawned ({p.respawns} of {respawn}), {how}"
        print(f"ftc_arm run: {note}", file=sys.stderr, flush=True)
        with p.log.open("a") as log:
            log.write(f"--- {note} ---\n")
        p.popen = _spawn(p.argv, p.log, env, "a")
        if pin_cpu is not None:
            pin(p.popen.pid, p.name, pin_cpu)


RESPAWN_GRACE_S = 90.0
"""How long sim time may stand still while a respawned node starts (imports, discovery, its checkpoint)."""
LOCKSTEP_PAIR = frozenset({"arm_plant", "ftc_controller"})


def pin(pid: int, name: str, cpu: int) -> None:
    """CPU affinity of a just-started node: the lockstep pair on ``cpu``, the others elsewhere.

    In lockstep the plant and the controller take turns, so one CPU serves both, and a wake-up
    on the same CPU is cheaper than one across CPUs (docs/benchmarks.md). Set right after the
    process starts, before it creates its DDS threads, which inherit it.
    """
    allowed = os.sched_getaffinity(0)
    if cpu not in allowed:
        raise GraphError(f"--pin: CPU {cpu} is not available here; choose one of {sorted(allowed)}")
    others = allowed - {cpu} or {cpu}
    os.sched_setaffinity(pid, {cpu} if name in LOCKSTEP_PAIR else others)


def _died(p: Proc, code: int, hint: str = "") -> GraphError:
    tail = p.log.read_text(errors="replace").strip().splitlines()[-8:]
    return GraphError(f"{p.name} exited early with status {code}; last log lines:\n  " + "\n  ".join(tail) + hint)


def _check_alive(procs: list[Proc]) -> None:
    for p in procs:
        code = p.popen.poll()
        if code is not None:
            raise _died(p, code)


STOP_GRACE_S = 20.0
"""How long a node may take to exit after SIGINT before it is killed: a bound for a hang, not a
speed. A plant once took over 5 s to tear its DDS participant down on a loaded host (the
previous bound) after a complete run, and was reported as failed."""


def stop_processes(procs: list[Proc], grace_s: float = STOP_GRACE_S) -> dict[str, int]:
    """SIGINT every process, wait (all of them within ``grace_s`` together), then SIGKILL what is left.

    SIGCONT first: a node stopped by SIGSTOP (a hung run's suspect) could not act on SIGINT.
    """
    for p in procs:
        if p.popen.poll() is None:
            p.popen.send_signal(signal.SIGCONT)
            p.popen.send_signal(signal.SIGINT)
    codes: dict[str, int] = {}
    deadline = time.monotonic() + grace_s
    for p in procs:
        try:
            codes[p.name] = p.popen.wait(timeout=max(deadline - time.monotonic(), 0.1))
        except subprocess.TimeoutExpired:
            p.popen.kill()
            codes[p.name] = p.popen.wait()
    return codes
