"""The noise rule (core/noise.py): a plant drawing step by step and the batch drawing ahead see numpy's own numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ftc_arm_ros.core import noise
from ftc_arm_ros.core.faults import Disturbance, DisturbanceParams
from ftc_arm_ros.core.noise import NoiseStream
from ftc_arm_ros.core.plant import SensorNoise, SensorNoiseParams

pytestmark = pytest.mark.unit


def per_step(seed: int, width: int, steps: int) -> np.ndarray:
    """The truth: one call of numpy's generator per step."""
    rng = np.random.default_rng(seed)
    return np.array([rng.standard_normal(width) for _ in range(steps)])


@pytest.mark.parametrize("width", [2, 4, 6])
def test_drawing_ahead_gives_the_numbers_of_one_draw_per_step(width: int) -> None:
    """Generator.standard_normal((m, w)) equals m draws of w, however the m steps are split."""
    one_by_one = per_step(7, width, 1000)
    np.testing.assert_array_equal(np.random.default_rng(7).standard_normal((1000, width)), one_by_one)
    ahead = np.random.default_rng(7)
    pieces = [ahead.standard_normal((m, width)) for m in (1, 99, 300, 600)]
    np.testing.assert_array_equal(np.concatenate(pieces), one_by_one)


def test_a_stream_of_several_runs_in_blocks_is_each_runs_draws_in_order(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(noise, "NOISE_LANE_STEPS", 66)  # blocks of 33 steps for two streams: refills within a take
    scale = np.array([[1e-3, 2e-3, 3e-3, 0.0], [1.0, 1.0, 1.0, 1.0]])
    stream = NoiseStream([11, 5], 4, scale, 250)
    got = np.concatenate([stream.take(m) for m in (10, 40, 200)])  # (steps, streams, width)
    np.testing.assert_array_equal(got[:, 0], scale[0] * per_step(11, 4, 250))
    np.testing.assert_array_equal(got[:, 1], per_step(5, 4, 250))


@pytest.mark.parametrize("joints", [2, 3, 7])
def test_sensor_noise_adds_std_times_one_draw_per_step_for_n_joints(joints: int) -> None:
    std_q, std_v = tuple(1e-3 * (i + 1) for i in range(joints)), tuple(1e-2 * (i + 1) for i in range(joints))
    sensor = SensorNoise(SensorNoiseParams(std_q, std_v, seed=3))
    x = tuple(0.1 * i for i in range(2 * joints))
    draws = per_step(3, 2 * joints, 20)
    for k in range(20):
        got = sensor.measure(k, x)
        assert sensor.measure(k, x) == got  # a resent step: the same draw
        want = [x[i] + (std_q + std_v)[i] * draws[k, i] for i in range(2 * joints)]
        assert list(got) == want


def test_a_noise_free_sensor_returns_the_truth_and_draws_nothing() -> None:
    sensor = SensorNoise(SensorNoiseParams((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), seed=3))
    assert sensor.measure(0, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)) == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def test_a_resumed_sensor_continues_the_stream() -> None:
    params = SensorNoiseParams((1e-3, 2e-3, 3e-3), (1e-2, 2e-2, 3e-2), seed=9)
    whole, first = SensorNoise(params), SensorNoise(params)
    x = (0.0,) * 6
    want = [whole.measure(k, x) for k in range(30)]
    got = [first.measure(k, x) for k in range(12)]
    resumed = SensorNoise(params)
    resumed.restore(first.snapshot())
    assert resumed.measure(11, x) == want[11]  # the latest draw came along
    got += [resumed.measure(k, x) for k in range(12, 30)]
    assert got == want


def test_a_sensor_scale_of_another_joint_count_is_refused() -> None:
    sensor = SensorNoise(SensorNoiseParams((1e-3, 1e-3), (1e-3, 1e-3), seed=0))
    with pytest.raises(ValueError, match="6 standard deviations for a stream of 4"):
        sensor.params = SensorNoiseParams((1e-3,) * 3, (1e-3,) * 3, seed=0)


@pytest.mark.parametrize("joints", [2, 3])
def test_the_disturbance_is_a_sine_plus_one_draw_per_taken_step(joints: int) -> None:
    amp = tuple(0.5 * (i + 1) for i in range(joints))
    freq = tuple(1.0 + i for i in range(joints))
    phase = tuple(0.1 * i for i in range(joints))
    std = tuple(0.01 * (i + 1) for i in range(joints))
    dist = Disturbance(DisturbanceParams(amp, freq, phase, std, seed=4))
    draws = per_step(4, joints, 10)
    for k in range(10):
        t = k * 0.001
        got = dist.at(t)
        assert dist.at(t) == got  # asked again before the step is taken: the same draw
        dist.commit()
        assert list(got) == [amp[i] * math.sin(freq[i] * t + phase[i]) + std[i] * draws[k, i] for i in range(joints)]


def test_a_resumed_disturbance_continues_the_stream() -> None:
    params = DisturbanceParams((0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.1, 0.2, 0.3), seed=2)
    whole, first = Disturbance(params), Disturbance(params)
    want = []
    for _ in range(20):
        want.append(whole.at(0.0))
        whole.commit()
    got = []
    for _ in range(7):
        got.append(first.at(0.0))
        first.commit()
    first.at(0.0)  # drawn, not yet taken: the resumed one must use it
    resumed = Disturbance(params)
    resumed.restore(first.snapshot())
    for _ in range(13):
        got.append(resumed.at(0.0))
        resumed.commit()
    assert got == want
