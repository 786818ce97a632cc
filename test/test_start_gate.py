"""The start gates by name, the best-effort clock, and the end of a run as a message (in-process)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ftc_arm_ros import topics
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.nodes.arm_plant import ArmPlant
from ftc_arm_ros.nodes.fault_injector import FaultInjector
from ftc_arm_ros.nodes.ftc_controller import FtcControllerNode
from ftc_arm_ros.nodes.qos import CLOCK_QOS, LATCHED_QOS, STATUS_QOS, STEP_QOS, STEP_READER_QOS
from ftc_arm_ros.nodes.readers import missing_readers
from ftc_arm_ros.nodes.stamps import to_stamp

from .test_nodes import controller_probe, spin_until, state_msg

pytestmark = pytest.mark.graph


def _reader(context: rclpy.Context, name: str, topic: str) -> Node:
    """A node called ``name`` reading joint states on ``topic`` (what a recorder looks like to a gate)."""
    node = Node(name, context=context)
    node.create_subscription(JointState, topic, lambda _m: None, STEP_READER_QOS)
    return node


def test_the_plant_waits_for_each_named_reader_and_says_which(context: rclpy.Context) -> None:
    plant = ArmPlant(context=context, parameter_overrides=[
        Parameter("wait_for_readers", value=["probe", "bag_recorder"]),
        Parameter("wait_for_clock_readers", value=["bag_recorder"])])
    probe, states, _ = controller_probe(context)
    # the controller alone is not enough: the recorder named is missing on both topics
    spin_until(context, [plant, probe], lambda: not any("probe" in w for w in plant.waiting_for()))
    waits = plant.waiting_for()
    assert "bag_recorder reading /joint_states" in waits and "bag_recorder reading /clock" in waits
    assert not plant.started and not states
    # a recorder that reads joint_states but not yet the clock still holds the start
    recorder = _reader(context, "bag_recorder", topics.JOINT_STATES)
    spin_until(context, [plant, probe, recorder],
               lambda: "bag_recorder reading /joint_states" not in plant.waiting_for())
    assert plant.waiting_for() == ["bag_recorder reading /clock"] and not plant.started
    recorder.create_subscription(ClockMsg, topics.CLOCK, lambda _m: None, STEP_READER_QOS)
    spin_until(context, [plant, probe, recorder], lambda: plant.started and len(states) > 0)
    assert states[0].header.stamp.sec == 0 and states[0].header.stamp.nanosec == 0
    for n in (plant, probe, recorder):
        n.destroy_node()


@pytest.mark.parametrize("names", [["bad name"], ["a//b"], ["/"], ["1st"]])
def test_a_reader_name_ros_would_refuse_is_refused_at_start(context: rclpy.Context, names: list[str]) -> None:
    with pytest.raises(ConfigError, match=r"wait_for_readers: .* is not a node name|an empty node name"):
        ArmPlant(context=context, parameter_overrides=[Parameter("wait_for_readers", value=names)])


def test_a_reader_name_set_at_run_time_is_checked_too(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context)
    result = ctrl.set_parameters([Parameter("wait_for_readers", value=["ok", "not ok"])])[0]
    assert not result.successful and "'not ok' is not a node name" in result.reason
    assert ctrl.params.values["wait_for_readers"] == ()
    ctrl.destroy_node()


def test_the_injector_follows_a_best_effort_clock(context: rclpy.Context) -> None:
    """As from `ros2 bag play --clock`: a best-effort /clock publisher still drives the schedule."""
    injector = FaultInjector(context=context, parameter_overrides=[Parameter("fault_time", value=0.5)])
    player = Node("player", context=context)
    clock = player.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)
    alphas: list[list[float]] = []
    player.create_subscription(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS,
                               lambda m: alphas.append(list(m.data)), LATCHED_QOS)  # type: ignore[attr-defined]
    spin_until(context, [injector, player], lambda: clock.get_subscription_count() > 0)
    ticks = iter(range(10_000))

    def tick_and_check() -> bool:
        clock.publish(ClockMsg(clock=to_stamp(0.1 * next(ticks))))
        return bool(alphas)

    spin_until(context, [injector, player], tick_and_check, timeout=20.0)
    assert alphas[-1] == [0.5, 0.7] and injector.active
    injector.destroy_node()
    player.destroy_node()


def _controller_side(context: rclpy.Context, end: float) -> tuple[Node, list[list[float]], Any, Any, Any]:
    """A plant's and an injector's ends of the controller's topics; the trajectory holds q_d = 0.3 up to ``end``."""
    side = Node("plant_side", context=context)
    got: list[list[float]] = []
    side.create_subscription(Float64MultiArray, topics.COMMANDS,
                             lambda m: got.append(list(m.data)), STEP_READER_QOS)  # type: ignore[attr-defined]
    states = side.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    traj = side.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, LATCHED_QOS)
    schedule = side.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)
    traj.publish(JointTrajectory(joint_names=list(topics.JOINT_NAMES), points=[
        JointTrajectoryPoint(positions=[0.3, 0.2], velocities=[0.0, 0.0], accelerations=[0.0, 0.0],
                             time_from_start=to_stamp(t)) for t in (0.0, end)]))
    return side, got, states, traj, schedule


def test_the_end_of_the_trajectory_is_a_zero_command_and_a_latched_status(context: rclpy.Context) -> None:
    ctrl = FtcControllerNode(context=context, parameter_overrides=[Parameter("controller", value="ctc")])
    plant_side, got, states, _, _ = _controller_side(context, 0.002)
    spin_until(context, [ctrl, plant_side], lambda: len(ctrl.trajectories) == 1 and states.get_subscription_count() > 0)
    for k in range(3):  # t = 0, 1, 2 ms are on the trajectory
        states.publish(state_msg(0.001 * k, [0.0, 0.0], [0.0, 0.0]))
    spin_until(context, [ctrl, plant_side], lambda: len(got) == 3)
    assert all(abs(u[0]) > 0.0 for u in got)  # holding q_d = 0.3 away from q = 0 takes torque
    states.publish(state_msg(0.003, [0.0, 0.0], [0.0, 0.0]))  # past the end
    spin_until(context, [ctrl, plant_side], lambda: len(got) == 4)
    assert got[-1] == [0.0, 0.0] and ctrl.finished
    states.publish(state_msg(0.004, [0.0, 0.0], [0.0, 0.0]))  # the plant's step under the zero command
    late = Node("late_watcher", context=context)  # joins after the end: the latched status still says so
    seen: list[dict[str, str]] = []
    late.create_subscription(DiagnosticArray, topics.TRAJECTORY_STATUS,
                             lambda m: seen.extend({kv.key: kv.value for kv in s.values} for s in m.status),  # type: ignore[attr-defined]
                             STATUS_QOS)
    spin_until(context, [ctrl, plant_side, late], lambda: bool(seen))
    assert seen[-1]["state"] == "ended" and float(seen[-1]["end_time_s"]) == pytest.approx(0.002)
    assert seen[-1]["answered"] == "3"
    assert len(got) == 4  # one zero command, not one per state past the end
    for n in (ctrl, plant_side, late):
        n.destroy_node()


def _status(name: str, values: dict[str, str]) -> DiagnosticArray:
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    return DiagnosticArray(status=[DiagnosticStatus(name=name, values=[KeyValue(key=k, value=v)
                                                                       for k, v in values.items()])])


def test_the_bringup_stops_the_recorder_only_once_it_has_every_step() -> None:
    """The end of a run waits for the recorder's counts, not for a fixed delay."""
    from ftc_arm_ros.graph import Progress

    progress = Progress(duration=1.0, out=None)
    progress.on_status(_status("ftc_controller: trajectory", {"state": "ended", "answered": "3"}))
    assert progress.finished and progress.answered == 3
    behind = {"/joint_states": "4", "/ftc_controller/reference": "2", "/ftc_controller/alpha_hat": "3",
              "/effort_controller/commands": "4", "/fault_injector/schedule": "1",
              "/ftc_controller/joint_trajectory": "1"}
    progress.on_recorder_status(_status("bag_recorder: recorded", behind))
    assert not progress.recorded_every_step()  # one reference still to write
    caught_up = {**behind, "/ftc_controller/reference": "3"}
    progress.on_recorder_status(_status("bag_recorder: recorded", {**caught_up, "/fault_injector/schedule": "0"}))
    assert not progress.recorded_every_step()  # every step, but not the fault schedule yet
    progress.on_recorder_status(_status("bag_recorder: recorded", caught_up))
    assert progress.recorded_every_step()


def test_the_recorder_reports_what_it_has_written(context: rclpy.Context, tmp_path: Path) -> None:
    from ftc_arm_ros.nodes.bag_recorder import BagRecorder

    recorder = BagRecorder(context=context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")), Parameter("topics", value=[topics.JOINT_STATES])])
    source = Node("source", context=context)
    states = source.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    reported: list[dict[str, str]] = []
    source.create_subscription(DiagnosticArray, topics.RECORDER_STATUS,
                               lambda m: reported.extend({kv.key: kv.value for kv in s.values} for s in m.status),  # type: ignore[attr-defined]
                               STATUS_QOS)
    spin_until(context, [recorder, source], lambda: "/joint_states" in recorder.counts)
    for k in range(3):
        states.publish(state_msg(0.001 * k, [0.0, 0.0], [0.0, 0.0]))
    spin_until(context, [recorder, source], lambda: bool(reported) and reported[-1].get("/joint_states") == "3")
    recorder.close()


def test_a_controller_told_to_wait_answers_its_first_state_once_it_knows_the_fault(context: rclpy.Context) -> None:
    """However late discovery brings the schedule, a fault-compensated law compensates from step 0."""
    from ftc_arm_ros.core.config import controller_from
    from ftc_arm_ros.core.faults import step_fault
    from ftc_arm_ros.core.simulation import make_controller

    ctrl = FtcControllerNode(context=context, parameter_overrides=[
        Parameter("controller", value="pid_fc"), Parameter("wait_for_fault_injector", value=1)])
    side, got, states, _, schedule = _controller_side(context, 0.01)
    spin_until(context, [ctrl, side], lambda: len(ctrl.trajectories) == 1
               and not missing_readers(side, states, ["ftc_controller"], 0)
               and not missing_readers(side, schedule, ["ftc_controller"], 0))
    x = (0.0, 0.0, 0.0, 0.0)
    states.publish(state_msg(0.0, [0.0, 0.0], [0.0, 0.0]))
    spin_until(context, [ctrl, side], lambda: ctrl._pending is not None)
    assert got == [] and ctrl.answered == 0  # held, not answered without the fault
    assert any("fault schedule" in w for w in ctrl.waiting_for())
    schedule.publish(Float64MultiArray(data=[0.0, 0.5, 0.7]))  # a fault from t = 0
    spin_until(context, [ctrl, side], lambda: len(got) == 1)
    ref = ctrl.trajectories[0].sample(0.0)
    knowing, unaware = (make_controller(controller_from(ctrl.params.values)) for _ in range(2))
    knowing.know_fault(step_fault((0.5, 0.7), 0.0))
    assert got[0] == list(knowing.command(0.0, x, ref))
    assert got[0] != list(unaware.command(0.0, x, ref))  # the check above can tell the difference
    for n in (ctrl, side):
        n.destroy_node()


def test_the_recorder_told_to_wait_reads_states_and_clock_only_after_the_schedule(
        context: rclpy.Context, tmp_path: Path) -> None:
    """The plant's gate waits for the recorder on both, so the bag has the fault truth from step 0."""
    from ftc_arm_ros.nodes.bag_recorder import BagRecorder

    recorder = BagRecorder(context=context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")), Parameter("wait_for_fault_injector", value=1),
        Parameter("topics", value=[topics.JOINT_STATES, topics.CLOCK, topics.FAULT_SCHEDULE])])
    source = Node("source", context=context)
    states = source.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    source.create_publisher(ClockMsg, topics.CLOCK, CLOCK_QOS)  # a clock to discover (the node keeps it)
    schedule = source.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)
    seen = ("/joint_states", "/clock", "/fault_injector/schedule")
    spin_until(context, [recorder, source], lambda: all(recorder.get_publishers_info_by_topic(t) for t in seen)
               and "/fault_injector/schedule" in recorder.counts)
    recorder._discover()  # every publisher is known: only the held-back topics stay unread
    assert "/joint_states" not in recorder.counts and "/clock" not in recorder.counts

    def recorder_reads(topic: str) -> bool:  # by name: other nodes on the domain may read the clock
        return any(i.node_name == "bag_recorder" for i in source.get_subscriptions_info_by_topic(topic))

    assert not recorder_reads("/joint_states") and not recorder_reads("/clock")
    schedule.publish(Float64MultiArray(data=[4.0, 0.5, 0.7]))
    spin_until(context, [recorder, source], lambda: recorder_reads("/clock")
               and not missing_readers(source, states, ["bag_recorder"], 0))
    for k in range(3):
        states.publish(state_msg(0.001 * k, [0.0, 0.0], [0.0, 0.0]))
    spin_until(context, [recorder, source], lambda: recorder.counts.get("/joint_states") == 3)
    assert recorder.counts["/fault_injector/schedule"] == 1
    recorder.close()
    for n in (recorder, source):
        n.destroy_node()


def test_a_recorder_told_to_wait_for_a_schedule_it_does_not_record_is_refused(
        context: rclpy.Context, tmp_path: Path) -> None:
    from ftc_arm_ros.nodes.bag_recorder import BagRecorder

    with pytest.raises(ConfigError, match=r"wait_for_fault_injector: 1 waits for /fault_injector/schedule"):
        BagRecorder(context=context, parameter_overrides=[
            Parameter("output", value=str(tmp_path / "bag")), Parameter("wait_for_fault_injector", value=1),
            Parameter("topics", value=[topics.JOINT_STATES])])
    assert not (tmp_path / "bag").exists()  # refused before anything was written
