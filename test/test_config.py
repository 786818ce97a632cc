"""Every kind of config error names the key, the value and what is allowed."""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from ftc_arm_ros.core.arm import ArmParams
from ftc_arm_ros.core.config import (
    ControllerConfig,
    DetectorConfig,
    PlantConfig,
    RecorderConfig,
    Scenario,
    default_config_path,
    load_scenario,
    scenario_from_mapping,
)
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.core.faults import DisturbanceParams, FaultTimeline
from ftc_arm_ros.core.gains import AdaptationGains, CtcGains, FtsmcGains, MracGains, PidGains, RlsGains
from ftc_arm_ros.core.params import DetectorParams, validate
from ftc_arm_ros.core.plant import SensorNoiseParams
from ftc_arm_ros.core.schema import NODE_PARAMS
from ftc_arm_ros.core.trajectory import SinusoidalTrajectory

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
         r"ftc_controller\.controller: unknown law 'pid'; installed: ftc, ctc, pid_fc"),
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


# --- the shipped files load to what they loaded to before the arm had n joints ----------------------


def _paper_at_head(fault: FaultTimeline) -> Scenario:
    """config/paper.yaml by hand: its values as written, the rest the schema's defaults at HEAD (2-joint)."""
    return Scenario(
        plant=PlantConfig(
            arm=ArmParams(1.0, 0.8, 0.5, 0.4, 9.81, "consistent"), dt=0.001, initial_state=(0.0, 0.0, 0.5, 0.5),
            disturbance=DisturbanceParams((0.05, 0.03), (3.0, 5.0), (0.0, 0.0), (0.0, 0.0), 0),
            torque_limit=(0.0, 0.0), sync="lockstep", real_time_factor=0.0, command_timeout=0.05,
            clock_period=0.01, watchdog_action="hold", max_command=1000.0, lockstep_timeout=1.0,
            wait_for_readers=("ftc_controller", "bag_recorder"),
            wait_for_clock_readers=("fault_injector", "bag_recorder"),
            wait_for_fault_injector=1, sensor_noise=SensorNoiseParams((0.0, 0.0), (0.0, 0.0), 0), robot=None),
        trajectory=SinusoidalTrajectory((0.5, 0.5), (1.0, 1.0), (0.0, 0.0), (0.0, 0.0)),
        duration=10.0,
        fault=fault,
        controller=ControllerConfig(
            controller="ftc", arm=ArmParams(1.0, 0.8, 0.5, 0.4, 9.81, "consistent"),
            gains=CtcGains(lam=(5.0, 5.0), ks=(8.0, 8.0)),
            adaptation=AdaptationGains(gamma=(50.0, 50.0), bounds=(0.1, 1.0), initial=(1.0, 1.0)),
            pid=PidGains((40.0, 40.0), (429.2, 3849.8), (10.43, 8.213)),
            mrac=MracGains((5.0, 5.0), (300.0, 300.0), 10.0, 2.0),
            ftsmc=FtsmcGains((40.0, 40.0), (0.0, 23.44), (20.0, 20.0), 0.3, 0.002),
            rls=RlsGains(300.0, 1.0, 2.0, 1.0, 0.05, 0.05, 2, (10000.0, 1000.0)),
            torque_limit=(0.0, 0.0), alpha_warn=0.9, alpha_error=0.6, state_timeout=1.0,
            wait_for_readers=("bag_recorder",), wait_for_fault_injector=1, model_mass_scale=(1.0, 1.0),
            robot=None),
        recorder=RecorderConfig("bag", "mcap", ()),
        source=None,
        detector=DetectorConfig(DetectorParams(0.85, 0.05, 0.03, 2.0, 50.0, 1e-3),
                                ArmParams(1.0, 0.8, 0.5, 0.4, 9.81, "consistent"), robot=None),
    )


SHIPPED_FAULTS: dict[str, FaultTimeline] = {
    "paper.yaml": FaultTimeline("step", 4_000_000_000, (0.5, 0.7)),
    "faults/step.yaml": FaultTimeline("step", 4_000_000_000, (0.5, 0.7)),
    "faults/ramp.yaml": FaultTimeline("ramp", 4_000_000_000, (0.5, 0.7), ramp_duration_ns=2_000_000_000),
    "faults/intermittent.yaml": FaultTimeline("intermittent", 4_000_000_000, (0.5, 0.7), period_ns=1_000_000_000,
                                              on_ns=500_000_000),
    "faults/sequence.yaml": FaultTimeline("sequence", 4_000_000_000, (0.5, 0.7), events=(
        (4_000_000_000, 0.8, 0.9), (5_500_000_000, 0.5, 0.7), (7_000_000_000, 0.3, 0.6))),
    "faults/bias.yaml": FaultTimeline("bias", 4_000_000_000, (1.0, 1.0), bias=(2.0, -1.0)),
    "faults/stuck.yaml": FaultTimeline("stuck", 4_000_000_000, (1.0, 1.0), stuck_joints=(False, True)),
}
"""The fault of each file shipped before arms had n joints, from its fault_injector section."""


@pytest.mark.parametrize("name", sorted(SHIPPED_FAULTS))
def test_each_shipped_paper_file_loads_to_its_values_as_before(name: str) -> None:
    loaded = load_scenario(default_config_path(name))
    assert loaded.joints == 2 and loaded.joint_names == ("joint1", "joint2")
    law_params = dict(loaded.controller.law_params)  # every law's own values, which the typed records repeat
    assert law_params["gamma"] == (50.0, 50.0) and law_params["integral_gain"] == (10000.0, 1000.0)
    loaded = replace(loaded, controller=replace(loaded.controller, law_params=()))
    assert replace(loaded, source=None) == _paper_at_head(SHIPPED_FAULTS[name])
    assert loaded.fault.to_message() == FaultTimeline.to_message(SHIPPED_FAULTS[name])
