# mypy: disallow-untyped-calls=False
"""Bags from bag_recorder open in other readers; bags from ``ros2 bag record`` analyse the same.

The recorder runs in-process on its own rclpy Context (conftest keeps traffic on this host
and on a per-run domain). The ``ros2 bag record``-style bag is written with rosbags' Writer
the way rosbag2 stores it: wall-clock receive times as bag timestamps.
"""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path
from typing import Any, cast

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Nodetype
from rosbags.rosbag2 import StoragePlugin, Writer
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ftc_arm_ros.analysis.bag import NO_SCHEDULES, Schedules, Series, read_bag
from ftc_arm_ros.analysis.report import bag_report
from ftc_arm_ros.analysis.runs import series_from_bag, true_alpha
from ftc_arm_ros.core.config import Scenario
from ftc_arm_ros.core.faults import FaultTimeline, step_fault
from ftc_arm_ros.core.simulation import SimulationResult, detection_report, result_report, simulate
from ftc_arm_ros.nodes.bag_recorder import TYPESTORE, BagRecorder
from ftc_arm_ros.nodes.qos import LATCHED_QOS

from .conftest import root_topics as topics
from .test_bag_recorder import PUB_QOS, STORAGES, clock_msg, joint_msg, recorder, spin_until, stamp_ns

pytestmark = pytest.mark.graph


def plain(msg: Any, msgtype: str) -> Any:
    """A message as nested dicts and lists, from any library's message object (field names agree)."""
    out: dict[str, Any] = {}
    for name, (kind, spec) in TYPESTORE.fielddefs[msgtype][1]:
        value, detail = getattr(msg, name), cast(Any, spec)
        if kind == Nodetype.NAME:
            out[name] = plain(value, detail)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (inner_kind, inner), _ = detail
            out[name] = [plain(v, inner) if inner_kind == Nodetype.NAME else v for v in value]
        else:
            out[name] = value
    return out


def float_array(values: list[float], label: str = "") -> Float64MultiArray:
    layout = MultiArrayLayout(dim=[MultiArrayDimension(label=label, size=len(values), stride=len(values))]
                              if label else [], data_offset=0)
    return Float64MultiArray(layout=layout, data=values)


def sample_messages(n: int) -> dict[str, list[Any]]:
    """What the test publishes: every recorded topic, with values that differ per message."""
    traj = JointTrajectory(joint_names=list(topics.JOINT_NAMES), points=[
        JointTrajectoryPoint(positions=[0.1, 0.2], velocities=[0.3, -0.4], accelerations=[0.0, 5.0]),
        JointTrajectoryPoint(positions=[0.5, 0.6], velocities=[], accelerations=[], effort=[1.0, 2.0]),
    ])
    traj.header.frame_id = "base_link"
    traj.points[1].time_from_start.sec, traj.points[1].time_from_start.nanosec = 1, 500
    return {
        topics.CLOCK: [clock_msg(stamp_ns(k)) for k in range(n)],
        topics.JOINT_STATES: [joint_msg(stamp_ns(k), [k * 0.25, -k / 7.0], [1e-3 * k, 2.0], [k, -k])
                              for k in range(n)],
        topics.REFERENCE: [joint_msg(stamp_ns(k), [k * 0.5, 1.0], [0.0, -1e300], [k / 3.0, 0.0]) for k in range(n)],
        topics.COMMANDS: [float_array([k * 0.125, -7.5]) for k in range(n)],
        topics.ALPHA_HAT: [float_array([1.0 - k / 64.0, 0.875], "joint") for k in range(n)],
        topics.ACTUATOR_EFFECTIVENESS: [float_array([0.5, 0.7])],
        topics.FAULT_SCHEDULE: [float_array([4.0, 0.5, 0.7])],
        topics.JOINT_TRAJECTORY: [traj],
    }


def record_sample(context: Context, bag: Path, storage: str, sent: dict[str, list[Any]]) -> None:
    """Publish ``sent`` to an in-process bag_recorder (latched topics before it starts) and close it."""
    classes = {topics.CLOCK: Clock, topics.JOINT_STATES: JointState, topics.REFERENCE: JointState,
               topics.JOINT_TRAJECTORY: JointTrajectory}
    node = Node("interop_publisher", context=context)
    rec: BagRecorder | None = None
    ex = EventsExecutor(context=context)
    try:
        pubs = {t: node.create_publisher(classes.get(t, Float64MultiArray), t,
                                         LATCHED_QOS if t in (topics.ACTUATOR_EFFECTIVENESS, topics.FAULT_SCHEDULE,
                                                              topics.JOINT_TRAJECTORY) else PUB_QOS)
                for t in sent}
        latched = [t for t in sent if pubs[t].qos_profile.durability == LATCHED_QOS.durability]
        for t in latched:
            for msg in sent[t]:
                pubs[t].publish(msg)
        rec = recorder(context, bag, storage)
        ex.add_node(node)
        ex.add_node(rec)
        r = rec
        spin_until(ex, lambda: set(sent) <= set(r.counts), "the recorder to subscribe to every topic")
        spin_until(ex, lambda: all(r.counts[t] == len(sent[t]) for t in latched), "the latched messages")
        stepped = [t for t in sent if t not in latched]
        for k in range(len(sent[topics.CLOCK])):
            for t in stepped:
                pubs[t].publish(sent[t][k])
            spin_until(ex, lambda k=k: all(r.counts[t] == k + 1 for t in stepped), f"step {k}")  # type: ignore[misc]
        rec.close()
    finally:
        ex.shutdown()
        for n in (rec, node):
            if n is not None:
                n.destroy_node()


@pytest.mark.parametrize("storage", STORAGES)
def test_recorder_bag_decodes_in_rosbags_and_mcap(context: Context, tmp_path: Path, storage: str) -> None:
    bag = tmp_path / "bag"
    sent = sample_messages(12)
    record_sample(context, bag, storage, sent)
    expected = {t: [plain(m, topics.RECORDED[t]) for m in msgs] for t, msgs in sent.items()}

    got: dict[str, list[Any]] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {t: topics.RECORDED[t] for t in sent}
        for conn, _, raw in reader.messages():
            got.setdefault(conn.topic, []).append(plain(reader.deserialize(raw, conn.msgtype), conn.msgtype))
    assert got == expected

    if storage != "mcap":
        return
    got = {}
    with (bag / "bag.mcap").open("rb") as f:
        reader2 = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader2.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == sum(len(v) for v in sent.values())
        for schema, channel, _, msg in reader2.iter_decoded_messages():
            assert schema is not None and schema.encoding == "ros2msg"
            assert "offered_qos_profiles" in channel.metadata
            got.setdefault(channel.topic, []).append(plain(msg, schema.name))
    assert got == expected


# --- ros2 bag record-style bags --------------------------------------------------------------


def _cdr(msgtype: str, **fields: Any) -> bytes:
    return bytes(TYPESTORE.serialize_cdr(TYPESTORE.types[msgtype](**fields), msgtype))


def _stamp(ns: int) -> Any:
    return TYPESTORE.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _joint(ns: int, q: Any, qdot: Any, effort: Any) -> bytes:
    header = TYPESTORE.types["std_msgs/msg/Header"](stamp=_stamp(ns), frame_id="")
    return _cdr("sensor_msgs/msg/JointState", header=header, name=list(topics.JOINT_NAMES),
                position=np.asarray(q, dtype=np.float64), velocity=np.asarray(qdot, dtype=np.float64),
                effort=np.asarray(effort, dtype=np.float64))


def _array(values: Any) -> bytes:
    layout = TYPESTORE.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return _cdr("std_msgs/msg/Float64MultiArray", layout=layout, data=np.asarray(values, dtype=np.float64))


LATE_STEPS = 3
"""The fault injector's own alpha message reaches the bag this many steps after t_f."""


def write_run(path: Path, result: SimulationResult, scenario: Scenario, wall_clock: bool,
              repeated: Collection[int] = (), unanswered: Collection[int] = ()) -> None:
    """A run of the core as the graph publishes it, stored with sim-time or wall-clock bag times.

    Per step k, in publication order: /clock, /joint_states, /ftc_controller/reference,
    alpha_hat, commands. Latched at start: alpha [1, 1] and the schedule [t_f, alpha_fault].
    The fault injector's alpha_fault message arrives ``LATE_STEPS`` steps after t_f.
    Restarts: a ``repeated`` step has its state and its whole answer a second time (a resumed
    plant, a controller answering again); an ``unanswered`` step has no reference (a controller
    killed between its command and its reference).
    """
    tr = result.trace
    step_ns = [round(t * 1e9) for t in tr.t]
    k_fault = int(np.flatnonzero(tr.t >= scenario.fault.fault_time)[0])
    wall0 = 1_765_432_100_123_456_789

    def bag_time(k: int, slot: int) -> int:
        """slot 0..4 in step order; -1 before the run; 5 after the step's messages."""
        if not wall_clock:
            return 0 if k < 0 else step_ns[k]
        return wall0 + (k + 1) * 1_300_000 + slot * 50_000 + 17  # receive times, ~1.3 ms per step

    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {t: w.add_connection(t, topics.RECORDED[t], typestore=TYPESTORE) for t in (
            topics.CLOCK, topics.JOINT_STATES, topics.REFERENCE, topics.ALPHA_HAT, topics.COMMANDS,
            topics.ACTUATOR_EFFECTIVENESS, topics.FAULT_SCHEDULE)}
        w.write(conns[topics.ACTUATOR_EFFECTIVENESS], bag_time(-1, 0), _array([1.0, 1.0]))
        a_f = scenario.fault.alpha_fault
        w.write(conns[topics.FAULT_SCHEDULE], bag_time(-1, 1), _array([scenario.fault.fault_time, *a_f]))
        clock_cls = TYPESTORE.types["rosgraph_msgs/msg/Clock"]
        for k, ns in enumerate(step_ns):
            w.write(conns[topics.CLOCK], bag_time(k, 0), bytes(TYPESTORE.serialize_cdr(
                clock_cls(clock=_stamp(ns)), "rosgraph_msgs/msg/Clock")))
            w.write(conns[topics.JOINT_STATES], bag_time(k, 1), _joint(ns, tr.q[k], tr.qdot[k], tr.tau[k]))
            if k not in unanswered:
                w.write(conns[topics.REFERENCE], bag_time(k, 2), _joint(ns, tr.q_ref[k], tr.qdot_ref[k], tr.u[k]))
            w.write(conns[topics.ALPHA_HAT], bag_time(k, 3), _array(tr.alpha_hat[k]))
            w.write(conns[topics.COMMANDS], bag_time(k, 4), _array(tr.u[k]))
            if k in repeated:
                w.write(conns[topics.JOINT_STATES], bag_time(k, 6), _joint(ns, tr.q[k], tr.qdot[k], tr.tau[k]))
                w.write(conns[topics.ALPHA_HAT], bag_time(k, 7), _array(tr.alpha_hat[k]))
                w.write(conns[topics.COMMANDS], bag_time(k, 8), _array(tr.u[k]))
                w.write(conns[topics.REFERENCE], bag_time(k, 9), _joint(ns, tr.q_ref[k], tr.qdot_ref[k], tr.u[k]))
            if k == k_fault + LATE_STEPS:
                w.write(conns[topics.ACTUATOR_EFFECTIVENESS], bag_time(k, 5), _array(list(a_f)))


def test_ros2_bag_record_style_bag_gives_the_same_metrics(tmp_path: Path, paper: Scenario) -> None:
    result = simulate(paper, "ftc")
    tr = result.trace
    write_run(tmp_path / "sim", result, paper, wall_clock=False)
    write_run(tmp_path / "wall", result, paper, wall_clock=True)
    sim, wall = read_bag(tmp_path / "sim"), read_bag(tmp_path / "wall")
    assert not sim.derived_times and wall.derived_times
    step_ns = np.array([round(t * 1e9) for t in tr.t], dtype=np.int64)
    for data in (sim, wall):
        np.testing.assert_array_equal(data.commands.t_ns, step_ns)
        np.testing.assert_array_equal(data.alpha_hat.t_ns, step_ns)
        assert data.schedules.timelines == (paper.fault,)  # an unlabelled [t_f, a1, a2]: a step
        np.testing.assert_array_equal(data.schedules.t_ns, [0])  # before the first step
        np.testing.assert_array_equal(data.schedule.values, [[paper.fault.fault_time, *paper.fault.alpha_fault]])
        # the true alpha is the plant's (the core's), not the late copy on actuator_effectiveness
        np.testing.assert_array_equal(true_alpha(data.reference.t_ns, data.schedules, data.actuator_effectiveness),
                                      tr.alpha)
    k_fault = int(np.flatnonzero(tr.t >= paper.fault.fault_time)[0])
    late = true_alpha(wall.reference.t_ns, NO_SCHEDULES, wall.actuator_effectiveness)
    assert not np.array_equal(late[k_fault], tr.alpha[k_fault])  # without the schedule: 3 steps late
    np.testing.assert_array_equal(late[k_fault + LATE_STEPS:], tr.alpha[k_fault + LATE_STEPS:])

    core = {**result_report(result, paper.fault.fault_time), **detection_report(result, paper)}
    for data in (sim, wall):
        assert data.detections is None  # no fault_detector in this graph: the rule is replayed on the bag
        ours = bag_report(data, "ftc", paper.fault.fault_time)
        assert ours.keys() == core.keys() | {"detector_coverage"}
        assert ours["detector_coverage"] == 1.0  # the rule replayed on the bag takes every interval it holds
        for key in core.keys() - {"controller", "exec_time_s"}:
            assert ours[key] == pytest.approx(core[key], rel=1e-12, abs=1e-15), key


@pytest.mark.parametrize("wall_clock", [False, True])
def test_steps_sent_again_or_left_unanswered_by_a_restart_line_up(tmp_path: Path, paper: Scenario,
                                                                 wall_clock: bool) -> None:
    result = simulate(paper, "ftc")
    tr = result.trace
    write_run(tmp_path / "bag", result, paper, wall_clock, repeated={0, 10, 4321}, unanswered={7000})
    data = read_bag(tmp_path / "bag")
    assert data.counts[topics.JOINT_STATES] == tr.t.size + 3 and data.counts[topics.ALPHA_HAT] == tr.t.size + 3
    run = series_from_bag(data, "ftc", paper.fault.fault_time)
    keep = np.arange(tr.t.size) != 7000  # the step without a reference is not a control step in the bag
    np.testing.assert_allclose(run.t, tr.t[keep], rtol=0, atol=1e-12)  # through integer ns
    np.testing.assert_array_equal(run.q, tr.q[keep])
    np.testing.assert_array_equal(run.u, tr.u[keep])
    assert run.alpha_hat is not None
    np.testing.assert_array_equal(run.alpha_hat, tr.alpha_hat[keep])  # each step its own estimate
    np.testing.assert_array_equal(run.alpha_true, tr.alpha[keep])


NO_VALUES = Series(np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, 2)))


def _series(rows: list[tuple[float, list[float]]]) -> Series:
    t_ns = np.array([round(t * 1e9) for t, _ in rows], dtype=np.int64)
    return Series(t_ns, t_ns / 1e9, np.array([v for _, v in rows], dtype=np.float64).reshape(len(rows), -1))


def _schedules(rows: list[tuple[float, list[float]]]) -> Schedules:
    """Unlabelled (step) schedule messages [t_f, a1, a2] at the given times."""
    t_ns = np.array([round(t * 1e9) for t, _ in rows], dtype=np.int64)
    return Schedules(t_ns, t_ns / 1e9, tuple(FaultTimeline.from_message("", v) for _, v in rows))


def test_true_alpha_replays_schedule_and_service_events() -> None:
    steps = np.arange(0, 8_000_000_001, 500_000_000, dtype=np.int64)  # 0, 0.5, ..., 8 s
    schedule = _schedules([(0.0, [4.0, 0.5, 0.7]),  # the start-up timeline ...
                           (1.0, [2.25, 0.6, 0.8]),  # ... moved to 2.25 s by a parameter change at 1 s
                           (5.2, [-1.0, 0.6, 0.8]),  # clear: no fault from then on
                           (7.0, [7.0, 0.3, 0.9])])  # inject, with another alpha_fault, at 7 s
    eff = _series([(2.6, [0.6, 0.8]),  # the injector's own (late) copy of the step fault
                   (5.2, [1.0, 1.0]),  # clear's value, after its timeline
                   (7.0, [0.3, 0.9])])  # inject's value, after its timeline
    t = steps / 1e9
    want = np.where((t >= 2.25)[:, None] & (t < 5.2)[:, None], [0.6, 0.8], [1.0, 1.0])
    want[t >= 7.0] = [0.3, 0.9]
    np.testing.assert_array_equal(true_alpha(steps, schedule, eff), want)
    # a timeline cancelled before its time: never a fault, whatever came on actuator_effectiveness before it
    cancelled = _schedules([(0.0, [4.0, 0.5, 0.7]), (3.9, [-1.0, 0.5, 0.7])])
    np.testing.assert_array_equal(true_alpha(steps, cancelled, _series([(0.0, [0.9, 0.9])])),
                                  np.where((t >= 0.0)[:, None] & (t < 3.9)[:, None], [0.9, 0.9], [1.0, 1.0]))
    at_start = _schedules([(0.0, [0.0, 0.5, 0.7])])  # a fault from t = 0
    np.testing.assert_array_equal(true_alpha(steps, at_start, NO_VALUES), [[0.5, 0.7]] * 17)


def test_a_new_timeline_ends_an_effectiveness_override_and_one_announced_again_does_not() -> None:
    steps = np.arange(0, 10, dtype=np.int64) * 1_000_000_000  # 0..9 s
    t = steps / 1e9
    start = step_fault((0.5, 0.7), 6.0)
    _, data = start.to_message()
    sched = _schedules([(0.0, data), (5.0, data)])  # at 5 s the same timeline again (a restarted injector)
    eff = _series([(2.0, [0.8, 0.9])])  # a value set at run time
    got = true_alpha(steps, sched, eff)
    want = np.where((t >= 2.0)[:, None], [0.8, 0.9], [1.0, 1.0])  # the value holds: the fault's 6 s changes nothing
    np.testing.assert_array_equal(got, want)
    moved = _schedules([(0.0, data), (5.0, [6.0, 0.4, 0.6])])  # a different timeline at 5 s ends the override
    want = np.where((t >= 2.0)[:, None], [0.8, 0.9], [1.0, 1.0])
    want[t >= 5.0] = [1.0, 1.0]
    want[t >= 6.0] = [0.4, 0.6]
    np.testing.assert_array_equal(true_alpha(steps, moved, eff), want)
