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
    hold_steps,
    regressor,
)
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.core.faults import timeline_from
from ftc_arm_ros.core.simulation import Trace, detect_trace, simulate

from .conftest import scenario_with
from .reference_arm import terms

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
            m11, m12, m22, cq1, cq2, g1, g2 = terms(model, q[b, 0], q[b, 1], v[b, 0], v[b, 1])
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


def numpy_regressor(q: np.ndarray, qdot: np.ndarray, acc: np.ndarray, kc: np.ndarray) -> np.ndarray:
    """The paper arm's Y as numpy expressions: the reference the compiled regressor's floats must equal."""
    q1, q2, v1, v2, a1, a2 = q[:, 0], q[:, 1], qdot[:, 0], qdot[:, 1], acc[:, 0], acc[:, 1]
    c2, ks2, c12 = np.cos(q2), kc * np.sin(q2), np.cos(q1 + q2)
    y = np.zeros((q.shape[0], 2, 5))
    y[:, 0] = np.stack([a1, c2 * (a1 + 0.5 * a2) - ks2 * v2 * (2.0 * v1 + v2), a2, np.cos(q1), c12], axis=-1)
    y[:, 1, 1:3] = np.stack([0.5 * c2 * a1 + ks2 * v1 * v1, a1 + a2], axis=-1)
    y[:, 1, 4] = c12
    return y


class NumpyRule:
    """The detector's rule (module doc, steps 1-5) as whole-batch numpy expressions, without the checks.

    What the detector computed before its loops were compiled: the reference its floats must equal.
    """

    def __init__(self, models: list[ArmModel], params: DetectorParams) -> None:
        base = [base_parameters(m) for m in models]
        self.theta_nom = np.array([t for t, _ in base])
        self.kc = np.array([k for _, k in base])
        self.params, self.hold = params, hold_steps(params.hold_time, DT)
        self.learning_ns = round(params.learning_time * 1e9)
        b = len(models)
        self.t0 = self.prev_t = -1
        self.q_prev = self.v_prev = self.yf = self.uf = np.zeros(0)
        self.a, self.c = np.zeros((b, 2, 5, 5)), np.zeros((b, 2, 5))
        self.learned = self.learning_ns == 0
        self.theta_hat = np.repeat(self.theta_nom[:, None, :], 2, axis=1)
        self.count, self.detected_at_ns = np.zeros((b, 2), dtype=np.int64), np.full((b, 2), -1, dtype=np.int64)
        self.level = np.zeros((b, 2), dtype=np.int64)
        self.alpha, self.residual = np.full((b, 2), np.nan), np.full((b, 2), np.nan)

    def update(self, t: int, q: np.ndarray, v: np.ndarray, u: np.ndarray | None) -> None:
        if u is None:
            self.t0 = self.prev_t = t
            self.q_prev, self.v_prev = q.copy(), v.copy()
            return
        dt = (t - self.prev_t) / 1e9
        y = numpy_regressor(0.5 * (q + self.q_prev), 0.5 * (v + self.v_prev), (v - self.v_prev) / dt, self.kc)
        if self.yf.size:
            beta = -math.expm1(-self.params.filter_bandwidth * dt)
            self.yf, self.uf = self.yf + (y - self.yf) * beta, self.uf + (u - self.uf) * beta
        else:
            self.yf, self.uf = y, u.copy()
        self.prev_t, self.q_prev, self.v_prev = t, q.copy(), v.copy()
        if not self.learned:
            if t - self.t0 <= self.learning_ns:
                self.a += self.yf[..., :, None] * self.yf[..., None, :]
                self.c += self.yf * self.uf[..., None]
                return
            trace = np.trace(self.a, axis1=-2, axis2=-1)
            rho = np.where(trace > 0.0, self.params.prior_weight * trace / 5, 1.0)
            rhs = self.c + rho[..., None] * self.theta_nom[:, None, :]
            self.theta_hat = np.linalg.solve(self.a + rho[..., None, None] * np.eye(5), rhs[..., None])[..., 0]
            self.learned = True
        p = self.yf * self.theta_hat
        tau_hat = p[..., 0] + p[..., 1] + p[..., 2] + p[..., 3] + p[..., 4]
        self.residual = self.uf - tau_hat
        magnitude = np.abs(self.uf)
        failing = np.abs(self.residual) > (1.0 - self.params.alpha_threshold) * magnitude + self.params.residual_floor
        self.count = np.where(failing, self.count + 1, 0)
        self.detected_at_ns[failing & (self.count >= self.hold) & (self.detected_at_ns < 0)] = t
        self.level = np.where(self.detected_at_ns >= 0, ERROR, np.where(failing, WARN, OK))
        self.alpha = np.full_like(self.uf, np.nan)
        np.divide(tau_hat, self.uf, out=self.alpha, where=magnitude > self.params.residual_floor)


@pytest.mark.parametrize("params", [PARAMS, replace(PARAMS, learning_time=0.0, hold_time=0.0, residual_floor=0.0)],
                         ids=["defaults", "no-learning"])
def test_the_compiled_detector_computes_the_numpy_rules_floats_bit_for_bit(params: DetectorParams) -> None:
    rng = np.random.default_rng(3)
    q, v, acc = rng.uniform(-4.0, 4.0, (3, 50, 2))
    kc = np.where(rng.random(50) < 0.5, 0.5, 1.0)
    assert np.array_equal(regressor(q, v, acc, kc), numpy_regressor(q, v, acc, kc))
    runs = [trace(**NOISE), trace(**NOISE, **LIGHTER, **{"fault_injector__alpha_fault": [1.0, 0.6]}), trace()]
    models = [NOMINAL, ArmModel(ArmParams(coriolis="paper")), ArmModel(ArmParams(m2=1.1))]
    det, rule = FaultDetector(models, params, DT), NumpyRule(models, params)
    x = np.zeros((3, 6))  # the batch engine hands over views of its state (B, 2n): not contiguous
    for rows in zip(*(samples(tr, 0, round(4.3 / DT)) for tr in runs), strict=True):
        t = rows[0][0]
        x[:, :2], x[:, 2:4] = [r[1] for r in rows], [r[2] for r in rows]
        u = None if rows[0][3] is None else np.stack([r[3] for r in rows])
        det.update(t, x[:, :2], x[:, 2:4], u)
        rule.update(t, x[:, :2].copy(), x[:, 2:4].copy(), u)
        for name in ("level", "detected_at_ns", "estimated_alpha", "residual", "theta_hat"):
            assert np.array_equal(getattr(det, name), getattr(rule, name.removeprefix("estimated_")),
                                  equal_nan=True), (t, name)
    assert (det.detected_at_ns >= 0).sum() >= 4  # the holds and latches were compared as well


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
        # two faults: the first in the rule's order (q, qdot, then u) is the one refused
        ((t, [math.nan, 0.0], v, None), "q is not finite"),
        ((t, [math.nan, 0.0], np.zeros(3), u), "q is not finite"),
        ((t, q, [0.0, math.inf], "not a number"), "qdot is not finite"),
        ((t, q, np.zeros(3), [math.nan, 1.0]), r"qdot has shape \(3,\)"),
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
