"""The core plant: what each actuator fault does to the applied torque, refused steps, sensor noise."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from ftc_arm_ros.core.arm import ArmParams
from ftc_arm_ros.core.arms import analytic_arm
from ftc_arm_ros.core.faults import Disturbance, DisturbanceParams, timeline_from
from ftc_arm_ros.core.plant import Plant, SensorNoise, SensorNoiseParams
from ftc_arm_ros.core.simulation import simulate

from .conftest import scenario_with

pytestmark = pytest.mark.unit

DT = 1e-3


def plant(profile: str, noise: float = 0.0, limit: float = 0.0, **extra: Any) -> Plant:
    faults = timeline_from({"profile": profile, "fault_time": 0.005, "alpha_fault": (0.5, 0.7), **extra})
    noisy = Disturbance(DisturbanceParams(noise_std=(noise, noise)))
    return Plant(analytic_arm(ArmParams()), DT, (limit, limit), noisy, faults, (0.0, 0.0, 0.0, 0.0))


def command(k: int) -> tuple[float, float]:
    return (3.0 + math.sin(k), -2.0 + math.cos(k))


def test_a_bias_adds_its_torque_to_what_the_faulted_actuator_delivers() -> None:
    p = plant("bias", bias=[2.0, -1.0])
    for k in range(10):
        u = command(k)
        a = p.step(u)
        assert a is not None
        bias = (2.0, -1.0) if k >= 5 else (0.0, 0.0)
        alpha = (0.5, 0.7) if k >= 5 else (1.0, 1.0)
        assert a.tau == (alpha[0] * u[0] + bias[0], alpha[1] * u[1] + bias[1])


def test_a_stuck_actuator_keeps_delivering_its_last_output_whatever_it_is_commanded() -> None:
    p = plant("stuck", stuck_joints=[0, 1])
    delivered = []
    for k in range(12):
        a = p.step(command(k))
        assert a is not None
        delivered.append(a.tau)
    before = delivered[4]  # the last step before the fault at 5 ms
    assert all(tau[1] == before[1] for tau in delivered[5:])
    assert all(tau[0] == 0.5 * command(k)[0] for k, tau in enumerate(delivered) if k >= 5)  # joint 1 stays faulted
    assert len({tau[1] for tau in delivered[:5]}) == 5  # it did follow its command until then


def test_a_refused_step_changes_nothing_and_its_retry_draws_the_same_noise() -> None:
    p = plant("step", noise=0.3, limit=1.0)
    for k in range(3):
        assert p.step(command(k)) is not None
    x, tau, k = p.x, p.tau, p.k
    expected = p.actuation(command(3))  # what the next step will do
    model = p.model

    class Runaway:  # an arm whose dynamics blow up: the integration gives inf
        n, size = model.n, model.size

        def acceleration(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
            return np.full_like(q, math.inf)

    p.model = Runaway()  # type: ignore[assignment]
    assert p.step(command(3)) is None
    assert (p.x, p.tau, p.k) == (x, tau, k)
    p.model = model
    taken = p.step(command(3))
    assert taken == expected  # same disturbance draw, same saturation flags


def test_sensor_noise_is_seeded_per_step_with_the_asked_spread() -> None:
    params = SensorNoiseParams(position_std=(1e-3, 2e-3), velocity_std=(0.01, 0.02), seed=5)
    a, b = SensorNoise(params), SensorNoise(params)
    x = (0.1, 0.2, 0.3, 0.4)
    draws = np.array([a.measure(k, x) for k in range(20_000)]) - x
    np.testing.assert_array_equal([b.measure(k, x) for k in range(3)], draws[:3] + x)  # the same seed
    again = SensorNoise(params)
    first = again.measure(0, x)
    assert again.measure(0, x) == first  # the same step measured twice (a resent state): the same draw
    np.testing.assert_allclose(draws.std(axis=0), [1e-3, 2e-3, 0.01, 0.02], rtol=0.03)
    assert abs(draws.mean(axis=0) / draws.std(axis=0)).max() < 0.05
    assert SensorNoise(SensorNoiseParams()).measure(3, x) == x


def test_the_controller_sees_the_noise_and_the_metrics_see_the_arm() -> None:
    quiet = scenario_with(trajectory_generator__duration=1.0)
    noisy = scenario_with(trajectory_generator__duration=1.0, arm_plant__position_noise_std=[1e-3, 1e-3],
                          arm_plant__velocity_noise_std=[1e-2, 1e-2], arm_plant__noise_seed=3)
    q, n = simulate(quiet, "ftc").trace, simulate(noisy, "ftc").trace
    np.testing.assert_array_equal(q.q_measured, q.q)
    spread = (n.q_measured - n.q).std(axis=0)
    np.testing.assert_allclose(spread, [1e-3, 1e-3], rtol=0.1)
    assert not np.array_equal(n.u, q.u)  # the law acted on what it measured
    again = simulate(noisy, "ftc").trace
    np.testing.assert_array_equal(again.q, n.q)  # the same seed, the same run
