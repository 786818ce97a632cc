"""The whole graph, composed and as separate processes, against the pure core."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np
import pytest

from ftc_arm_ros.analysis.bag import read_bag
from ftc_arm_ros.analysis.report import bag_report
from ftc_arm_ros.bringup import NODE_EXECUTABLES
from ftc_arm_ros.core.arm import ArmModel
from ftc_arm_ros.core.params import CONTROLLER_NAMES
from ftc_arm_ros.core.simulation import detect_trace, detection_report, result_report, simulate
from ftc_arm_ros.graph import Progress, isolated_env, run_composed, run_processes

from .conftest import PAPER_YAML, scenario_with

pytestmark = pytest.mark.graph

SHORT = 4.5  # long enough to cross the fault at 4 s


def _overrides(controller: str) -> list[str]:
    return [f"ftc_controller:controller:={controller}", f"trajectory_generator:duration:={SHORT}"]


def _assert_bag_matches_core(bag: Path, controller: str) -> None:
    sc = scenario_with(trajectory_generator__duration=SHORT)
    sim = simulate(sc, controller)
    data = read_bag(bag)
    ref = data.reference
    assert ref.t_ns.size == sim.trace.t.size
    np.testing.assert_allclose(ref.t, sim.trace.t, rtol=0, atol=1e-12)
    js = data.joint_states
    rows = [int(np.flatnonzero(js.t_ns == t)[0]) for t in ref.t_ns]
    assert np.max(np.abs(js.q[rows] - sim.trace.q)) < 1e-9
    # u to 1e-6 relative: the node's t comes from stamps (sec + nanosec 1e-9), the core's is k dt,
    # and MRAC-PID's integrators amplify that last-bit difference to about 1e-7 of u
    np.testing.assert_allclose(ref.u, sim.trace.u, rtol=1e-6, atol=1e-9)
    ours, core = bag_report(data, controller, sc.fault.fault_time), result_report(sim, sc.fault.fault_time)
    for key in ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q"):
        assert ours[key] == pytest.approx(core[key], rel=1e-9)
    np.testing.assert_allclose(data.alpha_hat.values, sim.trace.alpha_hat, rtol=1e-6, atol=1e-9)  # as u
    # fault_detector's own declarations, the same rule replayed on the bag, and the core's
    truth = detect_trace(sim.trace, ArmModel(sc.detector.arm), sc.detector.params, sc.plant.dt)
    assert truth[0] is not None and truth[1] is not None  # the paper fault, on both actuators
    assert data.detections is not None
    assert data.detections == pytest.approx(truth, abs=1e-9)
    replayed = bag_report(dataclasses.replace(data, detections=None), controller, sc.fault.fault_time)
    assert replayed["detection_delay_s"] == pytest.approx(ours["detection_delay_s"], abs=1e-9)
    assert ours["detection_delay_s"] == pytest.approx(detection_report(sim, sc)["detection_delay_s"], abs=1e-9)
    assert ours["false_alarm"] is False


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_composed_run_reproduces_the_core(tmp_path: Path, controller: str) -> None:
    progress = Progress(duration=SHORT, out=None, collect_states=True)
    run_composed(PAPER_YAML, _overrides(controller), progress, tmp_path / "bag")
    _assert_bag_matches_core(tmp_path / "bag", controller)
    # the watcher's own view of /joint_states agrees too
    states = np.array(progress.states)
    sim = simulate(scenario_with(trajectory_generator__duration=SHORT), controller).trace
    n = sim.t.size
    assert np.max(np.abs(states[:n, 1:3] - sim.q)) < 1e-9


def test_a_composed_run_without_a_recorder_steps_to_the_end_against_the_core() -> None:
    # the controller's wait_for_readers is overridden to [] here, which rclpy would read as a byte array
    progress = Progress(duration=SHORT, out=None, collect_states=True)
    run_composed(PAPER_YAML, _overrides("ftc"), progress, None)
    sim = simulate(scenario_with(trajectory_generator__duration=SHORT), "ftc").trace
    states = np.array(progress.states)
    assert progress.finished and states.shape[0] >= sim.t.size
    assert np.max(np.abs(states[:sim.t.size, 1:3] - sim.q)) < 1e-9


def test_two_composed_runs_give_identical_bag_contents(tmp_path: Path) -> None:
    for name in ("a", "b"):
        run_composed(PAPER_YAML, _overrides("ftc"), Progress(duration=SHORT, out=None), tmp_path / name)
    a, b = read_bag(tmp_path / "a"), read_bag(tmp_path / "b")
    np.testing.assert_array_equal(a.joint_states.q, b.joint_states.q)
    np.testing.assert_array_equal(a.reference.u, b.reference.u)
    np.testing.assert_array_equal(a.alpha_hat.values, b.alpha_hat.values)


def test_separate_processes_reproduce_the_core(tmp_path: Path) -> None:
    env = isolated_env(int(os.environ["ROS_DOMAIN_ID"]))
    stats = run_processes(PAPER_YAML, _overrides("ftc"), Progress(duration=SHORT, out=None),
                          tmp_path / "bag", tmp_path / "logs", env)
    assert stats.codes == dict.fromkeys(NODE_EXECUTABLES, 0)
    assert "fault_detector" in NODE_EXECUTABLES
    _assert_bag_matches_core(tmp_path / "bag", "ftc")
