"""Two graphs on two ROS domains on this host at the same time do not hear each other.

Both run as ``ftc_arm run --composed`` processes concurrently, with different controllers;
each bag must reproduce its own controller on the core, which cross-talk (a command or state
of the other graph) would break at once.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from ftc_arm_ros.analysis.bag import read_bag
from ftc_arm_ros.core.config import load_scenario
from ftc_arm_ros.core.simulation import simulate

from .conftest import PAPER_YAML, params, spare_domain

pytestmark = pytest.mark.graph


def test_two_graphs_on_two_domains_run_side_by_side(tmp_path: Path) -> None:
    doc = yaml.safe_load(PAPER_YAML.read_text())
    params(doc, "trajectory_generator")["duration"] = 4.5
    config = tmp_path / "short.yaml"
    config.write_text(yaml.safe_dump(doc))
    runs = {"ftc": spare_domain(10), "ctc": spare_domain(11)}  # two more of this session's reserved domains
    procs = {
        name: subprocess.Popen(
            [sys.executable, "-m", "ftc_arm_ros.cli", "run", "--composed", "--config", str(config),
             "--controller", name, "--out", str(tmp_path / name), "--domain-id", str(domain)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for name, domain in runs.items()
    }
    outputs = {}
    for name, p in procs.items():
        outputs[name], _ = p.communicate(timeout=180)
        assert p.returncode == 0, f"{name} run failed:\n{outputs[name][-3000:]}"
        assert "discovery limited to localhost" in outputs[name]
    scenario = load_scenario(config)
    for name in runs:
        data = read_bag(tmp_path / name / "bag")
        sim = simulate(scenario, name).trace
        js = data.joint_states
        rows = [int(np.flatnonzero(js.t_ns == t)[0]) for t in data.reference.t_ns]
        assert data.reference.t_ns.size == sim.t.size
        assert np.max(np.abs(js.q[rows] - sim.q)) < 1e-9, name
        # one command per step and the zero command at the end: none of the other graph's
        assert data.counts["/effort_controller/commands"] == sim.t.size + 1
