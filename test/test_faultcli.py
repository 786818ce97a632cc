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
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import Float64MultiArray

from ftc_arm_ros import faultcli, topics
from ftc_arm_ros.cli import main
from ftc_arm_ros.faultcli import FaultCallError, fault_command
from ftc_arm_ros.graph import executable, ros_args
from ftc_arm_ros.nodes.lifecycle import make_executor
from ftc_arm_ros.nodes.qos import LATCHED_QOS

from .conftest import PAPER_YAML, stop_processes

pytestmark = pytest.mark.graph

DEADLINE_S = 20.0
"""How long a condition may take to come true: generous, so a loaded machine does not fail a test."""
ANSWER_S = 60.0
"""How long a fault call may wait for the injector's answer: a bound for a hang, not a speed
claim (the call returns once answered; 15 s was once too short on a loaded machine)."""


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
            return fault_command("inject", {"alpha_fault": alpha}, timeout=ANSWER_S, namespace=namespace)
        except FaultCallError as exc:
            if "no subscriber" not in str(exc) or time.monotonic() > deadline:
                raise
        time.sleep(0.2)


def test_fault_inject_clear_and_status_act_on_the_running_injector(injector: list[list[float]]) -> None:
    status = fault_command("status", None, timeout=ANSWER_S)
    assert "alpha_fault = [0.5, 0.7], fault_time = 4 s" in status
    assert "schedule: fault alpha = [0.5, 0.7] at t = 4 s" in status
    assert "none announced since start" in status
    assert "fault alpha = [0.4, 0.9] at t = 0 s from the next step" in inject_when_heard([0.4, 0.9])
    wait_until(lambda: injector[-1:] == [[0.4, 0.9]], lambda: f"the stand-in plant got {injector}")
    assert "true alpha (last announced): [0.4, 0.9]" in fault_command("status", None, timeout=ANSWER_S)
    assert "restored from [0.4, 0.9] to [1.0, 1.0]" in fault_command("clear", None, timeout=ANSWER_S)


def test_fault_command_reaches_the_injector_in_its_namespace(injector_arm1: list[list[float]]) -> None:
    report = inject_when_heard([0.4, 0.9], namespace="/arm1")
    assert "set alpha_fault = [0.4, 0.9]" in report
    assert "fault alpha = [0.4, 0.9] at t = 0 s from the next step" in report  # inject: the fault starts now
    wait_until(lambda: injector_arm1[-1:] == [[0.4, 0.9]],
               lambda: f"the stand-in plant on /arm1/{topics.ACTUATOR_EFFECTIVENESS} got {injector_arm1}")
    status = fault_command("status", None, timeout=ANSWER_S, namespace="/arm1")
    assert "alpha_fault = [0.4, 0.9], fault_time = 0 s" in status  # no /clock here: sim time 0
    # The latched schedule now holds several samples (the start-up one first): the newest counts.
    assert "schedule: fault alpha = [0.4, 0.9] at t = 0 s" in status
    assert "true alpha (last announced): [0.4, 0.9]" in status


def test_the_root_namespace_does_not_reach_an_injector_in_arm1(injector_arm1: list[list[float]]) -> None:
    assert "alpha_fault = [0.5, 0.7]" in fault_command("status", None, timeout=ANSWER_S, namespace="/arm1")
    with pytest.raises(FaultCallError) as trigger:
        fault_command("clear", None, timeout=2.0)
    message = str(trigger.value)
    assert "service /fault_injector/clear not available" in message
    assert "namespace /" in message and "--namespace" in message and "ROS_DOMAIN_ID" in message
    with pytest.raises(FaultCallError, match="service /fault_injector/get_parameters not available"):
        fault_command("status", None, timeout=2.0)


def test_a_refused_alpha_gives_the_schemas_reason_and_changes_nothing(injector_arm1: list[list[float]]) -> None:
    assert "alpha_fault = [0.5, 0.7]" in fault_command("status", None, timeout=ANSWER_S, namespace="/arm1")
    with pytest.raises(FaultCallError, match=r"alpha_fault refused: fault_injector\.alpha_fault: .*out of range"):
        fault_command("inject", {"alpha_fault": [1.5, 0.5]}, timeout=ANSWER_S, namespace="/arm1")
    status = fault_command("status", None, timeout=ANSWER_S, namespace="/arm1")
    assert "alpha_fault = [0.5, 0.7], fault_time = 4 s" in status
    assert "schedule: fault alpha = [0.5, 0.7] at t = 4 s" in status
    assert "none announced since start" in status


def test_a_namespace_ros_refuses_is_a_one_line_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fault", "status", "--namespace", "bad//ns"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.splitlines() == ["ftc_arm fault: error: namespace 'bad//ns': empty token (a '//' in it)"]


@pytest.fixture
def no_ros(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if the fault CLI starts a ROS session (its node) at all."""
    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a ROS node was created before the request was checked")
    monkeypatch.setattr(faultcli, "_Session", refuse)
    monkeypatch.setattr(faultcli, "Node", refuse)


@pytest.mark.parametrize(("alpha", "named"), [
    (["1.5", "0.5"], "got [1.5, 0.5]"), (["nan", "0.5"], "got [nan, 0.5]"), (["0.5", "0"], "got [0.5, 0.0]"),
])
def test_a_bad_alpha_is_refused_before_any_ros_node(no_ros: None, capsys: pytest.CaptureFixture[str],
                                                     alpha: list[str], named: str) -> None:
    assert main(["fault", "inject", "--alpha", *alpha]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    [line] = captured.err.splitlines()
    assert line.startswith("ftc_arm fault: error: alpha_fault refused: fault_injector.alpha_fault: ")
    assert named in line and "expected a list of 2 numbers each > 0 and <= 1" in line


@pytest.mark.parametrize("timeout", ["-1", "nan", "0", "inf"])
def test_a_timeout_that_is_not_a_finite_positive_number_is_refused(no_ros: None, capsys: pytest.CaptureFixture[str],
                                                                    timeout: str) -> None:
    assert main(["fault", "status", "--timeout", timeout]) == 2
    [line] = capsys.readouterr().err.splitlines()
    assert line.startswith(f"ftc_arm fault: error: --timeout {float(timeout)!r}: not a finite number of seconds > 0")
    with pytest.raises(FaultCallError, match="--timeout"):
        fault_command("inject", None, timeout=float(timeout))


def test_status_refuses_alpha_and_changes_nothing(injector: list[list[float]], monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    before = fault_command("status", None, timeout=ANSWER_S)
    assert "alpha_fault = [0.5, 0.7], fault_time = 4 s" in before
    changes: list[str] = []

    def record(name: str) -> Callable[..., object]:
        def changed(*args: object, **kwargs: object) -> object:
            changes.append(name)
            raise AssertionError(f"status called {name}")
        return changed
    # From here on nothing may set a parameter or call a Trigger service (inject, clear).
    monkeypatch.setattr(AsyncParameterClient, "set_parameters", record("set_parameters"))
    monkeypatch.setattr(AsyncParameterClient, "set_parameters_atomically", record("set_parameters_atomically"))
    monkeypatch.setattr(faultcli._Session, "trigger", record("trigger"))
    assert main(["fault", "status", "--alpha", "0.3", "0.3", "--timeout", "15"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "ftc_arm fault: error: --alpha: only with inject (status only reads)"]
    with pytest.raises(FaultCallError, match="--alpha: only with inject"):
        fault_command("status", {"alpha_fault": [0.3, 0.3]}, timeout=ANSWER_S)
    after = fault_command("status", None, timeout=ANSWER_S)
    assert changes == []
    assert "alpha_fault = [0.5, 0.7], fault_time = 4 s" in after
    assert "schedule: fault alpha = [0.5, 0.7] at t = 4 s" in after
    assert "none announced since start" in after


@pytest.mark.parametrize(("argv", "named"), [
    (["--profile", "ramp", "--ramp-duration", "0"], "ramp_duration refused: fault_injector.ramp_duration"),
    (["--profile", "intermittent", "--duty", "1.5"], "duty refused: fault_injector.duty"),
    (["--profile", "intermittent", "--period", "0.5", "--duty", "0.5", "--ramp-duration", "-1"], "ramp_duration"),
    (["--profile", "sequence", "--events", "5", "0.5", "0.7", "4", "0.5", "0.7"], "not after event 0"),
    (["--profile", "sequence", "--events", "5", "0.5"], "[t, alpha1, alpha2"),
    (["--profile", "sequence", "--events", "5", "1.5", "0.7"], "(0, 1]"),
    (["--profile", "stuck", "--stuck-joints", "2", "0"], "stuck_joints refused: fault_injector.stuck_joints"),
    (["--profile", "stuck", "--stuck-joints", "0", "0"], "at least one joint"),
])
def test_a_profile_request_that_makes_no_timeline_is_refused_before_any_ros_node(
        no_ros: None, capsys: pytest.CaptureFixture[str], argv: list[str], named: str) -> None:
    assert main(["fault", "inject", *argv]) == 2
    captured = capsys.readouterr()
    [line] = captured.err.splitlines()
    assert line.startswith("ftc_arm fault: error: ") and named in line, line


def test_profile_options_only_go_with_inject(no_ros: None, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fault", "clear", "--profile", "ramp"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "ftc_arm fault: error: --profile: only with inject (clear restores a healthy arm)"]


def test_inject_with_a_profile_sets_it_atomically_and_starts_it_now(injector: list[list[float]]) -> None:
    deadline = time.monotonic() + DEADLINE_S
    while True:  # retried while the injector has not yet matched the stand-in plant's subscription
        try:
            report = fault_command("inject", {"profile": "ramp", "alpha_fault": [0.6, 0.8], "ramp_duration": 0.5},
                                   timeout=ANSWER_S)
            break
        except FaultCallError as exc:
            if "no subscriber" not in str(exc) or time.monotonic() > deadline:
                raise
        time.sleep(0.2)
    assert "set profile = ramp, alpha_fault = [0.6, 0.8], ramp_duration = 0.5" in report
    assert "ramp to alpha = [0.6, 0.8] over 0.5 s at t = 0 s from the next step" in report
    status = fault_command("status", None, timeout=ANSWER_S)
    assert "profile = ramp" in status and "schedule: ramp to alpha = [0.6, 0.8] over 0.5 s at t = 0 s" in status
    # a combination the injector refuses with its current values (a duty of 1 is a step) changes nothing
    with pytest.raises(FaultCallError, match="duty"):
        fault_command("inject", {"profile": "intermittent", "duty": 1.0}, timeout=ANSWER_S)
    assert "profile = ramp" in fault_command("status", None, timeout=ANSWER_S)
