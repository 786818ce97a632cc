"""fault_detector: tells which actuator failed, from the arm's motion and the commands it was given.

It runs the core's :class:`ftc_arm_ros.core.detector.FaultDetector` (docs/detection.md) on
two inputs, both stamped with the step's sim time: ``joint_states`` (what the controller saw)
and ``ftc_controller/reference``, whose effort field is the command the controller answered
that state with. The command of step k was held until step k + 1, so the detector takes state
k + 1 together with the command stamped k; whichever of the two arrives first waits for the
other. It is a pure reader: nothing in the loop waits for it except the start gate.

Output: one DiagnosticStatus per actuator (``fault_detector: joint1``, ``fault_detector:
joint2``; OK, WARN while the test fails but its hold has not elapsed, ERROR once a fault is
declared, latched for the run) with key values ``actuator``, ``detected_at`` (sim s, empty
while none) and ``estimated_alpha``. They go out on ``fault_detector/status`` (latched) on
every change of level or detection, and on ``/diagnostics`` once a second.

A state or reference that cannot be used (names, lengths, non-finite values, a stamp going
back) is dropped and counted, as in every node. Sim time going back to 0 (a restarted plant)
starts a new run: the detector learns the healthy arm again.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from contextlib import suppress
from math import isfinite
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState

from .. import topics
from ..core.arm import ArmModel
from ..core.config import detector_from
from ..core.detector import ERROR, OK, WARN, ActuatorStatus, DetectorError, FaultDetector
from ..core.errors import ConfigError
from ..core.params import DETECTOR_PARAMS, ParamValue
from ..core.stamps import stamp_ns
from .diagnostics import diagnostic, diagnostics_publisher
from .drops import DropCounter
from .lifecycle import closing_logger, run_node
from .parameters import SchemaParameters
from .qos import STATUS_QOS, STEP_QOS

LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}
GAP_STATES = 100
"""States waiting for one missing command before the detector gives up on that interval."""
NICENESS = 10
"""The detector process yields the CPU to the plant, the controller and the recorder: nothing waits
for it, and it catches up from the writers' history. On a loaded 2-CPU host, the recorder falling
behind the plant is what a crash of the plant can cost steps of (docs/detection.md)."""
PENDING_LIMIT = 1000
"""States or commands kept while their partner has not arrived (1 s at 1 kHz); older ones go."""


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
        """Samples the detector took (state with the command held before it)."""
        self.runs_started = 0
        self.gaps = 0
        """Intervals skipped because their command never came."""
        self._states: OrderedDict[int, tuple[float, float, float, float]] = OrderedDict()
        self._commands: OrderedDict[int, tuple[float, float]] = OrderedDict()
        self._last_ns: int | None = None
        """The stamp of the last state handed to the detector."""
        self._first: tuple[int, tuple[float, float, float, float]] | None = None
        """The run's first state, until the second one gives the sample period."""
        self._published: tuple[int, ...] | None = None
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
        t_ns = stamp_ns(msg.header.stamp)
        if t_ns in self._states or (self._last_ns is not None and t_ns == self._last_ns):
            return  # the same step sent again (a plant resending to a restarted controller)
        if self._last_ns is not None and t_ns < self._last_ns:
            if t_ns == 0:
                self._new_run()
            else:
                self.drops.drop(topics.JOINT_STATES, f"stamp {t_ns} ns not after {self._last_ns} ns")
                return
        self._states[t_ns] = (q[0], q[1], v[0], v[1])
        self._trim(self._states)
        self._advance()

    def _on_reference(self, msg: JointState) -> None:
        self.drops.took(topics.REFERENCE)
        u = joint_pair(msg, "effort")
        if isinstance(u, str):
            self.drops.drop(topics.REFERENCE, u)
            return
        self._commands[stamp_ns(msg.header.stamp)] = u
        self._trim(self._commands)
        self._advance()

    @staticmethod
    def _trim(pending: OrderedDict[int, Any]) -> None:
        while len(pending) > PENDING_LIMIT:
            pending.popitem(last=False)

    def _new_run(self) -> None:
        self.get_logger().warning("sim time went back to 0: a new run; learning the healthy arm again")
        self.detector = None
        self._first = None
        self._last_ns = None
        self._states = OrderedDict((k, s) for k, s in self._states.items() if k == 0)
        self._commands.clear()
        self.runs_started += 1

    def _advance(self) -> None:
        """Hand the detector every state whose preceding command is known, in stamp order."""
        while self._states:
            u: tuple[float, float] | None = None
            if self._last_ns is not None:
                u = self._commands.get(self._last_ns)
                if u is None:
                    if len(self._states) < GAP_STATES:
                        return  # the command of the previous step has not arrived yet
                    self.gaps += 1  # it never will (dropped): the next interval starts afresh
                    self.get_logger().warning(f"no command for the step at {self._last_ns} ns; the detector "
                                              f"skips that interval ({self.gaps} so far)")
                    if self.detector is not None:
                        self.detector.skip()
                    else:
                        self._first = None
            self._take(next(iter(self._states)), u)  # arrival order is stamp order (one writer)

    def _take(self, t_ns: int, u: tuple[float, float] | None) -> None:
        x = self._states.pop(t_ns)
        if self._last_ns is not None:
            self._commands.pop(self._last_ns, None)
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
                self.detector.update(t0, x0[:2], x0[2:], None)
            self.detector.update(t_ns, x[:2], x[2:], u)
        except (DetectorError, ConfigError) as exc:  # a bad sample; or a tuning the stamps' period cannot run
            self.drops.drop(topics.JOINT_STATES, str(exc))
            return
        self.samples += 1
        self._publish()

    # --- outputs -----------------------------------------------------------------------------

    def statuses(self) -> tuple[ActuatorStatus, ActuatorStatus] | None:
        """Both actuators' status (None before the second state)."""
        return None if self.detector is None else self.detector.statuses()

    def _status_messages(self) -> list[DiagnosticStatus]:
        current = self.statuses()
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
            }))
        return out

    def _publish(self, force: bool = False) -> None:
        """The status on fault_detector/status when a level or a detection changed."""
        det = self.detector
        key = () if det is None else (*det.level[0].tolist(), *det.detected_at_ns[0].tolist())  # cheap, every sample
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
        closing_logger(self).info(f"{self.samples} samples, {self.gaps} skipped intervals, "
                                  f"{self.drops.total} inputs dropped; {verdict}")

    def diagnostics(self) -> list[DiagnosticStatus]:
        """Per-actuator statuses and dropped inputs, for /diagnostics."""
        return [*self._status_messages(), self.drops.status({"samples": self.samples})]


def main(args: list[str] | None = None) -> int:
    """Console script ``fault_detector``, at a lower CPU priority than the loop it watches."""
    with suppress(OSError):  # not allowed here: run at the usual priority
        os.nice(NICENESS)
    return run_node(FaultDetectorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
