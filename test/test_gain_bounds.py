"""Upper bounds of the controller gains (docs/gain_bounds.md): refused above, stable at, divergent beyond.

The bounds live in the schema (core/params.py), so the loader, the nodes and the fault CLI
refuse the same values with the same words. The runs here check the measurement behind each
bound on the paper scenario: at the bound the law stays finite and usable, and at the value
the measurement found divergent (set past the schema with dataclasses.replace) it does not.

``python -m test.test_gain_bounds`` repeats the measurement (a few minutes on one CPU).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from typing import Any

import numpy as np
import pytest
from rclpy.parameter import Parameter

from ftc_arm_ros.core.config import Scenario, load_scenario
from ftc_arm_ros.core.errors import ConfigError, SimulationError
from ftc_arm_ros.core.params import PLANT_PARAMS, ParamSpec, validate
from ftc_arm_ros.core.schema import CONTROLLER_PARAMS
from ftc_arm_ros.core.simulation import simulate

from .conftest import PAPER_YAML, scenario_with

pytestmark = pytest.mark.graph

SPECS = {s.name: s for s in CONTROLLER_PARAMS}
MAX_COMMAND = float(next(s for s in PLANT_PARAMS if s.name == "max_command").default)  # type: ignore[arg-type]
"""arm_plant drops commands above this (N m): a law that needs more is unusable in the graph."""
MAX_ERROR = 0.5
"""rad: a tracking error as large as the reference's amplitude means tracking is lost."""

FIELDS: dict[str, tuple[tuple[str, str], ...]] = {
    "gamma": (("adaptation", "gamma"),),
    "lambda": (("gains", "lam"), ("mrac", "lam")),
    "ks": (("gains", "ks"),),
    "pid_kp": (("pid", "kp"),),
    "pid_ki": (("pid", "ki"),),
    "pid_kd": (("pid", "kd"),),
    "mrac_gamma": (("mrac", "gamma"),),
    "mrac_model_frequency": (("mrac", "model_frequency"),),
    "smc_lambda": (("ftsmc", "lam"),),
    "smc_k1": (("ftsmc", "k1"),),
    "smc_k2": (("ftsmc", "k2"),),
    "integral_gain": (("rls", "integral_gain"),),
}
"""Each bounded ftc_controller gain and where the loader puts it in ControllerConfig."""
GAINS = tuple(FIELDS)

LAWS: dict[str, tuple[str, ...]] = {
    "gamma": ("ftc",), "lambda": ("ftc", "ctc", "mrac_pid"), "ks": ("ftc", "ctc"),
    "pid_kp": ("pid_fc", "mrac_pid"), "pid_ki": ("pid_fc", "mrac_pid"), "pid_kd": ("pid_fc", "mrac_pid"),
    "mrac_gamma": ("mrac_pid",), "mrac_model_frequency": ("mrac_pid",), "integral_gain": ("ftc_rls",),
    "smc_lambda": ("ftsmc_fc",), "smc_k1": ("ftsmc_fc",), "smc_k2": ("ftsmc_fc",),
}
"""The laws that read each gain (what the measurement sweeps)."""

Value = float | tuple[float, float]

DIVERGENT: list[tuple[str, str, Value]] = [
    ("gamma", "ftc", (50.0, 450.0)),  # joint 2 from 410 with joint 1 shipped
    ("gamma", "ftc", (20.0, 300.0)),  # the worst joint-1 gain found: joint 2 from 282
    ("lambda", "ftc", (900.0, 5.0)),  # from 827
    ("ks", "ftc", (8.0, 25.0)),  # from 23.1
    ("pid_kp", "pid_fc", (40.0, 19000.0)),  # from 17800
    ("pid_ki", "pid_fc", (429.2, 40000.0)),  # from 38500
    ("pid_kd", "pid_fc", (10.43, 25.0)),  # from 23.3
    ("mrac_gamma", "mrac_pid", (300.0, 400.0)),  # from 386
    ("mrac_model_frequency", "mrac_pid", 750.0),  # from 717
    ("smc_lambda", "ftsmc_fc", (40.0, 2100.0)),  # from 1983
    ("smc_k1", "ftsmc_fc", (0.0, 2100.0)),  # from 1958
    ("smc_k2", "ftsmc_fc", (1300.0, 20.0)),  # peak |u| past max_command from 1231
    ("integral_gain", "ftc_rls", (10000.0, 30000.0)),  # joint 2 from about 25000
]
"""Values docs/gain_bounds.md found divergent (others shipped), a little above the onset."""

AT_BOUND: list[tuple[str, str, int | None]] = [
    ("gamma", "ftc", None), ("lambda", "ftc", None), ("lambda", "ctc", None),
    ("ks", "ftc", None), ("ks", "ctc", None),
    ("pid_kp", "pid_fc", None), ("pid_kp", "mrac_pid", None),
    ("pid_ki", "pid_fc", 1), ("pid_ki", "mrac_pid", None), ("pid_kd", "pid_fc", None),
    ("mrac_gamma", "mrac_pid", None), ("mrac_model_frequency", "mrac_pid", None),
    ("smc_lambda", "ftsmc_fc", None), ("smc_k1", "ftsmc_fc", None), ("smc_k2", "ftsmc_fc", None),
    ("gamma", "ftc_rls", None), ("lambda", "ftc_rls", None), ("ks", "ftc_rls", None),
    ("integral_gain", "ftc_rls", None),
]
"""(gain, law, joint) set to the bound (None: both joints, or the scalar). Left out, as the doc
says: lambda and pid_kd at their bounds with mrac_pid, pid_ki at its bound on joint 1."""


@functools.cache
def paper() -> Scenario:
    return load_scenario(PAPER_YAML)


def shipped(name: str) -> Value:
    """The gain's value in config/paper.yaml, as the loader made it."""
    field, sub = FIELDS[name][0]
    value: Value = getattr(getattr(paper().controller, field), sub)
    return value


def with_gain(scenario: Scenario, name: str, value: Value) -> Scenario:
    """The scenario with one gain replaced past the schema (as tools/tune_comparison.py does)."""
    c = scenario.controller
    for field, sub in FIELDS[name]:
        c = dataclasses.replace(c, **{field: dataclasses.replace(getattr(c, field), **{sub: value})})
    return dataclasses.replace(scenario, controller=c)


def blows_up(scenario: Scenario, law: str) -> str | None:
    """Why a run is unusable (diverged, commands the plant drops, tracking lost), or None."""
    try:
        trace = simulate(scenario, law).trace
    except SimulationError as exc:
        return str(exc)
    peak_u, error = float(np.abs(trace.u).max()), float(np.abs(trace.q - trace.q_ref).max())
    if peak_u > MAX_COMMAND:
        return f"peak |u| {peak_u:.3g} N m > max_command {MAX_COMMAND:g}"
    if error > MAX_ERROR:
        return f"max |q - q_d| {error:.3g} rad > {MAX_ERROR:g}"
    return None


def bound(name: str) -> float:
    high = SPECS[name].high
    assert high is not None, f"ftc_controller.{name} has no upper bound in the schema"
    return high


def at(name: str, value: float, joint: int | None = None, other: float | None = None) -> Value:
    """``value`` on ``joint`` (None: on both, or the scalar), the other joint as shipped or ``other``."""
    base = shipped(name)
    if isinstance(base, float):
        return value
    if joint is None:
        return (value, value)
    pair = list(base) if other is None else [other, other]
    pair[joint] = value
    return (pair[0], pair[1])


def as_yaml(value: Value) -> Any:
    return list(value) if isinstance(value, tuple) else value


@pytest.mark.parametrize("name", GAINS)
def test_a_gain_above_its_bound_is_refused_by_the_schema_naming_it_and_the_bound(name: str) -> None:
    spec: ParamSpec = SPECS[name]
    high = bound(name)
    for above in (high * 1.01, 1e308):
        with pytest.raises(ConfigError) as refused:
            validate(spec, as_yaml(at(name, above, 0)), "ftc_controller.")
        message = str(refused.value)
        assert message.startswith(f"ftc_controller.{name}: ") and "out of range" in message
        assert f"<= {high:g}" in message
    validate(spec, as_yaml(at(name, high)), "ftc_controller.")  # the bound itself is allowed


@pytest.mark.parametrize("name", GAINS)
def test_the_loader_refuses_a_gain_above_its_bound(name: str) -> None:
    high = bound(name)
    with pytest.raises(ConfigError, match=rf"ftc_controller\.{name}: .*out of range.*<= {high:g}"):
        scenario_with(**{f"ftc_controller__{name}": as_yaml(at(name, 1e308, 1))})


def test_the_controller_node_refuses_a_gain_above_its_bound_at_run_time(context: Any) -> None:
    from ftc_arm_ros.nodes.ftc_controller import FtcControllerNode

    ctrl = FtcControllerNode(context=context)  # the schema's defaults: every one within its bound
    before = dict(ctrl.params.values)
    for name, value in (("gamma", [1e308, 1.0]), ("smc_k2", [10.0, 1e4]), ("mrac_model_frequency", 1e4)):
        result = ctrl.set_parameters([Parameter(name, value=value)])[0]  # type: ignore[no-untyped-call]
        assert not result.successful, f"{name} = {value} was accepted"
        assert name in result.reason and f"{bound(name):g}" in result.reason, result.reason
    assert ctrl.params.values == before


@pytest.mark.parametrize(("name", "law", "joint"), AT_BOUND, ids=[f"{n}-{law}" for n, law, _ in AT_BOUND])
def test_a_gain_at_its_bound_runs_the_paper_scenario(name: str, law: str, joint: int | None) -> None:
    value = at(name, bound(name), joint)
    scenario = scenario_with(**{f"ftc_controller__{name}": as_yaml(value)})  # the loader accepts it
    loaded, wanted = scenario.controller, with_gain(paper(), name, value).controller
    assert dataclasses.replace(loaded, law_params=()) == dataclasses.replace(wanted, law_params=())  # law_params: again
    assert dict(loaded.law_params)[name] == (tuple(value) if isinstance(value, list) else value)
    assert blows_up(scenario, law) is None


@pytest.mark.parametrize(("law", "gains"), [
    ("ftc", {"lambda": 400.0, "ks": 10.0, "gamma": 100.0}), ("ctc", {"lambda": 400.0, "ks": 10.0}),
    ("ftsmc_fc", {"smc_lambda": 500.0, "smc_k1": 500.0, "smc_k2": 500.0}),
])
def test_a_laws_gains_all_at_their_bounds_together_still_run(law: str, gains: dict[str, float]) -> None:
    assert all(bound(n) == v for n, v in gains.items())
    assert blows_up(scenario_with(**{f"ftc_controller__{n}": [v, v] for n, v in gains.items()}), law) is None


@pytest.mark.parametrize(("name", "law", "value"), DIVERGENT, ids=[f"{n}-{v}" for n, _, v in DIVERGENT])
def test_the_measured_divergent_value_is_above_the_bound_and_diverges(name: str, law: str, value: Value) -> None:
    high = bound(name)
    assert max(value if isinstance(value, tuple) else (value,)) > high
    assert blows_up(with_gain(paper(), name, value), law) is not None


def measure(name: str, law: str, joint: int | None, other: float | None = None) -> str:
    """The onset of trouble for one gain: up from its shipped value by 10^(1/8), then bisected to 2 %.

    ``other``: the other joint's value instead of the shipped one.
    """
    base = paper()
    start = shipped(name)
    ok = max(float(start if isinstance(start, float) else start[joint or 0]), 1.0)
    if blows_up(with_gain(base, name, at(name, ok, joint, other)), law):
        return f"bad already at {ok:g}"
    bad = ok
    why = None
    while why is None and bad < 1e7:
        ok, bad = bad, bad * 10 ** 0.125
        why = blows_up(with_gain(base, name, at(name, bad, joint, other)), law)
    if why is None:
        return f"fine up to {ok:.4g}"
    while bad / ok > 1.02:
        mid = math.sqrt(ok * bad)
        w = blows_up(with_gain(base, name, at(name, mid, joint, other)), law)
        if w:
            bad, why = mid, w
        else:
            ok = mid
    return f"fine at {ok:.4g}, bad at {bad:.4g}: {why.split(';')[0]}"


if __name__ == "__main__":
    for gain in sys.argv[1:] or GAINS:
        for law in LAWS[gain]:
            for j in (None,) if gain == "mrac_model_frequency" else (0, 1):
                where = "" if j is None else f" joint {j + 1}"
                print(f"{gain}{where}, {law}: {measure(gain, law, j)}", flush=True)
        if gain == "gamma":  # joint 2's onset depends on joint 1's gain: the worst one sets the bound
            for g1 in (0.1, 1.0, 3.0, 5.0, 10.0, 20.0, 30.0, 100.0, 200.0):
                print(f"gamma joint 2 with joint 1 at {g1:g}, ftc: {measure(gain, 'ftc', 1, g1)}", flush=True)
