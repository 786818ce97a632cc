"""Every fault profile through the graph (separate processes, lockstep, sensor noise on) against the core."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from ftc_arm_ros.analysis.bag import read_bag
from ftc_arm_ros.analysis.report import bag_report
from ftc_arm_ros.core.config import default_config_path, load_scenario
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.faults import PROFILES
from ftc_arm_ros.core.simulation import result_report, simulate
from ftc_arm_ros.graph import GraphError, Progress, isolated_env, run_processes

from .conftest import params

pytestmark = pytest.mark.graph

DURATION = 4.0
SHIFT = 2.5
"""The shipped files fault at 4 s of 10; here every fault time comes SHIFT s earlier, in a shorter run."""
METRICS = ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q")


def _config(tmp_path: Path, profile: str, controller: str) -> Path:
    doc: dict[str, Any] = yaml.safe_load(default_config_path(f"faults/{profile}.yaml").read_text())
    params(doc, "trajectory_generator")["duration"] = DURATION
    params(doc, "ftc_controller")["controller"] = controller
    plant = params(doc, "arm_plant")
    plant["position_noise_std"] = [2e-4, 1e-4]
    plant["velocity_noise_std"] = [2e-3, 1e-3]
    plant["noise_seed"] = 11
    fault = params(doc, "fault_injector")
    fault["fault_time"] = fault["fault_time"] - SHIFT
    if "events" in fault:
        fault["events"] = [v - SHIFT if i % 3 == 0 else v for i, v in enumerate(fault["events"])]
    path = tmp_path / f"{profile}-{controller}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(("profile", "controller"), [*((p, "ftc") for p in PROFILES), ("ramp", "pid_fc")])
def test_the_bag_of_each_profile_equals_the_core(tmp_path: Path, profile: str, controller: str) -> None:
    config = _config(tmp_path, profile, controller)
    scenario = load_scenario(config)
    env = isolated_env(int(os.environ["ROS_DOMAIN_ID"]))
    try:
        sim = simulate(scenario, controller)
    except SimulationError as exc:  # the law asks for more than the plant takes: the graph stops there too
        assert exc.unsafe and exc.at is not None, exc
        with pytest.raises(GraphError, match=f"stalled: the answer to the state at t = {exc.at:.3f} s was refused"):
            run_processes(config, [], Progress(duration=DURATION, out=None), tmp_path / "bag", tmp_path / "logs", env)
        return
    run_processes(config, [], Progress(duration=DURATION, out=None), tmp_path / "bag", tmp_path / "logs", env)
    data = read_bag(tmp_path / "bag")
    ref = data.reference
    assert ref.t_ns.size == sim.trace.t.size
    # the controller saw the noisy state: joint_states is the measurement, ground truth the arm
    js = data.joint_states
    rows = [int(np.flatnonzero(js.t_ns == t)[0]) for t in ref.t_ns]
    np.testing.assert_allclose(js.q[rows], sim.trace.q_measured, rtol=0, atol=1e-9)
    assert np.max(np.abs(js.q[rows] - sim.trace.q)) > 1e-5  # the noise is there
    ours, core = bag_report(data, controller, scenario.fault.fault_time), result_report(sim, scenario.fault.fault_time)
    for key in METRICS:
        assert ours[key] == pytest.approx(core[key], rel=1e-9), key
    if controller == "ftc":
        np.testing.assert_allclose(np.asarray(ours["alpha_mae"], dtype=float), core["alpha_mae"], rtol=1e-9)
        alpha_hat = data.alpha_hat.values
        np.testing.assert_allclose(alpha_hat[:sim.trace.t.size], sim.trace.alpha_hat, rtol=1e-9, atol=1e-12)
