"""fault_detector: tells which actuator failed, from the arm's motion and the commands it was given.

It runs the core's :class:`ftc_arm_ros.core.detector.FaultDetector` (docs/detection.md) on
two inputs, both stamped with the step's sim time: ``joint_states`` (what the controller saw)
and ``ftc_controller/reference``, whose effort field is the command the controller answered
that state with. The command of step k was held until step k + 1, so the detector takes state
k + 1 together with the command stamped k; whichever of the two arrives first waits for the
other (:class:`ftc_arm_ros.core.pairing.StepPairing`: started late, the node gets all the states
so far in one burst and then all the commands, and pairs them from that history). It is a pure
reader: nothing in the loop waits for it except the start gate.

Output: one DiagnosticStatus per actuator (``fault_detector: joint1``, ``fault_detector:
joint2``; OK, WARN while the test fails but its hold has not elapsed, ERROR once a fault is
declared, latched for the run) with key values ``actuator``, ``detected_at`` (sim s, empty
while none), ``estimated_alpha``, ``coverage`` and ``missed_intervals`` (the run's intervals it
could not judge: before the first state it got, or with a lost command). They go out on
``fault_detector/status`` (latched) on every change of level, detection or missed intervals,
and on ``/diagnostics`` once a second.

A state or reference that cannot be used (names, lengths, non-finite values, a stamp going
back) is dropped and counted, as in every node. Sim time going back to 0 (a restarted plant)
starts a new run: the detector learns the healthy arm again.
"""

from __future__ import annotations

import os
from contextlib import suppress
from math import isfinite
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState

from .. import topics
from ..core.arm import ArmModel
from ..core.config import detector_from
from ..core.detector import (
    ERROR,
    OK,
    WARN,
    ActuatorStatus,
    DetectorError,
    FaultDetector,
    detector_coverage,
    run_intervals,
)
from ..core.errors import ConfigError
from ..core.pairing import Arrival, PairingError, StepPair, StepPairing
from ..core.params import DETECTOR_PARAMS, ParamValue
from ..core.stamps import stamp_ns
from .diagnostics import diagnostic, diagnostics_publisher
from .drops import DropCounter
from .lifecycle import closing_logger, run_node
from .parameters import SchemaParameters
from .qos import STATUS_QOS, STEP_DEPTH, STEP_QOS

LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}
State = tuple[float, float, float, float]
Command = tuple[float, float]
NICENESS = 10
"""The detector process yields the CPU to the plant, the controller and the recorder: nothing waits
for it, and it catches up from the writers' history. On a loaded 2-CPU host, the recorder falling
behind the plant is what a crash of the plant can cost steps of (docs/detection.md)."""


def joint_pair(msg: JointState, field: str) -> tuple[float, float] | str:
    """``field`` of a JointState in joint1, joint2 order, or why it cannot be read."""
    names = list(msg.name)
    if sorted(names) != sorted(topics.JOINT_NAMES):
        return f"joint names {names} are not {list(topics.JOINT_NAMES)}"
    values = getattr(msg, field)
    if len(values) != len(names):
        return f"{field} has {len(values)} values for {len(names)} names"
    pair = (float(values[names.index("joint1")]), float(values[names.index("joint2")]))
    if not (isfinite(pair[0]) and isfinite(pair[1])):
        return f"non-finite {field} {list(pair)}"
    return pair


class FaultDetectorNode(Node):
    """The core detector between joint_states / the controller's answers and a diagnostics status."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("fault_detector", **kwargs)
        self.params = SchemaParameters(self, DETECTOR_PARAMS, check=self._check)
        self.params.on_change = self._retune
        self.config = detector_from(self.params.values)
        self.detector: FaultDetector | None = None
        self.drops = DropCounter(self)
        self.samples = 0
        """Intervals of this run the detector took (a state with the command held before it)."""
        self.runs_started = 0
        self.gaps = 0
        """Intervals of this run skipped because their command never came."""
        # as deep as the writers' history: a late start gets all of it in a burst per topic
        self._pairing: StepPairing[State, Command] = StepPairing(STEP_DEPTH)
        self._last_ns: int | None = None
        """The stamp of the last state handed out by the pairing (taken or skipped)."""
        self._first: tuple[int, State] | None = None
        """The run's first state, until the second one gives the sample period."""
        self._period_ns: int | None = None
        """The run's sample period, from its first two states (what its intervals are counted in)."""
        self._published: tuple[int | None, ...] | None = None
        self._status_pub = self.create_publisher(DiagnosticArray, topics.DETECTOR_STATUS, STATUS_QOS)
        # Transient-local readers, as the recorder's: a late match fetches the steps it missed from
        # the writers' history, so no interval is lost (a volatile writer, e.g. a bag replay, is
        # not matched: docs/detection.md).
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_state, STEP_QOS)
        self.create_subscription(JointState, topics.REFERENCE, self._on_reference, STEP_QOS)
        diagnostics_publisher(self, self.diagnostics)
        self._publish(force=True)

    def _check(self, values: dict[str, ParamValue]) -> None:
        detector_from(values)  # the combination (e.g. learning_time against filter_bandwidth)

    def _retune(self, changed: set[str]) -> None:
        self.config = detector_from(self.params.values)
        if self.detector is not None:
            self.detector.retune(self.config.params)
        self.get_logger().info(f"thresholds changed ({sorted(changed)}); the learnt model is kept")

    # --- inputs ------------------------------------------------------------------------------

    def _on_state(self, msg: JointState) -> None:
        self.drops.took(topics.JOINT_STATES)
        q = joint_pair(msg, "position")
        v = joint_pair(msg, "velocity")
        if isinstance(q, str) or isinstance(v, str):
            self.drops.drop(topics.JOINT_STATES, q if isinstance(q, str) else str(v))
            return
        try:
            arrival = self._pairing.add_state(stamp_ns(msg.header.stamp), (q[0], q[1], v[0], v[1]))
        except PairingError as exc:
            self.drops.drop(topics.JOINT_STATES, str(exc))
            return
        if arrival is Arrival.NEW_RUN:
            self._new_run()
        self._advance()

    def _on_reference(self, msg: JointState) -> None:
        self.drops.took(topics.REFERENCE)
        u = joint_pair(msg, "effort")
        if isinstance(u, str):
            self.drops.drop(topics.REFERENCE, u)
            return
        self._pairing.add_command(stamp_ns(msg.header.stamp), u)
        self._advance()

    def _new_run(self) -> None:
        self._log_missed()
        self.get_logger().warning("sim time went back to 0: a new run; learning the healthy arm again")
        self.detector = None
        self._first = None
        self._last_ns = None
        self._period_ns = None
        self.samples = self.gaps = 0
        self.runs_started += 1

    def _advance(self) -> None:
        """Hand the detector every state the pairing has ready, in stamp order."""
        for pair in self._pairing.pairs():
            self._take(pair)

    def _take(self, pair: StepPair[State, Command]) -> None:
        if pair.lost:
            self.gaps += 1  # the next interval starts afresh
            if self.gaps == 1:  # once per run; the count goes out on the status and at the end
                self.get_logger().warning(
                    f"no command for the step at {self._last_ns} ns (a later one came, or the writers' history "
                    f"of {STEP_DEPTH} steps passed it): the detector skips that interval and judges the run "
                    "without it; further ones are counted on its status (missed_intervals) and at the end")
            if self.detector is not None:
                self.detector.skip()
            else:
                self._first = None
        t_ns, x, u = pair.t_ns, pair.state, pair.command
        self._last_ns = t_ns
        if self.detector is None and self._first is None:
            self._first = (t_ns, x)
            return
        try:
            if self.detector is None:  # the second state: now the sample period is known
                assert self._first is not None
                t0, x0 = self._first
                model = ArmModel(self.config.arm)
                self.detector = FaultDetector([model], self.config.params, (t_ns - t0) / 1e9)
                self._period_ns = t_ns - t0
                self.detector.update(t0, x0[:2], x0[2:], None)
                if t0 > 0:
                    self.get_logger().warning(
                        f"the detector's first interval starts at {t0 / 1e9:.3f} s: it does not judge the run "
                        "before (the writers' history no longer held it, or its commands were lost); "
                        "missed_intervals and coverage on its status say how much")
            self.detector.update(t_ns, x[:2], x[2:], u)
        except (DetectorError, ConfigError) as exc:  # a bad sample; or a tuning the stamps' period cannot run
            self.drops.drop(topics.JOINT_STATES, str(exc))
            return
        if u is not None:
            self.samples += 1
        self._publish()

    def _intervals(self) -> int | None:
        """The run's intervals from stamp 0 to the last state handed out (None before the period is known)."""
        if self._period_ns is None or self._last_ns is None:
            return None
        return run_intervals(self._last_ns, self._period_ns)

    def missed_intervals(self) -> int | None:
        """The run's intervals so far that the detector did not take (None before its second state)."""
        intervals = self._intervals()
        return None if intervals is None else max(0, intervals - self.samples)

    def coverage(self) -> float | None:
        """The share of the run's intervals so far that the detector took (None before its second state)."""
        intervals, missed = self._intervals(), self.missed_intervals()
        return None if intervals is None or missed is None else detector_coverage(missed, intervals)

    def seen(self) -> str:
        """How much of the run the detector took, in words, for the log."""
        missed, coverage = self.missed_intervals(), self.coverage()
        if missed is None or coverage is None:
            return f"{self.samples} intervals taken"
        return f"{self.samples} intervals taken, {missed} missed (coverage {coverage:.6f})"

    def _log_missed(self) -> None:
        """One line at the end of a run the detector saw only part of (silent when it saw all)."""
        if self.missed_intervals():
            self.get_logger().warning(f"that run is judged in part: {self.seen()}, {self.gaps} lost commands")

    # --- outputs -----------------------------------------------------------------------------

    def statuses(self) -> tuple[ActuatorStatus, ...] | None:
        """Every actuator' status (None before the second state)."""
        return None if self.detector is None else self.detector.statuses()

    def _status_messages(self) -> list[DiagnosticStatus]:
        current = self.statuses()
        missed, coverage = self.missed_intervals(), self.coverage()
        out = []
        for i, name in enumerate(topics.JOINT_NAMES):
            if current is None:
                level, message, at, alpha = "OK", "waiting for joint states and commands", None, None
            else:
                s = current[i]
                level, message, at, alpha = LEVEL_NAMES[s.level], s.message, s.detected_at, s.estimated_alpha
            out.append(diagnostic(self, name, level, message, {
                "actuator": name,
                "detected_at": "" if at is None else f"{at:.9f}",
                "estimated_alpha": "" if alpha is None else f"{alpha:.4f}",
                "coverage": "" if coverage is None else f"{coverage:.6f}",
                "missed_intervals": "" if missed is None else str(missed),
            }))
        return out

    def _publish(self, force: bool = False) -> None:
        """The status on fault_detector/status when a level, a detection or the missed intervals changed."""
        det = self.detector
        key = () if det is None else (*det.level[0].tolist(), *det.detected_at_ns[0].tolist(),  # cheap, every sample
                                      self.missed_intervals())
        if not force and key == self._published:
            return
        self._published = key
        msg = DiagnosticArray(status=self._status_messages())
        if self._last_ns is not None:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self._last_ns, 1_000_000_000)
        self._status_pub.publish(msg)

    def close(self) -> None:
        """Say what the run gave the detector and what it declared (run_node calls this at the end)."""
        current = self.statuses()
        verdict = "no state pair yet" if current is None else "; ".join(
            f"{name}: {s.message}" for name, s in zip(topics.JOINT_NAMES, current, strict=True))
        closing_logger(self).info(f"{self.seen()}, {self.gaps} lost commands, {self.drops.total} inputs "
                                  f"dropped; {verdict}")

    def diagnostics(self) -> list[DiagnosticStatus]:
        """Per-actuator statuses and dropped inputs, for /diagnostics."""
        return [*self._status_messages(), self.drops.status({"samples": self.samples,
                                                             "waiting_states": self._pairing.waiting})]


def main(args: list[str] | None = None) -> int:
    """Console script ``fault_detector``, at a lower CPU priority than the loop it watches."""
    with suppress(OSError):  # not allowed here: run at the usual priority
        os.nice(NICENESS)
    return run_node(FaultDetectorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
