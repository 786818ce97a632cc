"""arm_plant: integrates the arm under tau = diag(alpha) u + d and is the graph's sim clock.

/clock goes out every ``clock_period`` of sim time (default 10 ms, like gazebo_ros's
publish_rate), not every step: the other nodes use sim time only for logs, timers and the
fault schedule's bookkeeping, each step's data carry their own stamps, and a /clock message
per step costs every node of the graph a wake-up per step.

Lockstep (default): publish /clock (when due) and /joint_states for step k, wait for the command, apply
it over [t_k, t_k+1], repeat. Sim time moves only when the controller answers, so results do
not depend on machine load. The first state goes out once a controller is subscribed and a
command publisher exists; pacing and start-up timers run on a steady clock because this node
is the /clock source.

Realtime: a steady timer steps every dt / real_time_factor wall seconds with the latest valid
command, counting steps without a fresh command (missing) and late ticks (more than 1.5
periods after the previous one, which includes a tick the timer skipped). The watchdog: once
no valid command came for ``command_timeout`` wall seconds, the plant applies
``watchdog_action`` (hold the last command, zero, or gravity compensation G(q)) and says so;
the next valid command releases it.

Controller loss and restart (lockstep): a controller silent for ``lockstep_timeout`` is
reported (log and /diagnostics WARN: one whose trajectory ended is silent too; ERROR once no
command publisher is left). When a new command publisher appears while the plant
waits, the state it waits on is sent again (a new controller missed it: volatile) and the run
continues; a controller that had answered it answers it again with the same command.

Plant restart: with ``checkpoint`` set the plant rewrites the file at every published state
(step, arm state, last torque, applied alpha, pending and applied fault events, noise stream).
Restarted on a checkpoint its predecessor did not close, it publishes that state again and
the run goes on exactly as if nothing had happened; a fault event it has already applied is
not applied a second time when the injector announces it again.

Faults: a time-tagged event on /fault_injector/schedule applies at the first step with
t >= t_effective; a value on /fault_injector/actuator_effectiveness applies at the next step
started after it arrives. JointState effort is the torque applied over the step that ended
at the state's stamp (zero at t = 0).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .. import topics
from ..core import checkpoint
from ..core.arm import ArmModel
from ..core.config import check_arm, plant_from
from ..core.faults import Disturbance, reached
from ..core.params import PLANT_PARAMS
from ..core.simulation import applied_torque
from .checkpoints import open_checkpoint
from .diagnostics import diagnostic, diagnostics_publisher
from .drops import DropCounter
from .lifecycle import closing_logger, run_node
from .parameters import SchemaParameters
from .parsers import effectiveness_pair, finite_pair, schedule_event
from .plant_status import (
    COMMANDS_STATUS,
    LATE_STEPS_PCT,
    LATENCY_P50_MS,
    LATENCY_P99_MS,
    MISSING_COMMANDS,
    PLANT_NODE,
    REFUSED_STEPS,
    STEPS,
    WATCHDOG_TRIPS,
    PlantStatus,
)
from .qos import LATCHED_QOS, STEP_QOS, STEP_READER_QOS
from .readers import WAITING_LOG_PERIOD_S, missing_readers
from .stamps import steady_clock, to_stamp
from .streams import StreamGuard

RESEND_AFTER_S = 0.25
"""Lockstep: the state is resent to a new controller only after this long without an answer, so
a live controller (answering in milliseconds) never gets a state twice and answers it twice."""


class ArmPlant(Node):
    """The simulated arm."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(PLANT_NODE, **kwargs)
        self.params = SchemaParameters(self, PLANT_PARAMS, check=lambda v: check_arm(v, "arm_plant"))
        self.params.on_change = self._reconfigure
        self.config = plant_from(self.params.values)
        self.model = ArmModel(self.config.arm)
        self.disturbance = Disturbance(self.config.disturbance)
        self.k = 0
        self.x = self.config.initial_state
        self.alpha = (1.0, 1.0)
        self.last_tau = (0.0, 0.0)
        self._incoming_alpha: tuple[float, float] | None = None
        self._scheduled: tuple[float, float, float] | None = None
        self._applied_events: list[tuple[float, float, float]] = []
        """Schedule events already applied: announced again (a restarted injector), they are not re-applied."""
        self._heard_schedule = False
        self._latest_command: tuple[float, float] | None = None
        self._fresh_command = False
        self.waiting = False
        self.started = False
        self.drops = DropCounter(self)
        self.missing_commands = 0
        self.late_steps = 0
        self.watchdog_active = False
        self.watchdog_trips = 0
        self.watchdog_steps = 0
        self.controller_lost = False
        self.resent_states = 0
        self.refused_steps = 0
        self.latencies: list[float] = []
        """Realtime: wall seconds from publishing a state to the first command after it."""
        self._state_wall = 0.0
        self._last_command_wall = time.monotonic()
        self.controller_silent = False
        self._first_seen: dict[bytes, float] = {}
        """Wall time each command publisher and /joint_states subscriber was first seen."""
        self.resumed_at: float | None = None
        """Sim time this plant resumed a crashed run at (None: a fresh run)."""
        self._checkpoint = open_checkpoint(self, self.params.values, "arm_plant", self._fingerprint(), self._restore)

        self._state_msg = JointState()
        self._state_msg.name = list(topics.JOINT_NAMES)
        self._clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, STEP_QOS)
        self._state_pub = self.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
        self._command_sub = self.create_subscription(
            Float64MultiArray, topics.COMMANDS, self._on_command, STEP_READER_QOS)
        self.command_guard = StreamGuard(self, topics.COMMANDS, "the plant")
        self.create_subscription(
            Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS, self._on_alpha, LATCHED_QOS)
        self._schedule_topic = self.create_subscription(
            Float64MultiArray, topics.FAULT_SCHEDULE, self._on_schedule, LATCHED_QOS).topic_name
        steady = steady_clock()
        self._waiting_logged = time.monotonic() - WAITING_LOG_PERIOD_S + 1.0  # first line after 1 s
        self._start_timer = self.create_timer(0.02, self._try_start, clock=steady)
        self._tick_timer = None
        self._watch_timer = self.create_timer(0.1, self._check_controller, clock=steady)
        self.saturated_steps = [0, 0]
        self._reported: dict[str, int] = {}
        diagnostics_publisher(self, self.diagnostics)
        if self.config.sync == "realtime":
            rtf = self.config.real_time_factor or 1.0
            self._period = self.config.dt / rtf
            self._last_tick: float | None = None
            self._tick_timer = self.create_timer(self._period, self._realtime_tick, clock=steady)

    @property
    def t(self) -> float:
        """Sim time of the current state."""
        return self.k * self.config.dt

    def _fingerprint(self) -> str:
        c = self.config
        return checkpoint.fingerprint(c.arm, c.dt, c.initial_state, c.disturbance)

    def _seldom_key(self) -> object:
        """What the JSON part of the checkpoint is made of (the noise generator moves every step)."""
        return (self.alpha, self._incoming_alpha, self._scheduled, len(self._applied_events),
                self.k if self.disturbance.noisy else None)

    def _seldom(self) -> dict[str, Any]:
        """The checkpoint's JSON part: alpha, the fault events and the noise generator."""
        return {"alpha": list(self.alpha),
                "incoming_alpha": None if self._incoming_alpha is None else list(self._incoming_alpha),
                "scheduled": None if self._scheduled is None else list(self._scheduled),
                "applied_events": [list(e) for e in self._applied_events],
                "disturbance": self.disturbance.snapshot()}

    def _hot(self) -> tuple[float, ...]:
        """The checkpoint's doubles: the step and the arm state."""
        x, tau = self.x, self.last_tau
        return (float(self.k), x[0], x[1], x[2], x[3], tau[0], tau[1])

    def _restore(self, snap: checkpoint.Snapshot) -> str:
        state = snap.state
        k, q1, q2, v1, v2, tau1, tau2 = snap.hot
        self.k = int(k)
        self.x = (q1, q2, v1, v2)
        self.last_tau = (tau1, tau2)
        self.alpha = (float(state["alpha"][0]), float(state["alpha"][1]))
        incoming, scheduled = state["incoming_alpha"], state["scheduled"]
        self._incoming_alpha = None if incoming is None else (float(incoming[0]), float(incoming[1]))
        self._scheduled = None if scheduled is None else (
            float(scheduled[0]), float(scheduled[1]), float(scheduled[2]))
        self._applied_events = [(float(e[0]), float(e[1]), float(e[2])) for e in state["applied_events"]]
        self.disturbance.restore(state["disturbance"])
        self.resumed_at = self.t
        return f" at t = {self.t:.3f} s (step {self.k}, alpha {list(self.alpha)})"

    def _reconfigure(self, changed: set[str]) -> None:
        self.config = plant_from(self.params.values)
        self.model = ArmModel(self.config.arm)
        if any(name.startswith("disturbance_") for name in changed):  # the noise stream restarts
            self.disturbance = Disturbance(self.config.disturbance)
        if changed & {"initial_positions", "initial_velocities"} and not self.started and self.resumed_at is None:
            self.x = self.config.initial_state

    def waiting_for(self) -> list[str]:
        """What the first step still waits for, in words (empty: ready)."""
        missing = []
        if self.config.wait_for_fault_injector and not self._heard_schedule:
            missing.append(f"the fault schedule on {self._schedule_topic} (fault_injector)")
        if self.config.sync == "lockstep" and self._command_sub.get_publisher_count() == 0:
            missing.append(f"a controller publishing {self._command_sub.topic_name}")
        state_readers = missing_readers(self, self._state_pub, self.config.wait_for_readers)
        missing += [f"{r} reading {self._state_pub.topic_name}" for r in state_readers]
        clock_readers = missing_readers(self, self._clock_pub, self.config.wait_for_clock_readers,
                                        at_least=0)
        missing += [f"{r} reading {self._clock_pub.topic_name}" for r in clock_readers]
        return missing

    def _try_start(self) -> None:
        if self.started:
            self._start_timer.cancel()
            return
        missing = self.waiting_for()
        if missing:
            now = time.monotonic()
            if now - self._waiting_logged >= WAITING_LOG_PERIOD_S:
                self._waiting_logged = now
                self.get_logger().info("waiting to take the first step for: " + "; ".join(missing)
                                       + " (parameters wait_for_readers, wait_for_clock_readers, "
                                         "wait_for_fault_injector)")
            return
        pubs, subs = self._endpoints()  # the graph's view too, so a later look sees no old endpoint as new
        self.started = True
        self._start_timer.cancel()
        now = time.monotonic()
        for gid in pubs | subs:
            self._first_seen.setdefault(gid, now)
        self._publish_state()

    def _publish_state(self) -> None:
        stamp = to_stamp(self.t)
        if self.k % self.config.clock_every == 0:
            self._clock_pub.publish(ClockMsg(clock=stamp))
        msg = self._state_msg  # reused: publish copies it
        msg.header.stamp = stamp
        x = self.x
        msg.position = x[0:2]
        msg.velocity = x[2:4]
        msg.effort = self.last_tau
        if self._checkpoint is not None:  # before it goes out: a restart resumes from what was published
            self._checkpoint.save(self._seldom, self._hot(), key=self._seldom_key())
        self._state_pub.publish(msg)
        self.waiting = True
        self._state_wall = time.monotonic()

    def _on_command(self, msg: Float64MultiArray) -> None:
        self.drops.took(topics.COMMANDS)
        u = finite_pair(msg.data)
        if isinstance(u, str):
            self.drops.drop(topics.COMMANDS, u)
            return
        if abs(u[0]) > self.config.max_command or abs(u[1]) > self.config.max_command:
            self.drops.drop(topics.COMMANDS, f"command {list(u)} beyond max_command {self.config.max_command:g} N m")
            return
        if self.command_guard.hold():
            return
        now = time.monotonic()
        if self.waiting and self.config.sync == "realtime":  # the answer to the latest state
            self.latencies.append(now - self._state_wall)
            self.waiting = False
        self._latest_command = u
        self._fresh_command = True
        self._last_command_wall = now
        if self.controller_silent:
            self.controller_silent = False
            self.get_logger().warning(f"commands resumed at t = {self.t:.3f} s after {now - self._state_wall:.1f} s")
        if self.config.sync == "lockstep" and self.started and self.waiting and self.context.ok():
            self.waiting = False
            if self.step(u):
                self._publish_state()
            else:  # refused: the state stands, and a fresh command for it is what could move it on
                self.waiting = True

    def _on_alpha(self, msg: Float64MultiArray) -> None:
        self.drops.took(topics.ACTUATOR_EFFECTIVENESS)
        a = effectiveness_pair(msg.data)
        if isinstance(a, str):
            self.drops.drop(topics.ACTUATOR_EFFECTIVENESS, a)
            return
        self._incoming_alpha = a
        self.get_logger().info(f"alpha {list(a)} received at t = {self.t:.3f} s; applies from the next step")

    def _on_schedule(self, msg: Float64MultiArray) -> None:
        self.drops.took(topics.FAULT_SCHEDULE)
        event = schedule_event(msg.data)
        if isinstance(event, str):
            self.drops.drop(topics.FAULT_SCHEDULE, event)
            return
        t_f, a = event
        self._heard_schedule = True
        if (t_f, a[0], a[1]) in self._applied_events:
            self.get_logger().info(f"fault schedule {list(msg.data)} announced again: applied already, ignored")
            return
        self._scheduled = None if t_f < 0 else (t_f, a[0], a[1])
        self.get_logger().info(f"fault schedule received at t = {self.t:.3f} s: {list(msg.data)}")

    def step(self, u: tuple[float, float]) -> bool:
        """Apply u over one step from the current state (the core's step, exactly); False if refused."""
        t = self.t
        if self._scheduled is not None and reached(t, self._scheduled[0]):
            self.alpha = (self._scheduled[1], self._scheduled[2])
            self._applied_events.append(self._scheduled)
            self._scheduled = None
        if self._incoming_alpha is not None:
            self.alpha, self._incoming_alpha = self._incoming_alpha, None
        tau = applied_torque(self.alpha, u, self.disturbance.at(t), self.config.torque_limit)
        for i, limit in enumerate(self.config.torque_limit):
            if limit > 0.0 and abs(tau[i]) >= limit:
                self.saturated_steps[i] += 1
        try:
            x = self.model.rk4_step(self.x, tau[0], tau[1], self.config.dt)
        except (ValueError, OverflowError, ZeroDivisionError):
            x = (math.nan,) * 4
        if not all(math.isfinite(v) for v in x):
            # the integration broke down (a runaway arm): keep the last good state, say so
            self.refused_steps += 1
            self.get_logger().error(
                f"step from t = {t:.3f} s with tau = {list(tau)} diverged; state kept "
                f"({self.refused_steps} refused so far)", throttle_duration_sec=1.0)
            return False
        self.x = x
        self.last_tau = tau
        self.k += 1
        return True

    def _realtime_tick(self) -> None:
        if not self.started or self._latest_command is None or not self.context.ok() or self.command_guard.alarm:
            return
        now = time.monotonic()
        # late: more than half a period after the previous tick's due time (a skipped tick too)
        if self._last_tick is not None and now - self._last_tick > 1.5 * self._period:
            self.late_steps += 1
        self._last_tick = now
        if not self._fresh_command:
            self.missing_commands += 1
        self._fresh_command = False
        if self.step(self._watchdog(now)):
            self._publish_state()

    def _watchdog(self, now: float) -> tuple[float, float]:
        """The command to apply: the latest, or the safe action once commands stopped coming."""
        assert self._latest_command is not None
        silent = now - self._last_command_wall
        if silent <= self.config.command_timeout:
            if self.watchdog_active:
                self.watchdog_active = False
                self.get_logger().warning(f"commands resumed at t = {self.t:.3f} s; watchdog released")
            return self._latest_command
        if not self.watchdog_active:
            self.watchdog_active = True
            self.watchdog_trips += 1
            self.get_logger().error(
                f"no valid command for {silent:.3f} s (command_timeout {self.config.command_timeout:g} s) "
                f"at t = {self.t:.3f} s: applying '{self.config.watchdog_action}' until commands resume")
        self.watchdog_steps += 1
        action = self.config.watchdog_action
        if action == "zero":
            return (0.0, 0.0)
        if action == "gravity":
            q1, q2 = self.x[0], self.x[1]
            terms = self.model.terms(q1, q2, 0.0, 0.0)
            return (terms[5], terms[6])
        return self._latest_command

    def _endpoints(self, pubs: list[TopicEndpointInfo] | None = None) -> tuple[set[bytes], set[bytes]]:
        """GIDs of the command publishers (``pubs``, else queried) and of the /joint_states subscribers now."""
        if pubs is None:
            pubs = self.get_publishers_info_by_topic(self._command_sub.topic_name)
        subs = self.get_subscriptions_info_by_topic(self._state_pub.topic_name)
        return {bytes(i.endpoint_gid) for i in pubs}, {bytes(i.endpoint_gid) for i in subs}

    def _check_controller(self) -> None:
        """Lockstep: report a silent or vanished controller; resend the waited-on state to a new one.

        A controller started after the state went out has missed it (volatile), so once one is
        both publishing commands and reading /joint_states (endpoints first seen after that
        state was published), the plant publishes the state again, same stamp. DDS keeps a
        killed process's endpoints until its lease ends, so the check is on new endpoints, not
        on counts.
        """
        alarmed = self.command_guard.alarm is not None
        command_publishers = self.get_publishers_info_by_topic(self._command_sub.topic_name)
        self.command_guard.check(command_publishers)
        if not self.started or self.config.sync != "lockstep":
            return
        if alarmed and self.command_guard.alarm is None and self.waiting:  # the held answer is gone: ask again
            self._publish_state()
        now = time.monotonic()
        pubs, subs = self._endpoints(command_publishers)
        for gid in pubs | subs:
            self._first_seen.setdefault(gid, now)
        if not pubs and not self.controller_lost:
            self.controller_lost = True
            self.get_logger().error(f"no command publisher at t = {self.t:.3f} s: waiting for a controller")
        elif pubs:
            self.controller_lost = False
        if not self.waiting:
            return
        silent_for = now - self._state_wall
        timeout = self.config.lockstep_timeout
        if silent_for > timeout and not self.controller_silent:
            self.controller_silent = True
            self.get_logger().warning(
                f"no command for {silent_for:.1f} s at t = {self.t:.3f} s (lockstep_timeout {timeout:g} s): "
                "the controller is silent or gone (or its trajectory ended); sim time waits "
                f"({len(pubs)} command publisher(s) known; a killed one stays known until its DDS lease ends)")
        fresh = [g for g in pubs if self._first_seen[g] > self._state_wall]
        if silent_for > RESEND_AFTER_S and fresh and any(self._first_seen[g] > self._state_wall for g in subs):
            self.resent_states += 1
            self.get_logger().warning(f"a controller is back; resending the state at t = {self.t:.3f} s")
            self._publish_state()

    def _new_since_report(self, key: str, count: int) -> int:
        new = count - self._reported.get(key, 0)
        self._reported[key] = count
        return new

    def _timed(self) -> bool:
        """Whether there are realtime timing figures: realtime sync, and a command has answered a state."""
        return self.config.sync == "realtime" and bool(self.latencies)

    def plant_status(self) -> PlantStatus:
        """The figures of the "commands" status, typed; the timing ones only with :meth:`_timed`."""
        timing = PlantStatus()
        if self._timed():
            p50, p99 = np.percentile(self.latencies, [50, 99])
            timing = PlantStatus(steps=self.k, late_steps_pct=100.0 * self.late_steps / max(self.k, 1),
                                 latency_p50_ms=float(1e3 * p50), latency_p99_ms=float(1e3 * p99))
        return replace(timing, missing_commands=self.missing_commands, watchdog_trips=self.watchdog_trips,
                       refused_steps=self.refused_steps)

    def diagnostics(self) -> list[DiagnosticStatus]:
        """Commands (watchdog), saturation and dropped inputs, for /diagnostics."""
        if self.watchdog_active:
            cmd = ("ERROR", f"watchdog: no command, applying '{self.config.watchdog_action}'")
        elif self.controller_lost:
            cmd = ("ERROR", "no controller: waiting for a command publisher")
        elif self.controller_silent:  # WARN: a controller whose trajectory ended is silent too
            cmd = ("WARN", f"controller silent: no command for {time.monotonic() - self._state_wall:.1f} s")
        else:
            cmd = ("OK", "commands arriving" if self.started else "waiting to start")
        figures = self.plant_status()
        timing: dict[str, object] = {}
        if self._timed():
            timing = {STEPS: figures.steps,
                      LATE_STEPS_PCT: f"{figures.late_steps_pct:.3f}",
                      LATENCY_P50_MS: f"{figures.latency_p50_ms:.4f}",
                      LATENCY_P99_MS: f"{figures.latency_p99_ms:.4f}",
                      "period_ms": f"{1e3 * self._period:.4f}"}
        statuses = [diagnostic(self, COMMANDS_STATUS, *cmd, {
            **timing,
            "sim_time_s": f"{self.t:.3f}", "sync": self.config.sync, WATCHDOG_TRIPS: figures.watchdog_trips,
            "watchdog_steps": self.watchdog_steps, MISSING_COMMANDS: figures.missing_commands,
            "late_steps": self.late_steps, "resent_states": self.resent_states,
            "resumed_at_s": "" if self.resumed_at is None else f"{self.resumed_at:.3f}",
            REFUSED_STEPS: figures.refused_steps})]
        new_sat = self._new_since_report("saturated", sum(self.saturated_steps))
        statuses.append(diagnostic(
            self, "torque saturation", "WARN" if new_sat else "OK",
            f"{new_sat} saturated steps since the last report" if new_sat else "within limits",
            {"limit_nm": list(self.config.torque_limit), "saturated_steps": self.saturated_steps}))
        statuses.append(self.drops.status())
        statuses.append(self.command_guard.status())
        return statuses

    def close(self) -> None:
        """Close the checkpoint (the next start is a fresh run); log what happened to inputs."""
        if self._checkpoint is not None:
            self._checkpoint.close(self._seldom, self._hot())
        closing_logger(self).info(
            f"stopped at t = {self.t:.3f} s after {self.k} steps; dropped inputs: {dict(self.drops.counts)}"
            + (f"; missing commands {self.missing_commands}, late steps {self.late_steps}, "
               f"watchdog trips {self.watchdog_trips} ({self.watchdog_steps} steps)"
               if self.config.sync == "realtime" else "")
            + (f"; states resent to a restarted controller: {self.resent_states}" if self.resent_states else "")
        )


def main(args: list[str] | None = None) -> int:
    """Console script ``arm_plant``."""
    return run_node(ArmPlant, args)


if __name__ == "__main__":
    raise SystemExit(main())
