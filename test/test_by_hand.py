"""The graph as a user brings it up by hand, and two arms on one domain: every bag complete.

By hand means the README's recipe: one process per executable with nothing but the
parameter file and sim time, started in any order. The start gates named in
config/paper.yaml must hold the first step until the recorder reads everything, so the bag
holds step 0 onwards whatever the order.
"""

from __future__ import annotations

import os
import random
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml

from ftc_arm_ros import topics
from ftc_arm_ros.analysis.bag import read_bag
from ftc_arm_ros.analysis.report import bag_report
from ftc_arm_ros.bringup import NODE_EXECUTABLES
from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.core.simulation import result_report, simulate
from ftc_arm_ros.graph import Progress, executable
from ftc_arm_ros.nodes.lifecycle import make_executor

from .conftest import PAPER_YAML, params, stop_processes

pytestmark = pytest.mark.graph

WORST = ("arm_plant", "ftc_controller", "trajectory_generator", "fault_injector", "fault_detector", "bag_recorder")
"""The plant first and the recorder last: the order that lost steps before the gates."""
ORDERS = [WORST, *(tuple(random.Random(seed).sample(NODE_EXECUTABLES, len(NODE_EXECUTABLES))) for seed in (1, 2))]
assert all(sorted(order) == sorted(NODE_EXECUTABLES) for order in ORDERS)


def assert_bag_equals_sim(bag: Path, config: Path, controller: str, namespace: str | None = None) -> None:
    """Every step of the scenario in the bag, each equal to the offline core's."""
    scenario = load_scenario(config)
    sim = simulate(scenario, controller)
    data = read_bag(bag, namespace=namespace)
    js = data.joint_states
    on_trajectory = js.t_ns <= round(scenario.duration * 1e9)
    expected_ns = np.round(sim.trace.t * 1e9).astype(np.int64)
    # step 0 onwards, each step once (the plant's extra step under the final zero command is past the end)
    np.testing.assert_array_equal(js.t_ns[on_trajectory], expected_ns)
    assert np.max(np.abs(js.q[on_trajectory] - sim.trace.q)) < 1e-9
    assert data.reference.t_ns.size == sim.trace.t.size
    ours, core = bag_report(data, controller, scenario.fault.fault_time), result_report(sim, scenario.fault.fault_time)
    for key in ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q"):
        assert ours[key] == pytest.approx(core[key], rel=1e-9), key


def _wait_for_end(procs: dict[str, subprocess.Popen[bytes]], logs: Path, timeout: float = 240.0) -> None:
    """Until the trajectory ended and the recorder has written every answered step, as ``ftc_arm run``
    waits (its Progress: the controller's latched status, then the recorder's counts); a node that
    dies fails the test."""
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        progress = Progress(duration=load_scenario(PAPER_YAML).duration, out=None)
        node = progress.watcher(context)
        executor = make_executor(context)
        executor.add_node(node)
        deadline = time.monotonic() + timeout
        while not (progress.finished and progress.recorded_every_step()):
            for name, p in procs.items():
                if p.poll() is not None:
                    tail = (logs / f"{name}.log").read_text(errors="replace")[-2000:]
                    pytest.fail(f"{name} exited with {p.returncode}:\n{tail}")
            assert time.monotonic() < deadline, (
                f"the trajectory did not end or the recorder did not write it in time (ended: {progress.finished}, "
                f"answered {progress.answered}, recorded {progress.recorded})")
            executor.spin_once(timeout_sec=0.1)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize("order", ORDERS, ids=["-".join(n.split("_")[-1] for n in o) for o in ORDERS])
def test_a_graph_started_by_hand_in_any_order_records_every_step(tmp_path: Path, order: tuple[str, ...]) -> None:
    procs: dict[str, subprocess.Popen[bytes]] = {}
    try:
        for name in order:
            with (tmp_path / f"{name}.log").open("wb") as log:
                procs[name] = subprocess.Popen(
                    [executable(name), "--ros-args", "--params-file", str(PAPER_YAML), "-p", "use_sim_time:=true"],
                    cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT)
            time.sleep(0.3)
        _wait_for_end(procs, tmp_path)
    finally:
        codes = stop_processes(procs)
    assert codes == dict.fromkeys(order, 0), codes
    assert_bag_equals_sim(tmp_path / "bag", PAPER_YAML, "ftc")


def _short_config(tmp_path: Path, name: str, fault_time: float, alpha: list[float]) -> Path:
    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "trajectory_generator")["duration"] = 3.0
    params(doc, "fault_injector").update(fault_time=fault_time, alpha_fault=alpha)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_two_arms_in_their_namespaces_share_a_domain(tmp_path: Path) -> None:
    """/arm1 and /arm2 at once, different faults: each bag is its own arm's, complete and exact."""
    arms = {"/arm1": _short_config(tmp_path, "arm1", 1.0, [0.5, 0.7]),
            "/arm2": _short_config(tmp_path, "arm2", 2.0, [0.3, 0.9])}
    runs = {}
    try:
        for ns, config in arms.items():
            out = tmp_path / ns.strip("/")
            log = (tmp_path / f"{ns.strip('/')}.log").open("wb")
            runs[ns] = (subprocess.Popen(
                [executable("ftc_arm"), "run", "--config", str(config), "--namespace", ns, "--out", str(out)],
                stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ)), out, log)
        for ns, (proc, _, _) in runs.items():
            code = proc.wait(timeout=300)
            assert code == 0, (tmp_path / f"{ns.strip('/')}.log").read_text(errors="replace")[-3000:]
    finally:
        stop_processes({ns: proc for ns, (proc, _, _) in runs.items()})
        for _, _, log in runs.values():
            log.close()
    for ns, (_, out, _) in runs.items():
        data = read_bag(out / "bag")  # finds the one arm this bag holds
        assert {t for t in data.counts if t != "/rosout"} <= {
            topics.qualify(name, ns) for name in topics.RECORDED if name != topics.CLOCK} | {topics.clock_topic(ns)}
        assert_bag_equals_sim(out / "bag", arms[ns], "ftc", namespace=ns)
        fault = load_scenario(arms[ns]).fault  # its own fault schedule, not the other arm's
        assert data.schedule.values[-1].tolist() == [fault.fault_time, *fault.alpha_fault], ns

