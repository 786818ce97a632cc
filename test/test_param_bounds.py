"""Bounds set by what a parameter can mean, and the stop message of a run that starts away from the reference.

The bounds live in the schema (core/params.py), so the loader and the nodes refuse the same
values. The runs check the reason behind each bound on the paper scenario: below a floor of
``max_command`` no loss can be detected, a hold shorter than a sample is that sample, and
past ``rls_weight``'s bound the least-squares estimate misjudges a healthy actuator or stops
the run. Values past a bound are set past the schema with dataclasses.replace.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ftc_arm_ros.cli import main
from ftc_arm_ros.core import early_stop_hint
from ftc_arm_ros.core.config import Scenario, load_scenario
from ftc_arm_ros.core.detector import hold_steps
from ftc_arm_ros.core.errors import ConfigError, SimulationError
from ftc_arm_ros.core.params import DETECTOR_PARAMS, PLANT_PARAMS, ParamSpec, validate
from ftc_arm_ros.core.schema import CONTROLLER_PARAMS
from ftc_arm_ros.core.simulation import START_STEPS_S, detect_result, simulate

from .conftest import PAPER_YAML, scenario_with

SPECS: dict[str, ParamSpec] = {
    **{f"fault_detector.{s.name}": s for s in DETECTOR_PARAMS},
    **{f"ftc_controller.{s.name}": s for s in CONTROLLER_PARAMS},
}
MAX_COMMAND = float(next(s for s in PLANT_PARAMS if s.name == "max_command").default)  # type: ignore[arg-type]
DT = float(next(s for s in PLANT_PARAMS if s.name == "dt").default)  # type: ignore[arg-type]
FROM_REST = "initial_velocities: [0.0, 0.0]"

REFUSED: list[tuple[str, float]] = [
    ("fault_detector.residual_floor", 1e308), ("fault_detector.residual_floor", MAX_COMMAND),
    ("fault_detector.hold_time", 5e-324), ("fault_detector.hold_time", 0.0), ("fault_detector.hold_time", 10.5),
    ("ftc_controller.rls_weight", 1e300), ("ftc_controller.rls_weight", 51.0),
]
"""(node.parameter, value) the schema refuses: the issue's values, and each side of each bound."""
AT_BOUND: list[tuple[str, float]] = [
    ("fault_detector.residual_floor", 0.0), ("fault_detector.hold_time", DT), ("fault_detector.hold_time", 10.0),
    ("ftc_controller.rls_weight", 50.0), ("ftc_controller.rls_weight", 1e-6),
]


@functools.cache
def paper() -> Scenario:
    return load_scenario(PAPER_YAML)


def with_rls_weight(weight: float) -> Scenario:
    c = paper().controller
    rls = dataclasses.replace(c.rls, weight=weight)
    return dataclasses.replace(paper(), controller=dataclasses.replace(c, rls=rls))


def with_detector(**changes: float) -> Scenario:
    d = paper().detector
    params = dataclasses.replace(d.params, **changes)
    return dataclasses.replace(paper(), detector=dataclasses.replace(d, params=params))


def healthy_min_alpha_hat(weight: float) -> Any:
    """ftc_rls's lowest alpha_hat per actuator before the fault, while both are healthy."""
    trace = simulate(with_rls_weight(weight), "ftc_rls").trace
    return trace.alpha_hat[trace.t < paper().fault.fault_time].min(axis=0)


def from_rest_yaml(tmp_path: Path) -> Path:
    """config/paper.yaml with only the arm starting from rest (qdot(0) = 0, not qdot_d(0))."""
    text = PAPER_YAML.read_text()
    assert text.count("initial_velocities: [0.5, 0.5]") == 1
    path = tmp_path / "rest.yaml"
    path.write_text(text.replace("initial_velocities: [0.5, 0.5]", FROM_REST))
    return path


# --- refused by the schema, the loader and the nodes --------------------------------------------


@pytest.mark.unit
@pytest.mark.parametrize(("key", "value"), REFUSED)
def test_the_schema_and_the_loader_refuse_a_value_past_what_it_can_mean(key: str, value: float) -> None:
    node, name = key.split(".")
    words = re.escape(f"{key}: out of range (got {value!r}); expected a number >= ")
    with pytest.raises(ConfigError, match=f"^{words}"):
        validate(SPECS[key], value, f"{node}.")
    with pytest.raises(ConfigError, match=rf"^{key}: out of range"):
        scenario_with(**{f"{node}__{name}": value})


@pytest.mark.unit
@pytest.mark.parametrize(("key", "value"), AT_BOUND)
def test_the_bounds_themselves_are_accepted(key: str, value: float) -> None:
    node, name = key.split(".")
    assert validate(SPECS[key], value, f"{node}.") == value
    scenario_with(**{f"{node}__{name}": value})


@pytest.mark.unit
def test_ftc_arm_sim_refuses_a_yaml_with_the_issues_values_naming_each(tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    text = PAPER_YAML.read_text()
    for old, new, key in (("residual_floor: 0.05 ", "residual_floor: 1.0e308 ", "fault_detector.residual_floor"),
                          ("hold_time: 0.03 ", "hold_time: 1.0e-300 ", "fault_detector.hold_time"),
                          ("rls_weight: 1.0\n", "rls_weight: 1.0e300\n", "ftc_controller.rls_weight")):
        assert text.count(old) == 1
        path = tmp_path / "bad.yaml"
        path.write_text(text.replace(old, new))
        assert main(["sim", "--config", str(path)]) == 2
        assert f"ftc_arm sim: error: {key}: out of range" in capsys.readouterr().err


@pytest.mark.graph
def test_the_nodes_refuse_them_at_run_time_and_change_nothing(context: Any) -> None:
    from rclpy.parameter import Parameter

    from ftc_arm_ros.nodes.fault_detector import FaultDetectorNode
    from ftc_arm_ros.nodes.ftc_controller import FtcControllerNode

    for node, sets in ((FaultDetectorNode(context=context), (("residual_floor", 1e308), ("hold_time", 5e-324))),
                       (FtcControllerNode(context=context), (("rls_weight", 1e300),))):
        before = dict(node.params.values)
        for name, value in sets:
            result = node.set_parameters([Parameter(name, value=value)])[0]  # type: ignore[no-untyped-call]
            assert not result.successful, f"{node.get_name()}.{name} = {value} was accepted"
            assert name in result.reason, result.reason
        assert node.params.values == before


@pytest.mark.graph
def test_setting_an_undeclared_parameter_answers_with_its_name(context: Any) -> None:
    """Through the parameter service, as ``ros2 param set /fault_detector hold_tme 0.1`` asks."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.exceptions import ParameterNotDeclaredException
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from ftc_arm_ros.nodes.fault_detector import FaultDetectorNode

    from .test_nodes import spin_until

    detector = FaultDetectorNode(context=context)
    before = dict(detector.params.values)
    with pytest.raises(ParameterNotDeclaredException, match="hold_tme: not a parameter of /fault_detector"):
        detector.set_parameters([Parameter("hold_tme", value=0.1)])  # type: ignore[no-untyped-call]
    client_node = Node("asker", context=context)
    client = client_node.create_client(SetParameters, "/fault_detector/set_parameters")
    spin_until(context, [detector, client_node], client.service_is_ready)
    request = SetParameters.Request()
    request.parameters = [Parameter("hold_tme", value=0.1).to_parameter_msg(),  # type: ignore[no-untyped-call]
                          Parameter("residual_flor", value=0.1).to_parameter_msg()]  # type: ignore[no-untyped-call]
    future = client.call_async(request)
    spin_until(context, [detector, client_node], future.done)
    response: Any = future.result()  # type: ignore[no-untyped-call]
    reasons = [r.reason for r in response.results]
    assert len(reasons) == 2
    for name, reason in zip(("hold_tme", "residual_flor"), reasons, strict=True):
        assert reason.startswith(f"{name}: not a parameter of /fault_detector"), reason
        assert "hold_time" in reason and "residual_floor" in reason  # what it does have
    assert not any(r.successful for r in response.results)
    assert detector.params.values == before


# --- the reasons behind the bounds ---------------------------------------------------------------


@pytest.mark.unit
def test_the_residual_floor_bound_is_the_plants_command_limit_and_a_floor_that_high_detects_nothing() -> None:
    spec = SPECS["fault_detector.residual_floor"]
    assert spec.high == MAX_COMMAND and spec.high_open
    trace = simulate(paper(), "ftc").trace
    assert np.abs(trace.u).max() < MAX_COMMAND  # the plant took every command, so every residual is below it
    assert all(d is not None for d in detect_result(simulate(paper(), "ftc"), paper())[0])  # shipped: both found
    for floor, found in ((3.0, (True, False)), (10.0, (False, False)), (0.999 * MAX_COMMAND, (False, False))):
        scenario = with_detector(residual_floor=floor)
        detected, _ = detect_result(simulate(scenario, "ftc"), scenario)
        assert tuple(d is not None for d in detected) == found, (floor, detected)  # docs/detection.md


@pytest.mark.unit
def test_a_hold_shorter_than_one_sample_is_that_one_sample() -> None:
    assert SPECS["fault_detector.hold_time"].low == DT
    assert hold_steps(5e-324, DT) == hold_steps(1e-300, DT) == hold_steps(DT, DT) == 1
    shortest = with_detector(hold_time=1e-300)
    at_bound = with_detector(hold_time=DT)
    run = simulate(paper(), "ftc")
    assert detect_result(run, shortest)[0] == detect_result(run, at_bound)[0] == (4.004, 4.022)


@pytest.mark.unit
def test_a_hold_delays_the_declaration_by_itself_so_one_past_the_run_never_declares() -> None:
    run = simulate(paper(), "ftc")
    fault = paper().fault.fault_time
    for hold in (1.0, 5.0):
        detected, _ = detect_result(run, with_detector(hold_time=hold))
        assert all(d is not None and d >= fault + hold for d in detected), (hold, detected)
    assert SPECS["fault_detector.hold_time"].high == paper().duration
    assert detect_result(run, with_detector(hold_time=paper().duration - fault + DT))[0] == (None, None)


@pytest.mark.unit
def test_rls_weight_at_its_bound_keeps_a_healthy_estimate_above_alpha_warn_and_past_it_does_not() -> None:
    warn = paper().controller.alpha_warn
    assert SPECS["ftc_controller.rls_weight"].high == 50.0
    assert healthy_min_alpha_hat(50.0).min() > warn
    assert healthy_min_alpha_hat(100.0)[0] < warn  # joint 1 looks degraded (WARN) while it is healthy
    assert healthy_min_alpha_hat(200.0)[0] == paper().controller.adaptation.bounds[0]  # on its projection bound


@pytest.mark.unit
def test_rls_weight_far_past_its_bound_stops_the_run_in_its_first_steps() -> None:
    with pytest.raises(SimulationError) as stopped:
        simulate(with_rls_weight(1e300), "ftc_rls")
    assert stopped.value.unsafe and stopped.value.at is not None and stopped.value.at < 0.01


# --- a start away from the reference ------------------------------------------------------------


def reference_velocity_at_start(s: Scenario) -> tuple[float, float]:
    """qdot_d(0) = A_i w_i cos(phase_i) of q_d,i = offset_i + A_i sin(w_i t + phase_i)."""
    tr = s.trajectory
    return (tr.amplitude[0] * tr.frequency[0] * math.cos(tr.phase[0]),
            tr.amplitude[1] * tr.frequency[1] * math.cos(tr.phase[1]))


@pytest.mark.unit
def test_the_shipped_gamma_needs_the_start_at_the_references_velocity() -> None:
    """The truth the hint states: from rest the paper's ftc stops at once; at qdot_d(0) or a low gamma it runs."""
    rest = scenario_with(arm_plant__initial_velocities=[0.0, 0.0])
    assert paper().plant.initial_state[2:] == reference_velocity_at_start(paper()) == (0.5, 0.5)
    simulate(paper(), "ftc")
    with pytest.raises(SimulationError) as stopped:
        simulate(rest, "ftc")
    assert stopped.value.unsafe and stopped.value.at is not None and stopped.value.at <= START_STEPS_S
    simulate(scenario_with(arm_plant__initial_velocities=[0.0, 0.0], ftc_controller__gamma=[5.0, 5.0]), "ftc")


@pytest.mark.unit
def test_the_hint_names_the_start_mismatch_and_gamma_only_for_an_early_stop() -> None:
    rest = scenario_with(arm_plant__initial_velocities=[0.0, 0.0])
    hint = early_stop_hint(rest, "ftc", 0.004)
    assert hint is not None
    assert "initial_velocities [0, 0] vs qdot_d(0) [0.5, 0.5]" in hint and "gamma = [50, 50]" in hint
    assert "initial_positions" not in hint  # q(0) = q_d(0) = 0
    assert "start at the reference (initial_velocities: [0.5, 0.5] on arm_plant) or lower gamma" in hint
    assert "gamma" not in (early_stop_hint(rest, "ctc", 0.004) or "no hint")
    assert early_stop_hint(rest, "ftc", 4.3) is None  # a late stop has other causes
    assert early_stop_hint(paper(), "ftc", 0.004) is None  # started at the reference
    moved = scenario_with(arm_plant__initial_positions=[0.1, 0.0])
    assert "initial_positions [0.1, 0] vs q_d(0) [0, 0]" in (early_stop_hint(moved, "ftc", 0.0) or "")


@pytest.mark.unit
def test_ftc_arm_sim_from_rest_names_the_cause(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = from_rest_yaml(tmp_path)
    assert main(["sim", "--config", str(path), "--controller", "ftc", "ctc"]) == 1
    err = capsys.readouterr().err
    line = next(x for x in err.splitlines() if x.startswith("ftc_arm sim: error: ftc:"))
    assert "the run stopped at t = 0.004 s: the plant refuses its command" in line
    hint = early_stop_hint(load_scenario(path), "ftc", 0.004)
    assert hint is not None and line.endswith(f"; {hint}")


@pytest.mark.unit
def test_ftc_arm_run_adds_the_same_hint_to_the_plants_stop(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """The graph stands in: its plant's stall alarm at sim t = 0, as a run from rest ends (no node started)."""
    from ftc_arm_ros import graph

    alarm = ("arm_plant: commands: stalled: the answer to the state at t = 0.004 s was refused: command "
             "[449.27, -1329.52] beyond max_command 1000 N m")

    def plant_stalls(*args: Any, **kwargs: Any) -> Any:
        progress = args[2]
        progress.sim_time, progress.alarm = 0.0, alarm
        raise graph.GraphError(alarm)

    monkeypatch.setattr(graph, "run_processes", plant_stalls)
    path = from_rest_yaml(tmp_path)
    assert main(["run", "--config", str(path), "--controller", "ftc", "--out", str(tmp_path / "run")]) == 2
    hint = early_stop_hint(load_scenario(path), "ftc", 0.0)
    assert hint is not None and f"; {hint}" in capsys.readouterr().err
