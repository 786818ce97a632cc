"""The fault timeline: each profile against its definition, the message round trip, and refusals."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from ftc_arm_ros.core.config import default_config_path, load_scenario
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.core.faults import PROFILES, FaultState, FaultTimeline, describe, replay, timeline_from
from ftc_arm_ros.core.stamps import to_ns

from .conftest import params

pytestmark = pytest.mark.unit

S = 1_000_000_000


def make(profile: str, **extra: Any) -> FaultTimeline:
    return timeline_from({"profile": profile, "fault_time": 4.0, "alpha_fault": (0.5, 0.7), **extra})


def test_a_step_is_healthy_before_the_fault_and_alpha_fault_from_its_nanosecond_on() -> None:
    f = make("step")
    assert f.alpha(4 * S - 1) == (1.0, 1.0) and f.alpha(4 * S) == (0.5, 0.7) and f.alpha(9 * S) == (0.5, 0.7)
    assert timeline_from({"profile": "step", "fault_time": -1.0, "alpha_fault": (0.5, 0.7)}).alpha(9 * S) == (1.0, 1.0)


def test_a_ramp_is_the_straight_line_from_one_to_alpha_fault_then_holds() -> None:
    f = make("ramp", ramp_duration=2.0)
    for t in np.linspace(4.0, 6.0, 41):
        expected = [1.0 + (a - 1.0) * (t - 4.0) / 2.0 for a in (0.5, 0.7)]
        np.testing.assert_allclose(f.alpha(to_ns(float(t))), expected, rtol=0, atol=1e-12)
    assert f.alpha(4 * S) == (1.0, 1.0) and f.alpha(6 * S) == (0.5, 0.7) and f.alpha(8 * S) == (0.5, 0.7)


def test_an_intermittent_fault_is_on_for_duty_of_each_period() -> None:
    f = make("intermittent", period=0.4, duty=0.25)
    steps = np.arange(4 * S, 8 * S, 1_000_000)  # 1 ms over ten periods
    on = np.array([f.alpha(int(t)) == (0.5, 0.7) for t in steps])
    assert on.mean() == pytest.approx(0.25, abs=1e-9)
    assert on[0] and on[99] and not on[100] and not on[399] and on[400]  # 100 ms on, 300 ms off


def test_a_sequence_holds_each_events_alpha_from_its_time() -> None:
    f = make("sequence", events=[4.0, 0.8, 0.9, 5.5, 0.5, 0.7, 7.0, 0.3, 0.6])
    assert f.alpha(3 * S) == (1.0, 1.0) and f.alpha(4 * S) == (0.8, 0.9)
    assert f.alpha(5_499_999_999) == (0.8, 0.9) and f.alpha(5_500_000_000) == (0.5, 0.7)
    assert f.alpha(9 * S) == (0.3, 0.6)


def test_bias_and_stuck_act_from_the_fault_time_only() -> None:
    b = make("bias", bias=[2.0, -1.0])
    assert b.bias_at(4 * S - 1) == (0.0, 0.0) and b.bias_at(4 * S) == (2.0, -1.0) and b.alpha(5 * S) == (0.5, 0.7)
    s = make("stuck", stuck_joints=[0, 1])
    assert s.stuck_at(4 * S - 1) == (False, False) and s.stuck_at(4 * S) == (False, True)
    assert s.alpha(5 * S) == (0.5, 0.0)  # a stuck actuator does not follow its command at all
    assert s.compensation(5 * S) == (0.5, 1.0)  # and no law can rescale a command into it


@pytest.mark.parametrize("timeline", [
    make("step"), make("ramp", ramp_duration=0.3), make("intermittent", period=0.3, duty=0.1),
    make("sequence", events=[4.0, 0.8, 0.9, 4.0001, 0.2, 1.0]), make("bias", bias=[0.5, -2.25]),
    make("stuck", stuck_joints=[1, 1]), timeline_from({"fault_time": -1.0, "alpha_fault": (1.0, 1.0)}),
], ids=[*PROFILES, "none"])
def test_a_timeline_survives_its_schedule_message(timeline: FaultTimeline) -> None:
    label, data = timeline.to_message()
    assert FaultTimeline.from_message(label, data) == timeline
    assert describe(timeline)


def test_an_old_three_value_schedule_is_a_step() -> None:
    assert FaultTimeline.from_message("", [4.0, 0.5, 0.7]) == make("step")


@pytest.mark.parametrize(("profile", "extra", "named"), [
    ("ramp", {"ramp_duration": 0.0}, "ramp_duration"),
    ("ramp", {"ramp_duration": -1.0}, "ramp_duration"),
    ("intermittent", {"period": 1.0, "duty": 1.0}, "duty"),
    ("intermittent", {"period": 1.0, "duty": 0.0}, "duty"),
    ("intermittent", {"period": 0.0, "duty": 0.5}, "period"),
    ("sequence", {"events": [5.0, 0.5, 0.5, 4.5, 0.5, 0.5]}, "not after event 0"),
    ("sequence", {"events": [5.0, 1.5, 0.5]}, "(0, 1]"),
    ("sequence", {"events": [3.0, 0.5, 0.5]}, "before fault_time"),
    ("sequence", {"events": [5.0, 0.5]}, "[t, alpha1, alpha2"),
    ("sequence", {"events": []}, "at least one event"),
    ("stuck", {"stuck_joints": [0, 2]}, "stuck_joints"),
    ("stuck", {"stuck_joints": [1, 0, 1]}, "two joints"),
    ("stuck", {"stuck_joints": [0, 0]}, "at least one joint"),
    ("bias", {"bias": [math.nan, 0.0]}, "bias"),
])
def test_a_combination_that_makes_no_timeline_is_refused_naming_the_parameter(
        profile: str, extra: dict[str, Any], named: str) -> None:
    with pytest.raises(ConfigError) as exc:
        make(profile, **extra)
    assert named in str(exc.value)
    assert str(exc.value).startswith("fault_injector.")


def test_the_fault_state_takes_changes_from_the_next_step_in_order() -> None:
    state = FaultState(make("step"))
    assert state.receive((0.9, 0.9)) and state.alpha(5 * S) == (0.5, 0.7)  # not before the next step
    state.take()
    assert state.alpha(5 * S) == (0.9, 0.9)  # an effectiveness set at run time overrides the timeline
    ramp = make("ramp", ramp_duration=2.0)
    assert state.receive(ramp)
    assert not state.receive(ramp)  # announced again: nothing to do
    state.take()
    assert state.override is None and state.alpha(5 * S) == ramp.alpha(5 * S)
    restored = FaultState.restore(state.snapshot())
    assert restored.timeline == state.timeline and restored.override is None and not restored.receive(ramp)


@pytest.mark.parametrize(("section", "named"), [
    ({"profile": "ramp", "ramp_duration": 0.0}, "fault_injector.ramp_duration"),
    ({"profile": "intermittent", "duty": 1.5}, "fault_injector.duty"),
    ({"profile": "sequence", "events": [5.0, 0.5, 0.7, 4.5, 0.5, 0.7]}, "fault_injector.events"),
    ({"profile": "stuck", "stuck_joints": [0, 2]}, "fault_injector.stuck_joints"),
    ({"profile": "stuck", "stuck_joints": [0.0, 1.0]}, "fault_injector.stuck_joints"),
    ({"profile": "wobble"}, "fault_injector.profile"),
])
def test_a_config_file_with_a_bad_profile_is_refused_naming_the_parameter(
        tmp_path: Path, section: dict[str, Any], named: str) -> None:
    doc = yaml.safe_load(default_config_path().read_text())
    params(doc, "fault_injector").update(section)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    assert named in str(exc.value), str(exc.value)


# --- n actuators: the same profiles on a 3-joint arm, and the message for n = 2 and n = 3 -------------

A3 = (0.5, 0.7, 0.9)


def make3(profile: str, **extra: Any) -> FaultTimeline:
    return timeline_from({"profile": profile, "fault_time": 4.0, "alpha_fault": A3, **extra}, joints=3)


def test_a_three_actuator_step_holds_three_values_and_is_healthy_before() -> None:
    f = make3("step")
    assert f.joints == 3 and f.bias == (0.0, 0.0, 0.0) and f.stuck_joints == (False, False, False)
    assert f.alpha(4 * S - 1) == (1.0, 1.0, 1.0) and f.alpha(4 * S) == A3 and f.alpha(9 * S) == A3
    assert f.compensation(9 * S) == A3 and f.bias_at(9 * S) == (0.0, 0.0, 0.0)
    assert f.stuck_at(9 * S) == (False, False, False)
    series = f.alpha_series([0, 4 * S, 9 * S])
    assert series.shape == (3, 3)
    np.testing.assert_array_equal(series, [[1.0, 1.0, 1.0], A3, A3])


def test_a_three_actuator_ramp_is_each_actuators_straight_line() -> None:
    f = make3("ramp", ramp_duration=2.0)
    for t in np.linspace(4.0, 6.0, 21):
        expected = [1.0 + (a - 1.0) * (t - 4.0) / 2.0 for a in A3]
        np.testing.assert_allclose(f.alpha(to_ns(float(t))), expected, rtol=0, atol=1e-12)
    assert f.alpha(7 * S) == A3


def test_a_three_actuator_intermittent_fault_switches_all_three() -> None:
    f = make3("intermittent", period=0.4, duty=0.25)
    assert f.alpha(4 * S) == A3 and f.alpha(4 * S + 99_000_000) == A3
    assert f.alpha(4 * S + 100_000_000) == (1.0, 1.0, 1.0) and f.alpha(4 * S + 400_000_000) == A3


def test_a_three_actuator_sequence_has_four_values_per_event() -> None:
    f = make3("sequence", events=[4.0, 0.8, 0.9, 0.95, 5.5, 0.5, 0.7, 0.6])
    assert f.events == ((4 * S, 0.8, 0.9, 0.95), (5_500_000_000, 0.5, 0.7, 0.6))
    assert f.alpha(3 * S) == (1.0, 1.0, 1.0) and f.alpha(4 * S) == (0.8, 0.9, 0.95)
    assert f.alpha(5_499_999_999) == (0.8, 0.9, 0.95) and f.alpha(9 * S) == (0.5, 0.7, 0.6)
    with pytest.raises(ConfigError, match=r"fault_injector\.events: 6 values; a sequence is \[t, alpha1, alpha2, "
                                          r"alpha3, t, .*4 values per event for 3 joints"):
        make3("sequence", events=[4.0, 0.8, 0.9, 5.5, 0.5, 0.7])


def test_three_actuator_bias_and_stuck() -> None:
    b = make3("bias", bias=[2.0, -1.0, 0.5])
    assert b.bias_at(4 * S - 1) == (0.0, 0.0, 0.0) and b.bias_at(4 * S) == (2.0, -1.0, 0.5) and b.alpha(5 * S) == A3
    s = make3("stuck", stuck_joints=[0, 1, 1])
    assert s.stuck_at(4 * S - 1) == (False, False, False) and s.stuck_at(4 * S) == (False, True, True)
    assert s.alpha(5 * S) == (0.5, 0.0, 0.0) and s.compensation(5 * S) == (0.5, 1.0, 1.0)
    assert describe(s) == "joint2 and joint3 stuck (others alpha = [0.5, 0.7, 0.9]) at t = 4 s"


@pytest.mark.parametrize(("extra", "message"), [
    ({"alpha_fault": (0.5, 0.7)}, r"alpha_fault: \[0\.5, 0\.7\]; expected 3 values each in \(0, 1\]"),
    ({"profile": "bias", "bias": [2.0, -1.0]}, r"bias: \[2\.0, -1\.0\]; expected 3 finite torques"),
    ({"profile": "stuck", "stuck_joints": [0, 1]}, r"stuck_joints: \[0, 1\]; expected one flag per joint "
                                                   r"\[joint1, joint2, joint3\].*there are 3 joints"),
])
def test_a_value_of_the_wrong_length_for_three_actuators_is_refused_naming_n(
        extra: dict[str, Any], message: str) -> None:
    values = {"profile": "step", "fault_time": 4.0, "alpha_fault": A3, **extra}
    with pytest.raises(ConfigError, match=r"^fault_injector\." + message):
        timeline_from(values, joints=3)


def test_a_timeline_made_by_hand_must_be_one_length_and_none_of_any_length_is_none() -> None:
    f = FaultTimeline(alpha_fault=A3)  # the default bias and stuck flags are "none": none for 3 too
    assert f.bias == (0.0, 0.0, 0.0) and f.stuck_joints == (False, False, False)
    with pytest.raises(ConfigError, match=r"FaultTimeline\.bias: \[1\.0, 0\.0\] has 2 values for the 3 actuators"):
        FaultTimeline(alpha_fault=A3, bias=(1.0, 0.0))
    with pytest.raises(ConfigError, match=r"FaultTimeline\.events: event 0 .* \(t_ns, alpha1, alpha2, alpha3\)"):
        FaultTimeline(profile="sequence", alpha_fault=A3, events=((4 * S, 0.5, 0.5),))


@pytest.mark.parametrize(("timeline", "data"), [
    (make("step"), [4.0, 0.5, 0.7]),
    (make("ramp", ramp_duration=0.5), [4.0, 0.5, 0.7, 0.5]),
    (make("intermittent", period=0.4, duty=0.25), [4.0, 0.5, 0.7, 0.4, 0.25]),
    (make("sequence", events=[4.0, 0.8, 0.9, 5.5, 0.5, 0.25]), [4.0, 0.5, 0.7, 4.0, 0.8, 0.9, 5.5, 0.5, 0.25]),
    (make("bias", bias=[2.0, -1.0]), [4.0, 0.5, 0.7, 2.0, -1.0]),
    (make("stuck", stuck_joints=[0, 1]), [4.0, 0.5, 0.7, 0.0, 1.0]),
], ids=PROFILES)
def test_the_two_joint_schedule_message_keeps_its_layout(timeline: FaultTimeline, data: list[float]) -> None:
    """[t_f, a1, a2, *the profile's values], as bags recorded before n joints hold it."""
    assert timeline.to_message() == (timeline.profile, data)
    assert FaultTimeline.from_message(timeline.profile, data) == timeline


@pytest.mark.parametrize(("timeline", "data"), [
    (make3("step"), [4.0, *A3]),
    (make3("ramp", ramp_duration=0.5), [4.0, *A3, 0.5]),
    (make3("intermittent", period=0.4, duty=0.25), [4.0, *A3, 0.4, 0.25]),
    (make3("sequence", events=[4.0, 0.8, 0.9, 1.0, 5.5, 0.5, 0.25, 0.3]),
     [4.0, *A3, 4.0, 0.8, 0.9, 1.0, 5.5, 0.5, 0.25, 0.3]),
    (make3("bias", bias=[2.0, -1.0, 0.5]), [4.0, *A3, 2.0, -1.0, 0.5]),
    (make3("stuck", stuck_joints=[1, 0, 1]), [4.0, *A3, 1.0, 0.0, 1.0]),
], ids=PROFILES)
def test_a_three_joint_schedule_message_is_the_same_layout_with_three_per_joint_values(
        timeline: FaultTimeline, data: list[float]) -> None:
    assert timeline.to_message() == (timeline.profile, data)
    assert FaultTimeline.from_message(timeline.profile, data, joints=3) == timeline


@pytest.mark.parametrize(("label", "data", "message"), [
    ("step", [4.0, 0.5, 0.7, 0.9, 1.0], r"a step schedule has 4 values, got 5 \(for 3 joints\)"),
    ("bias", [4.0, 0.5, 0.7, 0.9, 1.0, 2.0], r"a bias schedule has 7 values, got 6 \(for 3 joints\)"),
    ("ramp", [4.0, 0.5], r"expected \[t_f, alpha1, alpha2, alpha3, \.\.\.\] for 3 joints, got 2 values"),
])
def test_a_schedule_message_of_the_wrong_size_for_three_joints_is_refused(
        label: str, data: list[float], message: str) -> None:
    with pytest.raises(ConfigError, match=r"^schedule: " + message):
        FaultTimeline.from_message(label, data, joints=3)


def test_the_fault_state_and_its_replay_for_three_actuators() -> None:
    state = FaultState(make3("stuck", stuck_joints=[0, 0, 1]))
    assert state.applied(3 * S) == ((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), None)
    assert state.applied(5 * S) == ((0.5, 0.7, 0.0), (0.0, 0.0, 0.0), (False, False, True))
    assert state.receive((0.9, 0.8, 0.7))
    state.take()
    assert state.alpha(5 * S) == (0.9, 0.8, 0.0)  # the override does not revive a stuck actuator
    restored = FaultState.restore(state.snapshot(), joints=3)
    assert restored.timeline == state.timeline and restored.override == (0.9, 0.8, 0.7)
    steps = np.array([3 * S, 5 * S], dtype=np.int64)
    got = replay(steps, make3("step"), [(4 * S + 1, make3("bias", bias=[1.0, 2.0, 3.0]))])
    assert got.shape == (2, 3)
    np.testing.assert_array_equal(got, [[1.0, 1.0, 1.0], A3])


def _edges(timelines: list[FaultTimeline]) -> np.ndarray:
    """Times around every change a timeline can have, plus a grid: where a held value would go wrong."""
    edges = []
    for tl in timelines:
        f = tl.fault_time_ns
        edges += [f - 1, f, f + 1, f + tl.ramp_duration_ns - 1, f + tl.ramp_duration_ns]
        for period in range(15):
            start = f + period * tl.period_ns
            edges += [start - 1, start, start + tl.on_ns - 1, start + tl.on_ns]
        edges += [t + d for t, *_ in tl.events for d in (-1, 0, 1)]
    t_ns = np.unique(np.array([*range(0, 1_000_000_001, 9_970_000), *edges], dtype=np.int64))
    return t_ns[t_ns >= 0]


def test_a_value_holds_until_the_time_the_timeline_gives_and_no_longer_is_assumed() -> None:
    """holds_until never reaches past a change: every sample up to it has the value at its start."""
    from ftc_arm_ros.core.faults import BatchTimeline

    from .test_batch import random_timelines

    timelines = random_timelines(np.random.default_rng(29), 60)
    t_ns = _edges(timelines)
    arrays = BatchTimeline(timelines)
    alpha, bias, stuck = arrays.alpha(t_ns), arrays.bias_at(t_ns), arrays.stuck_at(t_ns)
    until = arrays.holds_until(t_ns)
    assert np.all(until > t_ns[:, None])
    samples = np.arange(t_ns.size)
    for i, tl in enumerate(timelines):
        value = np.concatenate([alpha[:, i], bias[:, i], stuck[:, i]], axis=1)
        changes = np.flatnonzero(np.any(value[1:] != value[:-1], axis=1)) + 1  # samples unlike the one before
        changes = np.append(changes, t_ns.size)  # past the last sample: no change seen
        next_change = changes[np.searchsorted(changes, samples, side="right")]
        covered = np.searchsorted(t_ns, until[:, i], side="left")  # samples before holds_until
        assert np.all(next_change >= covered), tl


def test_a_timeline_asked_step_by_step_answers_as_its_arrays_do_at_each_time() -> None:
    """The reuse of a held value is invisible: forwards, backwards and at every edge."""
    from ftc_arm_ros.core.faults import BatchTimeline

    from .test_batch import random_timelines

    timelines = random_timelines(np.random.default_rng(31), 18)
    t_ns = _edges(timelines)
    for tl in timelines:
        truth = BatchTimeline([tl])
        alpha, bias, stuck = truth.alpha(t_ns)[:, 0], truth.bias_at(t_ns)[:, 0], truth.stuck_at(t_ns)[:, 0]
        for order in (range(t_ns.size), reversed(range(t_ns.size))):
            for s in order:
                t = int(t_ns[s])
                assert tl.alpha(t) == tuple(alpha[s].tolist()), (tl, t)
                assert tl.bias_at(t) == tuple(bias[s].tolist()) and tl.stuck_at(t) == tuple(stuck[s].tolist())
