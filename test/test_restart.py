"""Restart and loss of nodes, in-process: checkpoints resume exactly, silences are reported.

A "crash" here is ``destroy_node()`` without ``close()``: the node's checkpoint stays open, as
a SIGKILLed process leaves it (test_crash.py kills real processes).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ftc_arm_ros import topics
from ftc_arm_ros.core import checkpoint
from ftc_arm_ros.core.arm import ArmParams
from ftc_arm_ros.core.arms import analytic_arm, rk4_step
from ftc_arm_ros.core.config import controller_from
from ftc_arm_ros.core.errors import CheckpointError
from ftc_arm_ros.core.faults import Disturbance, DisturbanceParams, step_fault
from ftc_arm_ros.core.simulation import make_controller
from ftc_arm_ros.core.stamps import from_stamp
from ftc_arm_ros.nodes.arm_plant import ArmPlant
from ftc_arm_ros.nodes.fault_injector import FaultInjector
from ftc_arm_ros.nodes.ftc_controller import FtcControllerNode, parse_trajectory
from ftc_arm_ros.nodes.lifecycle import make_executor
from ftc_arm_ros.nodes.qos import LATCHED_QOS, STEP_QOS, STEP_READER_QOS
from ftc_arm_ros.nodes.stamps import to_stamp
from ftc_arm_ros.nodes.trajectory_generator import TrajectoryGenerator, trajectory_message

from .test_nodes import command_probe, controller_probe, lockstep_of, spin_until, state_msg

pytestmark = pytest.mark.graph


class Spinner:
    """One executor for a whole test: an EventsExecutor does not see what arrives for a node
    while no executor holds it, so a node must not be between executors when a message comes."""

    def __init__(self, context: rclpy.Context, *nodes: Node) -> None:
        self.executor = make_executor(context)
        for node in nodes:
            self.executor.add_node(node)

    def add(self, node: Node) -> None:
        self.executor.add_node(node)

    def drop(self, node: Node) -> None:
        """Take ``node`` out and destroy it (without close(): a crash, as far as its checkpoint knows)."""
        self.executor.remove_node(node)
        node.destroy_node()

    def until(self, cond: Callable[[], bool], timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while not cond():
            assert time.monotonic() < deadline, "condition not met in time"
            self.executor.spin_once(timeout_sec=0.05)

NOISY = [Parameter("disturbance_amplitude", value=[0.5, 0.3]), Parameter("disturbance_frequency", value=[2.0, 3.0]),
         Parameter("disturbance_noise_std", value=[0.1, 0.1])]


def _u(k: int) -> tuple[float, float]:
    return (3.0 * math.sin(k / 7.0), 2.0 * math.cos(k / 5.0))


def test_a_restarted_plant_resumes_the_crashed_run_exactly(context: rclpy.Context, tmp_path: Path) -> None:
    ckpt = [Parameter("checkpoint", value=str(tmp_path / "plant.ckpt"))]
    probe, states, cmd = controller_probe(context)
    schedule = probe.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)
    schedule.publish(Float64MultiArray(data=[0.01, 0.5, 0.7]))  # applies at step 10; latched, heard again later
    clearer = Node("clearer", context=context)
    clear = clearer.create_publisher(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS, LATCHED_QOS)
    announcer = Node("restarted_injector", context=context)
    again = announcer.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)

    def at_step(plant: ArmPlant, k: int) -> bool:
        return plant.k == k and bool(states) and states[-1].header.stamp == to_stamp(k * 1e-3)

    def drive(plant: ArmPlant, until: int) -> None:
        """Answer each state with u_k; alpha [1, 1] arrives before step 15's command.

        Each spin lasts until the message it waits for has arrived: an EventsExecutor does not
        see what arrives for a node while no executor holds it.
        """
        while plant.k < until:
            k = plant.k
            if k == 15:
                clear.publish(Float64MultiArray(data=[1.0, 1.0]))
                spin_until(context, [plant, clearer], lambda: plant.drops.received[topics.ACTUATOR_EFFECTIVENESS] == 1)
            if k == 30:  # a restarted injector announces the schedule again: applied already, not again
                n = plant.drops.received[topics.FAULT_SCHEDULE]
                again.publish(Float64MultiArray(data=[0.01, 0.5, 0.7]))
                spin_until(context, [plant, announcer], lambda: plant.drops.received[topics.FAULT_SCHEDULE] == n + 1)  # noqa: B023
            cmd.publish(Float64MultiArray(data=list(_u(k))))
            spin_until(context, [plant, probe], lambda: at_step(plant, k + 1))  # noqa: B023

    first = ArmPlant(context=context, parameter_overrides=NOISY + ckpt)
    spin_until(context, [first, probe], lambda: first.drops.received[topics.FAULT_SCHEDULE] == 1 and at_step(first, 0))
    drive(first, 25)
    crashed_x, crashed_alpha = first.x, first.alpha
    first.destroy_node()  # no close(): the checkpoint stays open

    second = ArmPlant(context=context, parameter_overrides=NOISY + ckpt)
    assert second.resumed_at == pytest.approx(0.025) and second.k == 25
    assert second.x == crashed_x and second.alpha == crashed_alpha == (1.0, 1.0)
    states.clear()
    # it sends step 25 again, and hears the fault schedule again, which it must not apply a second time
    spin_until(context, [second, probe], lambda: second.drops.received[topics.FAULT_SCHEDULE] >= 1
               and at_step(second, 25))
    drive(second, 50)
    # independent truth: 50 RK4 steps with the torques the plant should have applied
    model = analytic_arm(ArmParams())
    noise = Disturbance(DisturbanceParams(amplitude=(0.5, 0.3), frequency=(2.0, 3.0), noise_std=(0.1, 0.1)))
    q, v = np.zeros((1, 2)), np.zeros((1, 2))
    for k in range(50):
        alpha = np.array([(0.5, 0.7) if 10 <= k < 15 else (1.0, 1.0)])
        tau = alpha * np.array([_u(k)]) + np.array([noise.at(k * 1e-3)])  # eq. (5), no limit
        noise.commit()  # a taken step uses its draw up
        q, v = rk4_step(model, q, v, tau, 1e-3)
    assert second.x == (*q[0].tolist(), *v[0].tolist())
    second.close()  # a clean stop closes the checkpoint: the next start is a fresh run
    second.destroy_node()
    third = ArmPlant(context=context, parameter_overrides=NOISY + ckpt)
    assert third.k == 0 and third.resumed_at is None
    third.close()
    third.destroy_node()
    for node in (probe, clearer, announcer):
        node.destroy_node()


def test_a_restarted_controller_keeps_its_estimate_and_answers_the_missed_state_again(
        context: rclpy.Context, tmp_path: Path) -> None:
    overrides = [Parameter("controller", value="ftc"), Parameter("gamma", value=[50.0, 50.0]),
                 Parameter("checkpoint", value=str(tmp_path / "controller.ckpt"))]
    gen = TrajectoryGenerator(context=context, parameter_overrides=[
        Parameter("amplitude", value=[0.5, 0.4]), Parameter("frequency", value=[2.0, 1.5])])
    probe = Node("probe", context=context)
    got: list[list[float]] = []
    trajectory: list[JointTrajectory] = []
    probe.create_subscription(Float64MultiArray, topics.COMMANDS, lambda m: got.append(list(m.data)),  # type: ignore[attr-defined]
                              STEP_READER_QOS)
    probe.create_subscription(JointTrajectory, topics.JOINT_TRAJECTORY, trajectory.append, LATCHED_QOS)
    pub = probe.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    model = analytic_arm(ArmParams())
    x: tuple[float, ...] = (0.1, -0.1, 0.0, 0.0)

    def faulty_step(x: tuple[float, ...], u: list[float] | tuple[float, ...]) -> tuple[float, ...]:
        """One RK4 step of the arm whose actuators deliver 0.5 and 0.7 of the command."""
        q, v = rk4_step(model, np.array([x[:2]]), np.array([x[2:]]), np.array([[0.5 * u[0], 0.7 * u[1]]]), 1e-3)
        return (*q[0].tolist(), *v[0].tolist())

    def drive(ctrl: FtcControllerNode, steps: range) -> None:
        """A plant whose actuators have lost half their torque, answered by ``ctrl``."""
        nonlocal x
        for k in steps:
            n = len(got)
            pub.publish(state_msg(k * 1e-3, list(x[:2]), list(x[2:])))
            spin_until(context, [ctrl, gen, probe], lambda: len(got) == n + 1)  # noqa: B023
            x = faulty_step(x, got[-1])

    first = FtcControllerNode(context=context, parameter_overrides=overrides)
    spin_until(context, [first, gen, probe], lambda: bool(first.trajectories) and bool(trajectory)
               and pub.get_subscription_count() > 0)
    drive(first, range(300))
    estimate = first.law.alpha_hat
    assert estimate[0] < 0.95  # adapting: something to lose
    first.destroy_node()  # crashed after answering step 299; its plant did not get the command

    recorder = Node("recorder", context=context)  # from here on: what a recorder gets of the restart
    alphas: list[list[float]] = []
    refs: list[JointState] = []
    recorder.create_subscription(Float64MultiArray, topics.ALPHA_HAT,
                                 lambda m: alphas.append(list(m.data)), STEP_READER_QOS)  # type: ignore[attr-defined]
    recorder.create_subscription(JointState, topics.REFERENCE, refs.append, STEP_READER_QOS)
    n = len(got)
    second = FtcControllerNode(context=context, parameter_overrides=overrides)
    assert second.law.alpha_hat == estimate and second.answered == 300
    spin_until(context, [second, gen, probe, recorder], lambda: bool(second.trajectories)
               and pub.get_subscription_count() > 0 and len(refs) == 1)
    # the restored answer's alpha_hat and reference once more (the kill may have cut them off), no command
    assert alphas == [list(estimate)] and len(got) == n
    assert refs[0].header.stamp == to_stamp(0.299) and list(refs[0].effort) == got[-1]
    last_x = (x[0], x[1], x[2], x[3])
    n = len(got)
    # independent truth: the core law on the same states, uninterrupted
    law = make_controller(controller_from(second.params.values))
    traj = parse_trajectory(trajectory[0], 0.0)
    assert not isinstance(traj, str)
    replay: tuple[float, ...] = (0.1, -0.1, 0.0, 0.0)
    state_299 = replay
    expected = []
    for k in range(600):
        t = from_stamp(to_stamp(k * 1e-3))  # the time the controller reads off the stamp
        u = law.command(t, replay, traj.sample(t))
        expected.append(list(u))
        replay = faulty_step(replay, u)
        if k == 298:
            state_299 = replay
    assert got == expected[:300]
    # the plant sends step 299 again: answered again, same command, the law not advanced
    pub.publish(state_msg(0.299, list(state_299[:2]), list(state_299[2:])))
    spin_until(context, [second, gen, probe], lambda: len(got) == n + 1)
    assert got[-1] == got[-2] and second.reanswered == 1 and second.law.alpha_hat == estimate
    got.pop()  # the repeat, so got lines up with the steps again
    x = last_x
    drive(second, range(300, 600))
    assert got == expected  # as if the controller had never gone
    for node in (second, gen, probe, recorder):
        node.destroy_node()


def test_a_restarted_generators_trajectory_is_not_moved_to_now(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context)
    gen = TrajectoryGenerator(context=context)
    probe, got, pub = command_probe(context)
    spin = Spinner(context, ctrl, gen, probe)
    spin.until(lambda: bool(ctrl.trajectories) and pub.get_subscription_count() > 0)
    pub.publish(state_msg(0.5, [0.0, 0.0], [0.0, 0.0]))
    spin.until(lambda: len(got) == 1)
    assert ctrl.trajectories[0].start == 0.0
    spin.drop(gen)
    again = TrajectoryGenerator(context=context)  # the same parameters: the same message, stamp 0
    spin.add(again)
    spin.until(lambda: ctrl.drops.received[topics.JOINT_TRAJECTORY] >= 2)
    assert len(ctrl.trajectories) == 1 and ctrl.trajectories[0].start == 0.0  # not restarted at 0.5 s
    other = probe.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, LATCHED_QOS)
    other.publish(trajectory_message({**again.params.values, "amplitude": (0.1, 0.1)}, 0.0))  # another one
    spin.until(lambda: len(ctrl.trajectories) == 2)
    assert ctrl.trajectories[1].start == 0.5  # a zero stamp: from now on
    for node in (ctrl, again, probe):
        spin.drop(node)


def _call(spin: Spinner, client: rclpy.client.Client) -> Trigger.Response:
    future = client.call_async(Trigger.Request())
    spin.until(future.done)
    result: Trigger.Response = future.result()
    return result


def test_a_restarted_injector_announces_the_active_fault_not_a_healthy_arm(
        context: rclpy.Context, tmp_path: Path) -> None:
    ckpt = [Parameter("checkpoint", value=str(tmp_path / "injector.ckpt"))]
    probe = Node("probe", context=context)
    alphas: list[list[float]] = []
    probe.create_subscription(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS,
                              lambda m: alphas.append(list(m.data)), LATCHED_QOS)  # type: ignore[attr-defined]
    inject = probe.create_client(Trigger, topics.INJECT_SERVICE)
    first = FaultInjector(context=context, parameter_overrides=ckpt)
    spin = Spinner(context, first, probe)
    spin.until(lambda: first._alpha_pub.get_subscription_count() > 0)
    assert _call(spin, inject).success
    assert first.set_parameters([Parameter("alpha_fault", value=[0.4, 0.9])])[0].successful  # at run time
    spin.until(lambda: alphas == [[0.5, 0.7], [0.4, 0.9]])
    spin.drop(first)
    spin.drop(probe)

    late = Node("late_subscriber", context=context)  # a plant starting now must learn the active fault
    heard: list[list[float]] = []
    late.create_subscription(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS,
                             lambda m: heard.append(list(m.data)), LATCHED_QOS)  # type: ignore[attr-defined]
    spin.add(late)
    second = FaultInjector(context=context, parameter_overrides=ckpt)  # its command line says alpha_fault [0.5, 0.7]
    spin.add(second)
    assert second.resumed and second.active and second.alpha_fault == (0.4, 0.9)
    spin.until(lambda: bool(heard) and heard[-1] == [0.4, 0.9])
    assert second.alpha == (0.4, 0.9) and [1.0, 1.0] not in heard  # the active fault, never a healthy arm
    clear = late.create_client(Trigger, topics.CLEAR_SERVICE)
    answer = _call(spin, clear)
    assert answer.success and "from [0.4, 0.9] to [1.0, 1.0]" in answer.message
    second.close()
    spin.drop(second)
    fresh = FaultInjector(context=context, parameter_overrides=ckpt)  # closed checkpoint: a new run
    assert not fresh.resumed and fresh.alpha is None and fresh.alpha_fault == (0.5, 0.7)
    fresh.close()
    fresh.destroy_node()
    spin.drop(late)


def test_an_open_checkpoint_that_is_not_the_nodes_state_is_refused_naming_the_file(
        context: rclpy.Context, tmp_path: Path) -> None:
    path = tmp_path / "injector.ckpt"
    fingerprint = checkpoint.fingerprint(step_fault((0.5, 0.7), 4.0))  # the default configuration's
    checkpoint.CheckpointWriter(path, "fault_injector", fingerprint).save(lambda: {"alpha": None})  # fields missing
    with pytest.raises(CheckpointError, match=f"{path}: not a fault_injector state .*resume:=0"):
        FaultInjector(context=context, parameter_overrides=[Parameter("checkpoint", value=str(path))])
    fresh = FaultInjector(context=context, parameter_overrides=[Parameter("checkpoint", value=str(path)),
                                                                Parameter("resume", value=0)])
    assert not fresh.resumed  # resume:=0 starts afresh over it
    fresh.close()
    fresh.destroy_node()


def _crash(node: ArmPlant | FtcControllerNode | FaultInjector) -> None:
    """Leave the node's checkpoint open, as a killed process does: saved once, never closed."""
    if isinstance(node, ArmPlant):
        assert node._checkpoint is not None
        node._checkpoint.save(node._seldom, node._hot())
    elif isinstance(node, FtcControllerNode):
        node._write_checkpoint()
    node.destroy_node()  # without close(): the checkpoint stays open


@pytest.mark.parametrize(("factory", "changed"), [
    (ArmPlant, Parameter("link_masses", value=[1.2, 0.8])),
    (ArmPlant, Parameter("position_noise_std", value=[1e-3, 1e-3])),
    (FtcControllerNode, Parameter("gamma", value=[10.0, 10.0])),
    (FtcControllerNode, Parameter("link_lengths", value=[0.55, 0.4])),
    (FaultInjector, Parameter("profile", value="ramp")),
    (FaultInjector, Parameter("fault_time", value=6.0)),
], ids=["plant masses", "plant sensor noise", "controller gamma", "controller model", "injector profile",
        "injector schedule"])
def test_a_crashed_run_is_not_resumed_under_another_configuration(
        context: rclpy.Context, tmp_path: Path,
        factory: Callable[..., ArmPlant | FtcControllerNode | FaultInjector], changed: Parameter) -> None:
    path = tmp_path / "node.ckpt"
    ckpt = [Parameter("checkpoint", value=str(path))]
    _crash(factory(context=context, parameter_overrides=ckpt))
    with pytest.raises(CheckpointError, match="restart with the configuration of the crashed"):
        factory(context=context, parameter_overrides=[*ckpt, changed])
    same = factory(context=context, parameter_overrides=ckpt)  # the same configuration resumes
    assert same.resumed_at is not None if isinstance(same, ArmPlant) else same.resumed
    same.destroy_node()


class SchedulePublishing(FaultInjector):
    """A fault injector that also keeps what it publishes on the schedule topic (in-process, DDS
    can deliver a destroyed node's latched samples to a new reader, so readers cannot tell)."""

    def create_publisher(self, msg_type: Any, topic: str, *args: Any, **kwargs: Any) -> Any:
        publisher = super().create_publisher(msg_type, topic, *args, **kwargs)
        if topic == topics.FAULT_SCHEDULE:
            self.sent: list[list[float]] = []
            send = publisher.publish

            def publish(msg: Float64MultiArray) -> None:
                self.sent.append(list(msg.data))
                send(msg)

            publisher.publish = publish  # type: ignore[method-assign]
        return publisher


def test_a_restarted_injector_announces_a_cancelled_schedule_as_cancelled(
        context: rclpy.Context, tmp_path: Path) -> None:
    ckpt = [Parameter("checkpoint", value=str(tmp_path / "injector.ckpt"))]
    first = SchedulePublishing(context=context, parameter_overrides=ckpt)
    assert first.set_parameters([Parameter("fault_time", value=-1.0)])[0].successful  # cancelled at run time
    assert first.sent == [[4.0, 0.5, 0.7], [-1.0, 0.5, 0.7]]
    first.destroy_node()
    second = SchedulePublishing(context=context, parameter_overrides=ckpt)  # its command line says 4 s
    assert second.resumed and second.fault_time == -1.0
    assert second.sent == [[-1.0, 0.5, 0.7]]  # never the 4-s event a plant past 4 s would apply at once
    second.close()
    second.destroy_node()


def test_an_injector_fires_a_scheduled_fault_only_on_a_crossing_it_sees(context: rclpy.Context) -> None:
    probe = Node("probe", context=context)
    alphas: list[list[float]] = []
    probe.create_subscription(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS,
                              lambda m: alphas.append(list(m.data)), LATCHED_QOS)  # type: ignore[attr-defined]
    clock = probe.create_publisher(Clock, topics.CLOCK, STEP_QOS)
    timed = [Parameter("fault_time", value=0.05), Parameter("alpha_fault", value=[0.33, 0.44])]
    from_start = FaultInjector(context=context, parameter_overrides=timed)
    spin = Spinner(context, probe, from_start)

    def tick(node: FaultInjector, t: float) -> None:
        clock.publish(Clock(clock=to_stamp(t)))
        spin.until(lambda: node.sim_time == pytest.approx(t))

    spin.until(lambda: clock.get_subscription_count() > 0 and from_start._alpha_pub.get_subscription_count() > 0)
    for t in (0.0, 0.04, 0.06, 0.08):
        tick(from_start, t)
    spin.until(lambda: [0.33, 0.44] in alphas)
    assert from_start.active
    spin.drop(from_start)
    alphas.clear()
    # restarted without a checkpoint, after the fault time: the plant evaluates the timeline
    # itself; this injector announces no alpha of its own (in-process, a destroyed node's
    # latched samples can still reach a new reader: the values are this test's). It knows the
    # fault is in force from its timeline, which it announced again.
    restarted = FaultInjector(context=context, parameter_overrides=timed)
    spin.add(restarted)
    spin.until(lambda: clock.get_subscription_count() > 0 and restarted._alpha_pub.get_subscription_count() > 0)
    for t in (0.2, 0.21):
        tick(restarted, t)
    deadline = time.monotonic() + 0.3  # what it would have sent has had time to arrive
    spin.until(lambda: time.monotonic() > deadline)
    assert [0.33, 0.44] not in alphas and restarted.alpha is None and restarted.active
    spin.drop(restarted)
    spin.drop(probe)


def test_the_plant_reports_a_silent_controller_and_resends_to_a_new_one(context: rclpy.Context) -> None:
    plant = ArmPlant(context=context, parameter_overrides=[Parameter("lockstep_timeout", value=0.3)])
    old, states, cmd = controller_probe(context, "old_controller")
    spin_until(context, [plant, old], lambda: len(states) == 1)
    cmd.publish(Float64MultiArray(data=[0.0, 0.0]))
    spin_until(context, [plant, old], lambda: len(states) == 2)
    spin_until(context, [plant, old], lambda: lockstep_of(plant).controller_silent)  # no answer to step 1
    level = {s.name.split(": ")[-1]: s.level for s in plant.diagnostics()}
    assert level["commands"] == b"\x01"  # WARN: silent (gone shows as ERROR once no publisher is left)
    new, again, new_cmd = controller_probe(context, "new_controller")  # a restarted controller missed step 1
    spin_until(context, [plant, old, new], lambda: len(again) == 1)
    assert lockstep_of(plant).resent_states == 1 and again[0].header.stamp == states[1].header.stamp
    new_cmd.publish(Float64MultiArray(data=[0.0, 0.0]))
    spin_until(context, [plant, old, new], lambda: plant.k == 2)
    assert not lockstep_of(plant).controller_silent
    for node in (plant, old, new):
        node.destroy_node()


def test_the_controller_reports_a_plant_that_stopped_mid_run(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context, parameter_overrides=[Parameter("state_timeout", value=0.3)])
    gen = TrajectoryGenerator(context=context)
    probe, got, pub = command_probe(context)
    spin_until(context, [ctrl, gen, probe], lambda: bool(ctrl.trajectories) and pub.get_subscription_count() > 0)
    assert not ctrl.plant_silent  # not mid-run yet: nothing to miss
    pub.publish(state_msg(0.0, [0.0, 0.0], [0.0, 0.0]))
    spin_until(context, [ctrl, gen, probe], lambda: len(got) == 1)
    spin_until(context, [ctrl, gen, probe], lambda: ctrl.plant_silent)
    levels = {s.name.split(": ")[-1]: s.level for s in ctrl.diagnostics()}
    assert levels["joint states"] == b"\x02"
    pub.publish(state_msg(0.001, [0.0, 0.0], [0.0, 0.0]))
    spin_until(context, [ctrl, gen, probe], lambda: not ctrl.plant_silent)
    for node in (ctrl, gen, probe):
        node.destroy_node()
