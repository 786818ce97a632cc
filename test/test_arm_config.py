"""A scenario sized by its arm: robot_description, the joint count n, per-joint values and model_mass_scale.

The truths are the URDF files read as XML here (their actuated joints, in file order, and the
masses they state) and the values written into each test's document; the schema's defaults are
the paper's as docs/interfaces.md lists them.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
import yaml

from ftc_arm_ros.core.config import (
    Scenario,
    controller_from,
    detector_from,
    load_scenario,
    node_values,
    plant_from,
    scenario_from_mapping,
)
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.core.params import FAULT_PARAMS, joint_default, validate
from ftc_arm_ros.core.schema import CONTROLLER_PARAMS

from .conftest import REPO, paper_document, params

pytestmark = pytest.mark.unit

ROBOTS = REPO / "config" / "robots"
THREE_DOF = ROBOTS / "three_dof.urdf"
PANDA = ROBOTS / "panda_arm.urdf"
PAPER_2DOF = ROBOTS / "paper_2dof.urdf"

PER_JOINT: dict[str, tuple[str, ...]] = {
    "arm_plant": ("initial_positions", "initial_velocities", "torque_limit", "disturbance_amplitude",
                  "disturbance_frequency", "disturbance_phase", "disturbance_noise_std"),
    "trajectory_generator": ("amplitude", "frequency", "phase", "offset"),
    "ftc_controller": ("lambda", "ks", "gamma", "alpha_initial", "pid_kp", "pid_ki", "pid_kd", "mrac_gamma",
                       "smc_lambda", "smc_k1", "smc_k2", "integral_gain"),
    "fault_injector": ("alpha_fault",),
}
"""The per-joint keys config/paper.yaml sets (two values each), by section."""


def urdf_joints(path: Path) -> tuple[str, ...]:
    """The actuated (revolute, prismatic) joints of a URDF, in the file's order: a serial arm's chain."""
    root = ET.parse(path).getroot()
    return tuple(j.get("name", "") for j in root.findall("joint") if j.get("type") in ("revolute", "prismatic"))


def urdf_mass(path: Path, link: str) -> float:
    root = ET.parse(path).getroot()
    found = next(e for e in root.findall("link") if e.get("name") == link)
    mass = found.find("inertial/mass")
    assert mass is not None
    return float(mass.get("value", "nan"))


def widened(values: list[float], n: int) -> list[float]:
    """The paper's two values, the last one repeated up to n."""
    return [*values, *[values[-1]] * (n - len(values))]


def arm_document(robot: Path | str, n: int) -> dict[str, Any]:
    """config/paper.yaml on another arm: robot_description on arm_plant only, every per-joint list n long."""
    doc = copy.deepcopy(paper_document())
    params(doc, "arm_plant")["robot_description"] = str(robot)
    for node, keys in PER_JOINT.items():
        section = params(doc, node)
        for key in keys:
            section[key] = widened(section[key], n)
    return doc


@pytest.fixture(scope="module")
def three() -> Scenario:
    return scenario_from_mapping(arm_document(THREE_DOF, 3), "three")


def test_a_three_joint_scenario_is_sized_by_its_urdf(three: Scenario) -> None:
    names = urdf_joints(THREE_DOF)
    assert len(names) == 3
    assert three.joints == 3 and three.joint_names == names
    assert three.plant.robot is not None and three.plant.robot.joint_names == names
    assert three.plant.initial_state == (0.0, 0.0, 0.0, 0.5, 0.5, 0.5)
    assert three.plant.disturbance.amplitude == (0.05, 0.03, 0.03)
    assert three.plant.disturbance.frequency == (3.0, 5.0, 5.0)
    assert three.trajectory.amplitude == (0.5, 0.5, 0.5)
    c = three.controller
    assert c.gains.lam == (5.0, 5.0, 5.0) and c.gains.ks == (8.0, 8.0, 8.0)
    assert c.adaptation.gamma == (50.0, 50.0, 50.0) and c.adaptation.bounds == (0.1, 1.0)  # [min, max] stays a pair
    assert c.pid.ki == (429.2, 3849.8, 3849.8) and c.ftsmc.k1 == (0.0, 23.44, 23.44)
    assert c.rls.integral_gain == (10000.0, 1000.0, 1000.0)
    assert three.fault.alpha_fault == (0.5, 0.7, 0.7) and three.fault.joints == 3


def test_a_per_joint_key_left_out_takes_its_uniform_default_for_every_joint(three: Scenario) -> None:
    """torque_limit, the sensor noise, model_mass_scale are not in the document: [0, 0] is 0 per joint."""
    assert three.plant.torque_limit == (0.0, 0.0, 0.0)
    assert three.plant.sensor_noise.position_std == (0.0, 0.0, 0.0)
    assert three.plant.sensor_noise.velocity_std == (0.0, 0.0, 0.0)
    assert three.controller.torque_limit == (0.0, 0.0, 0.0)
    assert three.controller.model_mass_scale == (1.0, 1.0, 1.0)
    assert three.fault.bias == (0.0, 0.0, 0.0) and three.fault.stuck_joints == (False, False, False)
    doc = arm_document(THREE_DOF, 3)
    for key in ("pid_kp", "mrac_gamma", "alpha_initial"):
        del params(doc, "ftc_controller")[key]
    c = scenario_from_mapping(doc).controller
    assert c.pid.kp == (400.0, 400.0, 400.0) and c.mrac.gamma == (1.0, 1.0, 1.0)
    assert c.adaptation.initial == (1.0, 1.0, 1.0)


def test_a_per_joint_default_that_differs_by_joint_is_refused_on_another_arm() -> None:
    doc = arm_document(THREE_DOF, 3)
    del params(doc, "ftc_controller")["integral_gain"]
    with pytest.raises(ConfigError, match=r"^ftc_controller\.integral_gain: the default \[10000\.0, 1000\.0\] is for "
                                          r"the paper's 2-joint arm; set one value per joint \(n = 3: base_yaw, "
                                          r"shoulder_pitch, elbow_pitch\)$"):
        scenario_from_mapping(doc)


@pytest.mark.parametrize(("node", "key"), [
    ("arm_plant", "initial_positions"), ("arm_plant", "disturbance_phase"), ("trajectory_generator", "offset"),
    ("ftc_controller", "lambda"), ("ftc_controller", "smc_k2"), ("fault_injector", "alpha_fault"),
])
def test_a_per_joint_list_of_the_wrong_length_is_refused_naming_n_and_the_joints(node: str, key: str) -> None:
    doc = arm_document(THREE_DOF, 3)
    params(doc, node)[key] = params(doc, node)[key][:2]
    with pytest.raises(ConfigError, match=rf"^{node}\.{key}: wrong length 2 \(got .*\); expected a list of 3 "
                                          r"numbers.*, one per joint of the arm \(3 joints: base_yaw, shoulder_pitch, "
                                          r"elbow_pitch\)$"):
        scenario_from_mapping(doc)


def test_a_seven_joint_scenario_loads_and_refuses_a_pair() -> None:
    names = urdf_joints(PANDA)
    assert len(names) == 7
    scenario = scenario_from_mapping(arm_document(PANDA, 7))
    assert scenario.joints == 7 and scenario.joint_names == names
    assert len(scenario.plant.initial_state) == 14 and scenario.controller.gains.lam == (5.0,) * 7
    doc = arm_document(PANDA, 7)
    params(doc, "ftc_controller")["lambda"] = [5.0, 5.0]
    with pytest.raises(ConfigError, match=r"ftc_controller\.lambda: wrong length 2 \(got \[5\.0, 5\.0\]\); expected "
                                          r"a list of 7 numbers each > 0 and <= 400, one per joint of the arm "
                                          r"\(7 joints: panda_joint1, .*, panda_joint7\)"):
        scenario_from_mapping(doc)


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO / "config").glob("*.yaml")))
def test_every_shipped_config_loads_with_the_joints_of_its_arm(name: str) -> None:
    path = REPO / "config" / name
    description = yaml.safe_load(path.read_text())
    plant = params(description, "arm_plant").get("robot_description", "")
    scenario = load_scenario(path)
    names = urdf_joints(path.parent / plant) if plant else ("joint1", "joint2")
    assert scenario.joint_names == names and scenario.joints == len(names)
    assert scenario.fault.joints == len(names) and len(scenario.plant.initial_state) == 2 * len(names)


def test_the_analytic_arms_keys_are_ignored_on_a_urdf_arm() -> None:
    """link_masses and link_lengths (two values, the paper's) mean nothing to a URDF arm: never read."""
    doc = arm_document(THREE_DOF, 3)
    params(doc, "arm_plant")["link_masses"] = [1e-300, 5e-324]  # would make a singular analytic arm
    params(doc, "ftc_controller")["coriolis"] = "paper"
    assert scenario_from_mapping(doc).joints == 3


def test_robot_description_on_the_plant_is_the_controllers_and_detectors_too(three: Scenario) -> None:
    assert three.controller.robot is not None and three.detector.robot is not None
    assert three.controller.robot.joint_names == three.detector.robot.joint_names == urdf_joints(THREE_DOF)
    assert three.controller.robot.source == three.detector.robot.source == str(THREE_DOF)


def test_a_section_with_its_own_robot_description_keeps_it() -> None:
    """The controller's model from URDF text with a heavier turret; the detector keeps the plant's."""
    text = THREE_DOF.read_text().replace('<mass value="1.5"/>', '<mass value="3.0"/>')
    assert text != THREE_DOF.read_text()
    doc = arm_document(THREE_DOF, 3)
    params(doc, "ftc_controller")["robot_description"] = text
    params(doc, "fault_detector")["robot_description"] = ""  # empty: the plant's
    scenario = scenario_from_mapping(doc)
    assert scenario.controller.robot is not None and scenario.controller.robot.source == "robot_description"
    assert scenario.controller.robot.model.inertias[1].mass == pytest.approx(3.0, abs=0)
    assert scenario.detector.robot is not None and scenario.detector.robot.source == str(THREE_DOF)
    assert scenario.plant.robot is not None and scenario.plant.robot.model.inertias[1].mass == 1.5


def test_model_mass_scale_scales_the_controllers_urdf_model_only() -> None:
    turret = urdf_mass(THREE_DOF, "turret")  # the body of joint 1, base_yaw
    doc = arm_document(THREE_DOF, 3)
    params(doc, "ftc_controller")["model_mass_scale"] = [2.0, 1.0, 1.0]
    scenario = scenario_from_mapping(doc)
    assert scenario.controller.model_mass_scale == (2.0, 1.0, 1.0)
    assert scenario.controller.robot is not None and scenario.controller.robot.mass_scale == (2.0, 1.0, 1.0)
    assert scenario.controller.robot.model.inertias[1].mass == 2.0 * turret
    assert scenario.plant.robot is not None and scenario.plant.robot.model.inertias[1].mass == turret
    assert scenario.detector.robot is not None and scenario.detector.robot.model.inertias[1].mass == turret


def test_model_mass_scale_scales_m1_m2_of_the_analytic_model_and_one_changes_nothing() -> None:
    doc = copy.deepcopy(paper_document())
    params(doc, "ftc_controller")["model_mass_scale"] = [1.2, 0.5]
    scenario = scenario_from_mapping(doc)
    assert (scenario.controller.arm.m1, scenario.controller.arm.m2) == (1.0 * 1.2, 0.8 * 0.5)
    assert (scenario.plant.arm.m1, scenario.plant.arm.m2) == (1.0, 0.8)
    assert (scenario.controller.arm.l1, scenario.controller.arm.l2) == (0.5, 0.4)
    params(doc, "ftc_controller")["model_mass_scale"] = [1.0, 1.0]
    assert scenario_from_mapping(doc).controller.arm == scenario_from_mapping(paper_document()).controller.arm


@pytest.mark.parametrize("scale", [[1.0, 0.0], [-1.0, 1.0]])
def test_a_mass_scale_of_zero_or_below_is_refused(scale: list[float]) -> None:
    doc = copy.deepcopy(paper_document())
    params(doc, "ftc_controller")["model_mass_scale"] = scale
    with pytest.raises(ConfigError, match=r"^ftc_controller\.model_mass_scale: an element is out of range .* each > 0"):
        scenario_from_mapping(doc)


def test_a_model_with_other_joints_than_the_plant_is_refused_naming_both() -> None:
    doc = arm_document(THREE_DOF, 3)
    params(doc, "ftc_controller")["robot_description"] = str(PAPER_2DOF)
    with pytest.raises(ConfigError, match=r"^ftc_controller\.robot_description: paper_2dof from .* has joints "
                                          r"\['joint1', 'joint2'\], arm_plant's arm \(three_dof from .*\) has "
                                          r"\['base_yaw', 'shoulder_pitch', 'elbow_pitch'\]"):
        scenario_from_mapping(doc)
    doc = copy.deepcopy(paper_document())
    params(doc, "fault_detector")["robot_description"] = str(THREE_DOF)
    with pytest.raises(ConfigError, match=r"^fault_detector\.robot_description: three_dof .* arm_plant's arm \(the "
                                          r"paper's analytic arm\) has \['joint1', 'joint2'\]"):
        scenario_from_mapping(doc)


def test_a_urdf_model_of_the_analytic_plant_with_its_joints_is_accepted() -> None:
    doc = copy.deepcopy(paper_document())
    params(doc, "ftc_controller")["robot_description"] = str(PAPER_2DOF)
    scenario = scenario_from_mapping(doc)
    assert scenario.plant.robot is None and scenario.controller.robot is not None
    assert scenario.controller.robot.joint_names == urdf_joints(PAPER_2DOF) == ("joint1", "joint2")


def test_a_relative_robot_description_is_relative_to_the_config_files_folder(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "arms").mkdir()
    (tmp_path / "arms" / "mine.urdf").write_text(THREE_DOF.read_text())
    (tmp_path / "conf").mkdir()
    path = tmp_path / "conf" / "three.yaml"
    path.write_text(yaml.safe_dump(arm_document("../arms/mine.urdf", 3)))
    monkeypatch.chdir(REPO)  # not the file's folder
    scenario = load_scenario(path)
    assert scenario.joint_names == urdf_joints(THREE_DOF)
    assert scenario.plant.robot is not None and Path(scenario.plant.robot.source) == (tmp_path / "arms" / "mine.urdf")


def test_a_robot_description_that_is_no_urdf_is_refused_naming_the_key_and_file(tmp_path: Path) -> None:
    path = tmp_path / "three.yaml"
    path.write_text(yaml.safe_dump(arm_document("nowhere.urdf", 3)))
    with pytest.raises(ConfigError, match=r"^arm_plant\.robot_description: no such file .*nowhere\.urdf.* relative to "
                                          r"the config file folder"):
        load_scenario(path)
    (tmp_path / "broken.urdf").write_text("<robot name='x'><link name='a'>\n")
    path.write_text(yaml.safe_dump(arm_document("broken.urdf", 3)))
    with pytest.raises(ConfigError, match=r"^arm_plant\.robot_description: .*broken\.urdf: line \d+, column \d+: "
                                          r"not well-formed XML"):
        load_scenario(path)
    doc = arm_document(THREE_DOF, 3)
    params(doc, "fault_detector")["robot_description"] = "<robot name='empty'/>"
    with pytest.raises(ConfigError, match=r"^fault_detector\.robot_description: no actuated joint"):
        scenario_from_mapping(doc)


def test_a_robot_given_to_the_loader_replaces_every_sections_robot_description(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """ftc_arm sim --robot FILE: FILE is relative to the working directory, and the config's own arm is replaced."""
    doc = arm_document(PAPER_2DOF, 3)  # a 2-joint arm in the file, lists for three
    params(doc, "ftc_controller")["robot_description"] = str(PAPER_2DOF)
    path = tmp_path / "any.yaml"
    path.write_text(yaml.safe_dump(doc))
    monkeypatch.chdir(REPO)
    scenario = load_scenario(path, robot="config/robots/three_dof.urdf")
    assert scenario.joint_names == urdf_joints(THREE_DOF)
    for robot in (scenario.plant.robot, scenario.controller.robot, scenario.detector.robot):
        assert robot is not None and robot.source == str(THREE_DOF)
    assert load_scenario(path, robot=THREE_DOF.read_text()).joints == 3  # URDF text too
    with pytest.raises(ConfigError, match=r"^arm_plant\.initial_positions: wrong length 2 .* expected a list of 3"):
        load_scenario(REPO / "config" / "paper.yaml", robot=THREE_DOF)  # the paper's pairs do not fit three joints
    assert load_scenario(REPO / "config" / "paper.yaml", robot=PAPER_2DOF).plant.robot is not None
    with pytest.raises(ConfigError, match=r"^robot 'config/robots/none\.urdf': no such file \('/.*/none\.urdf'\)"):
        load_scenario(path, robot="config/robots/none.urdf")


def test_the_nodes_refuse_a_urdf_they_cannot_run() -> None:
    """Without the scenario loader there is no robot: a node's robot_description must stay empty."""
    for node, make in (("arm_plant", plant_from), ("ftc_controller", controller_from),
                       ("fault_detector", detector_from)):
        raw = dict(params(paper_document(), node)) if node != "fault_detector" else {}
        raw["robot_description"] = str(THREE_DOF)
        values = node_values(node, raw)
        with pytest.raises(ConfigError, match=rf"^{node}\.robot_description: a URDF \('.*three_dof\.urdf'\), but this "
                                              r"node simulates and models the paper's analytic 2-joint arm only"):
            make(values)


def test_validate_sizes_a_per_joint_array_by_the_arms_joints() -> None:
    lam = next(s for s in CONTROLLER_PARAMS if s.name == "lambda")
    bounds = next(s for s in CONTROLLER_PARAMS if s.name == "alpha_bounds")
    stuck = next(s for s in FAULT_PARAMS if s.name == "stuck_joints")
    assert validate(lam, [5.0, 5.0]) == (5.0, 5.0)  # the paper's arm unless told
    assert validate(lam, [5.0] * 7, "ftc_controller.", joints=7) == (5.0,) * 7
    assert validate(stuck, [0, 1, 1], joints=3) == (0, 1, 1)
    assert validate(bounds, [0.1, 1.0], joints=7) == (0.1, 1.0)  # [min, max] whatever the arm
    with pytest.raises(ConfigError, match=r"^ftc_controller\.lambda: wrong length 2 \(got \[5\.0, 5\.0\]\); expected a "
                                          r"list of 7 numbers each > 0 and <= 400, one per joint of the arm$"):
        validate(lam, [5.0, 5.0], "ftc_controller.", joints=7)
    with pytest.raises(ConfigError, match=r"expected a list of 3 integers each >= 0 and <= 1, one per joint of the "
                                          r"arm \(3 joints: a, b, c\)$"):
        validate(stuck, [0, 1], joints=("a", "b", "c"))
    assert "one per joint" in lam.allowed() and "one per joint" not in bounds.allowed()


def test_a_default_broadcasts_when_every_joint_has_the_same_value() -> None:
    specs = {s.name: s for s in CONTROLLER_PARAMS}
    assert joint_default(specs["pid_kd"], 4) == (10.0,) * 4
    assert joint_default(specs["model_mass_scale"], 3) == (1.0, 1.0, 1.0)
    assert joint_default(specs["alpha_bounds"], 3) == (0.1, 1.0)
    assert joint_default(specs["integral_gain"], 2) == (10000.0, 1000.0)
    with pytest.raises(ConfigError, match=r"^x\.integral_gain: the default .* set one value per joint \(n = 4\)$"):
        joint_default(specs["integral_gain"], 4, "x.")


def test_ftc_arm_run_refuses_a_urdf_arm_before_starting_any_node(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from ftc_arm_ros.cli import main

    path = tmp_path / "three.yaml"
    path.write_text(yaml.safe_dump(arm_document(THREE_DOF, 3)))
    assert main(["run", "--config", str(path), "--out", str(tmp_path / "run")]) == 2
    assert "--config: three.yaml has a URDF arm (three_dof, 3 joints" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
