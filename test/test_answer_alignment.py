"""One alpha_hat over its references (a controller killed between the two) is found where it is.

The sequences are built from a known truth: step k answered with alpha_hat a_k (all distinct),
then a kill at step K in one of the ways the controller's publish order allows, with the
recorder's timestamps a step early here and there as a loaded recorder gives them.
"""

from __future__ import annotations

import numpy as np
import pytest

from ftc_arm_ros.analysis.runs import surplus_answer

pytestmark = pytest.mark.unit

STEP = 1_000_000
N = 400
K = 237


def _truth(seed: int) -> tuple[np.ndarray, np.ndarray, np.random.Generator]:
    rng = np.random.default_rng(seed)
    steps = np.arange(N, dtype=np.int64) * STEP
    alpha = np.column_stack([np.linspace(1.0, 0.5, N), np.linspace(1.0, 0.7, N)]) + rng.normal(0, 1e-3, (N, 2))
    return steps, alpha, rng


def _stamped(times: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    early = rng.random(times.size) < 0.2  # the recorder saw the answer before its state
    return np.where(early & (times > 0), times - STEP, times)


@pytest.mark.parametrize("seed", range(5))
def test_killed_before_the_command_the_step_answered_again_is_the_surplus(seed: int) -> None:
    steps, alpha, rng = _truth(seed)
    # alpha_hat(K) went out, then the kill; the plant sent state K again and it was answered again
    values = np.concatenate([alpha[:K + 1], alpha[K:]])
    times = np.concatenate([steps[:K + 1], steps[K:]])
    answered = steps.copy()  # one reference per step: the killed answer had none
    drop = surplus_answer(values, _stamped(times, rng), answered, steps)
    assert np.array_equal(np.delete(values, drop, axis=0), alpha)


@pytest.mark.parametrize("seed", range(5))
def test_killed_after_the_command_the_step_without_a_reference_is_the_surplus(seed: int) -> None:
    steps, alpha, rng = _truth(seed)
    # alpha_hat(K) and the command went out, the plant went on; step K has no reference
    values, times = alpha, steps
    answered = np.delete(steps, K)
    drop = surplus_answer(values, _stamped(times, rng), answered, steps)
    assert drop == K
    assert np.array_equal(np.delete(values, drop, axis=0), np.delete(alpha, K, axis=0))


def test_stopped_after_the_last_alpha_hat_the_last_is_the_surplus() -> None:
    steps, alpha, rng = _truth(7)
    answered = steps[:-1]
    assert surplus_answer(alpha, _stamped(steps, rng), answered, steps) == N - 1


def test_a_constant_stretch_is_aligned_either_way() -> None:
    steps, alpha, rng = _truth(3)
    alpha[100:300] = [1.0, 1.0]  # held at the bound: equal messages in a row before the kill too
    values = np.concatenate([alpha[:K + 1], alpha[K:]])
    times = np.concatenate([steps[:K + 1], steps[K:]])
    drop = surplus_answer(values, _stamped(times, rng), steps.copy(), steps)
    assert np.array_equal(np.delete(values, drop, axis=0), alpha)
