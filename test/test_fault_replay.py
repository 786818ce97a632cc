"""The analysis's true alpha is the plant's rule (core.faults.replay), and its state is the ground truth.

The truths here are worked out independently of the code under test: the ramp as its formula,
the step at which a change is in force by comparing times, the metrics of the true state with
numpy. Bags are written with rosbags as bag_recorder stores them (bag time = sim time).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from ftc_arm_ros.analysis.analyse import fault_time_of
from ftc_arm_ros.analysis.bag import NO_SCHEDULES, Schedules, Series, read_bag
from ftc_arm_ros.analysis.errors import BagError
from ftc_arm_ros.analysis.report import bag_report
from ftc_arm_ros.analysis.runs import series_from_bag, true_alpha
from ftc_arm_ros.core.faults import NO_FAULT, FaultTimeline, replay, step_fault, timeline_from

from .conftest import root_topics as topics
from .test_partial import ARRAY, JS, TS, _array, _joint_state

pytestmark = pytest.mark.unit

S = 1_000_000_000
DT_NS = 1_000_000  # 1 ms steps
A_F = (0.5, 0.7)


def ramp(fault_time: float = 1.0, duration: float = 0.75) -> FaultTimeline:
    return timeline_from({"profile": "ramp", "fault_time": fault_time, "alpha_fault": list(A_F),
                          "ramp_duration": duration})


def analytic_ramp(t: np.ndarray, fault_time: float, duration: float) -> np.ndarray:
    """alpha_i(t) = 1 + (alpha_f,i - 1) min((t - t_f) / D, 1) from t_f on, 1 before."""
    frac = np.clip((t - fault_time) / duration, 0.0, 1.0)[:, None]
    return 1.0 + (np.asarray(A_F) - 1.0) * frac


def schedules(rows: list[tuple[int, FaultTimeline]], seq: list[int] | None = None) -> Schedules:
    t_ns = np.array([t for t, _ in rows], dtype=np.int64)
    return Schedules(t_ns, t_ns / 1e9, tuple(tl for _, tl in rows),
                     None if seq is None else np.array(seq, dtype=np.int64))


def values(rows: list[tuple[int, tuple[float, float]]], seq: list[int] | None = None) -> Series:
    t_ns = np.array([t for t, _ in rows], dtype=np.int64)
    return Series(t_ns, t_ns / 1e9, np.array([v for _, v in rows], dtype=np.float64).reshape(len(rows), 2),
                  None if seq is None else np.array(seq, dtype=np.int64))


NO_VALUES = values([])


# --- the rule ---------------------------------------------------------------------------------


def test_replay_of_a_ramp_is_the_analytic_ramp() -> None:
    steps = np.arange(0, 3 * S + 1, DT_NS, dtype=np.int64)
    got = replay(steps, NO_FAULT, [(0, ramp(1.0, 0.75))])
    want = analytic_ramp(steps / 1e9, 1.0, 0.75)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert np.all(got[steps < S] == 1.0) and np.all(got[steps >= 1_750_000_000] == A_F)
    # and the analysis gives the same through its own entry point
    np.testing.assert_array_equal(true_alpha(steps, schedules([(0, ramp(1.0, 0.75))]), NO_VALUES), got)


@pytest.mark.parametrize("arrival_ns", [355_000_000, 500_000_000])  # between two steps; on a step
def test_a_schedule_arriving_mid_run_takes_effect_from_the_step_at_or_after_its_time(arrival_ns: int) -> None:
    steps = np.arange(0, S + 1, 10_000_000, dtype=np.int64)  # 0, 10 ms, ..., 1 s
    late = step_fault(A_F, 0.2)  # its fault time already past when it arrives
    got = true_alpha(steps, schedules([(0, NO_FAULT), (arrival_ns, late)]), NO_VALUES)
    first = min(i for i, t in enumerate(steps.tolist()) if t >= arrival_ns)
    assert np.all(got[:first] == 1.0)
    assert np.all(got[first:] == A_F)
    # a timeline sent ahead of its fault: the fault's own time, whenever it arrived before it
    ahead = true_alpha(steps, schedules([(arrival_ns, step_fault(A_F, 0.8))]), NO_VALUES)
    np.testing.assert_array_equal(ahead, np.where((steps >= 800_000_000)[:, None], A_F, 1.0))


def test_an_override_holds_until_a_new_timeline() -> None:
    steps = np.arange(0, 5 * S + 1, 250_000_000, dtype=np.int64)
    t = steps / 1e9
    sched = schedules([(0, ramp(1.0, 0.75)), (3 * S, step_fault((0.6, 0.8), 3.5))])
    eff = values([(2 * S, (0.3, 0.4))])  # set at run time
    got = true_alpha(steps, sched, eff)
    want = analytic_ramp(t, 1.0, 0.75)  # the ramp until the override ...
    want[(t >= 2.0) & (t < 3.0)] = (0.3, 0.4)  # ... which replaces it until the next timeline ...
    want[t >= 3.0] = (1.0, 1.0)  # ... that is healthy until its own fault
    want[t >= 3.5] = (0.6, 0.8)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_an_override_cannot_revive_a_stuck_actuator() -> None:
    steps = np.arange(0, 4 * S + 1, 500_000_000, dtype=np.int64)
    t = steps / 1e9
    stuck = timeline_from({"profile": "stuck", "fault_time": 1.0, "alpha_fault": [0.9, 0.9], "stuck_joints": [0, 1]})
    got = true_alpha(steps, schedules([(0, stuck)]), values([(2 * S, (0.4, 0.6))]))
    want = np.ones((steps.size, 2))
    want[t >= 1.0] = (0.9, 0.0)
    want[t >= 2.0] = (0.4, 0.0)
    np.testing.assert_array_equal(got, want)


def test_changes_at_the_same_time_apply_in_the_order_the_bag_holds_them() -> None:
    steps = np.arange(0, 3 * S + 1, 500_000_000, dtype=np.int64)
    t = steps / 1e9
    sched = step_fault(A_F, 2.0)
    override = (0.9, 0.9)
    # the value first, then the timeline: the timeline ends it
    first = true_alpha(steps, schedules([(0, sched)], seq=[1]), values([(0, override)], seq=[0]))
    np.testing.assert_array_equal(first, np.where((t >= 2.0)[:, None], A_F, 1.0))
    # the timeline first, then the value: the value holds
    second = true_alpha(steps, schedules([(0, sched)], seq=[0]), values([(0, override)], seq=[1]))
    np.testing.assert_array_equal(second, np.full((steps.size, 2), 0.9))


def test_an_effectiveness_value_the_plant_refuses_is_left_out() -> None:
    steps = np.arange(0, 3, dtype=np.int64) * S
    eff = values([(S, (0.0, 0.5)), (2 * S, (0.5, 0.7))])  # alpha 0 is outside (0, 1]: the plant drops it
    np.testing.assert_array_equal(true_alpha(steps, NO_SCHEDULES, eff), [[1, 1], [1, 1], [0.5, 0.7]])


# --- through a bag ----------------------------------------------------------------------------


def _labelled(label: str, data: list[float]) -> bytes:
    dim = [TS.types["std_msgs/msg/MultiArrayDimension"](label=label, size=len(data), stride=len(data))]
    layout = TS.types["std_msgs/msg/MultiArrayLayout"](dim=dim, data_offset=0)
    return bytes(TS.serialize_cdr(TS.types[ARRAY](layout=layout, data=np.asarray(data, float)), ARRAY))


N_STEPS = 3000  # 0..3 s
T = np.arange(N_STEPS + 1) * DT_NS / 1e9
Q_REF = np.stack([np.sin(T), np.cos(T)], axis=1)
QDOT_REF = np.stack([np.cos(T), -np.sin(T)], axis=1)
Q_TRUE = Q_REF + 0.01 * np.stack([np.sin(5 * T), np.cos(3 * T)], axis=1)
QDOT_TRUE = QDOT_REF + 0.02 * np.stack([np.cos(4 * T), np.sin(2 * T)], axis=1)
OFFSET = np.array([0.05, -0.03])
"""What a (badly calibrated) sensor adds to the true state: joint_states = truth + OFFSET."""


def write_bag(bag: Path, schedule: tuple[str, list[float]], measured_offset: np.ndarray | None = None,
              truth: str = "none") -> None:
    """A run of the arrays above; ``truth``: "none" (no ground_truth topic), "messages", "empty" (connection only)."""
    offset = np.zeros(2) if measured_offset is None else measured_offset
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        names = [topics.JOINT_STATES, topics.REFERENCE, topics.ALPHA_HAT, topics.COMMANDS, topics.FAULT_SCHEDULE]
        if truth != "none":
            names.append(topics.GROUND_TRUTH)
        conn = {t: w.add_connection(t, topics.RECORDED[t], typestore=TS) for t in names}
        w.write(conn[topics.FAULT_SCHEDULE], 0, _labelled(*schedule))
        for k in range(N_STEPS + 1):
            ns = k * DT_NS
            u = [1.0 + T[k], -2.0]
            w.write(conn[topics.JOINT_STATES], ns, _joint_state(ns, Q_TRUE[k] + offset, QDOT_TRUE[k] + offset, u))
            if truth == "messages":
                w.write(conn[topics.GROUND_TRUTH], ns, _joint_state(ns, Q_TRUE[k], QDOT_TRUE[k], u))
            w.write(conn[topics.ALPHA_HAT], ns, _array([0.9, 0.8]))
            w.write(conn[topics.COMMANDS], ns, _array(u))
            w.write(conn[topics.REFERENCE], ns, _joint_state(ns, Q_REF[k], QDOT_REF[k], u))


def test_a_ramp_schedule_survives_the_bag_and_true_alpha_is_the_ramp(tmp_path: Path) -> None:
    timeline = ramp(1.0, 0.75)
    label, data = timeline.to_message()
    assert label == "ramp" and len(data) == 4
    write_bag(tmp_path / "bag", (label, data))
    bag = read_bag(tmp_path / "bag")  # no actuator_effectiveness at all: a ramp publishes none
    assert bag.schedules.timelines == (timeline,)
    assert bag.schedules.t_ns.tolist() == [0]
    assert fault_time_of(bag, default=9.0) == 1.0
    run = series_from_bag(bag, "ftc", 1.0)
    assert run.alpha_true is not None
    np.testing.assert_allclose(run.alpha_true, analytic_ramp(T, 1.0, 0.75), rtol=0, atol=1e-12)


def test_a_schedule_that_is_not_a_timeline_is_refused_naming_the_bag_time_and_reason(tmp_path: Path) -> None:
    with Writer(tmp_path / "bad", version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = {t: w.add_connection(t, ty, typestore=TS) for t, ty in (
            (topics.JOINT_STATES, JS), (topics.FAULT_SCHEDULE, ARRAY))}
        w.write(conn[topics.JOINT_STATES], 0, _joint_state(0, [0, 0], [0, 0], [0, 0]))
        w.write(conn[topics.JOINT_STATES], 500_000_000, _joint_state(500_000_000, [0, 0], [0, 0], [0, 0]))
        w.write(conn[topics.FAULT_SCHEDULE], 500_000_000, _labelled("ramp", [1.0, 0.5, 0.7]))  # no duration
    with pytest.raises(BagError, match=r"bad: topic /fault_injector/schedule: message 0 at t = 0\.500 s .*"
                                       r"a ramp schedule has 4 values, got 3"):
        read_bag(tmp_path / "bad", required=[topics.JOINT_STATES])


def _tracking(rep: dict[str, Any]) -> dict[str, Any]:
    return {k: rep[k] for k in ("rmse_q", "rmse_qdot", "peak_q", "ss_mae_q", "rmse_q_joint", "peak_q_joint")}


def test_with_ground_truth_the_metrics_are_of_the_true_state(tmp_path: Path) -> None:
    schedule = step_fault(A_F, 1.0).to_message()
    write_bag(tmp_path / "clean", schedule)
    write_bag(tmp_path / "noisy", schedule, OFFSET, truth="messages")
    write_bag(tmp_path / "empty", schedule, OFFSET, truth="empty")
    clean, noisy, empty = (read_bag(tmp_path / n) for n in ("clean", "noisy", "empty"))
    assert clean.ground_truth is None and empty.ground_truth is None and noisy.ground_truth is not None

    run = series_from_bag(noisy, "ftc", 1.0)
    np.testing.assert_array_equal(run.q, Q_TRUE)
    np.testing.assert_array_equal(run.qdot, QDOT_TRUE)
    assert run.q_measured is not None and run.qdot_measured is not None
    np.testing.assert_allclose(run.q_measured, Q_TRUE + OFFSET, rtol=0, atol=1e-15)
    np.testing.assert_allclose(run.qdot_measured, QDOT_TRUE + OFFSET, rtol=0, atol=1e-15)

    ours = bag_report(noisy, "ftc", 1.0)
    post = T >= 1.0 - 1e-9
    e = (Q_TRUE - Q_REF)[post]
    assert ours["rmse_q"] == pytest.approx(float(np.sqrt(np.mean(e ** 2))), rel=1e-12)
    assert _tracking(ours) == _tracking(bag_report(clean, "ftc", 1.0))  # the offset changes nothing
    # a ground_truth connection without messages is no truth: the measured state is used
    measured = bag_report(empty, "ftc", 1.0)
    e_measured = (Q_TRUE + OFFSET - Q_REF)[post]
    assert measured["rmse_q"] == pytest.approx(float(np.sqrt(np.mean(e_measured ** 2))), rel=1e-12)
    assert measured["rmse_q"] != pytest.approx(ours["rmse_q"])
