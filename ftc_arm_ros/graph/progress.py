"""Following a run from outside: its sim clock, the controller's status, the recorder's counts, stalls, CPU."""

from __future__ import annotations

import os
import resource
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from .. import topics
from ..bringup import WATCHER
from ..core import from_stamp
from ..nodes import plant_status
from ..nodes.diagnostics import LAW_FAILED_KEY
from ..nodes.plant_status import PlantStatus
from ..nodes.qos import CLOCK_QOS, STATUS_QOS, STEP_READER_QOS
from ..nodes.streams import ALARM_KEY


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
    out: IO[str] | None = field(default_factory=lambda: sys.stderr)  # the stderr of when it is made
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
    nodes_log_here: bool = False
    """The nodes log to this console (a composed run, not quiet): the recorder's own error line
    says why it failed, so the failure is not printed again."""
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
        now = time.monotonic()
        if t != self._clock:
            self._clock, self._moved_wall = t, now
        if t > self.sim_time:
            self.sim_time = t
            self.last_wall = now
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
                    if self.out is not None and not self.nodes_log_here:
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
                    and any(kv.key in (ALARM_KEY, LAW_FAILED_KEY, plant_status.STALLED_KEY) for kv in status.values):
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


DRAIN_S = 0.5
"""Once the last step is answered, the graph runs this long more (the plant's step under the
final zero command reaches the recorder) before the nodes are stopped."""
CATCH_UP_S = 20.0
"""How long the bring-up waits, at most, for a recorder that is behind to write every step."""


def drain(executor: Any, progress: Progress, recording: bool) -> None:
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
