"""A second live publisher on the plant's or the controller's input: reported, held, not mixed in."""

from __future__ import annotations

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ftc_arm_ros import topics
from ftc_arm_ros.graph import Progress
from ftc_arm_ros.nodes import streams
from ftc_arm_ros.nodes.arm_plant import ArmPlant
from ftc_arm_ros.nodes.ftc_controller import FtcControllerNode
from ftc_arm_ros.nodes.qos import STEP_QOS, STEP_READER_QOS
from ftc_arm_ros.nodes.streams import ALARM_KEY
from ftc_arm_ros.nodes.trajectory_generator import TrajectoryGenerator

from .test_nodes import spin_until, state_msg

pytestmark = pytest.mark.graph

WAIT_S = 60.0


def test_two_live_command_publishers_are_reported_and_the_plant_holds(
        context: rclpy.Context, monkeypatch: pytest.MonkeyPatch) -> None:
    # Commands carry no stamp: only a second publisher that outlives any DDS lease tells.
    # The lease is 20 s; here the persistence needed is 1 s, so the test does not wait 30.
    monkeypatch.setattr(streams, "PERSISTENT_S", 1.0)
    plant = ArmPlant(context=context)
    first, second = Node("controller_a", context=context), Node("controller_b", context=context)
    states: list[JointState] = []
    first.create_subscription(JointState, topics.JOINT_STATES, states.append, STEP_READER_QOS)
    cmd_a = first.create_publisher(Float64MultiArray, topics.COMMANDS, STEP_QOS)
    nodes = [plant, first, second]
    spin_until(context, nodes, lambda: len(states) == 1 and cmd_a.get_subscription_count() > 0, WAIT_S)
    cmd_a.publish(Float64MultiArray(data=[0.0, 0.0]))
    spin_until(context, nodes, lambda: plant.k == 1 and plant.command_guard.status().level == DiagnosticStatus.OK,
               WAIT_S)
    cmd_b = second.create_publisher(Float64MultiArray, topics.COMMANDS, STEP_QOS)
    spin_until(context, nodes, lambda: plant.command_guard.alarm is not None, WAIT_S)
    alarm = plant.command_guard.status()
    assert alarm.level == DiagnosticStatus.ERROR
    names = {kv.key: kv.value for kv in alarm.values}[ALARM_KEY]
    assert "/controller_a" in names and "/controller_b" in names
    assert any(s.name == alarm.name and s.level == DiagnosticStatus.ERROR for s in plant.diagnostics())
    steps = plant.k
    for _ in range(5):
        cmd_a.publish(Float64MultiArray(data=[1.0, 1.0]))
        cmd_b.publish(Float64MultiArray(data=[-1.0, -1.0]))
    spin_until(context, nodes, lambda: plant.command_guard.held >= 10, WAIT_S)
    assert plant.k == steps, "the plant stepped on commands while two streams were seen"
    second.destroy_publisher(cmd_b)  # one controller left: the plant asks it again and goes on
    before = len(states)
    spin_until(context, nodes, lambda: plant.command_guard.alarm is None and len(states) > before, WAIT_S)
    cmd_a.publish(Float64MultiArray(data=[0.0, 0.0]))
    spin_until(context, nodes, lambda: plant.k > steps, WAIT_S)


def test_two_plants_feeding_the_controller_are_reported_and_held_off(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context, parameter_overrides=[Parameter("controller", value="ctc")])  # type: ignore[no-untyped-call]
    gen = TrajectoryGenerator(context=context)
    first, second = Node("plant_a", context=context), Node("plant_b", context=context)
    got: list[list[float]] = []
    first.create_subscription(Float64MultiArray, topics.COMMANDS,
                              lambda m: got.append(list(m.data)), STEP_READER_QOS)  # type: ignore[attr-defined]
    pub_a = first.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    pub_b = second.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    nodes = [ctrl, gen, first, second]
    spin_until(context, nodes, lambda: len(ctrl.trajectories) == 1 and pub_b.get_subscription_count() > 0
               and ctrl.waiting_for() == [], WAIT_S)
    k = [0]

    def two_plants() -> bool:  # plant a runs ahead; plant b, a second arm started later, is behind it
        k[0] += 1
        pub_a.publish(state_msg(0.002 * k[0], [0.0, 0.0], [0.5, 0.5]))
        pub_b.publish(state_msg(0.001 * k[0], [0.0, 0.0], [0.5, 0.5]))
        return ctrl.state_guard.alarm is not None

    spin_until(context, nodes, two_plants, WAIT_S)
    status = ctrl.state_guard.status()
    assert status.level == DiagnosticStatus.ERROR
    names = {kv.key: kv.value for kv in status.values}[ALARM_KEY]
    assert "/plant_a" in names and "/plant_b" in names
    answered = ctrl.answered
    for _ in range(10):
        k[0] += 1
        pub_a.publish(state_msg(0.002 * k[0], [0.0, 0.0], [0.5, 0.5]))
    spin_until(context, nodes, lambda: ctrl.state_guard.held >= 10, WAIT_S)
    assert ctrl.answered == answered, "the controller answered states while two plants were seen"
    second.destroy_publisher(pub_b)
    spin_until(context, nodes, lambda: ctrl.state_guard.alarm is None, WAIT_S)
    pub_a.publish(state_msg(0.002 * (k[0] + 1), [0.0, 0.0], [0.5, 0.5]))
    spin_until(context, nodes, lambda: ctrl.answered > answered, WAIT_S)


def _alarm(name: str) -> DiagnosticArray:
    return DiagnosticArray(status=[DiagnosticStatus(
        level=DiagnosticStatus.ERROR, name=name, message="2 live publishers",
        values=[KeyValue(key=ALARM_KEY, value="/ftc_controller, /ftc_controller")])])


def test_the_bring_up_ends_a_run_on_an_alarm_of_its_own_arm_only() -> None:
    mine = Progress(duration=1.0, out=None)
    mine.on_diagnostics(_alarm("arm2/arm_plant: publishers of /arm2/effort_controller/commands"))
    assert mine.failure is None  # another arm's trouble
    mine.on_diagnostics(_alarm("arm_plant: publishers of /effort_controller/commands"))
    assert mine.failure is not None and "2 live publishers" in mine.failure
