"""fault_detector in-process: fed a core run's states and commands, it declares what the core detector declares.

The states and the references (the command in their effort field) are those of ``simulate()``,
sent in an order that makes the node wait for its partner messages; the truth is the core's
:func:`detect_trace` on the same run, a separate path through the same rule.
"""

from __future__ import annotations

import functools
import time
from typing import Any

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from ftc_arm_ros import topics
from ftc_arm_ros.core.arm import ArmModel
from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.detector import FaultDetector, detector_coverage, run_intervals
from ftc_arm_ros.core.simulation import SimulationResult, detect_trace, simulate
from ftc_arm_ros.core.stamps import stamp_ns
from ftc_arm_ros.nodes.fault_detector import FaultDetectorNode
from ftc_arm_ros.nodes.lifecycle import make_executor
from ftc_arm_ros.nodes.qos import STATUS_QOS, STEP_QOS

from .conftest import scenario_with
from .test_nodes import spin_until

pytestmark = pytest.mark.graph


@functools.cache
def short_run() -> tuple[Scenario, SimulationResult]:
    """A 3-s paper run with the fault on actuator 1 only at 2.5 s (after the 2 s of learning)."""
    scenario = scenario_with(trajectory_generator__duration=3.0, fault_injector__fault_time=2.5,
                             fault_injector__alpha_fault=[0.5, 1.0])
    return scenario, simulate(scenario, "ftc")


def joint_state(t_ns: int, position: list[float], velocity: list[float], effort: list[float]) -> JointState:
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
    msg.name = list(topics.JOINT_NAMES)
    msg.position, msg.velocity, msg.effort = position, velocity, effort
    return msg


def _probe(context: rclpy.Context, node: FaultDetectorNode) -> tuple[Node, Any, Any, list[DiagnosticArray]]:
    """A node that writes states and references as the plant and the controller do, and keeps the
    detector's statuses; returned once the detector is matched and has said its first status."""
    probe = Node("probe", context=context)
    states = probe.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    refs = probe.create_publisher(JointState, topics.REFERENCE, STEP_QOS)
    seen: list[DiagnosticArray] = []
    probe.create_subscription(DiagnosticArray, topics.DETECTOR_STATUS, seen.append, STATUS_QOS)
    spin_until(context, [node, probe], lambda: states.get_subscription_count() > 0
               and refs.get_subscription_count() > 0 and bool(seen))
    return probe, states, refs, seen


def test_the_node_declares_the_fault_the_core_detector_declares_and_only_on_that_actuator(
        context: rclpy.Context) -> None:
    scenario, result = short_run()
    tr = result.trace
    truth = detect_trace(tr, ArmModel(scenario.detector.arm), scenario.detector.params, scenario.plant.dt)
    assert truth[0] is not None and truth[1] is None  # the rule itself isolates it (tested in test_detector)
    node = FaultDetectorNode(context=context)
    probe, states, refs, seen = _probe(context, node)
    assert [s.name for s in seen[-1].status] == ["fault_detector: joint1", "fault_detector: joint2"]
    states.publish(joint_state(0, [1.0], [0.0], []))  # malformed: dropped and counted
    refs.publish(joint_state(0, [0.0, 0.0], [0.0, 0.0], [float("nan"), 0.0]))
    executor = make_executor(context)
    executor.add_node(node)
    executor.add_node(probe)
    try:
        deadline = time.monotonic() + 120.0  # a bound for a hang, not a timing claim
        for k in range(len(tr.t)):
            t_ns = round(float(tr.t[k]) * 1e9)
            state = joint_state(t_ns, tr.q_measured[k].tolist(), tr.qdot_measured[k].tolist(), [])
            ref = joint_state(t_ns, tr.q_ref[k].tolist(), tr.qdot_ref[k].tolist(), tr.u[k].tolist())
            for msg in ((ref, state) if k % 2 else (state, ref)):  # either may arrive first
                (refs if msg is ref else states).publish(msg)
            while node.samples < k - 20:  # keep the node near the sender, as a lockstep plant does
                assert time.monotonic() < deadline, f"stuck at {node.samples} samples"
                executor.spin_once(timeout_sec=0.05)
        while node.samples < len(tr.t) - 1 or seen[-1].status[0].level != DiagnosticStatus.ERROR:
            assert time.monotonic() < deadline, f"{node.samples} samples taken, statuses {node.statuses()}"
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(node)
        executor.remove_node(probe)
    last = {s.name: {kv.key: kv.value for kv in s.values} for s in seen[-1].status}
    assert float(last["fault_detector: joint1"]["detected_at"]) == pytest.approx(truth[0], abs=1e-9)
    assert last["fault_detector: joint2"]["detected_at"] == ""
    assert seen[-1].status[1].level == DiagnosticStatus.OK
    assert float(last["fault_detector: joint1"]["estimated_alpha"]) == pytest.approx(0.5, abs=0.1)
    assert node.drops.counts[topics.JOINT_STATES] == 1 and node.drops.counts[topics.REFERENCE] == 1
    levels = [m.status[0].level for m in seen]
    assert DiagnosticStatus.WARN in levels[levels.index(DiagnosticStatus.OK):]  # WARN came before ERROR


def test_inconsistent_or_out_of_range_thresholds_are_refused_and_change_nothing(context: rclpy.Context) -> None:
    node = FaultDetectorNode(context=context)
    before = node.config
    for name, value in (("alpha_threshold", 1.5), ("residual_floor", -0.1), ("hold_time", float("nan"))):
        result = node.set_parameters([Parameter(name, value=value)])[0]  # type: ignore[no-untyped-call]
        assert not result.successful and name in result.reason
    assert node.config == before
    ok = node.set_parameters([Parameter("alpha_threshold", value=0.8)])[0]  # type: ignore[no-untyped-call]
    assert ok.successful and node.config.params.alpha_threshold == 0.8


def test_a_filter_too_fast_for_the_stamps_period_drops_the_states_with_the_reason(context: rclpy.Context) -> None:
    # 5000 rad/s passes the schema but is above pi / dt at 1 ms: only the second state tells the period
    node = FaultDetectorNode(context=context, parameter_overrides=[
        Parameter("filter_bandwidth", value=5000.0)])  # type: ignore[no-untyped-call]
    probe = Node("probe", context=context)
    states = probe.create_publisher(JointState, topics.JOINT_STATES, STEP_QOS)
    refs = probe.create_publisher(JointState, topics.REFERENCE, STEP_QOS)
    spin_until(context, [node, probe], lambda: states.get_subscription_count() > 0
               and refs.get_subscription_count() > 0)
    for k in range(3):
        refs.publish(joint_state(k * 1_000_000, [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]))
        states.publish(joint_state(k * 1_000_000, [0.0, 0.0], [0.0, 0.0], []))
    spin_until(context, [node, probe], lambda: node.drops.counts[topics.JOINT_STATES] == 2)
    assert node.detector is None and node.samples == 0


def test_a_detector_that_saw_part_of_the_run_says_how_much_and_warns_once(context: rclpy.Context) -> None:
    """History from 0.2 s on (the writers' depth passed the start), two commands lost, all in bursts."""
    scenario, result = short_run()
    tr = result.trace
    first, lost = 200, {1000, 2000}
    node = FaultDetectorNode(context=context)
    warnings: list[str] = []
    logger = node.get_logger()  # type: ignore[no-untyped-call]
    log_warning = logger.warning

    def warning(message: str, **kwargs: Any) -> bool:
        warnings.append(message)
        return bool(log_warning(message, **kwargs))

    logger.warning = warning
    probe, states, refs, seen = _probe(context, node)
    stamps = [round(float(t) * 1e9) for t in tr.t]
    for k in range(first, len(tr.t)):  # all the states, then all the commands: a late reader's history
        states.publish(joint_state(stamps[k], tr.q_measured[k].tolist(), tr.qdot_measured[k].tolist(), []))
    for k in range(first, len(tr.t)):
        if k not in lost:
            refs.publish(joint_state(stamps[k], tr.q_ref[k].tolist(), tr.qdot_ref[k].tolist(), tr.u[k].tolist()))
    intervals = len(tr.t) - 1
    taken = intervals - first - len(lost)
    missed = str(first + len(lost))
    spin_until(context, [node, probe], lambda: node.samples == taken and bool(seen)
               and {kv.key: kv.value for kv in seen[-1].status[0].values}["missed_intervals"] == missed, timeout=120.0)
    # the truth: the core detector fed the same samples, skipping the intervals whose command was lost
    det = FaultDetector([ArmModel(scenario.detector.arm)], scenario.detector.params, scenario.plant.dt)
    for k in range(first, len(tr.t)):
        gap = k == first or k - 1 in lost
        if gap:
            det.skip()
        det.update(stamps[k], tr.q_measured[k], tr.qdot_measured[k], None if gap else tr.u[k - 1])
    for status, at_ns in zip(seen[-1].status, det.detected_at_ns[0].tolist(), strict=True):
        values = {kv.key: kv.value for kv in status.values}
        assert values["detected_at"] == ("" if at_ns < 0 else f"{at_ns / 1e9:.9f}")
        assert values["missed_intervals"] == missed
        so_far = run_intervals(stamp_ns(seen[-1].header.stamp), stamps[1])  # the status is as of its stamp
        assert float(values["coverage"]) == pytest.approx(detector_coverage(first + len(lost), so_far), abs=1e-6)
    assert node.gaps == len(lost)
    assert sum("no command for the step" in w for w in warnings) == 1  # once, not per interval
    assert sum("first interval starts at 0.200 s" in w for w in warnings) == 1
