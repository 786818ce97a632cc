"""What the docs claim about the fault profiles, on the core (docs/faults.md, "What the laws make of each profile")."""

from __future__ import annotations

import pytest

from ftc_arm_ros.core.config import default_config_path, load_scenario
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.simulation import result_report, simulate

pytestmark = pytest.mark.unit


def rmse(profile: str, controller: str) -> float:
    scenario = load_scenario(default_config_path(f"faults/{profile}.yaml"))
    return float(result_report(simulate(scenario, controller), scenario.fault.fault_time)["rmse_q"])


def test_the_estimator_follows_a_drifting_fault_about_as_well_as_a_step() -> None:
    assert rmse("ramp", "ftc") < 1.5 * rmse("step", "ftc")
    assert rmse("ramp", "ftc") < 0.01 * rmse("ramp", "ctc")


def test_a_fault_that_comes_and_goes_costs_the_estimator_an_order_of_magnitude() -> None:
    assert rmse("intermittent", "ftc") > 5 * rmse("step", "ftc")


def test_a_bias_is_not_a_loss_of_effectiveness() -> None:
    ftc, ctc, pid = rmse("bias", "ftc"), rmse("bias", "ctc"), rmse("bias", "pid_fc")
    assert ftc > 0.8 * ctc  # the estimator buys almost nothing against no FTC
    assert pid < 0.2 * ftc  # the PID's integral removes a constant torque


def test_no_law_moves_a_joint_whose_actuator_is_stuck() -> None:
    assert min(rmse("stuck", "ftc"), rmse("stuck", "ctc")) > 0.3
    with pytest.raises(SimulationError) as exc:
        rmse("stuck", "ftsmc_fc")
    assert exc.value.unsafe  # it winds up until the plant refuses its command
