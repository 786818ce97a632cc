"""Crash and restart: SIGKILL of single nodes mid-run, what the others do, and what is reported.

The nodes run as their console scripts (as ``ros2 run`` would) on this test run's domain with
localhost discovery; every process started here is killed and reaped at the end.
"""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import rclpy
import yaml
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from ftc_arm_ros import topics
from ftc_arm_ros.analysis.analyse import analyse_bag
from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.core.simulation import result_report, simulate
from ftc_arm_ros.core.stamps import from_stamp
from ftc_arm_ros.graph import GraphError, Progress, executable, isolated_env, ros_args, run_processes
from ftc_arm_ros.nodes.lifecycle import make_executor
from ftc_arm_ros.nodes.qos import STEP_READER_QOS

from .conftest import PAPER_YAML, params, signal_at, spare_domain

pytestmark = pytest.mark.crash


def _crash_env(offset: int) -> dict[str, str]:
    """A domain of its own: a SIGKILLed participant stays matched until its DDS lease (20 s)
    runs out, which would stall other tests' acknowledged writes on the same domain."""
    return isolated_env(spare_domain(1 + offset))


def _config(tmp_path: Path, duration: float) -> Path:
    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "trajectory_generator")["duration"] = duration
    path = tmp_path / f"scenario-{duration:g}.yaml"  # a unique path: it identifies this test's processes
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize("victim", ["ftc_controller", "bag_recorder"])
def test_run_reports_a_node_killed_mid_run_with_its_status_and_log(tmp_path: Path, victim: str) -> None:
    config = _config(tmp_path, 30.0)
    progress = Progress(duration=30.0, out=None)

    thread, _ = signal_at(lambda: progress.sim_time, 7.0, victim, config, signal.SIGKILL, 60)  # well past the fault
    with pytest.raises(GraphError) as exc:
        run_processes(config, [], progress, tmp_path / "bag", tmp_path / "logs", _crash_env(0), timeout_s=60)
    thread.join()
    text = str(exc.value)
    assert f"{victim} exited early with status -9" in text and "last log lines" in text
    # stopped cleanly by the bring-up, or killed and recovered: what the recorder had is analysable
    result = analyse_bag(tmp_path / "bag", "ftc", 4.0)
    assert (result.recovery is not None) == (victim == "bag_recorder")
    assert 4.5 <= result.run.t[-1] < 30.0  # a flush (0.5 s wall) behind the kill at most


@pytest.fixture
def graph(tmp_path: Path) -> Iterator[tuple[Path, dict[str, subprocess.Popen[bytes]], dict[str, str]]]:
    config = _config(tmp_path, 1000.0)
    env = _crash_env(1)
    procs: dict[str, subprocess.Popen[bytes]] = {}
    yield config, procs, env
    for p in procs.values():
        if p.poll() is None:
            p.kill()
        p.wait()


NO_RECORDER = {"ftc_controller": ["wait_for_readers:=[]"],
               "arm_plant": ["wait_for_readers:=[ftc_controller]", "wait_for_clock_readers:=[fault_injector]",
                             "wait_for_fault_injector:=1"]}
"""The start gates of a graph without a recorder (the parameter file names one)."""


def _start(procs: dict[str, subprocess.Popen[bytes]], name: str, config: Path, env: dict[str, str],
           tmp_path: Path, extra: list[str] | None = None) -> None:
    log = (tmp_path / f"{name}-{len(procs)}.log").open("wb")
    procs[f"{name}#{len(procs)}"] = subprocess.Popen(
        [executable(name), *ros_args(config, extra or [])], env=env, stdout=log, stderr=subprocess.STDOUT)


def test_killed_nodes_leave_the_rest_running_and_a_restart_resumes(
        graph: tuple[Path, dict[str, subprocess.Popen[bytes]], dict[str, str]], tmp_path: Path) -> None:
    config, procs, env = graph
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    watcher = Node("crash_watcher", context=context)
    seen = {"t": -1.0}

    def on_clock(msg: Clock) -> None:
        seen["t"] = from_stamp(msg.clock)

    watcher.create_subscription(Clock, topics.CLOCK, on_clock, STEP_READER_QOS)
    ex = make_executor(context)
    ex.add_node(watcher)

    # a hang guard, not a speed: on a loaded host a restarted controller was first seen by the plant
    # 22 s after the kill (start-up, discovery), and the 30 s this was once missed it by 40 ms
    def wait_for(cond: object, what: str, timeout: float = 120.0) -> None:
        deadline = time.monotonic() + timeout
        while not cond():  # type: ignore[operator]
            assert time.monotonic() < deadline, f"timed out: {what}"
            ex.spin_once(timeout_sec=0.05)

    try:
        for name in ("fault_injector", "trajectory_generator"):
            _start(procs, name, config, env, tmp_path)
        _start(procs, "ftc_controller", config, env, tmp_path, NO_RECORDER["ftc_controller"])
        wait_for(lambda: {"fault_injector", "trajectory_generator", "ftc_controller"} <= set(watcher.get_node_names()),
                 "discovery")
        _start(procs, "arm_plant", config, env, tmp_path, NO_RECORDER["arm_plant"])
        wait_for(lambda: seen["t"] > 0.5, "the run to start")
        controller = next(p for n, p in procs.items() if n.startswith("ftc_controller"))
        controller.send_signal(signal.SIGKILL)
        controller.wait()
        wait_for(lambda: "ftc_controller" not in watcher.get_node_names(), "the controller to vanish")
        stopped_at = seen["t"]
        deadline = time.monotonic() + 1.0  # lockstep: no controller, no sim time
        wait_for(lambda: time.monotonic() > deadline, "a quiet second")
        assert seen["t"] - stopped_at < 0.05
        alive = {n: p.poll() for n, p in procs.items() if not n.startswith("ftc_controller")}
        assert all(code is None for code in alive.values()), f"others died with the controller: {alive}"
        _start(procs, "ftc_controller", config, env, tmp_path, NO_RECORDER["ftc_controller"])  # restarted
        wait_for(lambda: seen["t"] > stopped_at + 1.0, "the run to resume")
        for name in ("trajectory_generator", "fault_injector"):  # these may die without stopping the run
            victim = next(p for n, p in procs.items() if n.startswith(name))
            victim.send_signal(signal.SIGKILL)
            victim.wait()
        t = seen["t"]
        wait_for(lambda: seen["t"] > t + 1.0, "the run to go on without them")
        plant_log = next(tmp_path.glob("arm_plant-*.log")).read_text()
        assert "the controller is silent or gone" in plant_log and "a controller is back" in plant_log
    finally:
        watcher.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("victim", ["arm_plant", "ftc_controller", "fault_injector", "trajectory_generator"])
def test_a_respawned_node_resumes_the_run_exactly(tmp_path: Path, victim: str) -> None:
    """SIGKILL mid-run, after the fault and while alpha_hat is still moving; ``--respawn`` restarts the
    node from its checkpoint. The bag must give the offline core's run of the same scenario."""
    config = _config(tmp_path, 6.0)
    progress = Progress(duration=6.0, out=None)
    thread, killed = signal_at(lambda: progress.sim_time, 4.3, victim, config, signal.SIGKILL, 90)
    stats = run_processes(config, [], progress, tmp_path / "bag", tmp_path / "logs", _crash_env(2 + len(victim) % 7),
                          timeout_s=90, checkpoint_dir=tmp_path / "checkpoints", respawn=1)
    thread.join()
    assert killed and stats.respawns == {victim: 1}
    log = (tmp_path / "logs" / f"{victim}.log").read_text()
    assert "respawned (1 of 1)" in log
    if victim != "trajectory_generator":  # the generator has no run state to resume
        assert "resuming the crashed run" in log
    result = analyse_bag(tmp_path / "bag", "ftc", 4.0)
    assert result.recovery is None
    core = simulate(load_scenario(config), "ftc")
    ours, truth = result.report, result_report(core, 4.0)
    for key in truth.keys() - {"controller", "exec_time_s"}:
        assert ours[key] == pytest.approx(truth[key], rel=1e-9, abs=1e-12), key
