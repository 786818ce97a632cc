"""Every node's console script exits cleanly (status 0) on SIGINT or SIGTERM, with no traceback.

How fast is not asserted (a loaded machine may take longer); HANG_S only tells a hang.

All five are started as ``ros2 run`` would start them, on this test run's domain with
localhost discovery, and each is signalled once the others have discovered it.
"""

from __future__ import annotations

import os
import signal
import subprocess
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
