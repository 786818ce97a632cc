"""The fault detector: its torque balance, detection and isolation, what learning buys, batch and checkpoint."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from ftc_arm_ros.core.arm import ArmModel, ArmParams
from ftc_arm_ros.core.detector import (
    ERROR,
    OK,
    WARN,
    DetectorError,
    DetectorParams,
    FaultDetector,
    base_parameters,
    detection_metrics,
    regressor,
)
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.core.faults import timeline_from
from ftc_arm_ros.core.simulation import Trace, detect_trace, simulate

from .conftest import scenario_with

pytestmark = pytest.mark.unit

DT = 1e-3
NOMINAL = ArmModel(ArmParams())
PARAMS = DetectorParams()
FAULT_S = 4.0
LIGHTER: dict[str, Any] = {"arm_plant__link_masses": [0.8, 0.64], "arm_plant__link_lengths": [0.4, 0.32]}  # -20 % each
NOISE: dict[str, Any] = {"arm_plant__position_noise_std": [2e-4, 2e-4], "arm_plant__velocity_noise_std": [2e-3, 2e-3]}
HEALTHY: dict[str, Any] = {"fault_injector__fault_time": -1.0}

_traces: dict[str, Trace] = {}


def trace(duration: float = 5.0, /, **overrides: Any) -> Trace:
    """The FTC run of the paper scenario with ``overrides``, cut at ``duration`` s (simulated once)."""
    key = json.dumps([duration, sorted(overrides.items())])
    if key not in _traces:
        _traces[key] = simulate(replace(scenario_with(**overrides), duration=duration), "ftc").trace
    return _traces[key]


def samples(tr: Trace, start: int = 0, stop: int | None = None) -> Iterator[tuple[int, Any, Any, Any]]:
    """(t_ns, measured q, measured qdot, command applied since the previous row) of rows start..stop."""
    for k in range(start, len(tr.t) if stop is None else stop):
        yield round(float(tr.t[k]) * 1e9), tr.q_measured[k], tr.qdot_measured[k], tr.u[k - 1] if k else None


def low_pass(x: np.ndarray, bandwidth: float) -> np.ndarray:
    """The detector's filter written out on its own: y_0 = x_0, y_k = y_{k-1} + beta (x_k - y_{k-1})."""
    beta = 1.0 - math.exp(-bandwidth * DT)
    y = np.empty_like(x)
    y[0] = x[0]
    for k in range(1, len(x)):
        y[k] = y[k - 1] + beta * (x[k] - y[k - 1])
    return y


# --- the torque balance ----------------------------------------------------------------------


@pytest.mark.parametrize("coriolis", ["consistent", "paper"])
def test_the_regressor_times_the_base_parameters_is_the_arms_torque_balance(coriolis: str) -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        m1, m2, l1, l2 = rng.uniform(0.3, 2.0, 4)
        model = ArmModel(ArmParams(m1=m1, m2=m2, l1=l1, l2=l2, coriolis=coriolis))  # type: ignore[arg-type]
        theta, kc = base_parameters(model)
        q, v, acc = rng.uniform(-3, 3, (3, 4, 2))
        y = regressor(q, v, acc, np.full(4, kc))
        for b in range(4):
            m11, m12, m22, cq1, cq2, g1, g2 = model.terms(q[b, 0], q[b, 1], v[b, 0], v[b, 1])
            tau = (m11 * acc[b, 0] + m12 * acc[b, 1] + cq1 + g1, m12 * acc[b, 0] + m22 * acc[b, 1] + cq2 + g2)
            assert float(y[b, 0] @ theta) == pytest.approx(tau[0], rel=1e-12, abs=1e-12)
            assert float(y[b, 1] @ theta) == pytest.approx(tau[1], rel=1e-12, abs=1e-12)


# --- detection and isolation -----------------------------------------------------------------


def test_the_healthy_paper_arm_raises_nothing_and_looks_fully_effective() -> None:
    tr = trace(10.0, **HEALTHY)
    det = FaultDetector([NOMINAL], PARAMS, DT)
    alphas = []
    for t, q, v, u in samples(tr):
        det.update(t, q, v, u)
        assert det.level.max() == OK
        if det.learned and t > 0:
            alphas.append(det.estimated_alpha[0])
    a = np.array(alphas)
    assert not np.isnan(a).any()  # the commands stay above the floor: every sample is judged
    # What is left is the paper's unmodelled disturbance (0.05 and 0.03 N m) against commands of
    # about 7 and 0.7-1.6 N m.
    assert (np.abs(a - 1.0).max(axis=0) < [0.03, 0.06]).all()
    assert (np.abs(np.median(a, axis=0) - 1.0) < 0.02).all()
    assert (det.detected_at_ns == -1).all()


def test_the_paper_fault_is_detected_on_both_actuators_within_0_3_s() -> None:
    tr = trace()
    at = detect_trace(tr, NOMINAL, PARAMS, DT)
    scored = detection_metrics(at, scenario_with().fault, [round(t * 1e9) for t in tr.t])
    assert not scored.false_alarm
    assert scored.onset_s == [FAULT_S, FAULT_S]
    for delay in scored.detection_delay_s:
        assert delay is not None and 0.0 <= delay < 0.3


@pytest.mark.parametrize("alpha", [[0.5, 1.0], [1.0, 0.7]])
def test_only_the_faulted_actuator_is_flagged(alpha: list[float]) -> None:
    at = detect_trace(trace(**{"fault_injector__alpha_fault": alpha}), NOMINAL, PARAMS, DT)
    for i in range(2):
        if alpha[i] < 1.0:
            assert at[i] is not None and FAULT_S <= at[i] < FAULT_S + 0.3  # type: ignore[operator]
        else:
            assert at[i] is None


def test_learning_the_arm_is_what_keeps_a_20_percent_lighter_arm_from_raising_an_alarm() -> None:
    tr = trace(10.0, **HEALTHY, **LIGHTER)
    assert detect_trace(tr, NOMINAL, PARAMS, DT) == (None, None)
    against_nominal = FaultDetector([NOMINAL], replace(PARAMS, learning_time=0.0), DT)
    for row in samples(tr, 0, 200):
        against_nominal.update(*row)
    # The nominal model expects a heavier arm: each joint seems to get far more torque than commanded.
    # Tested from the first interval on (sample 1), so detected as soon as the hold allows: at sample hold_steps.
    assert (against_nominal.detected_at_ns[0] == against_nominal.hold_steps * 1_000_000).all()
    assert (against_nominal.estimated_alpha[0] > 1.4).all()


def test_learning_also_holds_with_sensor_noise_on_a_lighter_arm_and_the_fault_is_still_found() -> None:
    tr = trace(**NOISE, **LIGHTER)
    scored = detection_metrics(detect_trace(tr, NOMINAL, PARAMS, DT), scenario_with().fault,
                               [round(t * 1e9) for t in tr.t])
    assert not scored.false_alarm
    assert all(d is not None and d < 0.3 for d in scored.detection_delay_s)


def test_after_the_fault_the_estimated_effectiveness_is_what_the_plant_delivers() -> None:
    tr = trace()
    det = FaultDetector([NOMINAL], PARAMS, DT)
    # The plant's own record: the torque it applied against the command, through the same filter
    # (the row's u is applied up to the next row, so the detector's sample k pairs with row k - 1).
    delivered = low_pass(tr.tau, PARAMS.filter_bandwidth) / low_pass(tr.u, PARAMS.filter_bandwidth)
    checked = 0
    for k, (t, q, v, u) in enumerate(samples(tr)):
        det.update(t, q, v, u)
        if tr.t[k] >= FAULT_S + 0.3 and k % 50 == 0:
            est = det.estimated_alpha[0]
            np.testing.assert_allclose(est, tr.alpha[k - 1], atol=0.05)
            np.testing.assert_allclose(est, delivered[k - 1], atol=0.02)
            checked += 1
    assert checked >= 10


def test_an_intermittent_fault_stays_detected_when_it_switches_off() -> None:
    tr = trace(5.9, fault_injector__profile="intermittent", fault_injector__period=0.4, fault_injector__duty=0.5)
    det = FaultDetector([NOMINAL], PARAMS, DT)
    for t, q, v, u in samples(tr):
        det.update(t, q, v, u)
    assert tr.alpha[-1].tolist() == [1.0, 1.0]  # healthy again since 5.8 s
    assert det.level.tolist() == [[ERROR, ERROR]]
    assert all(s.message.startswith("fault detected at 4.") for s in det.statuses())


def test_statuses_say_learning_then_healthy_then_how_far_the_hold_is_then_detected() -> None:
    tr = trace()
    det = FaultDetector([NOMINAL], PARAMS, DT)
    assert det.hold_steps == round(PARAMS.hold_time / DT)
    seen: dict[int, list[tuple[int, str]]] = {0: [], 1: []}
    failing = [0, 0]  # consecutive WARN samples, counted here
    for t, q, v, u in samples(tr):
        det.update(t, q, v, u)
        for i, s in enumerate(det.statuses()):
            if not seen[i] or seen[i][-1][1].split(" for ")[0] != s.message.split(" for ")[0]:
                seen[i].append((t, s.message))
            failing[i] = failing[i] + 1 if s.level == WARN else 0
            if s.level == WARN:
                assert s.message == f"residual beyond threshold for {failing[i]} of {det.hold_steps} samples"
    for i in range(2):
        messages = [m for _, m in seen[i]]
        assert messages[0] == f"learning the healthy arm until {PARAMS.learning_time:.3f} s"
        assert messages[1] == "healthy"
        assert messages[-1].startswith("fault detected at 4.0")
        first_warn = next(t for t, m in seen[i] if m.startswith("residual"))
        at = int(det.detected_at_ns[0, i])
        assert f"{at / 1e9:.3f}" in messages[-1]
        if messages[-2].startswith("residual"):  # one uninterrupted hold: it took exactly hold_steps samples
            assert at - first_warn == (det.hold_steps - 1) * 1_000_000
    status = det.statuses()[0]
    assert status.level == ERROR and status.detected_at == det.detected_at_ns[0, 0] / 1e9
    assert status.estimated_alpha == pytest.approx(0.5, abs=0.05)


@pytest.mark.parametrize(("hold_time", "dt", "steps"), [
    (0.0, 1e-3, 1), (5e-4, 1e-3, 1), (0.03, 1e-3, 30), (0.0305, 1e-3, 31),
    (0.07, 0.01, 7),  # 0.07 / 0.01 is 7.000000000000001 in floats: still 7 samples
])
def test_the_hold_is_the_hold_time_in_whole_samples_rounded_up(hold_time: float, dt: float, steps: int) -> None:
    assert FaultDetector([NOMINAL], DetectorParams(hold_time=hold_time), dt).hold_steps == steps


# --- one implementation for one run and a batch, and its checkpoint -------------------------------


def test_a_batch_of_three_runs_computes_exactly_what_three_single_detectors_do() -> None:
    runs = [trace(), trace(**NOISE, **{"fault_injector__alpha_fault": [0.5, 1.0]}), trace(**LIGHTER)]
    models = [NOMINAL, ArmModel(ArmParams(coriolis="paper")), ArmModel(ArmParams(m1=1.1, l2=0.45))]
    batch = FaultDetector(models, PARAMS, DT)
    singles = [FaultDetector([m], PARAMS, DT) for m in models]
    streams = [samples(tr, 0, round(4.2 / DT)) for tr in runs]
    for rows in zip(*streams, strict=True):
        t = rows[0][0]
        batch.update(t, np.stack([r[1] for r in rows]), np.stack([r[2] for r in rows]),
                     None if rows[0][3] is None else np.stack([r[3] for r in rows]))
        for det, r in zip(singles, rows, strict=True):
            det.update(*r)
        if batch.learned:
            for name in ("level", "detected_at_ns", "estimated_alpha", "residual"):
                together = getattr(batch, name)
                alone = np.concatenate([getattr(d, name) for d in singles])
                assert np.array_equal(together, alone, equal_nan=True), name
    assert np.array_equal(batch.theta_hat, np.concatenate([d.theta_hat for d in singles]))
    assert (batch.detected_at_ns >= 0).tolist() == [[True, True], [True, False], [True, True]]


@pytest.mark.parametrize("cut_s", [0.5, 4.01])  # while learning; while the fault's hold runs
def test_a_detector_restored_from_its_json_snapshot_goes_on_exactly_as_the_original(cut_s: float) -> None:
    tr = trace(**NOISE)
    cut = round(cut_s / DT)
    original = FaultDetector([NOMINAL], PARAMS, DT)
    for row in samples(tr, 0, cut):
        original.update(*row)
    state = json.loads(json.dumps(original.snapshot(), allow_nan=False))
    resumed = FaultDetector([NOMINAL], PARAMS, DT)
    resumed.restore(state)
    for row in samples(tr, cut, round(4.3 / DT)):
        original.update(*row)
        resumed.update(*row)
        assert np.array_equal(original.estimated_alpha, resumed.estimated_alpha, equal_nan=True)
        assert np.array_equal(original.level, resumed.level)
    assert np.array_equal(original.detected_at_ns, resumed.detected_at_ns)
    assert (resumed.detected_at_ns > 4_000_000_000).all()


@pytest.mark.parametrize("other", [
    lambda: FaultDetector([NOMINAL, NOMINAL], PARAMS, DT),
    lambda: FaultDetector([NOMINAL], replace(PARAMS, hold_time=0.04), DT),
    lambda: FaultDetector([ArmModel(ArmParams(m2=0.9))], PARAMS, DT),
    lambda: FaultDetector([NOMINAL], PARAMS, 2 * DT),
], ids=["batch", "params", "model", "dt"])
def test_a_snapshot_is_refused_by_a_detector_of_another_shape_or_setting(other: Any) -> None:
    source = FaultDetector([NOMINAL], PARAMS, DT)
    for row in samples(trace(), 0, 10):
        source.update(*row)
    target = other()
    before = target.snapshot()
    with pytest.raises(DetectorError, match="another detector"):
        target.restore(source.snapshot())
    assert target.snapshot() == before


# --- what is refused -----------------------------------------------------------------------------


@pytest.mark.parametrize(("field", "value"), [
    ("alpha_threshold", 0.0), ("alpha_threshold", 1.0), ("alpha_threshold", math.nan), ("alpha_threshold", True),
    ("residual_floor", -0.01), ("residual_floor", math.inf),
    ("hold_time", -1e-3), ("hold_time", math.nan),
    ("learning_time", -1.0), ("learning_time", math.inf),
    ("filter_bandwidth", 0.0), ("filter_bandwidth", -5.0), ("filter_bandwidth", math.inf),
    ("prior_weight", 0.0), ("prior_weight", math.nan), ("prior_weight", "0.1"),
])
def test_every_bad_parameter_is_refused_with_its_name_and_value(field: str, value: Any) -> None:
    with pytest.raises(ConfigError, match=rf"^fault_detector\.{field}: ") as err:
        DetectorParams(**{field: value})
    assert repr(value) in str(err.value) or f"{value:g}" in str(err.value)


def test_learning_shorter_than_the_filter_takes_to_settle_is_refused_with_what_would_do() -> None:
    with pytest.raises(ConfigError, match=r"fault_detector\.learning_time: 0\.05 s .* learning_time >= 0\.1 s, "
                                          r"a filter_bandwidth >= 100 rad/s, or learning_time 0"):
        DetectorParams(learning_time=0.05, filter_bandwidth=50.0)
    DetectorParams(learning_time=0.05, filter_bandwidth=100.0)  # 5 / 100 rad/s = 0.05 s: just settled
    DetectorParams(learning_time=0.0, filter_bandwidth=1.0)  # no learning: nothing to settle


@pytest.mark.parametrize(("dt", "params", "key"), [
    (0.0, PARAMS, "dt"), (math.nan, PARAMS, "dt"),
    (0.1, PARAMS, "filter_bandwidth"),  # 50 rad/s is above pi / 0.1 s
])
def test_a_detector_refuses_a_sample_period_its_parameters_do_not_fit(dt: float, params: DetectorParams,
                                                                      key: str) -> None:
    with pytest.raises(ConfigError, match=rf"fault_detector\.{key}: "):
        FaultDetector([NOMINAL], params, dt)


def test_a_sample_not_after_the_last_or_not_finite_is_refused_and_changes_nothing() -> None:
    det = FaultDetector([NOMINAL], PARAMS, DT)
    rows = list(samples(trace(), 0, 3))
    det.update(*rows[0])
    det.update(*rows[1])
    before = det.snapshot()
    t, q, v, u = rows[2]
    cases: list[tuple[tuple[Any, ...], str]] = [
        ((rows[1][0], q, v, u), "not after the previous one"),
        ((rows[1][0] - 5, q, v, u), "not after the previous one"),
        ((float(t), q, v, u), "not an integer"),
        ((t, [math.nan, 0.0], v, u), "q is not finite"),
        ((t, q, [0.0, math.inf], u), "qdot is not finite"),
        ((t, q, v, [math.nan, 1.0]), "u is not finite"),
        ((t, q, v, None), "u is None"),
        ((t, np.zeros(3), v, u), r"q has shape \(3,\)"),
    ]
    for args, message in cases:
        with pytest.raises(DetectorError, match=message):
            det.update(*args)
        assert det.snapshot() == before
    det.update(t, q, v, u)  # the good sample is still taken
    assert det.snapshot() != before


# --- scoring a run ---------------------------------------------------------------------------------


def grid(step_ns: int = 1_000_000, end_s: float = 10.0) -> list[int]:
    return list(range(0, round(end_s * 1e9) + 1, step_ns))


def test_a_detection_before_the_onset_is_a_false_alarm_and_has_no_delay() -> None:
    step = timeline_from({"profile": "step", "fault_time": 4.0, "alpha_fault": [0.5, 0.7]})
    m = detection_metrics([3.5, 4.1], step, grid())
    assert m.false_alarm
    assert m.detection_delay_s[0] is None
    assert m.detection_delay_s[1] == pytest.approx(0.1, abs=1e-12)


def test_a_missed_fault_has_no_delay_and_is_no_false_alarm() -> None:
    step = timeline_from({"profile": "step", "fault_time": 4.0, "alpha_fault": [0.5, 0.7]})
    m = detection_metrics([None, 4.05], step, grid())
    assert not m.false_alarm
    assert m.detection_delay_s[0] is None
    assert m.detection_delay_s[1] == pytest.approx(0.05, abs=1e-12)


def test_detecting_an_actuator_that_is_never_faulted_in_the_run_is_a_false_alarm() -> None:
    one = timeline_from({"profile": "step", "fault_time": 4.0, "alpha_fault": [0.5, 1.0]})
    m = detection_metrics([4.02, 4.5], one, grid())
    assert m.false_alarm and m.onset_s == [4.0, None]
    assert m.detection_delay_s[0] == pytest.approx(0.02, abs=1e-12) and m.detection_delay_s[1] is None
    late = timeline_from({"profile": "step", "fault_time": 12.0, "alpha_fault": [0.5, 0.7]})  # after the run
    assert detection_metrics([None, 9.0], late, grid()).false_alarm


def test_the_onset_is_the_first_sample_at_which_the_timeline_says_unhealthy() -> None:
    at_4_001 = {"fault_time": 4.001, "alpha_fault": [1.0, 1.0]}
    coarse = grid(step_ns=3_000_000)  # samples at 4.002 and 3.999 s, none at 4.001
    bias = timeline_from({"profile": "bias", **at_4_001, "bias": [0.5, 0.0]})
    assert detection_metrics([None, None], bias, coarse).onset_s == [4.002, None]
    stuck = timeline_from({"profile": "stuck", **at_4_001, "stuck_joints": [0, 1]})
    assert detection_metrics([None, None], stuck, coarse).onset_s == [None, 4.002]
    never = timeline_from({"profile": "step", "fault_time": -1.0, "alpha_fault": [0.5, 0.7]})
    m = detection_metrics([None, None], never, coarse)
    assert m.onset_s == [None, None] and not m.false_alarm and m.detection_delay_s == [None, None]
