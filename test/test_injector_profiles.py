"""fault_injector with every profile: refusals that change nothing, the timeline on the schedule, the plant."""

from __future__ import annotations

from typing import Any

import pytest
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from std_srvs.srv import Trigger

from ftc_arm_ros import topics
from ftc_arm_ros.core.faults import FaultTimeline, timeline_from
from ftc_arm_ros.nodes.arm_plant import ArmPlant
from ftc_arm_ros.nodes.fault_injector import FaultInjector
from ftc_arm_ros.nodes.parsers import profile_label
from ftc_arm_ros.nodes.qos import LATCHED_QOS

from .test_nodes import controller_probe, spin_until

pytestmark = pytest.mark.graph


def _schedules(context: rclpy.Context, inj: FaultInjector, probe: Node) -> list[FaultTimeline]:
    got: list[FaultTimeline] = []

    def keep(msg: Float64MultiArray) -> None:
        got.append(FaultTimeline.from_message(profile_label(msg.layout.dim), msg.data))

    probe.create_subscription(Float64MultiArray, topics.FAULT_SCHEDULE, keep, LATCHED_QOS)
    spin_until(context, [inj, probe], lambda: len(got) >= 1)
    return got


@pytest.mark.parametrize(("settings", "named"), [
    ({"profile": "ramp", "ramp_duration": 0.0}, "ramp_duration"),
    ({"profile": "intermittent", "duty": 1.0}, "duty"),
    ({"profile": "sequence", "events": [6.0, 0.5, 0.5, 5.0, 0.4, 0.4]}, "not after event 0"),
    ({"profile": "sequence", "events": [6.0, 0.0, 0.5]}, "(0, 1]"),
    ({"profile": "stuck", "stuck_joints": [0, 3]}, "stuck_joints"),
    ({"profile": "stuck", "stuck_joints": [0, 0]}, "at least one joint"),
    ({"profile": "sequence"}, "at least one event"),  # the default events: none
])
def test_a_profile_that_makes_no_timeline_is_refused_and_changes_nothing(
        context: rclpy.Context, settings: dict[str, Any], named: str) -> None:
    inj = FaultInjector(context=context)
    probe = Node("probe", context=context)
    got = _schedules(context, inj, probe)
    before = dict(inj.params.values)
    result = inj.set_parameters_atomically([Parameter(k, value=v) for k, v in settings.items()])
    assert not result.successful and named in result.reason, result.reason
    assert inj.params.values == before and inj.timeline == got[-1]
    spin_until(context, [inj, probe], lambda: True)
    assert len(got) == 1  # nothing new went out


def test_a_profile_set_at_run_time_goes_out_whole_and_inject_starts_it_now(context: rclpy.Context) -> None:
    inj = FaultInjector(context=context)
    probe = Node("probe", context=context)
    got = _schedules(context, inj, probe)
    assert got[-1] == timeline_from({"profile": "step", "fault_time": 4.0, "alpha_fault": (0.5, 0.7)})
    ok = inj.set_parameters_atomically([Parameter("profile", value="intermittent"), Parameter("period", value=0.2),
                                        Parameter("duty", value=0.3)])
    assert ok.successful, ok.reason
    want = timeline_from({"profile": "intermittent", "fault_time": 4.0, "alpha_fault": (0.5, 0.7),
                          "period": 0.2, "duty": 0.3})
    spin_until(context, [inj, probe], lambda: got[-1] == want)
    inj.sim_time_ns = 2_500_000_000  # as its /clock would have said
    client = probe.create_client(Trigger, topics.INJECT_SERVICE)
    fut = client.call_async(Trigger.Request())
    spin_until(context, [inj, probe], fut.done)
    assert fut.result().success, fut.result().message
    spin_until(context, [inj, probe], lambda: got[-1].fault_time_ns == 2_500_000_000)
    assert got[-1].profile == "intermittent" and got[-1].on_ns == 60_000_000


def test_the_plant_follows_a_ramp_from_the_schedule_step_by_step(context: rclpy.Context) -> None:
    plant = ArmPlant(context=context)
    probe, states, cmd = controller_probe(context)
    schedule = probe.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS)
    ramp = timeline_from({"profile": "ramp", "fault_time": 0.003, "alpha_fault": (0.5, 0.7), "ramp_duration": 0.004})
    label, data = ramp.to_message()
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    schedule.publish(msg)
    spin_until(context, [plant, probe], lambda: bool(plant.plant.faults.pending) or plant.plant.faults.timeline == ramp)
    spin_until(context, [plant, probe], lambda: plant.started and len(states) >= 1)
    u = (2.0, -1.0)
    for k in range(10):
        cmd.publish(Float64MultiArray(data=list(u)))
        spin_until(context, [plant, probe], lambda: len(states) >= k + 2)  # noqa: B023 (used at once)
    efforts = [list(s.effort) for s in states[1:11]]  # the torque applied over step k, d = 0 here
    for k, effort in enumerate(efforts):
        a = ramp.alpha(k * 1_000_000)
        assert effort == pytest.approx([a[0] * u[0], a[1] * u[1]], abs=0, rel=1e-15), k
