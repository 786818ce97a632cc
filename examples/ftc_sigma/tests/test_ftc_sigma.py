"""ftc_sigma against ftc on the paper scenario: sigma = 0 is ftc to the bit, sigma > 0 pulls alpha_hat toward 1.

Needs the package installed where ftc_arm_ros finds its entry point (``pip install -e
examples/ftc_sigma``, or ``pip install --target DIR`` and ``PYTHONPATH=DIR``); then
``pytest examples/ftc_sigma/tests``. Each run is the full 10 s paper scenario (fault alpha =
[0.5, 0.7] at 4 s) on the offline core, a fraction of a second.
"""

from __future__ import annotations

import copy
import dataclasses
from functools import cache
from typing import Any

import numpy as np
import pytest
import yaml

from ftc_arm_ros.core import default_config_path
from ftc_arm_ros.core.config import Scenario, scenario_from_mapping, section_node
from ftc_arm_ros.core.registry import registry
from ftc_arm_ros.core.simulation import simulate
from ftc_arm_ros.core.trace import Trace

STEADY_FROM = 6.0
"""s: 2 s after the fault, alpha_hat has long settled (Table 2: 0.03 s) and the leakage (time constant
1 / (sigma gamma) = 2 s at the default) has acted; the window [6, 10] s averages the disturbance."""
SIGMAS = (0.0, 0.003, 0.01, 0.03, 0.1)


@pytest.fixture(scope="module", autouse=True)
def installed() -> None:
    """Fail at once, saying how to install it, where the registry does not find the law."""
    if "ftc_sigma" not in registry().names():
        pytest.fail("ftc_sigma is not installed where ftc_arm_ros finds laws: pip install -e examples/ftc_sigma "
                    f"(or --target DIR and PYTHONPATH=DIR); broken: {dict(registry().broken)}")


@cache
def _document() -> dict[str, Any]:
    doc: dict[str, Any] = yaml.safe_load(default_config_path().read_text())  # the package's config/paper.yaml
    return doc


def scenario(plant: dict[str, Any] | None = None, **controller: Any) -> Scenario:
    """The paper scenario with these ftc_controller (and arm_plant) values."""
    doc = copy.deepcopy(_document())
    for key, body in doc.items():
        values = {"ftc_controller": controller, "arm_plant": plant or {}}.get(section_node(key), {})
        body["ros__parameters"].update(values)
    return scenario_from_mapping(doc, "test_ftc_sigma")


@cache
def run(sigma: float | None, law: str = "ftc_sigma") -> Trace:
    """The paper run of ``law`` with ``sigma`` on both joints (None: the default), once per process."""
    extra: dict[str, Any] = {} if sigma is None else {"sigma": [sigma, sigma]}
    return simulate(scenario(**extra), law).trace


def steady(trace: Trace) -> Any:
    """The samples of the steady post-fault window."""
    return trace.t >= STEADY_FROM


@pytest.mark.parametrize("limit", [None, [16.0, 2.2]], ids=["paper", "torque_limit"])
def test_sigma_zero_is_ftc_to_the_bit(limit: list[float] | None) -> None:
    """Every recorded array of the run equal, also where the anti-windup clips the command and holds alpha_hat."""
    values: dict[str, Any] = {} if limit is None else {"torque_limit": limit}
    ftc = simulate(scenario(plant=values, **values), "ftc").trace
    ours = simulate(scenario(plant=values, sigma=[0.0, 0.0], **values), "ftc_sigma").trace
    for field in dataclasses.fields(Trace):
        assert np.array_equal(getattr(ours, field.name), getattr(ftc, field.name)), field.name
    if limit is not None:  # the limit was reached on both joints: the clipped branch ran
        assert np.all(np.sum(np.abs(ftc.u) == limit, axis=0) > 0)


def test_the_default_sigma_is_not_ftc() -> None:
    """Without sigma in the config the law leaks at its documented default, 0.01 per joint."""
    assert not np.array_equal(run(None).alpha_hat, run(0.0, "ftc").alpha_hat)
    assert np.array_equal(run(None).alpha_hat, run(0.01).alpha_hat)  # the documented default


def test_more_leakage_pulls_alpha_hat_closer_to_one() -> None:
    """After the fault the steady alpha_hat rises toward 1 with sigma on both joints; before it, it wanders less."""
    means = np.array([np.mean(run(s).alpha_hat[steady(run(s))], axis=0) for s in SIGMAS])
    assert np.all(np.diff(means, axis=0) > 0) and np.all(means < 1.0), means
    pre = [np.mean(np.abs(1.0 - run(s).alpha_hat[(run(s).t > 0.5) & (run(s).t < 4.0)]), axis=0) for s in SIGMAS]
    assert np.all(pre[-1] < pre[0]), pre


@pytest.mark.parametrize("sigma", [0.01, 0.03, 0.1])
def test_the_steady_state_is_the_leakage_equilibrium(sigma: float) -> None:
    """alpha_hat steady: Gamma <u s> = sigma Gamma <alpha_hat - 1>, s recomputed from the trace, not the law.

    And the bias that equilibrium needs: with M sdot negligible on average, Ks s = -(alpha_hat - alpha) u + d,
    so <u s> = sigma (alpha_hat - 1) gives alpha_hat - alpha = (Ks sigma (1 - alpha_hat) + <d u>) / <u^2>;
    the <d u> part is ftc's own bias (sigma = 0), the rest the leakage's, to the 20 % the averaging leaves.
    """
    trace, ftc = run(sigma), run(0.0)
    lam, ks = scenario().controller.gains.lam, scenario().controller.gains.ks
    w = steady(trace)
    s = (trace.qdot_measured - trace.qdot_ref) + np.array(lam) * (trace.q_measured - trace.q_ref)
    us, a = np.mean(trace.u[w] * s[w], axis=0), np.mean(trace.alpha_hat[w], axis=0)
    assert us == pytest.approx(sigma * (a - 1.0), rel=0.03)
    bias = a - np.mean(ftc.alpha_hat[steady(ftc)], axis=0)
    predicted = np.array(ks) * sigma * (1.0 - a) / np.mean(trace.u[w] ** 2, axis=0)
    assert np.all((bias > 0.8 * predicted) & (bias < 1.4 * predicted)), (bias, predicted)
