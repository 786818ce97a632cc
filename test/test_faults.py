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
from ftc_arm_ros.core.faults import PROFILES, FaultState, FaultTimeline, describe, timeline_from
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
