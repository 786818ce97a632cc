"""ftc_rls, the least-squares effectiveness estimate: the issue's targets against ftc, and what the fit knows.

The targets compare two laws on one scenario with the same Lambda, Ks and Gamma; the truths
they are held to (alpha, the bias) are the plant's, set in the scenario, not computed by the law.
"""

from __future__ import annotations

import functools
import json
from typing import Any, NamedTuple

import numpy as np
import pytest

from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.metrics import report
from ftc_arm_ros.core.simulation import SimulationResult, make_controller, make_plant, simulate
from ftc_arm_ros.core.single import SingleLaw

from .conftest import scenario_with

pytestmark = pytest.mark.unit

FAULT_TIME = 4.0


@functools.cache
def paper_run(controller: str) -> SimulationResult:
    return simulate(scenario_with(), controller)


def metrics(result: SimulationResult) -> dict[str, Any]:
    tr = result.trace
    return report(result.controller, tr.t, tr.q, tr.q_ref, tr.qdot, tr.qdot_ref, tr.alpha_hat, tr.alpha,
                  FAULT_TIME, result.exec_time_s)


def test_on_the_paper_fault_the_estimate_is_twice_as_accurate_as_ftc_and_settles_no_later() -> None:
    ours: dict[str, Any] = metrics(paper_run("ftc_rls"))
    theirs: dict[str, Any] = metrics(paper_run("ftc"))
    for j in range(2):
        assert ours["alpha_mae"][j] <= 0.5 * theirs["alpha_mae"][j]
        assert ours["alpha_settling_s"][j] is not None
        assert ours["alpha_settling_s"][j] <= theirs["alpha_settling_s"][j]
    assert ours["rmse_q"] <= theirs["rmse_q"]
    assert ours["peak_q"] <= theirs["peak_q"]


def test_after_the_fault_the_estimate_never_falls_more_than_0_1_below_the_true_alpha() -> None:
    tr = paper_run("ftc_rls").trace
    after = tr.t >= FAULT_TIME
    assert np.max(tr.alpha[after] - tr.alpha_hat[after]) < 0.1
    ftc = paper_run("ftc").trace  # the dip the issue names: the paper's law undershoots by more
    assert np.max(ftc.alpha[after] - ftc.alpha_hat[after]) > 0.1


def test_the_estimate_ends_at_the_true_alpha_of_the_plant() -> None:
    tr = paper_run("ftc_rls").trace
    end = tr.t >= 8.0
    np.testing.assert_allclose(tr.alpha_hat[end].mean(axis=0), (0.5, 0.7), atol=2e-3)


def rls_law(scenario: Scenario) -> SingleLaw:
    return make_controller(scenario.controller, "ftc_rls")


class Run(NamedTuple):
    law: SingleLaw
    commands: list[tuple[float, ...]]
    resets: list[int]
    """Per joint, the samples whose fit went back to the start covariance (the error beyond its
    threshold for ``reset_steps`` samples in a row: the run length hit the count)."""


def step_by_step(scenario: Scenario, swap_at: int | None = None) -> Run:
    """Drive the law with the core plant by hand; at ``swap_at`` continue with a fresh law restored
    from the running one's checkpoint (through JSON, as a node's checkpoint file holds it)."""
    law = rls_law(scenario)
    plant = make_plant(scenario)
    dt, commands = scenario.plant.dt, []
    resets = np.zeros(2, dtype=int)
    for k in range(scenario.steps + 1):
        if k == swap_at:
            resumed = rls_law(scenario)
            resumed.restore(json.loads(json.dumps(law.snapshot())))
            law = resumed
        u = law.command(k * dt, plant.x, scenario.trajectory.sample(k * dt))
        resets += law.law._over[0] == scenario.controller.rls.reset_steps  # type: ignore[attr-defined]
        commands.append(u)
        plant.step(u)
    return Run(law, commands, resets.tolist())


def quiet(**overrides: object) -> Scenario:
    """The paper scenario without the disturbance, over 6 s."""
    return scenario_with(arm_plant__disturbance_amplitude=[0.0, 0.0], trajectory_generator__duration=6.0,
                         **overrides)


def test_under_a_bias_fault_the_fit_predicts_the_torque_the_plant_delivers() -> None:
    # alpha and b are told apart only as far as the command varies (joint 2's barely does on this
    # trajectory), so the claim is about their sum: the torque each actuator gave.
    scenario = quiet(fault_injector__profile="bias", fault_injector__bias=[0.3, -0.2],
                     fault_injector__alpha_fault=[0.8, 1.0])
    law = rls_law(scenario)
    plant = make_plant(scenario)
    dt = scenario.plant.dt
    misses = []
    for k in range(scenario.steps + 1):
        u = law.command(k * dt, plant.x, scenario.trajectory.sample(k * dt))
        delivered = plant.step(u)
        assert delivered is not None
        if k * dt >= 5.0:
            bias_hat = law.law._bias[0]  # type: ignore[attr-defined]
            predicted = [law.alpha_hat[i] * u[i] + bias_hat[i] for i in range(2)]
            misses.append([abs(predicted[i] - delivered.tau[i]) for i in range(2)])
    floor = scenario.controller.rls.reset_floor  # N m: what the law calls noise
    assert np.mean(misses) < floor and np.max(misses) < 2 * floor  # (the fit sees u through its filter)


def test_a_healthy_arm_never_resets_the_fit_and_a_fault_resets_each_faulted_joint() -> None:
    healthy = step_by_step(quiet(fault_injector__fault_time=-1.0))
    assert healthy.resets == [0, 0]
    assert healthy.law.alpha_hat == (1.0, 1.0)  # the projection's upper bound: alpha lies in (0, 1]
    one = step_by_step(quiet(fault_injector__alpha_fault=[0.5, 1.0]))
    assert one.resets[0] >= 1 and one.resets[1] == 0


def test_a_checkpointed_law_continues_as_if_never_stopped() -> None:
    scenario = quiet()
    whole = step_by_step(scenario).commands
    resumed = step_by_step(scenario, swap_at=4100).commands  # mid-transient, 0.1 s after the fault
    assert resumed == whole


def test_the_command_limit_clips_and_holds_the_integral() -> None:
    scenario = quiet(ftc_controller__torque_limit=[5.0, 5.0])
    commands = np.array(step_by_step(scenario).commands)
    assert np.abs(commands).max() <= 5.0
    assert (np.abs(commands[:, 0]) == 5.0).sum() > 0  # clipped: joint 1 needs about 13 N m after the fault
