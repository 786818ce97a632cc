"""bag_recorder and analysis.bag: round trips, signals, SIGKILL durability, refused parameters.

The ROS tests run in-process on their own rclpy Context; the signal tests start the recorder as
``python -m ftc_arm_ros.nodes.bag_recorder``. All traffic stays on this host and on a domain
derived from the pid, so parallel runs on a shared machine do not hear each other.
"""

from __future__ import annotations

import re
import signal
import sqlite3
import struct
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ftc_arm_ros.analysis.bag import read_bag
from ftc_arm_ros.analysis.errors import BagError
from ftc_arm_ros.core.errors import ConfigError
from ftc_arm_ros.nodes.bag_recorder import TYPESTORE, BagRecorder, stamped
from ftc_arm_ros.nodes.qos import LATCHED_QOS

from .conftest import root_topics as topics

pytestmark = pytest.mark.crash

REPO = Path(__file__).resolve().parents[1]
STORAGES = ("mcap", "sqlite3")
# Deep enough that the test can publish a whole step without spinning and lose nothing.
PUB_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                     history=HistoryPolicy.KEEP_LAST, depth=1000)
T0_NS = 1_995_000_000  # the run crosses a whole second: sec and nanosec both change
DT_NS = 1_000_000
TIMEOUT_S = 20.0


# --- helpers -------------------------------------------------------------------------------


def spin_until(ex: Executor, cond: Callable[[], bool], what: str, timeout: float = TIMEOUT_S) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        ex.spin_once(timeout_sec=0.01)


def wait_until(cond: Callable[[], bool], what: str, timeout: float = TIMEOUT_S) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.02)


def reached(rec: BagRecorder, names: list[str], count: int) -> Callable[[], bool]:
    """A condition: the recorder has written ``count`` messages on each of ``names``."""
    return lambda: all(rec.counts.get(t) == count for t in names)


def stamp_ns(k: int) -> int:
    return T0_NS + k * DT_NS


def clock_msg(ns: int) -> Clock:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
    return msg


def joint_msg(ns: int, q: list[float], qdot: list[float], effort: list[float]) -> JointState:
    msg = JointState(name=list(topics.JOINT_NAMES), position=q, velocity=qdot, effort=effort)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    return msg


def q_of(k: int) -> list[float]:
    return [0.5 * np.sin(k * 1e-3), -0.25 + k / 3.0]


def recorder(ctx: Context, bag: Path, storage: str = "mcap", **params: Any) -> BagRecorder:
    overrides = [Parameter("output", value=str(bag)), Parameter("storage", value=storage),
                 Parameter("use_sim_time", value=True)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return BagRecorder(context=ctx, parameter_overrides=overrides)


def mcap_message_counts(path: Path) -> dict[int, int]:
    """Message records per channel in the complete chunks of an mcap file (killed or not)."""
    data = path.read_bytes()
    if len(data) < 8:
        return {}  # nothing flushed yet
    assert data[:8] == b"\x89MCAP0\r\n", f"{path} is not an mcap file"
    pos, counts = 8, dict[int, int]()
    while pos + 9 <= len(data):
        op = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        if pos + 9 + length > len(data):
            break  # a record still being written
        if op == 0x06:  # Chunk: start, end, size, crc, compression, records
            body = data[pos + 9: pos + 9 + length]
            (clen,) = struct.unpack_from("<I", body, 28)
            assert body[32:32 + clen] == b"", "the recorder writes uncompressed chunks"
            (rlen,) = struct.unpack_from("<Q", body, 32 + clen)
            recs, p = body[40 + clen: 40 + clen + rlen], 0
            while p < len(recs):
                (rec_len,) = struct.unpack_from("<Q", recs, p + 1)
                if recs[p] == 0x05:
                    (cid,) = struct.unpack_from("<H", recs, p + 9)
                    counts[cid] = counts.get(cid, 0) + 1
                p += 9 + rec_len
        pos += 9 + length
    return counts


def on_disk_counts(bag: Path) -> list[int]:
    """Sorted messages per topic that are in the storage file now, read without rosbags."""
    db3 = bag / f"{bag.name}.db3"
    if db3.exists():
        con = sqlite3.connect(db3)
        try:
            rows = con.execute("SELECT count(*) FROM messages GROUP BY topic_id").fetchall()
        except sqlite3.OperationalError:
            return []  # tables not committed yet
        finally:
            con.close()
        return sorted(n for (n,) in rows)
    mcap = bag / f"{bag.name}.mcap"
    return sorted(mcap_message_counts(mcap).values()) if mcap.exists() else []


# --- pure parts ----------------------------------------------------------------------------


def test_timestamp_rule_picks_header_and_clock_types() -> None:
    assert stamped("sensor_msgs/msg/JointState")
    assert stamped("rosgraph_msgs/msg/Clock")
    assert not stamped("std_msgs/msg/Float64MultiArray")
    assert not stamped("trajectory_msgs/msg/JointTrajectory")  # its stamp is a start time
    assert not stamped("no_such_pkg/msg/Nothing")


def test_read_bag_refuses_missing_path_and_non_bags(tmp_path: Path) -> None:
    missing = tmp_path / "nope"
    with pytest.raises(BagError, match=re.escape(str(missing))):
        read_bag(missing)
    (tmp_path / "notabag").mkdir()
    (tmp_path / "notabag" / "x.txt").write_text("hello")
    with pytest.raises(BagError, match="not a readable rosbag2") as info:
        read_bag(tmp_path / "notabag")
    assert str(tmp_path / "notabag") in str(info.value)
    text = tmp_path / "file.txt"
    text.write_text("hello")
    with pytest.raises(BagError, match="not a readable rosbag2"):
        read_bag(text)
    assert issubclass(BagError, ValueError)


def write_bag(path: Path, content: dict[str, tuple[str, list[Any]]]) -> None:
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for topic, (msgtype, msgs) in content.items():
            conn = w.add_connection(topic, msgtype, typestore=TYPESTORE)
            for i, msg in enumerate(msgs):
                w.write(conn, i, TYPESTORE.serialize_cdr(msg, msgtype))


def float_array(values: list[float]) -> Any:
    cls = TYPESTORE.types["std_msgs/msg/Float64MultiArray"]
    layout = TYPESTORE.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return cls(layout=layout, data=np.array(values, dtype=np.float64))


def test_read_bag_names_missing_topic_and_bag(tmp_path: Path) -> None:
    bag = tmp_path / "only_alpha"
    write_bag(bag, {topics.ALPHA_HAT: ("std_msgs/msg/Float64MultiArray", [float_array([1.0, 1.0])])})
    with pytest.raises(BagError, match=re.escape(f"{bag}: topic {topics.JOINT_STATES} is not in the bag")):
        read_bag(bag)
    data = read_bag(bag, required=[topics.ALPHA_HAT])
    assert data.counts == {topics.ALPHA_HAT: 1}
    assert data.joint_states.q.shape == (0, 0)
    np.testing.assert_array_equal(data.alpha_hat.values, [[1.0, 1.0]])


def test_read_bag_refuses_wrong_type_and_ragged_rows(tmp_path: Path) -> None:
    bag = tmp_path / "wrong_type"
    write_bag(bag, {topics.JOINT_STATES: ("std_msgs/msg/Float64MultiArray", [float_array([1.0])])})
    with pytest.raises(BagError, match=f"topic {topics.JOINT_STATES} has type std_msgs/msg/Float64MultiArray"):
        read_bag(bag, required=[])
    bag = tmp_path / "ragged"
    write_bag(bag, {topics.COMMANDS: ("std_msgs/msg/Float64MultiArray",
                                      [float_array([1.0, 2.0]), float_array([3.0])])})
    with pytest.raises(BagError, match=f"topic {topics.COMMANDS}: message 1 has 1 values"):
        read_bag(bag, required=[])


# --- in-process round trip -----------------------------------------------------------------


@pytest.mark.parametrize("storage", STORAGES)
def test_round_trip(context: Context, tmp_path: Path, storage: str) -> None:
    bag = tmp_path / "bag"
    pub_node = Node("bag_test_publisher", context=context)
    rec: BagRecorder | None = None
    ex = EventsExecutor(context=context)
    try:
        pubs = {
            topics.CLOCK: pub_node.create_publisher(Clock, topics.CLOCK, PUB_QOS),
            topics.JOINT_STATES: pub_node.create_publisher(JointState, topics.JOINT_STATES, PUB_QOS),
            topics.REFERENCE: pub_node.create_publisher(JointState, topics.REFERENCE, PUB_QOS),
            topics.COMMANDS: pub_node.create_publisher(Float64MultiArray, topics.COMMANDS, PUB_QOS),
            topics.ALPHA_HAT: pub_node.create_publisher(Float64MultiArray, topics.ALPHA_HAT, PUB_QOS),
            topics.ACTUATOR_EFFECTIVENESS: pub_node.create_publisher(
                Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS, LATCHED_QOS),
            topics.FAULT_SCHEDULE: pub_node.create_publisher(Float64MultiArray, topics.FAULT_SCHEDULE, LATCHED_QOS),
        }
        # Latched values published before the recorder exists must still reach the bag.
        pubs[topics.ACTUATOR_EFFECTIVENESS].publish(Float64MultiArray(data=[1.0, 1.0]))
        pubs[topics.FAULT_SCHEDULE].publish(Float64MultiArray(data=[4.0, 0.5, 0.7]))
        rec = recorder(context, bag, storage)
        ex.add_node(pub_node)
        ex.add_node(rec)
        r = rec
        spin_until(ex, lambda: set(pubs) <= set(r.counts), "the recorder to subscribe to every topic")
        spin_until(ex, lambda: r.counts[topics.ACTUATOR_EFFECTIVENESS] == 1 and r.counts[topics.FAULT_SCHEDULE] == 1,
                   "the latched values")
        n = 60
        stepped = [topics.CLOCK, topics.JOINT_STATES, topics.REFERENCE, topics.COMMANDS, topics.ALPHA_HAT]
        for k in range(n):  # lockstep like the graph: the clock first, then the step's messages
            ns = stamp_ns(k)
            pubs[topics.CLOCK].publish(clock_msg(ns))
            spin_until(ex, reached(r, [topics.CLOCK], k + 1), f"/clock {k}")
            pubs[topics.JOINT_STATES].publish(joint_msg(ns, q_of(k), [k * 0.1, -k * 0.1], [1.5, -2.5 + k]))
            pubs[topics.REFERENCE].publish(joint_msg(ns, [k * 1e-3, 2.0], [0.25, 0.5], [k * 0.01, 7.0]))
            pubs[topics.COMMANDS].publish(Float64MultiArray(data=[k * 0.01, 7.0]))
            pubs[topics.ALPHA_HAT].publish(Float64MultiArray(data=[1.0 - k * 1e-3, 0.9]))
            spin_until(ex, reached(r, stepped, k + 1), f"step {k}")
        # A topic whose publisher appears late is found by the steady-clock discovery timer.
        late = pub_node.create_publisher(JointTrajectory, topics.JOINT_TRAJECTORY, LATCHED_QOS)
        late.publish(JointTrajectory(joint_names=list(topics.JOINT_NAMES), points=[
            JointTrajectoryPoint(positions=[0.1, 0.2], velocities=[0.0, 0.0], accelerations=[0.0, 0.0])]))
        spin_until(ex, lambda: r.counts.get(topics.JOINT_TRAJECTORY) == 1, "the late topic")
        counts = dict(rec.counts)
        assert rec.latest_sim_ns == stamp_ns(n - 1)
        rec.close()
        rec.close()  # idempotent
    finally:
        ex.shutdown()
        for node in (rec, pub_node):
            if node is not None:
                node.destroy_node()

    expected = {t: n for t in (topics.CLOCK, topics.JOINT_STATES, topics.REFERENCE, topics.COMMANDS,
                               topics.ALPHA_HAT)}
    expected |= {topics.ACTUATOR_EFFECTIVENESS: 1, topics.FAULT_SCHEDULE: 1, topics.JOINT_TRAJECTORY: 1}
    assert counts == expected
    step_ns = np.array([stamp_ns(k) for k in range(n)], dtype=np.int64)

    data = read_bag(bag)
    assert dict(data.counts) == expected
    js = data.joint_states
    np.testing.assert_array_equal(js.t_ns, step_ns)
    np.testing.assert_array_equal(js.t, step_ns / 1e9)
    np.testing.assert_array_equal(js.q, [q_of(k) for k in range(n)])
    np.testing.assert_array_equal(js.qdot, [[k * 0.1, -k * 0.1] for k in range(n)])
    np.testing.assert_array_equal(js.effort, [[1.5, -2.5 + k] for k in range(n)])
    assert js.names == topics.JOINT_NAMES
    ref = data.reference
    np.testing.assert_array_equal(ref.t_ns, step_ns)
    np.testing.assert_array_equal(ref.q_d, [[k * 1e-3, 2.0] for k in range(n)])
    np.testing.assert_array_equal(ref.qdot_d, [[0.25, 0.5]] * n)
    np.testing.assert_array_equal(ref.u, [[k * 0.01, 7.0] for k in range(n)])
    # Unstamped topics carry the latest sim time: here the clock of their step.
    np.testing.assert_array_equal(data.commands.t_ns, step_ns)
    np.testing.assert_array_equal(data.commands.values, [[k * 0.01, 7.0] for k in range(n)])
    np.testing.assert_array_equal(data.alpha_hat.t_ns, step_ns)
    np.testing.assert_array_equal(data.alpha_hat.values, [[1.0 - k * 1e-3, 0.9] for k in range(n)])
    np.testing.assert_array_equal(data.actuator_effectiveness.t_ns, [0])  # before the first clock
    np.testing.assert_array_equal(data.actuator_effectiveness.values, [[1.0, 1.0]])
    assert not js.q.flags.writeable

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9
    assert meta["storage_identifier"] == storage
    decoded: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for conn in reader.connections:
            assert conn.msgtype == topics.RECORDED[conn.topic]
            qos = conn.ext.offered_qos_profiles  # type: ignore[union-attr]
            assert len(qos) == 1, conn.topic
            latched = conn.topic in (topics.ACTUATOR_EFFECTIVENESS, topics.FAULT_SCHEDULE, topics.JOINT_TRAJECTORY)
            assert qos[0].durability.name == ("TRANSIENT_LOCAL" if latched else "VOLATILE"), conn.topic
            assert qos[0].reliability.name == "RELIABLE"
        for conn, t, raw in reader.messages():
            decoded.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    assert {t: len(v) for t, v in decoded.items()} == expected
    assert [t for t, _ in decoded[topics.CLOCK]] == list(step_ns)
    assert [m.clock.sec * 10**9 + m.clock.nanosec for _, m in decoded[topics.CLOCK]] == list(step_ns)
    (t_traj, traj), = decoded[topics.JOINT_TRAJECTORY]
    assert t_traj == stamp_ns(n - 1)
    assert list(traj.joint_names) == list(topics.JOINT_NAMES)
    np.testing.assert_array_equal(traj.points[0].positions, [0.1, 0.2])
    (_, schedule), = decoded[topics.FAULT_SCHEDULE]
    np.testing.assert_array_equal(schedule.data, [4.0, 0.5, 0.7])


def test_odd_input_is_recorded_not_fatal(context: Context, tmp_path: Path) -> None:
    bag = tmp_path / "odd"
    pub_node = Node("bag_test_odd", context=context)
    rec: BagRecorder | None = None
    ex = EventsExecutor(context=context)
    try:
        clock = pub_node.create_publisher(Clock, topics.CLOCK, PUB_QOS)
        js = pub_node.create_publisher(JointState, topics.JOINT_STATES, PUB_QOS)
        rec = recorder(context, bag, topics=[topics.CLOCK, topics.JOINT_STATES])
        ex.add_node(pub_node)
        ex.add_node(rec)
        r = rec
        spin_until(ex, lambda: set(r.counts) == {topics.CLOCK, topics.JOINT_STATES}, "subscriptions")
        clock.publish(clock_msg(5 * 10**9))
        spin_until(ex, lambda: r.counts[topics.CLOCK] == 1, "the clock")
        short = b"\x00\x01\x00\x00\x07"  # an encapsulation header and one byte: no stamp to read
        js.publish(short)
        negative = joint_msg(0, [0.0, 0.0], [], [])
        negative.header.stamp.sec = -3
        js.publish(negative)
        spin_until(ex, lambda: r.counts[topics.JOINT_STATES] == 2, "the odd messages")
        assert rec.unreadable_stamps == 2
        rec.close()
    finally:
        ex.shutdown()
        for node in (rec, pub_node):
            if node is not None:
                node.destroy_node()
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        got = [(t, raw) for conn, t, raw in reader.messages() if conn.topic == topics.JOINT_STATES]
    assert [t for t, _ in got] == [5 * 10**9, 5 * 10**9]  # the latest sim time
    assert got[0][1] == short


# --- parameters ----------------------------------------------------------------------------


def test_bad_parameters_are_refused_with_a_reason(context: Context, tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with pytest.raises(ConfigError, match=r"bag_recorder.storage: unknown value \(got 'rosbag1'\); "
                                          r"expected one of 'mcap', 'sqlite3'"):
        recorder(context, bag, "rosbag1")
    assert not bag.exists()
    with pytest.raises(ConfigError, match="invalid topic name 'no spaces'"):
        recorder(context, bag, topics=["no spaces"])
    (tmp_path / "taken").mkdir()
    with pytest.raises(ConfigError, match="exists already"):
        recorder(context, tmp_path / "taken")

    rec = recorder(context, bag, "sqlite3")
    try:
        result = rec.set_parameters([Parameter("storage", value="rosbag1")])[0]
        assert not result.successful
        assert "expected one of 'mcap', 'sqlite3'" in result.reason
        result = rec.set_parameters([Parameter("output", value=str(tmp_path / "other"))])[0]
        assert not result.successful
        assert "cannot change while recording" in result.reason
        assert rec.params.values["output"] == str(bag)
        assert rec.get_parameter("storage").value == "sqlite3"
    finally:
        rec.close()
        rec.destroy_node()


def run_recorder(*ros_args: str) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "ftc_arm_ros.nodes.bag_recorder", "--ros-args", *ros_args]
    return subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.kill()
    proc.communicate(timeout=10)


def test_bad_parameter_on_the_command_line_exits_2(tmp_path: Path) -> None:
    proc = run_recorder("-p", f"output:={tmp_path / 'bag'}", "-p", "storage:=rosbag1")
    try:
        out, _ = proc.communicate(timeout=TIMEOUT_S)
        assert proc.returncode == 2, out
        assert "bag_recorder.storage: unknown value (got 'rosbag1'); expected one of 'mcap', 'sqlite3'" in out
        assert "Traceback" not in out
    finally:
        stop(proc)


# --- the recorder as a process: signals and SIGKILL ----------------------------------------


def publish_steps(context: Context, n: int, subscribers_on_clock: int) -> None:
    """Publish n lockstep-like steps once the recorder (another process) has subscribed."""
    node = Node("bag_test_remote_publisher", context=context)
    ex = EventsExecutor(context=context)
    try:
        clock = node.create_publisher(Clock, topics.CLOCK, PUB_QOS)
        js = node.create_publisher(JointState, topics.JOINT_STATES, PUB_QOS)
        alpha = node.create_publisher(Float64MultiArray, topics.ALPHA_HAT, PUB_QOS)
        ex.add_node(node)
        spin_until(ex, lambda: clock.get_subscription_count() >= subscribers_on_clock
                   and js.get_subscription_count() >= 1 and alpha.get_subscription_count() >= 1,
                   "the recorder process to subscribe")
        for k in range(n):
            ns = stamp_ns(k)
            clock.publish(clock_msg(ns))
            js.publish(joint_msg(ns, q_of(k), [0.0, 0.0], [0.0, 0.0]))
            alpha.publish(Float64MultiArray(data=[1.0, 1.0 - k * 1e-4]))
        for pub in (clock, js, alpha):
            assert pub.wait_for_all_acked(Duration(seconds=TIMEOUT_S))
    finally:
        ex.shutdown()
        node.destroy_node()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_exits_cleanly_on_signal_with_a_readable_bag(context: Context, tmp_path: Path, sig: int) -> None:
    bag = tmp_path / "bag"
    n = 100
    proc = run_recorder("-p", f"output:={bag}", "-p", "storage:=mcap")
    try:
        publish_steps(context, n, subscribers_on_clock=1)
        # Signal only once every message is in the file, so the count below is exact.
        wait_until(lambda: on_disk_counts(bag) == [n, n, n], "the periodic flush")
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=TIMEOUT_S)  # a bound for a hang, not a speed claim
        assert proc.returncode == 0, out
        assert "Traceback" not in out
        assert f"wrote {3 * n} messages" in out
    finally:
        stop(proc)
    data = read_bag(bag, required=[topics.JOINT_STATES, topics.ALPHA_HAT])
    assert data.counts == {topics.CLOCK: n, topics.JOINT_STATES: n, topics.ALPHA_HAT: n}
    np.testing.assert_array_equal(data.joint_states.t_ns, [stamp_ns(k) for k in range(n)])
    np.testing.assert_array_equal(data.joint_states.q, [q_of(k) for k in range(n)])
    np.testing.assert_array_equal(data.alpha_hat.values[:, 1], [1.0 - k * 1e-4 for k in range(n)])


@pytest.mark.parametrize("storage", STORAGES)
def test_sigkill_keeps_what_was_flushed(context: Context, tmp_path: Path, storage: str) -> None:
    """rosbags alone keeps < 1 MiB of mcap, or an sqlite3 transaction, in memory: the timer flushes."""
    bag = tmp_path / "bag"
    n = 300
    proc = run_recorder("-p", f"output:={bag}", "-p", f"storage:={storage}", "-p", "use_sim_time:=true")
    try:
        # use_sim_time: the recorder's time source subscribes to /clock too
        publish_steps(context, n, subscribers_on_clock=2)
        wait_until(lambda: on_disk_counts(bag) == [n, n, n], "the periodic flush")
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=TIMEOUT_S)
    finally:
        stop(proc)
    assert not (bag / "metadata.yaml").exists()
    assert on_disk_counts(bag) == [n, n, n]
    with pytest.raises(BagError, match=r"metadata\.yaml"):
        read_bag(bag)
    if storage == "sqlite3":  # a killed sqlite3 bag still reads as a bare .db3 file
        data = read_bag(bag / "bag.db3", required=[topics.JOINT_STATES])
        np.testing.assert_array_equal(data.joint_states.t_ns, [stamp_ns(k) for k in range(n)])
        np.testing.assert_array_equal(data.joint_states.q, [q_of(k) for k in range(n)])

