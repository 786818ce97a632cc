"""``ftc_arm fault``: what ``ros2 service call`` and ``ros2 param set`` do, for machines without ros2cli."""

from __future__ import annotations

import time
from collections.abc import Callable

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from . import topics
from .core.errors import FtcArmError
from .nodes.common import LATCHED_QOS


class FaultCallError(FtcArmError, RuntimeError):
    """The running graph could not be reached or refused the request."""


def _call(node: Node, srv_type: type, name: str, request: object, timeout: float) -> object:
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=timeout):
        raise FaultCallError(f"service {name} not available within {timeout:g} s: is fault_injector running "
                             "on this ROS_DOMAIN_ID?")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done() or future.result() is None:
        raise FaultCallError(f"service {name} did not answer within {timeout:g} s")
    return future.result()


def fault_command(action: str, alpha: list[float] | None, timeout: float = 5.0) -> str:
    """Run ``inject`` (optionally setting alpha_fault first), ``clear`` or ``status``; returns a report."""
    rclpy.init(args=["--ros-args"])
    node = Node("ftc_arm_fault")
    try:
        lines = []
        if alpha is not None:
            req = SetParameters.Request()
            req.parameters = [ParameterMsg(name="alpha_fault", value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=alpha))]
            res = _call(node, SetParameters, "/fault_injector/set_parameters", req, timeout)
            result = res.results[0]  # type: ignore[attr-defined]
            if not result.successful:
                raise FaultCallError(f"alpha_fault refused: {result.reason}")
            lines.append(f"alpha_fault set to {alpha}")
        if action in ("inject", "clear"):
            service = topics.INJECT_SERVICE if action == "inject" else topics.CLEAR_SERVICE
            res = _call(node, Trigger, service, Trigger.Request(), timeout)
            ok, message = res.success, res.message  # type: ignore[attr-defined]
            if not ok:
                raise FaultCallError(message)
            lines.append(message)
        if action == "status":
            req = GetParameters.Request(names=["alpha_fault", "fault_time", "profile"])
            res = _call(node, GetParameters, "/fault_injector/get_parameters", req, timeout)
            values = res.values  # type: ignore[attr-defined]
            lines.append(f"alpha_fault = {list(values[0].double_array_value)}, "
                         f"fault_time = {values[1].double_value:g} s, profile = {values[2].string_value}")
            lines += _announced(node, min(timeout, 2.0))
        return "\n".join(lines)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _announced(node: Node, timeout: float) -> list[str]:
    """What the injector announced last on its latched topics: the schedule and the true alpha."""
    latest: dict[str, list[float]] = {}

    def keeper(topic: str) -> Callable[[Float64MultiArray], None]:
        def keep(msg: Float64MultiArray) -> None:
            latest[topic] = list(msg.data)
        return keep

    for topic in (topics.FAULT_SCHEDULE, topics.ACTUATOR_EFFECTIVENESS):
        node.create_subscription(Float64MultiArray, topic, keeper(topic), LATCHED_QOS)
    deadline = time.monotonic() + timeout
    settle: float | None = None
    while time.monotonic() < deadline and (settle is None or time.monotonic() < settle):
        rclpy.spin_once(node, timeout_sec=0.05)
        if settle is None and topics.FAULT_SCHEDULE in latest:
            settle = time.monotonic() + 0.3  # the alpha, if any, comes from the same writer's history
    lines = []
    schedule = latest.get(topics.FAULT_SCHEDULE)
    if schedule is None:
        lines.append(f"schedule: nothing on {topics.FAULT_SCHEDULE} within {timeout:g} s")
    elif len(schedule) == 3 and schedule[0] >= 0.0:
        lines.append(f"schedule: fault alpha = {schedule[1:]} at t = {schedule[0]:g} s")
    else:
        lines.append("schedule: no fault pending")
    alpha = latest.get(topics.ACTUATOR_EFFECTIVENESS)
    lines.append(f"true alpha (last announced): {alpha}" if alpha is not None else
                 "true alpha: none announced since start ([1, 1] unless a scheduled fault has fired)")
    return lines
