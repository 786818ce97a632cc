"""Every kind of config error names the key, the value and what is allowed."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

from ftc_arm_ros.core.config import default_config_path, load_scenario, scenario_from_mapping
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.core.params import NODE_PARAMS, validate

from .conftest import PAPER_YAML, paper_document, params

pytestmark = pytest.mark.unit


def _with(node: str, key: str, value: Any) -> dict[str, Any]:
    doc = copy.deepcopy(paper_document())
    params(doc, node)[key] = value
    return doc


def _without(node: str, key: str) -> dict[str, Any]:
    doc = copy.deepcopy(paper_document())
    del params(doc, node)[key]
    return doc


def test_paper_config_loads_the_table_1_arm_and_fault() -> None:
    sc = load_scenario(PAPER_YAML)
    assert (sc.plant.arm.m1, sc.plant.arm.m2, sc.plant.arm.l1, sc.plant.arm.l2) == (1.0, 0.8, 0.5, 0.4)
    assert sc.fault.alpha_fault == (0.5, 0.7) and sc.fault.fault_time == 4.0
    assert sc.duration == 10.0 and sc.steps == 10000 and sc.source == PAPER_YAML
    assert default_config_path() == PAPER_YAML


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        (_without("ftc_controller", "gamma"),
         r"ftc_controller\.gamma: missing; expected a list of 2 numbers each > 0"),
        (_with("ftc_controller", "gamma", [1.0]),
         r"ftc_controller\.gamma: wrong length 1 \(got \[1\.0\]\); expected a list of 2 numbers"),
        (_with("ftc_controller", "gamma", [1.0, "fast"]),
         r"ftc_controller\.gamma: list holds a non-number"),
        (_with("ftc_controller", "ks", [-1.0, 2.0]),
         r"ftc_controller\.ks: an element is out of range \(got \[-1\.0, 2\.0\]\); expected .* each > 0"),
        (_with("fault_injector", "alpha_fault", [0.0, 0.7]),
         r"fault_injector\.alpha_fault: an element is out of range .* each > 0 and <= 1"),
        (_with("fault_injector", "alpha_fault", [0.5, 1.2]), r"each > 0 and <= 1"),
        (_with("arm_plant", "dt", "0.001"), r"arm_plant\.dt: not a number \(got '0\.001'\)"),
        (_with("arm_plant", "dt", float("nan")), r"arm_plant\.dt: not finite"),
        (_with("arm_plant", "gravity", True), r"arm_plant\.gravity: not a number \(got True\)"),
        (_with("ftc_controller", "controller", "pid"),
         r"ftc_controller\.controller: unknown value \(got 'pid'\); expected one of 'ftc', 'ctc'"),
        (_with("arm_plant", "disturbance_seed", 1.5), r"arm_plant\.disturbance_seed: not an integer"),
        (_with("arm_plant", "sync", "fast"), r"expected one of 'lockstep', 'realtime'"),
        (_with("arm_plant", "frobnicate", 1), r"arm_plant\.frobnicate: unknown parameter; arm_plant accepts"),
        (_with("ftc_controller", "alpha_bounds", [0.9, 0.5]), r"alpha_bounds: min must be below max"),
        (_with("ftc_controller", "alpha_initial", [1.0, 0.05]), r"alpha_initial: outside alpha_bounds"),
        (_with("trajectory_generator", "duration", 0.0001), r"duration: shorter than one step"),
        (_with("bag_recorder", "storage", "rosbag1"), r"bag_recorder\.storage: unknown value"),
    ],
)
def test_bad_values_are_named(doc: dict[str, Any], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        scenario_from_mapping(doc)


def test_structure_errors() -> None:
    with pytest.raises(ConfigError, match="top level must be a mapping"):
        scenario_from_mapping([1, 2])
    doc = copy.deepcopy(paper_document())
    del doc["/**/fault_injector"]
    with pytest.raises(ConfigError, match="missing node section 'fault_injector'"):
        scenario_from_mapping(doc)
    doc = copy.deepcopy(paper_document())
    doc["arm_plantt"] = doc.pop("/**/arm_plant")
    with pytest.raises(ConfigError, match="unknown node section 'arm_plantt'"):
        scenario_from_mapping(doc)
    doc = copy.deepcopy(paper_document())
    doc["/**/arm_plant"] = {"parameters": {}}
    with pytest.raises(ConfigError, match=r"arm_plant\.ros__parameters: missing or not a mapping"):
        scenario_from_mapping(doc)


@pytest.mark.parametrize("key", ["arm_plant", "/arm_plant", "/**/arm_plant", "/arm1/arm_plant", "arm1/arm_plant"])
def test_ros_file_conventions_are_accepted(key: str) -> None:
    """Every key form rcl applies to a node called arm_plant (in some namespace) is its section."""
    doc = copy.deepcopy(paper_document())
    doc[key] = doc.pop("/**/arm_plant")
    params(doc, "arm_plant")["dt"] = 0.002
    doc["/**"] = {"ros__parameters": {"use_sim_time": True}}
    params(doc, "ftc_controller")["use_sim_time"] = True
    assert scenario_from_mapping(doc).plant.dt == 0.002


def test_two_sections_for_one_node_are_refused() -> None:
    doc = copy.deepcopy(paper_document())
    doc["arm_plant"] = copy.deepcopy(doc["/**/arm_plant"])
    with pytest.raises(ConfigError, match="two sections for arm_plant"):
        scenario_from_mapping(doc)


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_scenario(tmp_path / "absent.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("arm_plant: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_scenario(bad)


def test_every_default_passes_its_own_validation() -> None:
    for node, specs in NODE_PARAMS.items():
        for spec in specs:
            assert validate(spec, spec.default, f"{node}.") == spec.default


def test_masses_and_lengths_that_break_the_inertia_matrix_are_refused() -> None:
    from .conftest import scenario_with

    with pytest.raises(ConfigError, match=r"arm_plant.link_masses/link_lengths: .* singular or non-finite"):
        scenario_with(arm_plant__link_masses=[1.0, 5e-324])
    with pytest.raises(ConfigError, match=r"ftc_controller.link_masses/link_lengths"):
        scenario_with(ftc_controller__link_lengths=[1e200, 0.4])


def test_non_finite_values_are_refused_everywhere() -> None:
    import math

    from .conftest import scenario_with

    with pytest.raises(ConfigError, match=r"trajectory_generator.duration: not finite"):
        scenario_with(trajectory_generator__duration=math.inf)
    with pytest.raises(ConfigError, match=r"ftc_controller.gamma: an element is not finite"):
        scenario_with(ftc_controller__gamma=[math.nan, 1.0])
