"""``ftc_arm fault``: what ``ros2 service call`` and ``ros2 param set`` do, for machines without ros2cli."""

from __future__ import annotations

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node
from std_srvs.srv import Trigger

from . import topics
from .core.errors import FtcArmError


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
        return "\n".join(lines)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
