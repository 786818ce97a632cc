"""config/faults/*.yaml: one per profile, written by tools/fault_configs.py, each runnable as is."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from ftc_arm_ros.cli import main
from ftc_arm_ros.core.config import default_config_path, load_scenario
from ftc_arm_ros.core.faults import PROFILES

# Loaded by path: tools/ is not a package, and mypy checks tools/fault_configs.py as its own module.
_spec = importlib.util.spec_from_file_location(
    "ftc_arm_tools_fault_configs", Path(__file__).resolve().parents[1] / "tools" / "fault_configs.py")
assert _spec is not None and _spec.loader is not None
fault_configs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fault_configs)

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("profile", PROFILES)
def test_each_profile_file_is_what_the_tool_writes_and_names_its_profile(profile: str) -> None:
    path = default_config_path(f"faults/{profile}.yaml")
    assert path.read_text() == fault_configs.render(profile), f"run: python -m tools.fault_configs ({path})"
    scenario = load_scenario(path)
    assert scenario.fault.profile == profile and scenario.fault.fault_time == 4.0
    paper = load_scenario(default_config_path())
    assert scenario.plant == paper.plant and scenario.controller == paper.controller  # only the fault differs


def test_a_profile_file_runs_through_ftc_arm_sim_as_is(capsys: pytest.CaptureFixture[str]) -> None:
    path = default_config_path("faults/ramp.yaml")
    assert main(["sim", "--config", str(path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["controller"] == "ftc" and report["rmse_q"] < 0.01
