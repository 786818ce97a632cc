"""``ftc_arm fault``: what ``ros2 service call`` and ``ros2 param set`` do, for machines without ros2cli.

The injector is addressed as ``<namespace>/fault_injector``: its services, its parameter
services (through rclpy's :class:`~rclpy.parameter_client.AsyncParameterClient`) and its
latched topics, all qualified with :func:`topics.qualify`, so one domain can hold several arms.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable, Mapping
from typing import Any

import rclpy
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from . import domain, topics
from .core import ConfigError, FtcArmError
from .core.faults import describe, timeline_from
from .core.params import FAULT_PARAMS, validate
from .nodes.parameters import ros_parameter
from .nodes.parsers import profile_label, schedule_timeline
from .nodes.qos import LATCHED_QOS

INJECTOR = "fault_injector"
"""The injector's node name, relative to its namespace."""

ACTIONS = ("inject", "clear", "status")
_STATUS_PARAMS = ["alpha_fault", "fault_time", "profile"]


class FaultCallError(FtcArmError, RuntimeError):
    """The running graph could not be reached or refused the request."""


class _Session:
    """One CLI node on an rclpy Context of its own, so a caller's global context is untouched."""

    def __init__(self, namespace: str, timeout: float) -> None:
        self.namespace = namespace
        self.timeout = timeout
        self.context = rclpy.Context()
        rclpy.init(args=["--ros-args"], context=self.context)  # no signal handlers: Ctrl-C stays KeyboardInterrupt
        self.node: Node | None = None
        self.executor: Executor | None = None
        try:
            self.node = Node("ftc_arm_fault", context=self.context)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        if self.executor is not None:
            self.executor.shutdown()
        if self.node is not None:
            self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def name(self, relative: str) -> str:
        return topics.qualify(relative, self.namespace)

    def unavailable(self, service: str) -> FaultCallError:
        """Why nothing answered, with the two usual causes: another namespace or another domain."""
        assert self.node is not None
        elsewhere = sorted(topics.qualify(INJECTOR, ns) for name, ns in self.node.get_node_names_and_namespaces()
                           if name == INJECTOR and topics.qualify(INJECTOR, ns) != self.name(INJECTOR))
        seen = f"; a fault_injector is running as {', '.join(elsewhere)}" if elsewhere else ""
        return FaultCallError(
            f"service {service} not available within {self.timeout:g} s: no fault_injector in namespace "
            f"{self.namespace} on ROS_DOMAIN_ID {self.context.get_domain_id()}{seen}; give its namespace with "
            "--namespace NS, or set ROS_DOMAIN_ID to its domain")

    def wait(self, future: Future, what: str) -> Any:
        """The future's result, spun on this session's executor (rclpy's global one has the wrong context)."""
        assert self.executor is not None
        self.executor.spin_until_future_complete(future, timeout_sec=self.timeout)
        if not future.done():
            future.cancel()
            raise FaultCallError(f"{what} did not answer within {self.timeout:g} s")
        error = future.exception()
        if error is not None:
            raise FaultCallError(f"{what} failed: {error}") from error
        result = future.result()
        if result is None:
            raise FaultCallError(f"{what} gave no answer")
        return result

    def parameters(self, using: str) -> AsyncParameterClient:
        """The injector's rclpy AsyncParameterClient, once all its parameter services are up.

        ``using`` (``set_parameters`` or ``get_parameters``) names the service in the error.
        """
        assert self.node is not None
        # The remote name must be absolute: AsyncParameterClient appends /set_parameters etc.
        # and a relative name would resolve against this node's namespace instead.
        client = AsyncParameterClient(self.node, self.name(INJECTOR))
        if not client.wait_for_services(timeout_sec=self.timeout):
            raise self.unavailable(self.name(f"{INJECTOR}/{using}"))
        return client

    def trigger(self, relative: str) -> str:
        """Call a std_srvs/Trigger service of the injector; its message, or FaultCallError with it."""
        assert self.node is not None
        service = self.name(relative)
        client = self.node.create_client(Trigger, service)
        if not client.wait_for_service(timeout_sec=self.timeout):
            raise self.unavailable(service)
        res = self.wait(client.call_async(Trigger.Request()), f"service {service}")
        if not res.success:
            raise FaultCallError(res.message)
        return str(res.message)


PROFILE_SETTINGS = ("profile", "alpha_fault", "ramp_duration", "period", "duty", "events", "bias", "stuck_joints")
"""The fault_injector parameters ``inject`` may set first (``fault_time`` is what inject itself sets)."""
_SPECS = {s.name: s for s in FAULT_PARAMS}


def flag(name: str) -> str:
    """The ``ftc_arm fault`` option that sets the fault_injector parameter ``name``."""
    return "--alpha" if name == "alpha_fault" else "--" + name.replace("_", "-")


def check_request(action: str, settings: Mapping[str, object] | None, timeout: float) -> dict[str, Any]:
    """Refuse a bad request before any ROS node exists, so it costs no wait on the graph.

    ``settings`` are fault_injector parameters to set before ``inject`` (None or empty: none),
    each checked by the schema's own :func:`~.core.params.validate`, the rule the injector
    applies, with the injector's words; when a profile is given, the combination is checked
    as the injector checks it, with the schema's defaults for what is not given. Returns them
    as ROS parameter values. ``clear`` and ``status`` take none.
    """
    if action not in ACTIONS:
        raise FaultCallError(f"action {action!r}: unknown; expected one of {', '.join(ACTIONS)}")
    number = isinstance(timeout, int | float) and not isinstance(timeout, bool)
    if not (number and math.isfinite(timeout) and timeout > 0.0):
        raise FaultCallError(f"--timeout {timeout!r}: not a finite number of seconds > 0; "
                             "give how long to wait for the graph, e.g. --timeout 5")
    given = {k: v for k, v in (settings or {}).items() if v is not None}
    if not given:
        return {}
    if action != "inject":
        what = "restores a healthy arm" if action == "clear" else "only reads"
        raise FaultCallError(f"{flag(next(iter(given)))}: only with inject ({action} {what})")
    checked: dict[str, Any] = {}
    for name, value in given.items():
        if name not in _SPECS or name not in PROFILE_SETTINGS:
            raise FaultCallError(f"{name}: not a fault profile parameter; "
                                 f"expected one of {', '.join(PROFILE_SETTINGS)}")
        try:
            v = validate(_SPECS[name], list(value) if isinstance(value, tuple | list) else value, f"{INJECTOR}.")
        except ConfigError as exc:
            raise FaultCallError(f"{name} refused: {exc}") from None
        checked[name] = list(v) if isinstance(v, tuple) else v  # a double list stays floats: the schema refuses ints
    if "profile" in checked:
        combined = {s.name: s.default for s in FAULT_PARAMS} | checked | {"fault_time": 0.0}
        if checked["profile"] == "sequence" and "events" in checked:
            combined["fault_time"] = min(checked["events"][0::3])
        try:
            timeline_from(combined)
        except ConfigError as exc:
            raise FaultCallError(f"--profile {checked['profile']} refused: {exc}") from None
    return checked


def fault_command(action: str, settings: Mapping[str, object] | None = None, timeout: float = 5.0,
                  namespace: str = "/") -> str:
    """Run ``inject`` (setting the given profile parameters first, in one atomic set), ``clear`` or ``status``.

    ``namespace`` is the injector's (``-r __ns:=...``). A bad action, value, timeout or a name
    ROS would refuse raises :class:`FaultCallError` with the reason before anything is
    started; a combination the injector refuses (with its current values) is its reason, and
    nothing is injected. ``status`` is read-only: it gets parameters and reads latched topics.
    A ROS_DOMAIN_ID no participant can use raises :class:`~ftc_arm_ros.errors.DomainIdError` first.
    """
    values = check_request(action, settings, timeout)
    try:
        ns = topics.normalize_namespace(namespace)
    except topics.NamespaceError as exc:
        raise FaultCallError(str(exc)) from None
    domain.domain_of(os.environ)  # rcl answers a bad ROS_DOMAIN_ID with a traceback, Fast DDS only logs one > 232
    session = _Session(ns, timeout)
    try:
        lines = []
        if action == "inject" and values:
            params = session.parameters("set_parameters_atomically")
            request = [ros_parameter(_SPECS[n], v) for n, v in values.items()]
            res = session.wait(params.set_parameters_atomically(request),
                               f"{session.name(INJECTOR)}/set_parameters_atomically")
            if not res.result.successful:
                raise FaultCallError(f"refused by {session.name(INJECTOR)}: {res.result.reason}")
            lines.append("set " + ", ".join(f"{n} = {v}" for n, v in values.items()))
        if action in ("inject", "clear"):
            lines.append(session.trigger(topics.INJECT_SERVICE if action == "inject" else topics.CLEAR_SERVICE))
        if action == "status":
            params = session.parameters("get_parameters")
            res = session.wait(params.get_parameters(_STATUS_PARAMS), f"{session.name(INJECTOR)}/get_parameters")
            got = [parameter_value_to_python(v) for v in res.values]
            if len(got) != len(_STATUS_PARAMS) or None in got:
                raise FaultCallError(f"{session.name(INJECTOR)} lacks some of the parameters "
                                     f"{', '.join(_STATUS_PARAMS)}: is it this package's fault_injector?")
            lines.append(f"alpha_fault = {list(got[0])}, fault_time = {got[1]:g} s, profile = {got[2]}")
            lines += _announced(session, min(timeout, 2.0))
        return "\n".join(lines)
    finally:
        session.close()


def _announced(session: _Session, timeout: float) -> list[str]:
    """What the injector announced last on its latched topics: the schedule and the true alpha.

    A subscription of our own, not ``rclpy.wait_for_message``. wait_for_message takes the
    latched QoS and a timeout and does read a transient_local history, but it returns the
    *first* sample it takes: with the injector's depth-10 history that is the oldest one (after
    two sets of alpha_fault it still returns the start-up schedule), and with a depth-1 reader
    it is whatever was newest when the first sample of the burst woke it. It also waits on one
    topic at a time, and the alpha topic stays empty until a fault: it would wait out its whole
    timeout there. Here both readers start together and the last sample received wins.
    """
    assert session.node is not None and session.executor is not None
    schedule_topic = session.name(topics.FAULT_SCHEDULE)
    alpha_topic = session.name(topics.ACTUATOR_EFFECTIVENESS)
    latest: dict[str, list[float]] = {}

    labels: dict[str, str] = {}

    def keeper(topic: str) -> Callable[[Float64MultiArray], None]:
        def keep(msg: Float64MultiArray) -> None:
            latest[topic] = list(msg.data)
            labels[topic] = profile_label(msg.layout.dim)
        return keep

    for topic in (schedule_topic, alpha_topic):
        session.node.create_subscription(Float64MultiArray, topic, keeper(topic), LATCHED_QOS)
    deadline = time.monotonic() + timeout
    settle: float | None = None
    while time.monotonic() < deadline and (settle is None or time.monotonic() < settle):
        session.executor.spin_once(timeout_sec=0.05)
        if settle is None and schedule_topic in latest:
            settle = time.monotonic() + 0.3  # the rest of the history, and the alpha's, follow at once
    lines = []
    schedule = latest.get(schedule_topic)
    if schedule is None:
        lines.append(f"schedule: nothing on {schedule_topic} within {timeout:g} s")
    else:
        timeline = schedule_timeline(labels.get(schedule_topic, ""), schedule)
        lines.append(f"schedule: {timeline if isinstance(timeline, str) else describe(timeline)}")
    alpha = latest.get(alpha_topic)
    lines.append(f"true alpha (last announced): {alpha}" if alpha is not None else
                 "true alpha: none announced since start ([1, 1] unless a scheduled fault has fired)")
    return lines
