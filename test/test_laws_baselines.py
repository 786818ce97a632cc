"""ctc_i and ftc_i, the baselines with ftc_rls's integral: what they add to ctc and ftc, and nothing else.

Independent truths: with integral_gain 0 each is its parent law, float for float; under a constant
disturbance torque d on a held reference, ctc settles at the error d / (Ks Lambda) (M sdot + Ks s = d,
s = edot + Lambda e) and the integral takes it to zero.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.simulation import simulate

from .conftest import scenario_with

pytestmark = pytest.mark.unit

OFFSET = [0.3, -0.2]
D = (0.5, -0.2)
"""The constant disturbance, N m: sinusoids of frequency 0 and phase +-pi / 2, amplitudes |D|."""


def _without_integral(sc: Scenario, limit: tuple[float, float] = (0.0, 0.0)) -> Scenario:
    c = sc.controller
    return replace(sc, controller=replace(c, rls=replace(c.rls, integral_gain=(0.0, 0.0)), torque_limit=limit))


@pytest.mark.parametrize(("baseline", "parent", "limit"), [
    ("ctc_i", "ctc", (0.0, 0.0)), ("ftc_i", "ftc", (0.0, 0.0)),
    ("ftc_i", "ftc", (15.0, 2.0)),  # both clip and hold alpha_hat there (ctc reads no limit)
], ids=["ctc_i", "ftc_i", "ftc_i clipped"])
def test_without_its_integral_a_baseline_is_its_parent_law(baseline: str, parent: str,
                                                           limit: tuple[float, float]) -> None:
    sc = _without_integral(scenario_with(trajectory_generator__duration=6.0), limit)
    got, want = simulate(sc, baseline).trace, simulate(sc, parent).trace
    if limit[0] > 0.0:
        assert np.isclose(np.abs(want.u), limit).any()  # the clipped case does clip
    for field in ("u", "q", "qdot", "alpha_hat"):
        np.testing.assert_array_equal(getattr(got, field), getattr(want, field), err_msg=field)


def _held(**extra: Any) -> Scenario:
    values: dict[str, Any] = dict(
        trajectory_generator__amplitude=[0.0, 0.0], trajectory_generator__offset=OFFSET,
        arm_plant__initial_positions=OFFSET, arm_plant__initial_velocities=[0.0, 0.0],
        arm_plant__disturbance_amplitude=[abs(d) for d in D], arm_plant__disturbance_frequency=[0.0, 0.0],
        arm_plant__disturbance_phase=[math.copysign(math.pi / 2, d) for d in D], fault_injector__fault_time=-1.0,
        trajectory_generator__duration=6.0)
    return scenario_with(**(values | extra))


def test_ctc_settles_at_d_over_ks_lambda_and_the_integral_removes_it() -> None:
    sc = _held()
    ks, lam = np.array(sc.controller.gains.ks), np.array(sc.controller.gains.lam)
    # the plant adds d to the torque: tau = u + d, so the error settles where Ks Lambda e = d
    ctc = simulate(sc, "ctc").trace
    np.testing.assert_allclose(ctc.q[-1] - ctc.q_ref[-1], np.array(D) / (ks * lam), rtol=1e-6)
    for law in ("ctc_i", "ftc_i"):
        tr = simulate(sc, law).trace
        assert np.abs(tr.q[-1] - tr.q_ref[-1]).max() < 1e-6 * np.abs(np.array(D) / (ks * lam)).max(), law


def test_the_integral_also_holds_the_arm_through_a_fault() -> None:
    sc = _held(fault_injector__fault_time=2.0)
    ks, lam = np.array(sc.controller.gains.ks), np.array(sc.controller.gains.lam)
    for law in ("ctc_i", "ftc_i"):
        tr = simulate(sc, law).trace
        assert np.abs(tr.q[-1] - tr.q_ref[-1]).max() < 1e-4 * np.abs(np.array(D) / (ks * lam)).max(), law
