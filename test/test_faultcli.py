"""``ftc_arm fault``: service and parameter calls on a running fault injector (a real process)."""

from __future__ import annotations

import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import pytest
import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from ftc_arm_ros import topics
from ftc_arm_ros.cli import main
from ftc_arm_ros.faultcli import FaultCallError, fault_command
from ftc_arm_ros.graph import executable, ros_args
from ftc_arm_ros.nodes.common import LATCHED_QOS, make_executor

from .conftest import PAPER_YAML, stop_processes

DEADLINE_S = 20.0
"""How long a condition may take to come true: generous, so a loaded machine does not fail a test."""


@contextmanager
def running_injector(namespace: str = "/") -> Iterator[list[list[float]]]:
    """A fault_injector process in ``namespace``, and a stand-in plant that collects the alphas it announces.

    The plant subscribes to the injector's absolute topic (``<ns>/fault_injector/...``): the
    inject service refuses to act without a subscriber there.
    """
    argv = [executable("fault_injector"), *ros_args(PAPER_YAML, [])]
    if namespace != "/":
        argv += ["-r", f"__ns:={namespace}"]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        context = rclpy.Context()
        rclpy.init(args=[], context=context)
        try:
            plant = Node("stand_in_plant", context=context)
            alphas: list[list[float]] = []
            plant.create_subscription(Float64MultiArray, topics.qualify(topics.ACTUATOR_EFFECTIVENESS, namespace),
                                      lambda m: alphas.append(list(m.data)), LATCHED_QOS)  # type: ignore[attr-defined]
            executor = make_executor(context)
            executor.add_node(plant)
            stop = threading.Event()

            def spin() -> None:
                while not stop.is_set():
                    executor.spin_once(timeout_sec=0.05)

            thread = threading.Thread(target=spin)
            thread.start()
            try:
                yield alphas
            finally:
                stop.set()
                thread.join()
                executor.shutdown()
                plant.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
    finally:
        stop_processes({"fault_injector": proc}, grace_s=10.0)


@pytest.fixture
def injector() -> Iterator[list[list[float]]]:
    """An injector at the root namespace."""
    with running_injector() as alphas:
        yield alphas


@pytest.fixture
def injector_arm1() -> Iterator[list[list[float]]]:
    """An injector started with ``-r __ns:=/arm1``."""
    with running_injector("/arm1") as alphas:
        yield alphas


def wait_until(condition: Callable[[], bool], what: Callable[[], str]) -> None:
    deadline = time.monotonic() + DEADLINE_S
    while not condition():
        assert time.monotonic() < deadline, what()
        time.sleep(0.05)


def inject_when_heard(alpha: list[float], namespace: str = "/") -> str:
    """``inject``, retried while the injector has not yet matched the stand-in plant's subscription."""
    deadline = time.monotonic() + DEADLINE_S
    while True:
        try:
            return fault_command("inject", alpha, timeout=15.0, namespace=namespace)
        except FaultCallError as exc:
            if "no subscriber" not in str(exc) or time.monotonic() > deadline:
                raise
        time.sleep(0.2)


def test_fault_inject_clear_and_status_act_on_the_running_injector(injector: list[list[float]]) -> None:
    status = fault_command("status", None, timeout=15.0)
    assert "alpha_fault = [0.5, 0.7], fault_time = 4 s" in status
    assert "schedule: fault alpha = [0.5, 0.7] at t = 4 s" in status
    assert "none announced since start" in status
    assert "[0.4, 0.9] from the next step" in inject_when_heard([0.4, 0.9])
    wait_until(lambda: injector[-1:] == [[0.4, 0.9]], lambda: f"the stand-in plant got {injector}")
    assert "true alpha (last announced): [0.4, 0.9]" in fault_command("status", None, timeout=15.0)
    assert "restored from [0.4, 0.9] to [1.0, 1.0]" in fault_command("clear", None, timeout=15.0)


def test_fault_command_reaches_the_injector_in_its_namespace(injector_arm1: list[list[float]]) -> None:
    report = inject_when_heard([0.4, 0.9], namespace="/arm1")
    assert "alpha_fault set to [0.4, 0.9]" in report
    assert "[0.4, 0.9] from the next step" in report
    wait_until(lambda: injector_arm1[-1:] == [[0.4, 0.9]],
               lambda: f"the stand-in plant on /arm1/{topics.ACTUATOR_EFFECTIVENESS} got {injector_arm1}")
    status = fault_command("status", None, timeout=15.0, namespace="/arm1")
    assert "alpha_fault = [0.4, 0.9], fault_time = 4 s" in status
    # The latched schedule now holds two samples ([0.5, 0.7] from start-up, then [0.4, 0.9]): the newest counts.
    assert "schedule: fault alpha = [0.4, 0.9] at t = 4 s" in status
    assert "true alpha (last announced): [0.4, 0.9]" in status


def test_the_root_namespace_does_not_reach_an_injector_in_arm1(injector_arm1: list[list[float]]) -> None:
    assert "alpha_fault = [0.5, 0.7]" in fault_command("status", None, timeout=15.0, namespace="/arm1")
    with pytest.raises(FaultCallError) as trigger:
        fault_command("clear", None, timeout=2.0)
    message = str(trigger.value)
    assert "service /fault_injector/clear not available" in message
    assert "namespace /" in message and "--namespace" in message and "ROS_DOMAIN_ID" in message
    with pytest.raises(FaultCallError, match="service /fault_injector/get_parameters not available"):
        fault_command("status", None, timeout=2.0)


def test_a_refused_alpha_gives_the_injectors_reason_and_changes_nothing(injector_arm1: list[list[float]]) -> None:
    assert "alpha_fault = [0.5, 0.7]" in fault_command("status", None, timeout=15.0, namespace="/arm1")
    with pytest.raises(FaultCallError, match=r"alpha_fault refused: fault_injector\.alpha_fault: .*out of range"):
        fault_command("inject", [1.5, 0.5], timeout=15.0, namespace="/arm1")
    status = fault_command("status", None, timeout=15.0, namespace="/arm1")
    assert "alpha_fault = [0.5, 0.7], fault_time = 4 s" in status
    assert "schedule: fault alpha = [0.5, 0.7] at t = 4 s" in status
    assert "none announced since start" in status


def test_a_namespace_ros_refuses_is_a_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fault", "status", "--namespace", "bad//ns"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.splitlines() == ["ftc_arm fault: error: namespace 'bad//ns': empty token (a '//' in it)"]
