"""arm_plant: the simulated arm (:class:`ftc_arm_ros.core.plant.Plant`) on ROS topics; the graph's sim clock.

This file holds what both sync modes share: parameters, the core plant, the fault inputs,
the start gate, publishing, checkpoints and diagnostics. How steps are paced lives in the
drivers: :mod:`.plant_lockstep` (default: one step per command) and :mod:`.plant_realtime`
(a steady timer with a watchdog).

/clock goes out every ``clock_period`` of sim time (default 10 ms, like gazebo_ros's
publish_rate), not every step: the other nodes use sim time only for logs, timers and the
fault schedule's bookkeeping, each step's data carry their own stamps, and a /clock message
per step costs every node of the graph a wake-up per step. The first state goes out once the
readers the parameters name are there; pacing and start-up timers run on a steady clock
because this node is the /clock source.

Sensor noise: /joint_states carries the measured state (the truth plus seeded Gaussian
noise, ``position_noise_std``, ``velocity_noise_std``, ``noise_seed``), what a controller on
real hardware sees; while noise is on, arm_plant/ground_truth carries the true state with the
same stamps. JointState effort is the torque applied over the step that ended at the state's
stamp (zero at t = 0).

Faults: the timeline on /fault_injector/schedule and a value on
/fault_injector/actuator_effectiveness each take effect from the next step started after
they arrive, by the core's rule (:class:`ftc_arm_ros.core.faults.FaultState`); a timeline
evaluated at each step applies a scheduled fault at exactly the first step with t >= t_f
whatever the delivery delay.

Plant restart: with ``checkpoint`` set the plant rewrites the file at every published state
(step, arm state, last torque and actuator output, the faults in force and pending, both
noise streams). Restarted on a checkpoint its predecessor did not close, under the same
configuration, it publishes that state again and the run goes on exactly as if nothing had
happened; a timeline the injector announces again changes nothing.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from .. import topics
from ..core import checkpoint
from ..core.config import check_arm, plant_from
from ..core.faults import NO_FAULT, Disturbance, FaultState, describe
from ..core.params import PLANT_PARAMS
from ..core.plant import Plant, SensorNoise
from ..core.types import Joints, Pair
from ..core.urdf import lane_arm
from .checkpoints import open_checkpoint
from .diagnostics import diagnostic, diagnostics_publisher
from .drops import DropCounter
from .lifecycle import closing_logger, run_node
from .parameters import SchemaParameters
from .parsers import effectiveness_pair, finite_pair, profile_label, schedule_timeline
from .plant_lockstep import LockstepDriver
from .plant_realtime import RealtimeDriver
from .plant_status import (
    COMMANDS_STATUS,
    LATE_STEPS_PCT,
    LATENCY_P50_MS,
    LATENCY_P99_MS,
    MISSING_COMMANDS,
    PLANT_NODE,
    REFUSED_STEPS,
    STALLED_KEY,
    STEPS,
    WATCHDOG_TRIPS,
    PlantStatus,
)
from .qos import LATCHED_QOS, STEP_QOS, STEP_READER_QOS
from .readers import WAITING_LOG_PERIOD_S, missing_readers
from .stamps import steady_clock, to_stamp
from .streams import StreamGuard


class ArmPlant(Node):
    """The simulated arm."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(PLANT_NODE, **kwargs)
        self.params = SchemaParameters(self, PLANT_PARAMS, check=lambda v: check_arm(v, "arm_plant"))
        self.params.on_change = self._reconfigure
        self.config = plant_from(self.params.values)
        self.model = lane_arm([self.config.arm], [self.config.robot])
        c = self.config
        self.plant = Plant(self.model, c.dt, c.torque_limit, Disturbance(c.disturbance), NO_FAULT, c.initial_state,
                           c.max_command)
        self.sensor = SensorNoise(c.sensor_noise)
        self.alpha: Joints = (1.0, 1.0)
        """The effectiveness applied over the latest step."""
        self._heard_schedule = False
        self.waiting = False
        """A state is out and its command has not come yet."""
        self.started = False
        self.state_wall = 0.0
        """Steady time the latest state went out."""
        self.drops = DropCounter(self)
        self.refused_steps = 0
        self.saturated_steps = [0, 0]
        self.resumed_at: float | None = None
        """Sim time this plant resumed a crashed run at (None: a fresh run)."""
        self._checkpoint = open_checkpoint(self, self.params.values, "arm_plant", self._fingerprint(), self._restore)

        self._state_msg = JointState()
        self._state_msg.name = list(topics.JOINT_NAMES)
        self._truth_msg = JointState()
        self._truth_msg.name = list(topics.JOINT_NAMES)
        self._clock_pub = self.create_publisher(ClockMsg, topics.CLOCK, STEP_QOS)
        self._state_pub = self.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
        self._truth_pub = self.create_publisher(JointState, topics.GROUND_TRUTH, STEP_QOS)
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
        self._watch_timer = self.create_timer(0.1, self._watch, clock=steady)
        self._reported: dict[str, int] = {}
        self.lockstep = LockstepDriver(self) if c.sync == "lockstep" else None
        self.realtime = RealtimeDriver(self) if c.sync == "realtime" else None
        diagnostics_publisher(self, self.diagnostics)

    @property
    def k(self) -> int:
        """The current step."""
        return self.plant.k

    @property
    def x(self) -> tuple[float, ...]:
        """The true arm state (q1, q2, qdot1, qdot2)."""
        return self.plant.x

    @property
    def t(self) -> float:
        """Sim time of the current state."""
        return self.plant.t

    def _fingerprint(self) -> str:
        """What a resume must not change: the arm, the step, the start, both noise streams."""
        c = self.config
        return checkpoint.fingerprint(c.arm, c.dt, c.initial_state, c.disturbance, c.sensor_noise, c.torque_limit)

    def _seldom_key(self) -> object:
        """What the JSON part of the checkpoint is made of (a noise generator moves every step)."""
        noisy = self.plant.disturbance.noisy or self.config.sensor_noise.noisy
        return (self.alpha, self.plant.faults.timeline, self.plant.faults.override, self.plant.faults.pending,
                self.plant.output, self.k if noisy else None)

    def _seldom(self) -> dict[str, Any]:
        """The checkpoint's JSON part: faults, actuator output and the noise generators."""
        return {"alpha": list(self.alpha), "output": list(self.plant.output),
                "faults": self.plant.faults.snapshot(), "heard_schedule": self._heard_schedule,
                "disturbance": self.plant.disturbance.snapshot(), "sensor": self.sensor.snapshot()}

    def _hot(self) -> tuple[float, ...]:
        """The checkpoint's doubles: the step and the arm state."""
        x, tau = self.plant.x, self.plant.tau
        return (float(self.k), x[0], x[1], x[2], x[3], tau[0], tau[1])

    def _restore(self, snap: checkpoint.Snapshot) -> str:
        state = snap.state
        k, q1, q2, v1, v2, tau1, tau2 = snap.hot
        plant = self.plant
        plant.k = int(k)
        plant.x = (q1, q2, v1, v2)
        plant.tau = (tau1, tau2)
        plant.output = (float(state["output"][0]), float(state["output"][1]))
        plant.faults = FaultState.restore(state["faults"])
        plant.disturbance.restore(state["disturbance"])
        self.sensor.restore(state["sensor"])
        self.alpha = (float(state["alpha"][0]), float(state["alpha"][1]))
        self._heard_schedule = bool(state["heard_schedule"])
        self.resumed_at = self.t
        return (f" at t = {self.t:.3f} s (step {self.k}, alpha {list(self.alpha)}, "
                f"{describe(plant.faults.timeline)})")

    def _reconfigure(self, changed: set[str]) -> None:
        self.config = plant_from(self.params.values)
        self.model = lane_arm([self.config.arm], [self.config.robot])
        plant = self.plant
        plant.model, plant.torque_limit, plant.max_command = self.model, self.config.torque_limit, \
            self.config.max_command
        if any(name.startswith("disturbance_") for name in changed):  # the noise stream restarts
            plant.disturbance = Disturbance(self.config.disturbance)
        if changed & {"position_noise_std", "velocity_noise_std"}:  # same stream, new scale
            self.sensor.params = self.config.sensor_noise
        if changed & {"initial_positions", "initial_velocities"} and not self.started and self.resumed_at is None:
            q1, q2, v1, v2 = self.config.initial_state  # the paper's arm
            plant.x = (q1, q2, v1, v2)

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
        pubs, subs = self.endpoints()  # the graph's view too, so a later look sees no old endpoint as new
        self.started = True
        self._start_timer.cancel()
        if self.lockstep is not None:
            self.lockstep.started(pubs, subs)
        self.publish_state()

    def publish_state(self) -> None:
        """Send the current state (measured on joint_states, true on ground_truth) and, when due, /clock."""
        stamp = to_stamp(self.t)
        if self.k % self.config.clock_every == 0:
            self._clock_pub.publish(ClockMsg(clock=stamp))
        x, tau = self.plant.x, self.plant.tau
        y = self.sensor.measure(self.k, x)
        msg = self._state_msg  # reused: publish copies it
        msg.header.stamp = stamp
        msg.position = y[0:2]
        msg.velocity = y[2:4]
        msg.effort = tau
        if self._checkpoint is not None:  # before it goes out: a restart resumes from what was published
            self._checkpoint.save(self._seldom, self._hot(), key=self._seldom_key())
        if self.config.sensor_noise.noisy:
            truth = self._truth_msg
            truth.header.stamp = stamp
            truth.position = x[0:2]
            truth.velocity = x[2:4]
            truth.effort = tau
            self._truth_pub.publish(truth)
        self._state_pub.publish(msg)
        self.waiting = True
        self.state_wall = time.monotonic()

    def _on_command(self, msg: Float64MultiArray) -> None:
        self.drops.took(topics.COMMANDS)
        u = finite_pair(msg.data)
        if isinstance(u, str):
            self.drops.drop(topics.COMMANDS, u)
            return
        unsafe = self.plant.unsafe(u)
        if unsafe is not None:
            self.drops.drop(topics.COMMANDS, unsafe)
            if self.lockstep is not None and self.started and self.waiting:
                self.lockstep.stall(f"the answer to the state at t = {self.t:.3f} s was refused: {unsafe}")
            return
        if self.command_guard.hold():
            return
        now = time.monotonic()
        if self.lockstep is not None:
            self.lockstep.on_command(u, now)
        elif self.realtime is not None:
            self.realtime.on_command(u, now)

    def _on_alpha(self, msg: Float64MultiArray) -> None:
        self.drops.took(topics.ACTUATOR_EFFECTIVENESS)
        a = effectiveness_pair(msg.data)
        if isinstance(a, str):
            self.drops.drop(topics.ACTUATOR_EFFECTIVENESS, a)
            return
        self.plant.faults.receive(a)
        self.get_logger().info(f"alpha {list(a)} received at t = {self.t:.3f} s; applies from the next step")

    def _on_schedule(self, msg: Float64MultiArray) -> None:
        self.drops.took(topics.FAULT_SCHEDULE)
        timeline = schedule_timeline(profile_label(msg.layout.dim), msg.data)
        if isinstance(timeline, str):
            self.drops.drop(topics.FAULT_SCHEDULE, timeline)
            return
        self._heard_schedule = True
        if not self.plant.faults.receive(timeline):
            self.get_logger().info(f"fault timeline announced again ({describe(timeline)}): nothing changes")
            return
        self.get_logger().info(f"fault timeline received at t = {self.t:.3f} s: {describe(timeline)}; "
                               "in force from the next step")

    def step(self, u: Pair) -> bool:
        """Apply u over one step from the current state (the core's step, exactly); False if refused."""
        t = self.t
        done = self.plant.step(u)
        if done is None:  # the integration broke down (a runaway arm): the last good state stands
            self.refused_steps += 1
            self.get_logger().error(
                f"step from t = {t:.3f} s with u = {list(u)} diverged; state kept "
                f"({self.refused_steps} refused so far)", throttle_duration_sec=1.0)
            return False
        self.alpha = done.alpha
        for i, hit in enumerate(done.saturated):
            if hit:
                self.saturated_steps[i] += 1
        return True

    def endpoints(self, pubs: list[TopicEndpointInfo] | None = None) -> tuple[set[bytes], set[bytes]]:
        """GIDs of the command publishers (``pubs``, else queried) and of the /joint_states subscribers now."""
        if pubs is None:
            pubs = self.get_publishers_info_by_topic(self._command_sub.topic_name)
        subs = self.get_subscriptions_info_by_topic(self._state_pub.topic_name)
        return {bytes(i.endpoint_gid) for i in pubs}, {bytes(i.endpoint_gid) for i in subs}

    def _watch(self) -> None:
        """10 Hz: a second command publisher; in lockstep, a silent, vanished or restarted controller."""
        alarmed = self.command_guard.alarm is not None
        command_publishers = self.get_publishers_info_by_topic(self._command_sub.topic_name)
        self.command_guard.check(command_publishers)
        if self.started and self.lockstep is not None:
            self.lockstep.check(command_publishers, alarmed and self.command_guard.alarm is None)

    def _new_since_report(self, key: str, count: int) -> int:
        new = count - self._reported.get(key, 0)
        self._reported[key] = count
        return new

    def plant_status(self) -> PlantStatus:
        """The figures of the "commands" status, typed; timing ones in realtime once a command answered."""
        rt = self.realtime
        timed = rt.timing(self.k) if rt is not None else None
        return replace(timed or PlantStatus(), missing_commands=rt.missing_commands if rt is not None else 0,
                       watchdog_trips=rt.watchdog_trips if rt is not None else 0, refused_steps=self.refused_steps)

    def diagnostics(self) -> list[DiagnosticStatus]:
        """Commands (watchdog, controller), saturation and dropped inputs, for /diagnostics."""
        driver = self.lockstep or self.realtime
        cmd = driver.command_status() if driver is not None else None
        if cmd is None:
            cmd = ("OK", "commands arriving" if self.started else "waiting to start")
        figures = self.plant_status()
        timing: dict[str, object] = {}
        rt = self.realtime
        if rt is not None and rt.latencies:
            timing = {STEPS: figures.steps,
                      LATE_STEPS_PCT: f"{figures.late_steps_pct:.3f}",
                      LATENCY_P50_MS: f"{figures.latency_p50_ms:.4f}",
                      LATENCY_P99_MS: f"{figures.latency_p99_ms:.4f}",
                      "period_ms": f"{1e3 * rt.period:.4f}"}
        stalled = {STALLED_KEY: self.lockstep.stalled} if self.lockstep is not None and self.lockstep.stalled else {}
        statuses = [diagnostic(self, COMMANDS_STATUS, *cmd, {
            **timing, **stalled,
            "sim_time_s": f"{self.t:.3f}", "sync": self.config.sync, WATCHDOG_TRIPS: figures.watchdog_trips,
            "watchdog_steps": rt.watchdog_steps if rt is not None else 0,
            MISSING_COMMANDS: figures.missing_commands,
            "late_steps": rt.late_steps if rt is not None else 0,
            "resent_states": self.lockstep.resent_states if self.lockstep is not None else 0,
            "resumed_at_s": "" if self.resumed_at is None else f"{self.resumed_at:.3f}",
            "faults": describe(self.plant.faults.timeline),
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
        driver = self.lockstep or self.realtime
        closing_logger(self).info(
            f"stopped at t = {self.t:.3f} s after {self.k} steps; dropped inputs: {dict(self.drops.counts)}"
            + (driver.summary() if driver is not None else ""))


def main(args: list[str] | None = None) -> int:
    """Console script ``arm_plant``."""
    return run_node(ArmPlant, args)


if __name__ == "__main__":
    raise SystemExit(main())
