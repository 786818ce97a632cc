"""A run in a batch reports what it reports alone (B = 1, the trace then scored offline): the same reports,
detections, stops and noise, whatever its batch-mates, segments and chunks."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any, NamedTuple

import numpy as np
import pytest

from ftc_arm_ros.core import batch, noise
from ftc_arm_ros.core.arm import ArmModel
from ftc_arm_ros.core.batch import BatchResult, simulate_batch
from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.detector import detection_metrics
from ftc_arm_ros.core.errors import ConfigError, MetricsError, SimulationError
from ftc_arm_ros.core.faults import PROFILES, BatchTimeline, FaultTimeline, timeline_from
from ftc_arm_ros.core.params import CONTROLLER_NAMES
from ftc_arm_ros.core.simulation import detect_trace, detection_report, result_report, simulate
from ftc_arm_ros.core.stamps import to_ns

from .conftest import scenario_with

pytestmark = pytest.mark.unit

SEED = 20261217


def _u(rng: np.random.Generator, lo: float, hi: float, n: int = 2) -> list[float]:
    return [float(v) for v in rng.uniform(lo, hi, n)]


def random_fault(rng: np.random.Generator, profile: str, fault_time: float) -> dict[str, Any]:
    """fault_injector overrides of one profile with random values."""
    out: dict[str, Any] = {"fault_injector__profile": profile, "fault_injector__fault_time": fault_time,
                           "fault_injector__alpha_fault": _u(rng, 0.4, 1.0)}
    if profile == "ramp":
        out["fault_injector__ramp_duration"] = float(rng.uniform(0.01, 0.6))
    elif profile == "intermittent":
        out["fault_injector__period"] = float(rng.uniform(0.02, 0.3))
        out["fault_injector__duty"] = float(rng.uniform(0.2, 0.8))
    elif profile == "sequence":
        times = fault_time + np.cumsum(rng.uniform(0.0, 0.3, int(rng.integers(1, 5))))
        out["fault_injector__events"] = [float(v) for t in times for v in (t, *rng.uniform(0.4, 1.0, 2))]
    elif profile == "bias":
        out["fault_injector__bias"] = _u(rng, -1.0, 1.0)
    elif profile == "stuck":
        out["fault_injector__stuck_joints"] = [[1, 0], [0, 1], [1, 1]][int(rng.integers(3))]
    return out


def random_overrides(rng: np.random.Generator, profile: str, noisy: bool) -> dict[str, Any]:
    """A 1-s scenario with its fault early and most parameters drawn at random."""
    amplitude, frequency, phase = _u(rng, 0.1, 0.6), _u(rng, 0.5, 2.0), _u(rng, -1.0, 1.0)
    offset = _u(rng, -0.3, 0.3)
    q0 = [o + a * math.sin(p) for o, a, p in zip(offset, amplitude, phase, strict=True)]  # near q_d(0), qdot_d(0)
    v0 = [a * w * math.cos(p) for a, w, p in zip(amplitude, frequency, phase, strict=True)]
    masses, lengths = _u(rng, 0.8, 1.2), _u(rng, 0.35, 0.55)
    out: dict[str, Any] = {
        "trajectory_generator__duration": 1.0,
        "trajectory_generator__amplitude": amplitude,
        "trajectory_generator__frequency": frequency,
        "trajectory_generator__phase": phase,
        "trajectory_generator__offset": offset,
        "arm_plant__link_masses": masses,
        "arm_plant__link_lengths": lengths,
        "arm_plant__initial_positions": [q + d for q, d in zip(q0, _u(rng, -0.02, 0.02), strict=True)],
        "arm_plant__initial_velocities": [v + d for v, d in zip(v0, _u(rng, -0.1, 0.1), strict=True)],
        "arm_plant__disturbance_amplitude": _u(rng, 0.0, 0.1),
        "arm_plant__disturbance_frequency": _u(rng, 1.0, 6.0),
        "arm_plant__disturbance_phase": _u(rng, -1.0, 1.0),
        # model error: the controller's arm is not the plant's
        "ftc_controller__link_masses": [m * f for m, f in zip(masses, _u(rng, 0.85, 1.15), strict=True)],
        "ftc_controller__link_lengths": [m * f for m, f in zip(lengths, _u(rng, 0.95, 1.05), strict=True)],
        "ftc_controller__lambda": _u(rng, 4.0, 6.0),  # mrac_pid shares it: beyond, it runs away
        "ftc_controller__ks": _u(rng, 5.0, 10.0),
        "ftc_controller__gamma": _u(rng, 20.0, 80.0),
        "ftc_controller__alpha_bounds": [float(rng.uniform(0.05, 0.3)), 1.0],
        "ftc_controller__mrac_gamma": _u(rng, 50.0, 250.0),
        "ftc_controller__smc_k2": _u(rng, 10.0, 30.0),
        "ftc_controller__smc_power": float(rng.uniform(0.2, 0.8)),
        **random_fault(rng, profile, float(np.round(rng.uniform(0.05, 0.5), 3))),
    }
    if noisy:
        out["arm_plant__position_noise_std"] = _u(rng, 0.0, 2e-4)
        out["arm_plant__velocity_noise_std"] = _u(rng, 0.0, 2e-3)
        out["arm_plant__noise_seed"] = int(rng.integers(1000))
        out["arm_plant__disturbance_noise_std"] = _u(rng, 0.0, 0.05)
        out["arm_plant__disturbance_seed"] = int(rng.integers(1000))
    if rng.uniform() < 0.3:
        out["arm_plant__torque_limit"] = [float(rng.uniform(8.0, 20.0)), 0.0]
        out["ftc_controller__torque_limit"] = [0.0, float(rng.uniform(2.0, 8.0))]
    return out


def random_rls(rng: np.random.Generator) -> dict[str, Any]:
    """ftc_rls's own settings at random: filter, weight, memory, bias fitted or not, reset threshold, K_I."""
    return {
        "ftc_controller__rls_bandwidth": float(rng.uniform(50.0, 2000.0)),
        "ftc_controller__rls_weight": float(10.0 ** rng.uniform(-1.0, 1.0)),
        "ftc_controller__rls_forgetting_time": float(rng.uniform(0.1, 5.0)),
        "ftc_controller__rls_bias_variance": 0.0 if rng.uniform() < 0.25 else float(rng.uniform(0.1, 5.0)),
        "ftc_controller__rls_reset_ratio": float(rng.uniform(0.01, 0.3)),
        "ftc_controller__rls_reset_floor": float(rng.uniform(0.0, 0.2)),
        "ftc_controller__rls_reset_steps": int(rng.integers(1, 6)),
        "ftc_controller__integral_gain": [float(rng.uniform(1000.0, 10000.0)), float(rng.uniform(100.0, 3000.0))],
    }


TUNINGS: list[dict[str, float]] = [
    {"learning_time": 0.15},
    {"learning_time": 0.0, "alpha_threshold": 0.7},  # the nominal model as it is: model error may alarm
    {"learning_time": 0.25, "alpha_threshold": 0.8, "hold_time": 0.01, "filter_bandwidth": 80.0,
     "residual_floor": 0.03},
]
"""Detector tunings short enough to test within the sample's 1-s runs (the default learns for 1 s)."""


def random_detector(rng: np.random.Generator, run: dict[str, Any]) -> dict[str, Any]:
    """fault_detector overrides: one of TUNINGS, and a nominal arm off the plant's (model error)."""
    out: dict[str, Any] = {f"fault_detector__{k}": v for k, v in TUNINGS[int(rng.integers(len(TUNINGS)))].items()}
    out["fault_detector__link_masses"] = [m * f for m, f in zip(run["arm_plant__link_masses"], _u(rng, 0.85, 1.15),
                                                                strict=True)]
    out["fault_detector__link_lengths"] = [m * f for m, f in zip(run["arm_plant__link_lengths"],
                                                                 _u(rng, 0.95, 1.05), strict=True)]
    return out


def sample() -> list[Scenario]:
    """Every profile with and without noise, random otherwise; one run without a fault, one at dt 2 ms.

    ftc_rls's and the detector's settings come from generators of their own, so the other laws'
    sample is unchanged.
    """
    rng, rls, det = np.random.default_rng(SEED), np.random.default_rng(SEED + 1), np.random.default_rng(SEED + 2)
    overrides = [random_overrides(rng, p, noisy) for noisy in (False, True) for p in PROFILES]
    overrides.append({**random_overrides(rng, "step", True), "fault_injector__fault_time": -1.0})
    overrides.append({**random_overrides(rng, "ramp", False), "arm_plant__dt": 0.002,
                      "trajectory_generator__duration": 0.7})
    return [scenario_with(**o, **random_rls(rls), **random_detector(det, o)) for o in overrides]


SAMPLE = sample()


class Want(NamedTuple):
    """What a run gives alone: the metrics and detection keys, the detection and onset times."""

    report: dict[str, Any]
    detected_at_s: list[float | None]
    fault_onset_s: list[float | None]


def alone(scenario: Scenario, controller: str) -> Want | SimulationError:
    """``result_report`` and ``detection_report`` of the run by itself; the times from ``detect_trace`` on its trace."""
    try:
        result = simulate(scenario, controller)
    except SimulationError as exc:
        return exc
    report = {**result_report(result, scenario.fault.fault_time), **detection_report(result, scenario)}
    tr = result.trace
    detected = detect_trace(tr, ArmModel(scenario.detector.arm), scenario.detector.params, scenario.plant.dt)
    onset = detection_metrics(detected, scenario.fault, [round(float(t) * 1e9) for t in tr.t]).onset_s
    return Want(report, list(detected), onset)


DETECTION_KEYS = ("detection_delay_s", "false_alarm")


def assert_same_report(got: dict[str, Any], want: dict[str, Any]) -> None:
    assert list(got) == list(want)
    for key, value in want.items():
        if key == "exec_time_s":
            continue
        if key in DETECTION_KEYS:  # step times, subtracted alike: the same floats
            assert got[key] == value, key
        elif isinstance(value, list):
            assert len(got[key]) == len(value), key
            for g, w in zip(got[key], value, strict=True):
                assert (g is None) == (w is None), key
                if w is not None:
                    assert g == pytest.approx(w, rel=1e-9, abs=1e-12), key
        elif isinstance(value, float):
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        else:
            assert got[key] == value, key


def assert_same(got: BatchResult, want: Want | SimulationError, controller: str) -> None:
    assert got.controller == controller
    if isinstance(want, SimulationError):
        assert (got.diverged, got.stopped_at_s, got.unsafe, got.reason) == (True, want.at, want.unsafe, str(want))
        assert (got.report, got.detected_at_s, got.fault_onset_s) == (None, None, None)  # a stopped run: no detection
    else:
        assert (got.diverged, got.stopped_at_s, got.reason) == (False, None, "")
        assert got.report is not None
        assert_same_report(got.report, want.report)
        assert (got.detected_at_s, got.fault_onset_s) == (want.detected_at_s, want.fault_onset_s)


@pytest.fixture
def small_segments(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Segments of a few dozen steps and noise drawn in short blocks: every boundary gets crossed."""
    monkeypatch.setattr(batch, "SEGMENT_LANE_STEPS", 37 * len(SAMPLE))
    monkeypatch.setattr(noise, "NOISE_LANE_STEPS", 101)
    yield


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_every_run_reports_what_it_reports_alone(controller: str, small_segments: None) -> None:
    results = simulate_batch(SAMPLE, controller, chunk=7)
    wants = [alone(s, controller) for s in SAMPLE]
    for got, want in zip(results, wants, strict=True):
        assert_same(got, want, controller)
    finished = [r.report for r in results if r.report is not None]
    assert len(finished) >= 5  # the sample exercises the metrics, not only the stops
    exec_times = {rep["exec_time_s"] for rep in finished}  # the call's wall time over B, the same for all
    assert len(exec_times) == 1 and exec_times.pop() > 0.0
    assert sum(d is not None for rep in finished for d in rep["detection_delay_s"]) >= 5  # and the detector


def test_the_sample_covers_every_profile_noise_and_model_error() -> None:
    assert {s.fault.profile for s in SAMPLE} == set(PROFILES)
    assert {s.plant.sensor_noise.noisy for s in SAMPLE} == {True, False}
    assert all(s.controller.arm != s.plant.arm for s in SAMPLE)
    assert all(s.detector.arm != s.plant.arm for s in SAMPLE)
    assert len({(s.plant.dt, s.steps) for s in SAMPLE}) == 2
    assert len({s.detector.params for s in SAMPLE}) == len(TUNINGS)


def test_the_sample_exercises_the_rls_anti_windup_and_both_fits() -> None:
    """The ftc_rls branches a lane must keep apart: a clipped command, b fitted or not, several reset lengths."""
    clipped = 0
    for s in SAMPLE:
        limit = np.array(s.controller.torque_limit)
        if not (limit > 0.0).any():
            continue
        try:
            u = simulate(s, "ftc_rls").trace.u
        except SimulationError:
            continue
        clipped += bool(np.isclose(np.abs(u), limit, rtol=0.0, atol=1e-12)[:, limit > 0.0].any())
    assert clipped >= 1
    assert {s.controller.rls.bias_variance > 0.0 for s in SAMPLE} == {True, False}
    assert len({s.controller.rls.reset_steps for s in SAMPLE}) >= 3


def test_a_stopped_run_is_marked_where_it_stops_alone_and_the_others_carry_on() -> None:
    # the detector fits its model at 0.2 s, with the runaway's lane frozen (and non-finite) by then
    short = {"trajectory_generator__duration": 1.0, "fault_injector__fault_time": 0.3,
             "fault_detector__learning_time": 0.2}
    runaway = scenario_with(**short, arm_plant__link_masses=[0.02, 0.02], arm_plant__max_command=1e308)
    refused = scenario_with(**short, arm_plant__max_command=12.0)
    fine = [scenario_with(**short), scenario_with(**short, arm_plant__position_noise_std=[1e-4, 1e-4],
                                                  fault_injector__profile="bias", fault_injector__bias=[0.3, -0.2])]
    runs = [fine[0], runaway, fine[1], refused]
    reasons = []
    for controller in ("ctc", "ftc", "ftc_rls"):
        results = simulate_batch(runs, controller)
        reasons.append(results[1].reason)
        wants = [alone(s, controller) for s in runs]
        assert isinstance(wants[1], SimulationError) and not wants[1].unsafe  # the state goes non-finite
        assert isinstance(wants[3], SimulationError) and wants[3].unsafe  # a command beyond max_command
        assert not isinstance(wants[0], SimulationError) and not isinstance(wants[2], SimulationError)
        for got, want in zip(results, wants, strict=True):
            assert_same(got, want, controller)
        assert all(r.report is not None and None not in r.report["detection_delay_s"] for r in (results[0], results[2]))
    assert "(command" not in reasons[0] and "(command [" in reasons[1]  # the state went non-finite, then the command


def test_a_run_without_a_post_fault_window_has_the_metrics_error_as_reason() -> None:
    late = scenario_with(trajectory_generator__duration=0.5, fault_injector__fault_time=0.8)
    with pytest.raises(MetricsError) as exc:
        result_report(simulate(late, "ctc"), late.fault.fault_time)
    got = simulate_batch([late, scenario_with(trajectory_generator__duration=0.5, fault_injector__fault_time=0.2)],
                         "ctc")
    assert (got[0].report, got[0].diverged, got[0].reason) == (None, False, str(exc.value))
    assert got[1].report is not None


# --- fault detection -------------------------------------------------------------------------

NOISY = {"arm_plant__position_noise_std": [1e-4, 1e-4], "arm_plant__velocity_noise_std": [1e-3, 1e-3],
         "arm_plant__disturbance_noise_std": [0.02, 0.02]}


def test_fault_free_runs_with_noise_and_model_error_detect_what_the_offline_detector_does() -> None:
    """No fault: a detection is a false alarm. Learnt, the detector has none; on the nominal model, one run has."""
    runs = []
    for i, (masses, lengths, learning) in enumerate([([1.2, 0.8], [0.55, 0.45], 0.3), ([0.8, 1.0], [0.45, 0.5], 0.3),
                                                     ([1.2, 0.8], [0.55, 0.45], 0.0), ([0.8, 1.0], [0.45, 0.5], 0.0)]):
        runs.append(scenario_with(**NOISY, trajectory_generator__duration=2.0, fault_injector__fault_time=-1.0,
                                  arm_plant__link_masses=masses, arm_plant__link_lengths=lengths,
                                  arm_plant__noise_seed=i, arm_plant__disturbance_seed=i,
                                  fault_detector__learning_time=learning))
    assert all(s.plant.arm != s.detector.arm and s.plant.sensor_noise.noisy for s in runs)
    for controller in ("ftc", "ctc"):
        results = simulate_batch(runs, controller)
        for got, want in zip(results, [alone(s, controller) for s in runs], strict=True):
            assert_same(got, want, controller)
        reports = [r.report for r in results]
        assert all(r is not None and r["detection_delay_s"] == [None, None] for r in reports)
        assert [r["false_alarm"] for r in reports if r is not None] == [False, False, False, True]
        assert results[3].fault_onset_s == [None, None]
        at = results[3].detected_at_s or []
        assert at[0] is None and at[1] is not None and at[1] < 0.1  # from the first test on: the model is off


def test_in_one_batch_some_runs_detect_and_some_do_not() -> None:
    """Both actuators, one, a fault too small to see (missed), none, a bias, a fault while learning: one group."""
    base = {**NOISY, "trajectory_generator__duration": 1.5, "fault_injector__fault_time": 0.6,
            "fault_detector__learning_time": 0.3, "arm_plant__link_masses": [1.1, 0.9]}
    runs = [scenario_with(**base, fault_injector__alpha_fault=a, arm_plant__noise_seed=i)
            for i, a in enumerate([[0.5, 0.7], [0.95, 1.0], [1.0, 0.4], [1.0, 1.0]])]
    runs.append(scenario_with(**base, fault_injector__profile="bias", fault_injector__alpha_fault=[1.0, 1.0],
                              fault_injector__bias=[2.0, 0.0]))
    runs.append(scenario_with(**{**base, "fault_injector__fault_time": 0.2}, fault_injector__alpha_fault=[0.5, 0.7]))
    for controller in ("ftc", "ctc", "pid_fc"):
        results = simulate_batch(runs, controller)
        for got, want in zip(results, [alone(s, controller) for s in runs], strict=True):
            assert_same(got, want, controller)
        detected = [[t is not None for t in r.detected_at_s or []] for r in results]
        assert detected == [[True, True], [False, False], [False, True], [False, False], [True, False], [True, True]]
        assert [r.fault_onset_s for r in results] == [[0.6, 0.6], [0.6, None], [None, 0.6], [None, None],
                                                      [0.6, None], [0.2, 0.2]]
        for r in results:
            assert r.report is not None and not r.report["false_alarm"]
            assert r.detected_at_s is not None and r.fault_onset_s is not None
            for delay, at, onset in zip(r.report["detection_delay_s"], r.detected_at_s, r.fault_onset_s, strict=True):
                assert delay == (None if at is None or onset is None else at - onset)
        first = (results[5].detected_at_s or [None])[0]
        assert first is not None and 0.3 < first < 0.4  # a fault while learning: found once the test starts


def test_one_detector_per_tuning_in_a_group_and_chunks_change_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    parts: list[list[int]] = []

    class Spy(batch._Detection):
        def __init__(self, scenarios: Any, dt: float, n: int) -> None:
            super().__init__(scenarios, dt, n)
            parts.append([self.size if runs is None else runs.size for _, runs in self.parts])

    monkeypatch.setattr(batch, "_Detection", Spy)
    whole, chunked = simulate_batch(SAMPLE, "ctc"), simulate_batch(SAMPLE, "ctc", chunk=5)
    assert [len(p) for p in parts[:2]] == [len(TUNINGS), 1]  # the 13 runs at 1 ms: three tunings; the one at 2 ms
    assert max(max(p) for p in parts) > 1 and any(len(p) > 1 for p in parts[2:])
    for a, b in zip(whole, chunked, strict=True):
        assert (a.detected_at_s, a.fault_onset_s) == (b.detected_at_s, b.fault_onset_s)
        assert (a.report is None) == (b.report is None)
        if a.report is not None and b.report is not None:
            assert [a.report[k] for k in DETECTION_KEYS] == [b.report[k] for k in DETECTION_KEYS]


def test_a_detector_that_cannot_run_at_the_runs_dt_is_refused_as_by_the_scalar_core() -> None:
    coarse = scenario_with(trajectory_generator__duration=0.5, fault_detector__filter_bandwidth=4000.0)  # > pi / dt
    with pytest.raises(ConfigError) as exc:
        detection_report(simulate(coarse, "ctc"), coarse)
    with pytest.raises(ConfigError) as got:
        simulate_batch([scenario_with(trajectory_generator__duration=0.5), coarse], "ctc")
    assert str(got.value) == str(exc.value) and "Nyquist" in str(got.value)


def test_an_unknown_controller_or_chunk_is_refused() -> None:
    with pytest.raises(ConfigError, match="controller"):
        simulate_batch(SAMPLE[:1], "lqr")
    with pytest.raises(ConfigError, match="chunk"):
        simulate_batch(SAMPLE[:1], "ftc", chunk=0)
    assert simulate_batch([], "ftc") == []


# --- the assumptions and parts the engine rests on -------------------------------------------


def random_timelines(rng: np.random.Generator, count: int) -> list[FaultTimeline]:
    out = []
    for i in range(count):
        profile = PROFILES[i % len(PROFILES)]
        values = {k.split("__")[1]: v for k, v in random_fault(rng, profile, float(rng.uniform(0.0, 0.5))).items()}
        if i % 7 == 6:
            values["fault_time"] = -1.0
        out.append(timeline_from(values))
    return out


def test_timelines_evaluated_together_are_each_timeline_alone() -> None:
    """B lanes of every profile on one grid of times (the batch's way) give each lane's own answer."""
    timelines = random_timelines(np.random.default_rng(SEED), 60)
    edges = [to_ns(v) + d for tl in timelines for v in (tl.fault_time,) for d in (-1, 0, 1)]
    events = [t + d for tl in timelines for t, *_ in tl.events for d in (-1, 0, 1)]
    t_ns = np.unique(np.array([*range(0, 1_000_000_001, 997_000), *edges, *events], dtype=np.int64))
    t_ns = t_ns[t_ns >= 0]
    vec = BatchTimeline(timelines)
    alpha, bias, stuck = vec.alpha(t_ns), vec.bias_at(t_ns), vec.stuck_at(t_ns)
    for i, tl in enumerate(timelines):
        np.testing.assert_array_equal(alpha[:, i], [tl.alpha(int(t)) for t in t_ns], err_msg=tl.profile)  # (S, B, n)
        np.testing.assert_array_equal(bias[:, i], [tl.bias_at(int(t)) for t in t_ns], err_msg=tl.profile)
        np.testing.assert_array_equal(stuck[:, i], [tl.stuck_at(int(t)) for t in t_ns], err_msg=tl.profile)


def test_time_to_ns_rounds_as_the_scalar_stamps() -> None:
    t = np.arange(0, 200_001, dtype=np.float64) * 0.001
    t = np.concatenate([t, np.arange(0, 20_001, dtype=np.float64) * 0.0007, [0.5e-9, 1.5e-9, 2.5e-9]])
    assert batch.to_ns(t).tolist() == [to_ns(float(v)) for v in t]
