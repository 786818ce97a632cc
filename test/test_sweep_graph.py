"""One run of a sweep, emitted as a parameter file and replayed through the graph, equals its row."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest

from ftc_arm_ros.analysis.bag import read_bag
from ftc_arm_ros.analysis.report import bag_report
from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.graph import Progress, isolated_env, run_processes
from ftc_arm_ros.sweep import emit_config, load_campaign, run_sweep

from .test_sweep import short_base, write_campaign

pytestmark = pytest.mark.graph

METRICS = ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q")


def test_an_emitted_run_through_the_graph_equals_its_row(tmp_path: Path) -> None:
    short_base(tmp_path, duration=3.0, fault_time=1.0)
    campaign = write_campaign(tmp_path, {
        "base": "base.yaml",
        "controllers": ["ftc", "pid_fc"],
        "grid": {"fault_injector.profile": ["ramp"], "fault_injector.alpha_fault": [[0.6, 0.8]]},
        "random": {"samples": 1, "seed": 7,
                   "arm_plant.link_masses": {"uniform": [[0.9, 0.72], [1.1, 0.88]]},   # model error
                   "arm_plant.position_noise_std": {"uniform": [[1e-4, 1e-4], [2e-4, 2e-4]]},
                   "arm_plant.noise_seed": {"integers": [0, 1000]}}})
    run_sweep(load_campaign(campaign), tmp_path / "out", progress=None, plots=False)
    with (tmp_path / "out" / "results.csv").open(newline="") as f:
        rows = {r["run_id"]: r for r in csv.DictReader(f)}
    row = next(r for r in rows.values() if r["controller"] == "pid_fc")  # not the default law: the file says it
    config = tmp_path / "replay.yaml"
    config.write_text(emit_config(tmp_path / "out", row["run_id"]))
    scenario = load_scenario(config)
    assert scenario.controller.controller == "pid_fc" and scenario.fault.profile == "ramp"
    env = isolated_env(int(os.environ["ROS_DOMAIN_ID"]))
    run_processes(config, [], Progress(duration=scenario.duration, out=None), tmp_path / "bag", tmp_path / "logs",
                  env, controller=scenario.controller.controller)
    report = bag_report(read_bag(tmp_path / "bag"), "pid_fc", scenario.fault.fault_time)
    for key in METRICS:
        assert report[key] == pytest.approx(float(row[key]), rel=1e-9), key
