"""The paper scenario: calibration of the baseline and the FTC figures the issue demands."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from ftc_arm_ros.analysis.paper import TABLE2_MAE, TABLE2_SETTLING_S, TABLE3
from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.errors import SimulationError
from ftc_arm_ros.core.simulation import result_report, simulate

from .conftest import scenario_with

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def reports(paper: Scenario) -> dict[str, dict[str, Any]]:
    return {c: result_report(simulate(paper, c), paper.fault.fault_time) for c in ("ctc", "ftc")}


@pytest.mark.parametrize("key", ["rmse_q", "peak_q", "ss_mae_q"])
def test_no_ftc_baseline_lands_within_30_percent_of_the_paper(reports: dict[str, Any], key: str) -> None:
    paper_value = getattr(TABLE3["ctc"], key)
    assert reports["ctc"][key] == pytest.approx(paper_value, rel=0.30)


@pytest.mark.parametrize("key", ["rmse_q", "peak_q", "ss_mae_q"])
def test_ftc_meets_or_beats_the_paper(reports: dict[str, Any], key: str) -> None:
    assert reports["ftc"][key] <= getattr(TABLE3["ftc"], key)


def test_ftc_estimation_meets_or_beats_table_2(reports: dict[str, Any]) -> None:
    rep = reports["ftc"]
    for j in range(2):
        assert rep["alpha_settling_s"][j] is not None
        assert rep["alpha_settling_s"][j] <= TABLE2_SETTLING_S[j]
        assert rep["alpha_mae"][j] <= TABLE2_MAE[j]


def test_fault_takes_effect_at_the_first_step_at_or_after_t_f(paper: Scenario) -> None:
    tr = simulate(paper, "ctc").trace
    k = int(np.argmax(tr.alpha[:, 0] < 1.0))
    assert tr.t[k] >= 4.0 > tr.t[k - 1]
    np.testing.assert_array_equal(tr.alpha[k:], np.tile([0.5, 0.7], (tr.t.size - k, 1)))


def test_applied_torque_is_alpha_times_command_plus_disturbance(paper: Scenario) -> None:
    tr = simulate(paper, "ftc").trace
    d1 = 0.05 * np.sin(3.0 * tr.t)
    d2 = 0.03 * np.sin(5.0 * tr.t)
    np.testing.assert_allclose(tr.tau, tr.alpha * tr.u + np.column_stack([d1, d2]), atol=1e-12)


def test_torque_limit_saturates_the_applied_torque() -> None:
    tr = simulate(scenario_with(arm_plant__torque_limit=[3.0, 0.0]), "ctc").trace
    assert np.max(np.abs(tr.tau[:, 0])) == pytest.approx(3.0)
    assert np.max(np.abs(tr.tau[:, 1])) > 0.0


def test_runs_are_deterministic_including_seeded_noise() -> None:
    sc = scenario_with(arm_plant__disturbance_noise_std=[0.02, 0.02], arm_plant__disturbance_seed=3)
    a, b = simulate(sc, "ftc").trace, simulate(sc, "ftc").trace
    np.testing.assert_array_equal(a.q, b.q)
    other = simulate(scenario_with(arm_plant__disturbance_noise_std=[0.02, 0.02],
                                   arm_plant__disturbance_seed=4), "ftc").trace
    assert not np.array_equal(a.q, other.q)


def test_divergence_is_reported_not_returned() -> None:
    sc = scenario_with(arm_plant__max_command=1e300)  # no command refused: the state itself runs away
    c = sc.controller
    wild = replace(sc, controller=replace(c, adaptation=replace(c.adaptation, gamma=(5000.0, 5000.0))))
    stopped = r"ftc: (the state diverged|its command is not finite) at t ="
    with pytest.raises(SimulationError, match=stopped) as diverged:
        simulate(wild, "ftc")  # a gain the schema refuses (docs/gain_bounds.md); the core runs it as given
    assert not diverged.value.unsafe and diverged.value.at is not None and diverged.value.at > 4.0


def test_a_command_beyond_max_command_stops_the_run_where_the_plant_would_refuse_it() -> None:
    sc = scenario_with()
    c = sc.controller
    wild = replace(sc, controller=replace(c, adaptation=replace(c.adaptation, gamma=(5000.0, 5000.0))))
    with pytest.raises(SimulationError, match=r"the plant refuses its command .* beyond max_command 1000 N m") as exc:
        simulate(wild, "ftc")
    assert exc.value.unsafe and exc.value.at is not None
    k = round(exc.value.at / sc.plant.dt)
    shorter = simulate(replace(wild, duration=(k - 1) * sc.plant.dt), "ftc")  # up to the step before: runs
    assert abs(shorter.trace.u).max() <= 1000.0
