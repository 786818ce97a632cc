"""fault_detector started by hand last, after the plant has run: it catches up from the writers' history.

The README's recipe says the detector needs no gate, since it reads the steps transient-local.
Started after the plant has run 3 s of sim time, it gets every state so far in one burst, then
every command: it must pair each state with its command from that history and declare what the
core declares for the same scenario (the truth: :func:`detect_trace` on ``simulate()``), seeing
the whole run (coverage 1), on its own status and in the bag.
"""

from __future__ import annotations

import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from ftc_arm_ros import topics
from ftc_arm_ros.analysis.bag import read_bag
from ftc_arm_ros.analysis.report import bag_report
from ftc_arm_ros.core.arm import ArmModel
from ftc_arm_ros.core.simulation import detect_trace, simulate
from ftc_arm_ros.graph import executable
from ftc_arm_ros.nodes.lifecycle import make_executor
from ftc_arm_ros.nodes.qos import CLOCK_QOS, STATUS_QOS

from .conftest import PAPER_YAML, scenario_with, stop_processes

pytestmark = pytest.mark.graph

DURATION = 5.0
"""A shorter run than the paper's 10 s that still crosses its fault at 4 s."""
LATE_S = 3.0
"""Sim time the plant has run before the detector starts: past learning, before the fault."""
ORDERS = [
    ("ftc_controller", "arm_plant", "trajectory_generator", "bag_recorder", "fault_injector"),
    ("arm_plant", "trajectory_generator", "bag_recorder", "ftc_controller", "fault_injector"),
    ("bag_recorder", "fault_injector", "trajectory_generator", "ftc_controller", "arm_plant"),
]
"""The other nodes' start orders: the two of the report, and the README's (the plant last)."""
TIMEOUT_S = 300.0
"""A bound for a hang on a loaded 2-CPU host, not a timing claim."""


def _command(name: str) -> list[str]:
    extra = ["-p", f"duration:={DURATION}"] if name == "trajectory_generator" else []
    return [executable(name), "--ros-args", "--params-file", str(PAPER_YAML), "-p", "use_sim_time:=true", *extra]


class Watcher:
    """The test's own node: the sim clock, the graph's node names and the detector's /diagnostics."""

    def __init__(self, context: rclpy.Context, procs: dict[str, subprocess.Popen[bytes]], logs: Path) -> None:
        self.node = Node("late_detector_watcher", context=context)
        self.procs, self.logs = procs, logs
        self.sim_s = 0.0
        self.samples = -1
        """The detector's ``samples`` (intervals taken) on /diagnostics; -1 before its first report."""
        self.node.create_subscription(Clock, topics.CLOCK, self._on_clock, CLOCK_QOS)
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics, 10)
        self.recorded: dict[str, int] = {}
        """What bag_recorder says it has written, per topic (its latched bag_recorder/status)."""
        self.node.create_subscription(DiagnosticArray, topics.RECORDER_STATUS, self._on_recorded, STATUS_QOS)
        self.executor = make_executor(context)
        self.executor.add_node(self.node)

    def _on_clock(self, msg: Clock) -> None:
        self.sim_s = max(self.sim_s, msg.clock.sec + msg.clock.nanosec * 1e-9)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name == "fault_detector: inputs":
                self.samples = int({kv.key: kv.value for kv in s.values}["samples"])

    def _on_recorded(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            for kv in s.values:
                if kv.value.isdigit():
                    self.recorded[kv.key.strip("/")] = int(kv.value)

    def wait(self, cond: Callable[[], bool], what: Callable[[], str]) -> None:
        """Spin until ``cond()``; a node that exits, or no progress within TIMEOUT_S, fails the test."""
        deadline = time.monotonic() + TIMEOUT_S
        while not cond():
            for name, p in self.procs.items():
                if p.poll() is not None:
                    tail = (self.logs / f"{name}.log").read_text(errors="replace")[-2000:]
                    pytest.fail(f"{name} exited with {p.returncode} while waiting for {what()}:\n{tail}")
            if time.monotonic() > deadline:
                pytest.fail(f"not in {TIMEOUT_S:g} s: {what()}")
            self.executor.spin_once(timeout_sec=0.1)

    def wait_for_node(self, name: str) -> None:
        """Until a node called ``name`` is in the graph."""
        self.wait(lambda: name in self.node.get_node_names(), lambda: f"{name} in the graph")

    def latest_status(self) -> dict[str, dict[str, str]]:
        """The detector's latched status as a new reader gets it: per actuator, its key values."""
        got: list[DiagnosticArray] = []
        sub = self.node.create_subscription(DiagnosticArray, topics.DETECTOR_STATUS, got.append, STATUS_QOS)
        self.wait(lambda: bool(got), lambda: "the detector's latched status")
        self.node.destroy_subscription(sub)
        return {kv_values(s)["actuator"]: kv_values(s) for s in got[-1].status}


def kv_values(status: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


@pytest.mark.parametrize("order", ORDERS, ids=["-".join(n.split("_")[-1] for n in o) for o in ORDERS])
def test_a_detector_started_after_the_plant_has_run_declares_what_the_core_declares(
        tmp_path: Path, order: tuple[str, ...]) -> None:
    scenario = scenario_with(trajectory_generator__duration=DURATION)
    sim = simulate(scenario, "ftc")
    truth = detect_trace(sim.trace, ArmModel(scenario.detector.arm), scenario.detector.params, scenario.plant.dt)
    assert truth[0] is not None and truth[1] is not None and min(truth[0], truth[1]) > LATE_S
    intervals = sim.trace.t.size - 1
    procs: dict[str, subprocess.Popen[bytes]] = {}
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        watcher = Watcher(context, procs, tmp_path)
        for name in order:
            with (tmp_path / f"{name}.log").open("wb") as log:
                procs[name] = subprocess.Popen(_command(name), cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT)
            watcher.wait_for_node(name)  # the next starts once this one is up: the order is the one asked for
        watcher.wait(lambda: watcher.sim_s >= LATE_S, lambda: f"sim time {LATE_S} s (at {watcher.sim_s:.3f} s)")
        with (tmp_path / "fault_detector.log").open("wb") as log:
            procs["fault_detector"] = subprocess.Popen(_command("fault_detector"), cwd=tmp_path, stdout=log,
                                                       stderr=subprocess.STDOUT)
        watcher.wait(lambda: watcher.samples >= intervals,
                     lambda: f"the detector to take {intervals} intervals (it reports {watcher.samples})")
        # the recorder finds the late detector's publisher in its own time (DDS discovery): the
        # detector's latched status reaches the bag once they match, whenever that is
        status = topics.DETECTOR_STATUS.strip("/")
        watcher.wait(lambda: watcher.recorded.get(status, 0) >= 1,
                     lambda: f"the recorder to record the detector's status (it reports {watcher.recorded})")
        declared = watcher.latest_status()
        watcher.node.destroy_node()  # type: ignore[no-untyped-call]
    finally:
        codes = stop_processes(procs)
        rclpy.try_shutdown(context=context)
    assert codes == dict.fromkeys(procs, 0), codes
    tail = (tmp_path / "fault_detector.log").read_text(errors="replace")[-3000:]
    for i, name in enumerate(topics.JOINT_NAMES):
        assert declared[name]["detected_at"] != "", (declared, tail)
        assert float(declared[name]["detected_at"]) == pytest.approx(truth[i], abs=1e-9), (declared, tail)
        assert float(declared[name]["coverage"]) == 1.0, declared
    data = read_bag(tmp_path / "bag")
    assert data.detections == pytest.approx(truth, abs=1e-9)  # the node's own status, recorded
    report = bag_report(data, "ftc", scenario.fault.fault_time)
    assert report["detector_coverage"] == 1.0 and report["false_alarm"] is False
