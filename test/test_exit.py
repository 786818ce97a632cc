"""Every node's console script exits cleanly (status 0) on SIGINT or SIGTERM, with no traceback.

How fast is not asserted (a loaded machine may take longer); HANG_S only tells a hang.

All five are started as ``ros2 run`` would start them, on this test run's domain with
localhost discovery, and each is signalled once the others have discovered it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from rclpy.node import Node

from ftc_arm_ros.bringup import NODE_EXECUTABLES
from ftc_arm_ros.graph import executable, isolated_env, ros_args

pytestmark = pytest.mark.graph

REPO = Path(__file__).resolve().parents[1]
PAPER_YAML = REPO / "config" / "paper.yaml"
HANG_S = 30.0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_every_node_exits_cleanly_on_a_signal(sig: signal.Signals, tmp_path: Path) -> None:
    env = isolated_env(int(os.environ["ROS_DOMAIN_ID"]))
    procs: dict[str, subprocess.Popen[bytes]] = {}
    context = rclpy.Context()
    rclpy.init(context=context)
    probe = Node("exit_probe", context=context)
    try:
        for name in NODE_EXECUTABLES:
            extra = [f"bag_recorder:output:={tmp_path / 'bag'}"] if name == "bag_recorder" else []
            procs[name] = subprocess.Popen(
                [executable(name), *ros_args(PAPER_YAML, extra)], env=env,
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
        deadline = time.monotonic() + 30.0
        while not set(NODE_EXECUTABLES) <= set(probe.get_node_names()):
            dead = {n: p.poll() for n, p in procs.items() if p.poll() is not None}
            assert not dead, f"exited before the signal: {dead}"
            assert time.monotonic() < deadline, f"not discovered: {set(NODE_EXECUTABLES) - set(probe.get_node_names())}"
            time.sleep(0.05)  # graph discovery runs in DDS threads; nothing to spin here
        sent = {}
        for name, p in procs.items():
            p.send_signal(sig)
            sent[name] = time.monotonic()
        for name, p in procs.items():
            remaining = max(0.0, sent[name] + HANG_S - time.monotonic())
            try:
                code = p.wait(timeout=remaining)
            except subprocess.TimeoutExpired:
                pytest.fail(f"{name} still running {HANG_S:g} s after {sig.name}")
            err = p.stderr.read().decode(errors="replace") if p.stderr else ""
            assert code == 0, f"{name} exited with {code} after {sig.name}:\n{err[-2000:]}"
            assert "Traceback" not in err, f"{name} printed a traceback on {sig.name}:\n{err[-2000:]}"
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
            p.wait()
            if p.stderr:
                p.stderr.close()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)


def test_pin_puts_the_lockstep_pair_on_one_cpu_and_the_rest_elsewhere() -> None:
    from ftc_arm_ros.graph import GraphError, pin

    allowed = os.sched_getaffinity(0)
    cpu = max(allowed)
    procs = [subprocess.Popen(["sleep", "30"]) for _ in range(2)]
    try:
        pin(procs[0].pid, "arm_plant", cpu)
        pin(procs[1].pid, "bag_recorder", cpu)
        assert os.sched_getaffinity(procs[0].pid) == {cpu}
        assert os.sched_getaffinity(procs[1].pid) == (allowed - {cpu} or {cpu})
        with pytest.raises(GraphError, match="not available here"):
            pin(procs[0].pid, "arm_plant", 10_000)
    finally:
        for p in procs:
            p.kill()
            p.wait()


_SHUTDOWN_RACE = '''
import sys, threading, time
import rclpy
from rclpy.node import Node
from ftc_arm_ros.nodes.lifecycle import run_node

signalled = threading.Event()

def tear_down_soon():
    # a signal arrives; rclpy's signal thread shuts the context down a moment later
    def thread():
        signalled.set()
        time.sleep(0.2)
        rclpy.shutdown()
    threading.Timer(0.05, thread).start()

def late_start():
    node = Node("late_starter")
    tear_down_soon()
    from std_msgs.msg import String
    while True:  # a start-up step that runs on into the shutdown ("context is invalid")
        node.create_publisher(String, "late", 10)
        time.sleep(0.001)

class Failing(Node):
    def __init__(self):
        super().__init__("failing_callback")
        self.create_timer(0.01, self.tick)
        tear_down_soon()
    def tick(self):
        if signalled.is_set():  # rclpy.ok() is still True here
            raise RuntimeError("Unable to convert call argument '0' to Python object")

def real_bug():
    raise RuntimeError("a real bug, no shutdown anywhere")

sys.exit(run_node({"late": late_start, "callback": Failing, "bug": real_bug}[sys.argv[1]], args=[]))
'''


@pytest.mark.parametrize("case", ["late", "callback"])
def test_a_failure_caused_by_the_shutdown_is_the_end_of_the_run(case: str) -> None:
    """A start-up step or a callback that fails because a signal began the shutdown exits 0, quietly.

    The signal itself cannot be timed into the window; the test tears the context down the way
    rclpy's signal thread does and lets the node run into it.
    """
    done = subprocess.run([sys.executable, "-c", _SHUTDOWN_RACE, case], capture_output=True, text=True,
                          timeout=120, env=isolated_env(int(os.environ["ROS_DOMAIN_ID"])))
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Traceback" not in done.stderr and "error:" not in done.stderr, done.stderr[-2000:]


def test_a_failure_without_a_shutdown_is_still_reported() -> None:
    done = subprocess.run([sys.executable, "-c", _SHUTDOWN_RACE, "bug"], capture_output=True, text=True,
                          timeout=120, env=isolated_env(int(os.environ["ROS_DOMAIN_ID"])))
    assert done.returncode == 1 and "a real bug, no shutdown anywhere" in done.stderr
