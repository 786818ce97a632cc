"""Each node on its own, in-process: answers, services, parameter validation, bad input survived."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ftc_arm_ros import topics
from ftc_arm_ros.core.arm import ArmModel, ArmParams
from ftc_arm_ros.core.faults import step_fault
from ftc_arm_ros.nodes.arm_plant import ArmPlant
from ftc_arm_ros.nodes.fault_injector import FaultInjector
from ftc_arm_ros.nodes.ftc_controller import FtcControllerNode
from ftc_arm_ros.nodes.lifecycle import make_executor
from ftc_arm_ros.nodes.plant_lockstep import LockstepDriver
from ftc_arm_ros.nodes.plant_realtime import RealtimeDriver
from ftc_arm_ros.nodes.qos import LATCHED_QOS, STEP_QOS, STEP_READER_QOS
from ftc_arm_ros.nodes.stamps import to_stamp
from ftc_arm_ros.nodes.trajectory_generator import TrajectoryGenerator

from . import reference_arm

pytestmark = pytest.mark.graph



def realtime_of(plant: ArmPlant) -> RealtimeDriver:
    """The realtime driver of a plant started with sync: realtime."""
    assert plant.realtime is not None, "the plant runs in lockstep"
    return plant.realtime


def lockstep_of(plant: ArmPlant) -> LockstepDriver:
    """The lockstep driver of a plant started with sync: lockstep."""
    assert plant.lockstep is not None, "the plant runs in realtime"
    return plant.lockstep

def spin_until(context: rclpy.Context, nodes: list[Node], cond: Callable[[], bool], timeout: float = 60.0) -> None:
    executor = make_executor(context)
    for n in nodes:
        executor.add_node(n)
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, "condition not met in time"
        executor.spin_once(timeout_sec=0.05)
    for n in nodes:
        executor.remove_node(n)


def controller_probe(context: rclpy.Context, name: str = "probe") -> tuple[Node, list[JointState], Any]:
    """A stand-in controller: a node that collects the joint states and a command publisher."""
    probe = Node(name, context=context)
    states: list[JointState] = []
    probe.create_subscription(JointState, topics.JOINT_STATES, states.append, STEP_READER_QOS)
    return probe, states, probe.create_publisher(Float64MultiArray, topics.COMMANDS, STEP_QOS)


def command_probe(context: rclpy.Context) -> tuple[Node, list[list[float]], Any]:
    """A stand-in plant: a node that collects the commands and a /joint_states publisher."""
    probe = Node("probe", context=context)
    got: list[list[float]] = []
    probe.create_subscription(Float64MultiArray, topics.COMMANDS, lambda m: got.append(list(m.data)),  # type: ignore[attr-defined]
                              STEP_READER_QOS)
    return probe, got, probe.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)


def state_msg(t: float, q: list[float], v: list[float], names: tuple[str, ...] = topics.JOINT_NAMES) -> JointState:
    m = JointState()
    m.header.stamp = to_stamp(t)
    m.name = list(names)
    m.position, m.velocity = q, v
    return m


def test_controller_answers_a_state_with_the_cores_command_and_drops_bad_states(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context, parameter_overrides=[
        Parameter("controller", value="ctc"), Parameter("lambda", value=[5.0, 5.0]),
        Parameter("ks", value=[8.0, 8.0])])
    gen = TrajectoryGenerator(context=context, parameter_overrides=[
        Parameter("amplitude", value=[0.5, 0.5]), Parameter("frequency", value=[1.0, 1.0])])
    probe = Node("probe", context=context)
    got: list[list[float]] = []
    probe.create_subscription(Float64MultiArray, topics.COMMANDS, lambda m: got.append(list(m.data)),  # type: ignore[attr-defined]
                             STEP_READER_QOS)
    pub = probe.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    nodes = [ctrl, gen, probe]
    spin_until(context, nodes, lambda: len(ctrl.trajectories) == 1 and pub.get_subscription_count() > 0)
    bad = [state_msg(0.0, [math.nan, 0.0], [0.5, 0.5]), state_msg(0.0, [0.0], [0.5, 0.5]),
           state_msg(0.0, [0.0, 0.0], [0.5, 0.5], ("a", "b"))]
    for m in bad:
        pub.publish(m)
    pub.publish(state_msg(0.0, [0.1, -0.1], [0.5, 0.5]))
    spin_until(context, nodes, lambda: len(got) == 1)
    assert ctrl.drops.counts[topics.JOINT_STATES] == 3
    # independent truth: CTC at q = [0.1, -0.1] on the reference q_d = 0, qdot_d = 0.5, qddot_d = 0
    model = ArmModel(ArmParams())
    m11, m12, m22, cq1, cq2, g1, g2 = reference_arm.terms(model, 0.1, -0.1, 0.5, 0.5)
    lam, ks = 5.0, 8.0
    r1 = r2 = -lam * 0.0
    s1, s2 = lam * 0.1, lam * -0.1
    expected = [m11 * r1 + m12 * r2 + cq1 + g1 - ks * s1, m12 * r1 + m22 * r2 + cq2 + g2 - ks * s2]
    assert got[0] == pytest.approx(expected, abs=1e-12)
    # the same state again (a plant resending it): the same command, the law not advanced
    pub.publish(state_msg(0.0, [0.1, -0.1], [0.5, 0.5]))
    spin_until(context, nodes, lambda: len(got) == 2)
    assert got[1] == got[0] and ctrl.reanswered == 1 and ctrl.answered == 1
    pub.publish(state_msg(0.0, [0.2, -0.1], [0.5, 0.5]))  # same stamp, another state: refused
    spin_until(context, nodes, lambda: ctrl.drops.counts[topics.JOINT_STATES] == 4)
    assert len(got) == 2
    for n in nodes:
        n.destroy_node()


def test_controller_rejects_malformed_trajectories(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context)
    probe = Node("probe", context=context)
    pub = probe.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, LATCHED_QOS)
    from ftc_arm_ros.nodes.trajectory_generator import trajectory_message

    good = trajectory_message({"amplitude": (0.5, 0.5), "frequency": (1.0, 1.0), "phase": (0.0, 0.0),
                               "offset": (0.0, 0.0), "duration": 1.0, "point_period": 0.1}, 0.0)
    names = JointTrajectory(joint_names=["x", "y"], points=good.points)
    short = JointTrajectory(joint_names=good.joint_names, points=list(good.points))
    short.points[3].velocities = [0.0]
    backwards = JointTrajectory(joint_names=good.joint_names, points=[good.points[2], good.points[1]])
    spin_until(context, [ctrl, probe], lambda: pub.get_subscription_count() > 0)
    for m in (names, short, backwards):
        pub.publish(m)
    spin_until(context, [ctrl, probe], lambda: ctrl.drops.counts[topics.JOINT_TRAJECTORY] == 3)
    assert ctrl.trajectories == []
    ctrl.destroy_node()
    probe.destroy_node()


def test_controller_refuses_a_switch_mid_run_and_bad_gains(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context)
    res = ctrl.set_parameters([Parameter("alpha_bounds", value=[0.9, 0.5])])[0]
    assert not res.successful and "min must be below max" in res.reason
    res = ctrl.set_parameters([Parameter("controller", value="pid")])[0]
    assert not res.successful
    assert "unknown law 'pid'; installed: ftc, ctc, pid_fc, mrac_pid, ftsmc_fc" in res.reason
    ctrl.answered = 1
    res = ctrl.set_parameters([Parameter("controller", value="ctc")])[0]
    assert not res.successful and "mid-run" in res.reason
    ctrl.destroy_node()


def test_plant_integrates_publishes_and_survives_bad_commands(context: rclpy.Context) -> None:
    plant = ArmPlant(context=context)
    probe, states, cmd = controller_probe(context)
    spin_until(context, [plant, probe], lambda: len(states) == 1)
    for data in ([math.nan, 1.0], [1.0], [], [math.inf, 0.0]):
        cmd.publish(Float64MultiArray(data=data))
    spin_until(context, [plant, probe], lambda: plant.drops.counts[topics.COMMANDS] == 4)
    assert len(states) == 1 and plant.k == 0
    cmd.publish(Float64MultiArray(data=[0.0, 0.0]))
    spin_until(context, [plant, probe], lambda: len(states) == 2)
    # independent check of one step: torque-free RK4 from the initial state conserves energy
    model = ArmModel(ArmParams())
    x0 = plant.config.initial_state
    x1 = (*states[1].position, *states[1].velocity)
    assert reference_arm.energy(model, *x1) == pytest.approx(reference_arm.energy(model, *x0), rel=1e-9)
    assert states[1].header.stamp.nanosec == 1_000_000
    plant.destroy_node()
    probe.destroy_node()


def test_plant_rejects_alpha_outside_zero_one(context: rclpy.Context) -> None:
    plant = ArmPlant(context=context)
    probe = Node("probe", context=context)
    pub = probe.create_publisher(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS, LATCHED_QOS)
    spin_until(context, [plant, probe], lambda: pub.get_subscription_count() > 0)
    for data in ([0.0, 0.5], [1.5, 0.5], [math.nan, 0.5], [0.5]):
        pub.publish(Float64MultiArray(data=data))
    spin_until(context, [plant, probe], lambda: plant.drops.counts[topics.ACTUATOR_EFFECTIVENESS] == 4)
    res = plant.set_parameters([Parameter("dt", value=0.01)])[0]
    assert not res.successful  # read-only
    plant.destroy_node()
    probe.destroy_node()


def test_fault_injector_services_and_parameters(context: rclpy.Context) -> None:
    inj = FaultInjector(context=context)
    probe = Node("probe", context=context)
    alphas: list[list[float]] = []
    client = probe.create_client(Trigger, topics.INJECT_SERVICE)
    clear = probe.create_client(Trigger, topics.CLEAR_SERVICE)

    def call(c: rclpy.client.Client) -> Trigger.Response:
        fut = c.call_async(Trigger.Request())
        spin_until(context, [inj, probe], fut.done)
        result: Trigger.Response = fut.result()
        return result

    res = call(client)
    assert not res.success and "no subscriber" in res.message  # no plant to apply it to
    probe.create_subscription(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS,
                              lambda m: alphas.append(list(m.data)), LATCHED_QOS)  # type: ignore[attr-defined]
    schedules: list[list[float]] = []
    probe.create_subscription(Float64MultiArray, topics.FAULT_SCHEDULE,
                              lambda m: schedules.append(list(m.data)), LATCHED_QOS)  # type: ignore[attr-defined]
    spin_until(context, [inj, probe], lambda: schedules == [[4.0, 0.5, 0.7]])
    assert alphas == []  # nothing announced at start: the plant starts healthy by itself
    res = call(client)
    assert res.success and "[0.5, 0.7]" in res.message
    spin_until(context, [inj, probe], lambda: alphas[-1] == [0.5, 0.7])
    ok = inj.set_parameters([Parameter("alpha_fault", value=[0.4, 0.9])])[0]
    assert ok.successful
    spin_until(context, [inj, probe], lambda: alphas[-1] == [0.4, 0.9])  # active fault follows the parameter
    assert call(clear).success
    spin_until(context, [inj, probe], lambda: alphas[-1] == [1.0, 1.0])
    bad = inj.set_parameters([Parameter("alpha_fault", value=[1.5, 0.5])])[0]
    assert not bad.successful and "each > 0 and <= 1" in bad.reason
    inj.sim_time_ns = 5_000_000_000
    past = inj.set_parameters([Parameter("fault_time", value=3.0)])[0]
    assert not past.successful and "already past" in past.reason
    inj.destroy_node()
    probe.destroy_node()


def test_realtime_plant_holds_the_latest_command_and_counts_missing_ones(context: rclpy.Context) -> None:
    plant = ArmPlant(context=context, parameter_overrides=[
        Parameter("sync", value="realtime"), Parameter("real_time_factor", value=1.0),
        Parameter("initial_positions", value=[0.2, -0.3]), Parameter("initial_velocities", value=[0.0, 0.0])])
    probe, _states, cmd = controller_probe(context)
    spin_until(context, [plant, probe], lambda: plant.started and cmd.get_subscription_count() > 0)
    u = (1.5, -0.4)
    cmd.publish(Float64MultiArray(data=list(u)))  # one command, then silence: the plant holds it
    spin_until(context, [plant, probe], lambda: plant.k >= 40)
    k = plant.k
    assert realtime_of(plant).missing_commands == k - 1  # only the first step had a fresh command
    # independent truth: k RK4 steps of the held torque from the initial state (no fault, d = 0)
    model = ArmModel(ArmParams())
    x = (0.2, -0.3, 0.0, 0.0)
    for _ in range(k):
        x = reference_arm.rk4_step(model, x, u[0], u[1], 1e-3)
    assert plant.x == pytest.approx(x, abs=1e-12)
    assert plant.t == pytest.approx(k * 1e-3)
    plant.destroy_node()
    probe.destroy_node()


def test_realtime_plant_counts_late_steps_when_the_period_is_too_short(context: rclpy.Context) -> None:
    # 1 ms of sim time per 10 us of wall time cannot be kept by a Python timer: ticks run late.
    plant = ArmPlant(context=context, parameter_overrides=[
        Parameter("sync", value="realtime"), Parameter("real_time_factor", value=100.0)])
    probe = Node("probe", context=context)
    probe.create_subscription(JointState, topics.JOINT_STATES, lambda m: None, STEP_READER_QOS)
    cmd = probe.create_publisher(Float64MultiArray, topics.COMMANDS, STEP_QOS)
    spin_until(context, [plant, probe], lambda: plant.started and cmd.get_subscription_count() > 0)
    cmd.publish(Float64MultiArray(data=[0.0, 0.0]))
    spin_until(context, [plant, probe], lambda: plant.k >= 50)
    assert realtime_of(plant).late_steps > 0
    assert plant.drops.total == 0
    plant.destroy_node()
    probe.destroy_node()


def test_lockstep_plant_does_not_move_without_a_command(context: rclpy.Context) -> None:
    plant = ArmPlant(context=context)
    probe, states, cmd = controller_probe(context)
    spin_until(context, [plant, probe], lambda: len(states) == 1)
    cmd.publish(Float64MultiArray(data=[0.1, 0.1]))
    spin_until(context, [plant, probe], lambda: len(states) == 2)
    # one command, one step; spinning on with no command must not advance sim time
    deadline = time.monotonic() + 0.3
    spin_until(context, [plant, probe], lambda: time.monotonic() > deadline)
    assert plant.k == 1 and len(states) == 2
    plant.destroy_node()
    probe.destroy_node()


def test_controller_holds_the_first_answer_until_the_recorder_has_matched(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context, parameter_overrides=[Parameter("wait_for_readers", value=["recorder"])])
    gen = TrajectoryGenerator(context=context)
    plant_side = Node("plant_side", context=context)
    commands: list[list[float]] = []
    plant_side.create_subscription(Float64MultiArray, topics.COMMANDS,
                                   lambda m: commands.append(list(m.data)), STEP_READER_QOS)  # type: ignore[attr-defined]
    pub = plant_side.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    nodes = [ctrl, gen, plant_side]
    spin_until(context, nodes, lambda: len(ctrl.trajectories) == 1 and pub.get_subscription_count() > 0)
    pub.publish(state_msg(0.0, [0.0, 0.0], [0.0, 0.0]))
    spin_until(context, nodes, lambda: ctrl._pending is not None)
    deadline = time.monotonic() + 0.3  # a recorder is missing: nothing may go out meanwhile
    spin_until(context, nodes, lambda: time.monotonic() > deadline)
    assert commands == [] and ctrl.answered == 0
    assert "recorder reading /ftc_controller/alpha_hat" in ctrl.waiting_for()
    recorder = Node("recorder", context=context)
    seen: dict[str, list[object]] = {t: [] for t in (topics.ALPHA_HAT, topics.REFERENCE, topics.COMMANDS)}
    for topic, kind in ((topics.ALPHA_HAT, Float64MultiArray), (topics.REFERENCE, JointState),
                        (topics.COMMANDS, Float64MultiArray)):
        recorder.create_subscription(kind, topic, seen[topic].append, STEP_READER_QOS)
    spin_until(context, [*nodes, recorder], lambda: all(len(v) == 1 for v in seen.values()) and len(commands) == 1)
    ref = seen[topics.REFERENCE][0]
    assert isinstance(ref, JointState) and ref.header.stamp.sec == 0 and ref.header.stamp.nanosec == 0
    for n in (*nodes, recorder):
        n.destroy_node()


def test_controller_takes_the_known_fault_of_the_fc_laws_from_the_schedule(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context, parameter_overrides=[Parameter("controller", value="pid_fc")])
    probe = Node("probe", context=context)
    pub = probe.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)
    spin_until(context, [ctrl, probe], lambda: pub.get_subscription_count() > 0)
    pub.publish(Float64MultiArray(data=[2.5, 0.5, 0.7]))
    spin_until(context, [ctrl, probe], lambda: ctrl.known_fault is not None)
    assert ctrl.known_fault is not None and ctrl.known_fault.fault_time == 2.5
    assert ctrl.law.known_fault == ctrl.known_fault
    pub.publish(Float64MultiArray(data=[1.0, 1.5, 0.7]))  # alpha outside (0, 1]: dropped
    pub.publish(Float64MultiArray(data=[-1.0, 0.5, 0.7]))  # no fault any more (what clear sends)
    spin_until(context, [ctrl, probe], lambda: ctrl.known_fault is not None and ctrl.known_fault.fault_time_ns < 0)
    assert ctrl.drops.counts[topics.FAULT_SCHEDULE] == 1
    # a gain change rebuilds the law; it keeps what is known about the fault
    pub.publish(Float64MultiArray(data=[3.0, 0.6, 0.6]))
    spin_until(context, [ctrl, probe], lambda: ctrl.known_fault is not None and ctrl.known_fault.fault_time == 3.0)
    assert ctrl.set_parameters([Parameter("pid_kp", value=[30.0, 30.0])])[0].successful
    assert ctrl.law.known_fault == step_fault((0.6, 0.6), 3.0)
    ctrl.destroy_node()
    probe.destroy_node()


def _realtime_plant(context: rclpy.Context, action: str) -> tuple[ArmPlant, Node, list[JointState], Any]:
    plant = ArmPlant(context=context, parameter_overrides=[
        Parameter("sync", value="realtime"), Parameter("real_time_factor", value=1.0),
        Parameter("command_timeout", value=0.05), Parameter("watchdog_action", value=action),
        Parameter("initial_positions", value=[0.3, -0.2])])
    probe, states, cmd = controller_probe(context)
    spin_until(context, [plant, probe], lambda: plant.started and cmd.get_subscription_count() > 0)
    return plant, probe, states, cmd


@pytest.mark.parametrize("action", ["zero", "gravity", "hold"])
def test_realtime_watchdog_applies_its_safe_action_and_releases(context: rclpy.Context, action: str) -> None:
    plant, probe, states, cmd = _realtime_plant(context, action)
    u = (2.0, -1.0)
    cmd.publish(Float64MultiArray(data=list(u)))
    spin_until(context, [plant, probe], lambda: realtime_of(plant).watchdog_active)  # silence > command_timeout
    first = len(states)
    spin_until(context, [plant, probe], lambda: len(states) >= first + 20)
    model = ArmModel(ArmParams())
    for prev, msg in zip(states[first:-1], states[first + 1:], strict=True):  # effort = torque over the step
        if action == "zero":
            want: tuple[float, ...] = (0.0, 0.0)
        elif action == "gravity":  # G(q) at the state the step started from
            want = tuple(reference_arm.gravity_vector(model, np.array(prev.position)))
        else:
            want = u
        assert list(msg.effort) == pytest.approx(list(want), abs=1e-12)
    assert realtime_of(plant).watchdog_trips == 1
    cmd.publish(Float64MultiArray(data=[0.5, 0.5]))  # commands resume: the watchdog lets go
    spin_until(context, [plant, probe], lambda: not realtime_of(plant).watchdog_active)
    assert realtime_of(plant).watchdog_steps > 0
    plant.destroy_node()
    probe.destroy_node()


def test_lockstep_run_continues_after_the_controller_is_restarted(context: rclpy.Context) -> None:
    plant = ArmPlant(context=context, parameter_overrides=[Parameter("initial_velocities", value=[0.5, 0.5])])
    gen = TrajectoryGenerator(context=context, parameter_overrides=[
        Parameter("amplitude", value=[0.5, 0.5]), Parameter("duration", value=2.0)])
    ctrl = FtcControllerNode(context=context)
    spin_until(context, [plant, gen, ctrl], lambda: plant.k >= 200)
    ctrl.destroy_node()  # the controller dies mid-run
    spin_until(context, [plant, gen], lambda: lockstep_of(plant).controller_lost)
    k_lost = plant.k
    ctrl = FtcControllerNode(context=context)  # and is restarted
    spin_until(context, [plant, gen, ctrl], lambda: plant.k >= k_lost + 200)
    assert lockstep_of(plant).resent_states == 1 and not lockstep_of(plant).controller_lost
    assert ctrl.drops.total == 0  # the resent state was new to it, not a duplicate
    for n in (plant, gen, ctrl):
        n.destroy_node()


def test_diagnostics_show_a_failing_actuator_and_the_watchdog(context: rclpy.Context) -> None:
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    ctrl = FtcControllerNode(context=context)
    ctrl.law.law._alpha[:] = (0.5, 0.7)  # type: ignore[attr-defined]  # as after the paper's fault
    probe = Node("probe", context=context)
    got: list[DiagnosticArray] = []
    probe.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, got.append, 10)
    spin_until(context, [ctrl, probe], lambda: any(s.name.startswith("ftc_controller") for m in got for s in m.status))
    status = {s.name: s for m in got for s in m.status}
    assert status["ftc_controller: actuator joint1"].level == DiagnosticStatus.ERROR  # 0.5 < 0.6
    assert status["ftc_controller: actuator joint2"].level == DiagnosticStatus.WARN  # 0.6 <= 0.7 < 0.9
    assert "failing" in status["ftc_controller: actuator joint1"].message
    res = ctrl.set_parameters([Parameter("alpha_error", value=0.95)])[0]
    assert not res.successful and "below alpha_warn" in res.reason
    assert ctrl.set_parameters([Parameter("alpha_error", value=0.4)])[0].successful
    assert ctrl.effectiveness_level(0.5) == "WARN"
    ctrl.destroy_node()

    plant, probe2, _states, cmd = _realtime_plant(context, "zero")
    cmd.publish(Float64MultiArray(data=[1.0, 1.0]))
    spin_until(context, [plant, probe2], lambda: realtime_of(plant).watchdog_active)
    levels = {s.name: s.level for s in plant.diagnostics()}
    assert levels["arm_plant: commands"] == DiagnosticStatus.ERROR
    assert levels["arm_plant: inputs"] == DiagnosticStatus.OK
    for n in (plant, probe, probe2):
        n.destroy_node()


def test_controller_starts_a_new_run_when_sim_time_goes_back_to_zero(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context)
    gen = TrajectoryGenerator(context=context)
    probe, got, pub = command_probe(context)
    nodes = [ctrl, gen, probe]
    spin_until(context, nodes, lambda: len(ctrl.trajectories) == 1 and pub.get_subscription_count() > 0)
    for k in range(3):
        pub.publish(state_msg(k * 1e-3, [0.0, 0.0], [0.5, 0.5]))
    spin_until(context, nodes, lambda: len(got) == 3)
    pub.publish(state_msg(1e-3, [0.0, 0.0], [0.5, 0.5]))  # older stamp: dropped
    pub.publish(state_msg(0.0, [0.0, 0.0], [0.5, 0.5]))  # back to 0: a restarted plant, a new run
    spin_until(context, nodes, lambda: len(got) == 4)
    assert ctrl.runs_started == 1 and ctrl.drops.counts[topics.JOINT_STATES] == 1
    assert got[3] == got[0]  # the law started afresh: the same first answer
    for n in nodes:
        n.destroy_node()
