"""``ftc_arm fault``: service and parameter calls on a running fault injector (a real process)."""

from __future__ import annotations

import subprocess
import threading
import time
from collections.abc import Iterator

import pytest
import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from ftc_arm_ros import topics
from ftc_arm_ros.faultcli import FaultCallError, fault_command
from ftc_arm_ros.graph import executable, ros_args
from ftc_arm_ros.nodes.common import LATCHED_QOS, make_executor

from .conftest import PAPER_YAML


@pytest.fixture
def injector() -> Iterator[list[list[float]]]:
    """A fault_injector process, and a stand-in plant that collects the alphas it announces."""
    proc = subprocess.Popen([executable("fault_injector"), *ros_args(PAPER_YAML, [])],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    context = rclpy.Context()
    rclpy.init(context=context)
    plant = Node("stand_in_plant", context=context)
    alphas: list[list[float]] = []
    plant.create_subscription(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS,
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
        plant.destroy_node()
        rclpy.try_shutdown(context=context)
        proc.terminate()
        proc.wait(timeout=10)


def test_fault_inject_clear_and_status_act_on_the_running_injector(injector: list[list[float]]) -> None:
    status = fault_command("status", None, timeout=15.0)
    assert "alpha_fault = [0.5, 0.7], fault_time = 4 s" in status
    assert "schedule: fault alpha = [0.5, 0.7] at t = 4 s" in status
    assert "none announced since start" in status
    assert "[0.4, 0.9] from the next step" in fault_command("inject", [0.4, 0.9])
    deadline = time.monotonic() + 5
    while injector[-1:] != [[0.4, 0.9]]:
        assert time.monotonic() < deadline, f"the stand-in plant got {injector}"
        time.sleep(0.05)
    assert "true alpha (last announced): [0.4, 0.9]" in fault_command("status", None)
    assert "restored from [0.4, 0.9] to [1.0, 1.0]" in fault_command("clear", None)
    with pytest.raises(FaultCallError, match="alpha_fault refused"):
        fault_command("inject", [1.5, 0.5])
