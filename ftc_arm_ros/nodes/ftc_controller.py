"""ftc_controller: answers each joint state with a command, like a ros2_control effort controller.

The reference comes as a JointTrajectory (positions, velocities and accelerations per point)
and is sampled with quintic interpolation. A new trajectory replaces the old one from its
start time (header.stamp; zero = from the first point's time) on, as in
joint_trajectory_controller. States whose stamp lies beyond the last point are not answered:
the run ends there (in lockstep the plant then waits). A state that arrives before any
trajectory is kept and answered once one arrives.

A state received again, same stamp and same values (a plant resending it to a restarted
controller, or a restarted plant resuming), is answered again with the same three messages
and without advancing the law: the lockstep plant is waiting for exactly that command.

With ``checkpoint`` set, the law's state and the last answer are written before the answer
goes out, so a controller restarted on its predecessor's open checkpoint carries on with the
same alpha_hat (and integrals) instead of re-adapting from alpha_initial. The checkpoint also
keeps the time each latched trajectory was read at, so the history the generator delivers
again is placed where it was (a zero stamp means "from now", and now is no longer 0).

A run in progress without a joint state for ``state_timeout`` wall seconds is reported (the
plant is gone or stalled).

Per answered state, in this order: alpha_hat, the command, then the reference (stamped with
the state's time, effort = u). The two unstamped messages go out before the plant can move
on, so a recorder that stores them at the latest sim time it has seen stores them at this
step; the reference carries its own stamp and leaves the plant's critical path.
"""

from __future__ import annotations

import math
import time
from collections import deque
from math import isfinite
from typing import Any, cast

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from .. import topics
from ..core import checkpoint
from ..core.arm import State
from ..core.checkpoint import flatten, unflatten
from ..core.config import check_controller, controller_from
from ..core.errors import ConfigError
from ..core.faults import FaultTimeline
from ..core.lawplugin import LawError
from ..core.params import CONTROLLER_NAMES, ParamValue
from ..core.schema import controller_params
from ..core.simulation import make_controller
from ..core.stamps import from_stamp
from ..core.trajectory import QuinticTrajectory
from .checkpoints import open_checkpoint
from .diagnostics import LAW_FAILED_KEY, diagnostic, diagnostics_publisher
from .drops import DropCounter
from .lifecycle import closing_logger, run_node
from .parameters import SchemaParameters
from .parsers import profile_label, schedule_timeline
from .qos import LATCHED_QOS, STATUS_QOS, STEP_QOS, STEP_READER_QOS
from .readers import WAITING_LOG_PERIOD_S, missing_readers
from .stamps import steady_clock, to_stamp
from .streams import StreamGuard


def parse_trajectory(msg: JointTrajectory, now: float) -> QuinticTrajectory | str:
    """A trajectory message as an interpolant, or the reason it is unusable."""
    names = list(msg.joint_names)
    if sorted(names) != sorted(topics.JOINT_NAMES):
        return f"joint_names {names} are not {list(topics.JOINT_NAMES)}"
    order = [names.index(n) for n in topics.JOINT_NAMES]
    if not msg.points:
        return "no points"
    start = from_stamp(msg.header.stamp)
    if start == 0.0:
        start = now
    times: list[float] = []
    pos: list[tuple[float, float]] = []
    vel: list[tuple[float, float]] = []
    acc: list[tuple[float, float]] = []
    for i, p in enumerate(msg.points):
        for field in ("positions", "velocities", "accelerations"):
            values = getattr(p, field)
            if len(values) != 2:
                return f"point {i}: {field} has {len(values)} values, expected 2"
            if not all(isfinite(v) for v in values):
                return f"point {i}: non-finite {field}"
        t = start + from_stamp(p.time_from_start)
        if times and t <= times[-1]:
            return f"point {i}: time_from_start not increasing"
        times.append(t)
        pos.append((p.positions[order[0]], p.positions[order[1]]))
        vel.append((p.velocities[order[0]], p.velocities[order[1]]))
        acc.append((p.accelerations[order[0]], p.accelerations[order[1]]))
    return QuinticTrajectory(times, pos, vel, acc)


_JOINT_ORDER = list(topics.JOINT_NAMES)

Answer = tuple[float, State, tuple[float, ...], tuple[float, ...], tuple[float, ...]]
"""The last answered state and what went out for it: t, x, alpha_hat, u, the reference."""


class FtcControllerNode(Node):
    """The control laws of the core behind the ros2_control effort interface."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("ftc_controller", **kwargs)
        self.params = SchemaParameters(self, controller_params(), check=self._check)  # the laws installed now
        self.params.on_change = self._reconfigure
        self.config = controller_from(self.params.values)
        self.law = make_controller(self.config)
        self.trajectories: list[QuinticTrajectory] = []
        self._messages: list[JointTrajectory] = []
        """The message of each trajectory in use, to recognise one announced again."""
        self.drops = DropCounter(self)
        self.last_t: float | None = None
        self.answered = 0
        self.withheld = 0
        """States the law failed on: its command raised or came out non-finite, and nothing was sent. The law
        then answers no more, so this is 0 or 1."""
        self.law_failed: str | None = None
        """Why the law's step failed (it raised or returned no command): no state is answered after it."""
        self.unanswered = 0
        """States that arrived after the law failed."""
        self.runs_started = 0
        """Times sim time went back to 0 (a restarted plant) and the law was reset."""
        self.finished = False
        self._pending: tuple[float, State] | None = None
        self._alpha_msg, self._cmd_msg, self._ref_msg = Float64MultiArray(), Float64MultiArray(), JointState()
        self._ref_msg.name = list(topics.JOINT_NAMES)
        self._alpha_pub = self.create_publisher(Float64MultiArray, topics.ALPHA_HAT, STEP_QOS)
        self._ref_pub = self.create_publisher(JointState, topics.REFERENCE, STEP_QOS)
        self._cmd_pub = self.create_publisher(Float64MultiArray, topics.COMMANDS, STEP_QOS)
        self._status_pub = self.create_publisher(DiagnosticArray, topics.TRAJECTORY_STATUS, STATUS_QOS)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_state, STEP_READER_QOS)
        self.state_guard = StreamGuard(self, topics.JOINT_STATES, "the controller", "states going back in time")
        self.create_subscription(JointTrajectory, topics.JOINT_TRAJECTORY, self._on_trajectory, LATCHED_QOS)
        self._schedule_topic = self.create_subscription(
            Float64MultiArray, topics.FAULT_SCHEDULE, self._on_schedule, LATCHED_QOS).topic_name
        self.known_fault: FaultTimeline | None = None
        self._outputs_matched = False
        self._waiting_logged = time.monotonic() - WAITING_LOG_PERIOD_S + 1.0  # first line after 1 s
        self._retry_timer = self.create_timer(0.02, self._retry_pending, clock=steady_clock())
        self.reanswered = 0
        """States received again (same stamp and values) and answered again with the same command."""
        self._last_answer: Answer | None = None
        self._last_state_wall = time.monotonic()
        self.plant_silent = False
        self.resumed_at: float | None = None
        self.resumed = False
        """True when this node took over a crashed run from its checkpoint."""
        self._trajectory_nows: deque[float] = deque(maxlen=LATCHED_QOS.depth)
        """The "now" each received trajectory was read at (a zero stamp starts it then)."""
        self._replayed_nows: list[float] = []
        self._resumed_answer: Answer | None = None
        """Restored from a checkpoint: its alpha_hat and reference go out again once the recorder reads."""
        self._checkpoint = open_checkpoint(self, self.params.values, "ftc_controller",
                                           self._fingerprint(), self._restore)
        self.create_timer(0.1, self._check_plant, clock=steady_clock())
        diagnostics_publisher(self, self.diagnostics)
        self._publish_status()

    def _fingerprint(self) -> str:
        """What a resume must not change: the law, its gains and its arm model (what its state means)."""
        c = self.config
        return checkpoint.fingerprint(c.controller, c.arm, c.gains, c.adaptation, c.pid, c.mrac, c.ftsmc, c.rls,
                                      c.torque_limit, *(c.law_params if c.controller not in CONTROLLER_NAMES else ()))

    def _restore(self, snap: checkpoint.Snapshot) -> str:
        answered, last_t, *rest = snap.hot
        shape = [(str(name), int(n)) for name, n in snap.state["law_shape"]]
        law_state, rest = unflatten(shape, rest)
        self.law.restore(law_state)
        self.answered = int(answered)
        self.last_t = None if math.isnan(last_t) else last_t
        self._replayed_nows = [float(t) for t in snap.state["trajectory_nows"]]
        if snap.state["answered_before"]:
            t, q1, q2, v1, v2, a1, a2, u1, u2, *ref = rest
            self._last_answer = (t, (q1, q2, v1, v2), (a1, a2), (u1, u2), tuple(ref))
            self._resumed_answer = self._last_answer
        self.resumed_at = self.last_t
        self.resumed = True
        return f" at t = {self.last_t} s with alpha_hat {list(self.law.alpha_hat)}"

    def _write_checkpoint(self, final: bool = False) -> None:
        """Save (or, ``final``, close) the checkpoint.

        JSON: the law's shape and the seldom-changing bookkeeping, encoded again only when they
        change. Doubles: answered, last_t, the law's numbers and the last answer.
        """
        assert self._checkpoint is not None
        shape, numbers = flatten(self.law.snapshot())
        answered_before = self._last_answer is not None
        nows = tuple(self._trajectory_nows)

        def seldom() -> dict[str, object]:
            return {"law_shape": [list(s) for s in shape], "trajectory_nows": list(nows),
                    "answered_before": answered_before}

        last = self._last_answer
        answer = () if last is None else (last[0], *last[1], *last[2], *last[3], *last[4])
        hot = (float(self.answered), math.nan if self.last_t is None else self.last_t, *numbers, *answer)
        if final:
            self._checkpoint.close(seldom, hot)
        else:
            self._checkpoint.save(seldom, hot, key=(shape, answered_before, nows))

    def _check_plant(self) -> None:
        """Report a run in progress whose plant stopped sending states, or a second plant."""
        self.state_guard.check()
        if self.answered == 0 or self.finished or self.plant_silent:
            return
        silent_for = time.monotonic() - self._last_state_wall
        timeout = self.config.state_timeout
        if silent_for > timeout:
            self.plant_silent = True
            self.get_logger().error(
                f"no joint state for {silent_for:.1f} s after t = {self.last_t} s (state_timeout {timeout:g} s): "
                "the plant is silent or gone")

    def _check(self, proposed: dict[str, ParamValue]) -> None:
        check_controller(proposed)
        if hasattr(self, "params"):  # a change at run time: the law must build with it (a plugin may refuse)
            make_controller(controller_from(proposed))
        current = self.params.values.get("controller") if hasattr(self, "params") else None
        if current is not None and proposed["controller"] != current and self.answered > 0:
            raise ConfigError(
                f"ftc_controller.controller: cannot switch from {current!r} to {proposed['controller']!r} "
                "mid-run; set it before the run starts"
            )

    def _on_schedule(self, msg: Float64MultiArray) -> None:
        """The fault timeline, which the fault-compensated laws (pid_fc, ftsmc_fc) assume known."""
        self.drops.took(topics.FAULT_SCHEDULE)
        timeline = schedule_timeline(profile_label(msg.layout.dim), msg.data)
        if isinstance(timeline, str):
            self.drops.drop(topics.FAULT_SCHEDULE, timeline)
            return
        self.known_fault = timeline
        self.law.know_fault(self.known_fault)
        self._retry_pending()  # a first state held for the schedule goes out now, not at the next tick

    def _reconfigure(self, changed: set[str]) -> None:
        old = self.law
        self.config = controller_from(self.params.values)
        self.law = make_controller(self.config)
        self.law.know_fault(self.known_fault)
        if "controller" not in changed:  # gains or model changed: keep the estimate and its clock
            self.law.carry_over(old)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        self.drops.took(topics.JOINT_TRAJECTORY)
        if msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0 and msg in self._messages:
            # a restarted generator publishing its trajectory again: "from now" would shift it
            self.get_logger().info("the same trajectory announced again (a restarted generator?): kept as it was")
            return
        now = self.last_t if self.last_t is not None else 0.0
        if self._replayed_nows:  # the latched history again, after a restart: "now" as it was then
            now = self._replayed_nows.pop(0)
        self._trajectory_nows.append(now)
        traj = parse_trajectory(msg, now)
        if isinstance(traj, str):
            self.drops.drop(topics.JOINT_TRAJECTORY, traj)
            return
        # keep the ones still needed before the new one starts
        kept = [i for i, tr in enumerate(self.trajectories) if tr.start < traj.start]
        self.trajectories = [self.trajectories[i] for i in kept] + [traj]
        self._messages = [self._messages[i] for i in kept] + [msg]
        if self.finished:
            self.finished = False
            self._publish_status()
        if self._pending is not None:
            t, x = self._pending
            self._pending = None
            self._answer(t, x)

    def _reference_for(self, t: float) -> QuinticTrajectory | None:
        for tr in reversed(self.trajectories):
            if tr.start <= t:
                return tr if tr.covers(t) else None
        return None

    def _on_state(self, msg: JointState) -> None:
        self.drops.took(topics.JOINT_STATES)
        if self.state_guard.hold():
            return
        self._last_state_wall = time.monotonic()
        if self.plant_silent:
            self.plant_silent = False
            self.get_logger().warning("joint states are arriving again")
        names = msg.name
        if names == _JOINT_ORDER:  # the usual case, checked without building anything
            i1, i2 = 0, 1
        elif sorted(names) != sorted(topics.JOINT_NAMES):
            self.drops.drop(topics.JOINT_STATES, f"joint names {list(names)} are not {list(topics.JOINT_NAMES)}")
            return
        else:
            i1, i2 = names.index("joint1"), names.index("joint2")
        pos, vel = msg.position, msg.velocity
        if len(pos) != len(names) or len(vel) != len(names):
            self.drops.drop(topics.JOINT_STATES, "position/velocity lengths do not match the names")
            return
        x = cast(State, (pos[i1], pos[i2], vel[i1], vel[i2]))
        if not (isfinite(x[0]) and isfinite(x[1]) and isfinite(x[2]) and isfinite(x[3])):
            self.drops.drop(topics.JOINT_STATES, f"non-finite state {list(x)}")
            return
        t = from_stamp(msg.header.stamp)
        if self.last_t is not None and t <= self.last_t:
            if t == 0.0 and self.last_t > 0.0:  # a restarted plant: sim time begins again
                self.get_logger().warning(
                    f"sim time went back from {self.last_t:.3f} s to 0: a new run; the law starts afresh")
                self.law.reset()
                self.last_t = None
                self.runs_started += 1
            elif self._is_last_answered(t, x):
                self._answer(t, x)  # answered again, once the outputs are ready
                return
            else:
                self.state_guard.suspicious()  # one plant's stamps only go forward
                self.drops.drop(topics.JOINT_STATES,
                                f"stamp {t:.9f} s not after the last answered {self.last_t:.9f} s")
                return
        self._answer(t, x)

    def _outputs_ready(self) -> bool:
        """True once the readers asked for read every output and the plant takes commands (then for good)."""
        if not self._outputs_matched:
            self._outputs_matched = not self.waiting_for()
        return self._outputs_matched

    def waiting_for(self) -> list[str]:
        """What the first answer still waits for, in words (empty: ready)."""
        names = self.config.wait_for_readers
        missing = []
        for pub, at_least in ((self._alpha_pub, 0), (self._ref_pub, 0), (self._cmd_pub, 1)):
            missing += [f"{r} reading {pub.topic_name}" for r in missing_readers(self, pub, names, at_least)]
        if self.config.wait_for_fault_injector and self.known_fault is None:
            missing.append(f"the fault schedule on {self._schedule_topic} (fault_injector)")
        return missing

    def _record_resumed_answer(self) -> None:
        """Send the restored last answer's alpha_hat and reference again (not its command).

        The run was killed somewhere in that answer's three messages, and only the recorder
        can have missed some: the command either reached the plant or will be asked for again.
        Sent again as a pair, the bag holds one alpha_hat per reference as always (each step
        keeps its first), and a step whose reference the kill cut off is not lost.
        """
        if self._resumed_answer is None or not self._outputs_ready():
            return
        t, _, alpha_hat, u, ref = self._resumed_answer
        self._resumed_answer = None
        self._alpha_msg.data = alpha_hat
        self._alpha_pub.publish(self._alpha_msg)
        r = self._ref_msg
        r.header.stamp = to_stamp(t)
        r.position, r.velocity, r.effort = ref[0:2], ref[2:4], u
        self._ref_pub.publish(r)

    def _retry_pending(self) -> None:
        self._record_resumed_answer()
        if self._outputs_matched and self._pending is None and self._resumed_answer is None:
            self._retry_timer.cancel()
        elif self._pending is not None and self._outputs_ready():
            t, x = self._pending
            self._pending = None
            self._answer(t, x)
        elif self._pending is not None and not self._outputs_matched:
            now = time.monotonic()
            if now - self._waiting_logged >= WAITING_LOG_PERIOD_S:
                self._waiting_logged = now
                self.get_logger().info("holding the first answer until: " + "; ".join(self.waiting_for())
                                       + " (parameters wait_for_readers, wait_for_fault_injector)")

    def _is_last_answered(self, t: float, x: State) -> bool:
        return self._last_answer is not None and self._last_answer[0] == t and self._last_answer[1] == x

    def _fail_law(self, reason: str) -> None:
        """The law failed: answer nothing more, say why once, and let /diagnostics end the run.

        Nothing is sent in its place: the plant's own watchdog (realtime: ``watchdog_action``) decides
        what the arm gets, as it does when a controller stops answering for any reason.
        """
        self.law_failed = reason
        self.get_logger().error(f"{reason}; the controller answers no more states (ERROR on /diagnostics, which "
                                "ends an ftc_arm run)")

    def _answer(self, t: float, x: State) -> None:
        if not self._outputs_ready():
            self._pending = (t, x)  # answered by _retry_pending once the recorders have matched
            return
        self._record_resumed_answer()  # before anything new goes out
        if self._is_last_answered(t, x):
            self._reanswer()
            return
        traj = self._reference_for(t)
        if traj is None:
            if self.trajectories and t > self.trajectories[-1].end:
                if not self.finished:
                    self.finished = True
                    # an effort interface holds the last torque it got: release the arm
                    self._cmd_msg.data = (0.0, 0.0)
                    self._cmd_pub.publish(self._cmd_msg)
                    self._publish_status()
                    self.get_logger().info(f"trajectory ended at {self.trajectories[-1].end:g} s after "
                                           f"{self.answered} answered states; sent a zero command")
            else:
                self._pending = (t, x)
            return
        ref = traj.sample(t)
        if self.law_failed is not None:  # the state is used up, as an answered one, and not answered
            self.last_t = t
            self.unanswered += 1
            return
        try:
            u = self.law.command(t, x, ref)
        except LawError as exc:
            self.withheld += 1
            self._fail_law(str(exc))
            return
        except (ValueError, OverflowError, ZeroDivisionError):
            u = (math.nan, math.nan)
        self.last_t = t
        if not (isfinite(u[0]) and isfinite(u[1])):
            # never send the arm a NaN or Inf: the command is withheld, and the law answers no more
            self.withheld += 1
            self._fail_law(f"{self.law.name}: its command is not finite at t = {t:g} s (command {list(u)}; "
                           "gains too large, or a diverged state?)")
            return
        self.answered += 1
        if self.answered == 1:
            self._publish_status()
        self._last_answer = (t, x, self.law.alpha_hat, u, tuple(ref))
        if self._checkpoint is not None:  # before the answer goes out: a restart knows it was given
            self._write_checkpoint()
        self._publish_answer(t, self.law.alpha_hat, u, ref)

    def _reanswer(self) -> None:
        """The last answer again, for a plant that did not get it (restarted, or a new controller)."""
        assert self._last_answer is not None
        t, _, alpha_hat, u, ref = self._last_answer
        self.reanswered += 1
        self.get_logger().warning(f"state at t = {t:.3f} s received again: answering it again with the same command")
        self._publish_answer(t, alpha_hat, u, ref)

    def _publish_answer(self, t: float, alpha_hat: tuple[float, ...], u: tuple[float, ...],
                        ref: tuple[float, ...]) -> None:
        # the three messages are reused: publishing copies them, building them costs a step's µs
        alpha_msg, cmd_msg, r = self._alpha_msg, self._cmd_msg, self._ref_msg
        alpha_msg.data = alpha_hat
        self._alpha_pub.publish(alpha_msg)
        cmd_msg.data = u
        self._cmd_pub.publish(cmd_msg)
        r.header.stamp = to_stamp(t)
        r.position = ref[0:2]
        r.velocity = ref[2:4]
        r.effort = u
        self._ref_pub.publish(r)

    def trajectory_status(self) -> DiagnosticStatus:
        """Where the run stands: waiting for the first answer, running, or ended (the end of a run)."""
        state = "ended" if self.finished else "running" if self.answered else "waiting"
        end = self.trajectories[-1].end if self.trajectories else math.nan
        return diagnostic(self, "trajectory", "OK", {
            "waiting": "waiting to answer the first state", "running": "following the trajectory",
            "ended": f"trajectory ended at {end:g} s; a zero command was sent"}[state],
            {"state": state, "end_time_s": "" if math.isnan(end) else f"{end:.9g}", "answered": self.answered})

    def _publish_status(self) -> None:
        msg = DiagnosticArray(status=[self.trajectory_status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._status_pub.publish(msg)

    def effectiveness_level(self, alpha_hat: float) -> str:
        """OK, WARN or ERROR of one actuator from its alpha_hat and the thresholds."""
        if alpha_hat < self.config.alpha_error:
            return "ERROR"
        if alpha_hat < self.config.alpha_warn:
            return "WARN"
        return "OK"

    def diagnostics(self) -> list[DiagnosticStatus]:
        """Per-actuator effectiveness from alpha_hat, and dropped inputs, for /diagnostics."""
        statuses = []
        words = {"OK": "healthy", "WARN": "degraded", "ERROR": "failing"}
        for name, a in zip(topics.JOINT_NAMES, self.law.alpha_hat, strict=True):
            level = self.effectiveness_level(a)
            statuses.append(diagnostic(
                self, f"actuator {name}", level, f"{words[level]}: effectiveness estimate {a:.3f}",
                {"alpha_hat": f"{a:.4f}", "controller": self.law.name,
                 "alpha_warn": self.config.alpha_warn, "alpha_error": self.config.alpha_error}))
        statuses.append(self.trajectory_status())
        statuses.append(self.drops.status(
            {"answered": self.answered, "withheld": self.withheld, "answered_again": self.reanswered}))
        if self.plant_silent:
            statuses.append(diagnostic(self, "joint states", "ERROR",
                                       f"plant silent: no joint state for more than "
                                       f"{self.config.state_timeout} s mid-run", {}))
        else:
            statuses.append(diagnostic(self, "joint states", "OK",
                                       "arriving" if self.answered else "waiting for the first", {}))
        statuses.append(self.state_guard.status())
        if self.law_failed is not None:
            statuses.append(diagnostic(self, "law", "ERROR", self.law_failed,
                                       {LAW_FAILED_KEY: self.law.name, "unanswered": self.unanswered}))
        else:
            statuses.append(diagnostic(self, "law", "OK", f"{self.law.name} answering", {}))
        return statuses

    def close(self) -> None:
        """Close the checkpoint (the next start is a fresh run); log a summary."""
        if self._checkpoint is not None:
            self._write_checkpoint(final=True)
        closing_logger(self).info(f"answered {self.answered} states; dropped inputs: {dict(self.drops.counts)}")


def main(args: list[str] | None = None) -> int:
    """Console script ``ftc_controller``."""
    return run_node(FtcControllerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
