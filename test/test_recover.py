# mypy: disallow-untyped-calls=False
"""analysis.recover: killed recorders, stale metadata, cut mcap files, things that are not bags.

The truth in every test is what was written or published, or what an independent parser of
the storage (test_bag_recorder.on_disk_counts) finds on disk; never the recovery's output.
The recorder process runs on this host and the conftest's per-run domain.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import signal
import struct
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
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ftc_arm_ros.analysis.bag import read_bag
from ftc_arm_ros.analysis.errors import BagError
from ftc_arm_ros.analysis.recover import needs_recovery, recover_bag, recovered_path, scan_mcap
from ftc_arm_ros.nodes.bag_recorder import TYPESTORE
from ftc_arm_ros.nodes.qos import LATCHED_QOS

from .conftest import root_topics as topics
from .test_bag_recorder import (
    PUB_QOS,
    STORAGES,
    TIMEOUT_S,
    clock_msg,
    joint_msg,
    on_disk_counts,
    q_of,
    run_recorder,
    spin_until,
    stamp_ns,
    stop,
    wait_until,
)

pytestmark = pytest.mark.crash

JS = "sensor_msgs/msg/JointState"


def snapshot(folder: Path) -> dict[str, str]:
    """sha256 of every file in the folder: the original must be left exactly as it was."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def read_all(bag: Path) -> dict[str, list[tuple[int, Any]]]:
    """Every message of a closed bag, decoded by rosbags' AnyReader, per topic in bag order."""
    out: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([bag], default_typestore=TYPESTORE) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    return out


# --- the recorder killed with SIGKILL ---------------------------------------------------------


class Stream:
    """Publishes lockstep-like steps (/clock, /joint_states, alpha_hat, latched alpha) to a recorder process."""

    def __init__(self, context: Context) -> None:
        self.node = Node("recover_test_publisher", context=context)
        self.ex: Executor = EventsExecutor(context=context)
        self.ex.add_node(self.node)
        self.clock = self.node.create_publisher(Clock, topics.CLOCK, PUB_QOS)
        self.js = self.node.create_publisher(JointState, topics.JOINT_STATES, PUB_QOS)
        self.alpha = self.node.create_publisher(Float64MultiArray, topics.ALPHA_HAT, PUB_QOS)
        self.eff = self.node.create_publisher(Float64MultiArray, topics.ACTUATOR_EFFECTIVENESS, LATCHED_QOS)
        self.eff.publish(Float64MultiArray(data=[0.5, 0.7]))

    def wait_for_recorder(self) -> None:
        # use_sim_time: the recorder's time source subscribes to /clock too
        spin_until(self.ex, lambda: self.clock.get_subscription_count() >= 2 and all(
            p.get_subscription_count() >= 1 for p in (self.js, self.alpha, self.eff)), "the recorder to subscribe")

    def publish(self, ks: range, acked: bool = True) -> None:
        for k in ks:
            ns = stamp_ns(k)
            self.clock.publish(clock_msg(ns))
            self.js.publish(joint_msg(ns, q_of(k), [0.0, 0.0], [0.0, 0.0]))
            self.alpha.publish(Float64MultiArray(data=[1.0, 1.0 - k * 1e-4]))
        for pub in () if not acked else (self.clock, self.js, self.alpha, self.eff):
            assert pub.wait_for_all_acked(Duration(seconds=TIMEOUT_S))

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()


@pytest.mark.parametrize("storage", STORAGES)
def test_sigkill_mid_run_recovers_everything_flushed(context: Context, tmp_path: Path, storage: str) -> None:
    bag = tmp_path / "bag"
    n, more = 400, 300
    proc = run_recorder("-p", f"output:={bag}", "-p", f"storage:={storage}", "-p", "use_sim_time:=true")
    stream = Stream(context)
    try:
        stream.wait_for_recorder()
        stream.publish(range(n))
        wait_until(lambda: on_disk_counts(bag) == [1, n, n, n], "the periodic flush")
        stream.publish(range(n, n + more), acked=False)  # killed at once: most of these are not on disk
        proc.send_signal(signal.SIGKILL)
        proc.communicate(timeout=TIMEOUT_S)
        assert proc.returncode == -signal.SIGKILL
    finally:
        stop(proc)
        stream.close()
    assert not (bag / "metadata.yaml").exists()
    before = snapshot(bag)
    assert needs_recovery(bag) is not None and "no metadata.yaml" in str(needs_recovery(bag))

    rec = recover_bag(bag)
    assert snapshot(bag) == before  # the original is untouched (sqlite3: its journal too)
    # the independent count, on a copy: opening the .db3 with sqlite3 would roll back its journal
    on_disk = on_disk_counts(Path(shutil.copytree(bag, tmp_path / "copy" / "bag")))
    assert rec.recovered == recovered_path(bag) == tmp_path / "bag.recovered"
    assert rec.storage == storage and rec.metadata == "missing" and not rec.reused
    assert sorted(rec.per_topic.values()) == on_disk
    # each topic keeps a prefix of what was sent, at least what was flushed before the kill; the
    # three of a step are separate callbacks, so a flush between them may keep one topic a step
    # further than another
    kept = {t: rec.per_topic[t] for t in (topics.CLOCK, topics.JOINT_STATES, topics.ALPHA_HAT)}
    assert all(n <= k <= n + more for k in kept.values()) and max(kept.values()) - min(kept.values()) <= 1, kept
    assert rec.per_topic == {**kept, topics.ACTUATOR_EFFECTIVENESS: 1}
    assert rec.messages == sum(kept.values()) + 1

    meta = yaml.safe_load((rec.recovered / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == storage
    assert meta["message_count"] == rec.messages
    assert needs_recovery(rec.recovered) is None
    got = read_all(rec.recovered)
    js, clocks, alphas = kept[topics.JOINT_STATES], kept[topics.CLOCK], kept[topics.ALPHA_HAT]
    assert [t for t, _ in got[topics.JOINT_STATES]] == [stamp_ns(k) for k in range(js)]
    np.testing.assert_array_equal([m.position for _, m in got[topics.JOINT_STATES]], [q_of(k) for k in range(js)])
    assert [m.clock.sec * 10**9 + m.clock.nanosec for _, m in got[topics.CLOCK]] == [stamp_ns(k) for k in range(clocks)]
    np.testing.assert_array_equal([m.data[1] for _, m in got[topics.ALPHA_HAT]],
                                  [1.0 - k * 1e-4 for k in range(alphas)])
    (_, eff), = got[topics.ACTUATOR_EFFECTIVENESS]  # its bag time is when DDS delivered it
    assert list(eff.data) == [0.5, 0.7]
    with AnyReader([rec.recovered], default_typestore=TYPESTORE) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}  # type: ignore[union-attr]
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types == {t: topics.RECORDED[t] for t in types}
    assert qos[topics.ACTUATOR_EFFECTIVENESS][0].durability.name == "TRANSIENT_LOCAL"
    assert qos[topics.JOINT_STATES][0].durability.name == "VOLATILE"
    assert qos[topics.JOINT_STATES][0].reliability.name == "RELIABLE"  # depth: rmw does not report it
    # the analysis reads the recovered bag
    data = read_bag(rec.recovered, required=[topics.JOINT_STATES, topics.ALPHA_HAT])
    np.testing.assert_array_equal(data.joint_states.t_ns, [stamp_ns(k) for k in range(js)])

    again = recover_bag(bag)  # an up-to-date copy is reused, not rewritten
    assert again.reused and again.recovered == rec.recovered
    assert again.per_topic == rec.per_topic and again.metadata == "missing" and again.notes == rec.notes
    assert snapshot(bag) == before


# --- synthetic bags ---------------------------------------------------------------------------


def joint_cdr(k: int) -> bytes:
    """A JointState whose bytes are unique to k (so its place in the file can be found)."""
    cls = TYPESTORE.types[JS]
    header = TYPESTORE.types["std_msgs/msg/Header"](
        stamp=TYPESTORE.types["builtin_interfaces/msg/Time"](sec=k // 1000, nanosec=(k % 1000) * 10**6),
        frame_id="")
    msg = cls(header=header, name=list(topics.JOINT_NAMES), position=np.array([k * 1e-3, -k / 9.0]),
              velocity=np.array([float(k), 2.0]), effort=np.zeros(2))
    return bytes(TYPESTORE.serialize_cdr(msg, JS))


def write_chunked(bag: Path, n: int, per_chunk: int, close: bool) -> list[bytes]:
    """An mcap bag of n JointStates on /joint_states, a chunk closed after every per_chunk; closed or not."""
    payloads = [joint_cdr(k) for k in range(n)]
    w = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    conn = w.add_connection(topics.JOINT_STATES, JS, typestore=TYPESTORE)
    storage = w.storage
    assert isinstance(storage, McapWriter)
    for k, data in enumerate(payloads):
        w.write(conn, k * 1_000_000, data)
        if (k + 1) % per_chunk == 0:
            storage.close_chunk()
    if close:
        w.close()
    else:
        storage.bio.close()  # what a SIGKILL leaves after a flush: no summary, no footer
    return payloads


def top_level_records(data: bytes) -> list[tuple[int, int]]:
    """(opcode, offset) of each complete top-level mcap record: a walk independent of the code."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        if pos + 9 + length > len(data):
            break
        out.append((op, pos))
        pos += 9 + length
    return out


@pytest.mark.parametrize("cut_at", ["mid_chunk", "chunk_header", "record_header", "after_chunk"])
def test_cut_mcap_keeps_every_complete_message(tmp_path: Path, cut_at: str) -> None:
    full = tmp_path / "full"
    payloads = write_chunked(full, 300, 100, close=False)
    data = (full / "full.mcap").read_bytes()
    chunks = [offset for op, offset in top_level_records(data) if op == 0x06]
    assert len(chunks) == 3
    chunk3 = chunks[2]  # messages 200..299
    assert chunk3 < data.find(payloads[200])
    cut = {"mid_chunk": data.find(payloads[230]) + 5, "chunk_header": chunk3 + 20, "record_header": chunk3 + 4,
           "after_chunk": chunk3}[cut_at]
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "bag.mcap").write_bytes(data[:cut])
    truth = [k for k, p in enumerate(payloads) if data.find(p) + len(p) <= cut]
    assert truth[:200] == list(range(200))
    assert needs_recovery(bag) is not None
    rec = recover_bag(bag)
    assert rec.messages == len(truth) and rec.per_topic == {topics.JOINT_STATES: len(truth)}
    got = read_all(rec.recovered)[topics.JOINT_STATES]
    assert [t for t, _ in got] == [k * 1_000_000 for k in truth]
    np.testing.assert_array_equal([m.position for _, m in got], [[k * 1e-3, -k / 9.0] for k in truth])
    if cut_at == "mid_chunk":
        assert len(truth) == 230
        assert any("cut short" in note for note in rec.notes), rec.notes


def test_stale_metadata_is_detected_and_the_storage_wins(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    payloads = write_chunked(bag, 120, 50, close=True)
    assert needs_recovery(bag) is None
    same = recover_bag(bag)  # a consistent bag needs nothing
    assert same.recovered == bag and same.metadata == "ok" and not recovered_path(bag).exists()
    meta_path = bag / "metadata.yaml"
    doc = yaml.safe_load(meta_path.read_text())
    info = doc["rosbag2_bagfile_information"]
    info["message_count"] = 40  # as if written when only 40 messages were in
    info["duration"]["nanoseconds"] = 39_000_000
    info["topics_with_message_count"][0]["message_count"] = 40
    meta_path.write_text(yaml.safe_dump(doc))
    before = snapshot(bag)
    reason = needs_recovery(bag)
    assert reason is not None and reason.startswith("stale metadata.yaml")
    assert f"{topics.JOINT_STATES}: 40 messages in metadata.yaml, 120 in the storage" in reason
    rec = recover_bag(bag)
    assert snapshot(bag) == before
    assert rec.metadata == "stale" and rec.reason == reason
    got = read_all(rec.recovered)[topics.JOINT_STATES]
    assert [t for t, _ in got] == [k * 1_000_000 for k in range(120)]
    with AnyReader([rec.recovered], default_typestore=TYPESTORE) as reader:
        raws = [raw for _, _, raw in reader.messages()]
    assert raws == payloads  # byte for byte
    # the source changes: the copy is rebuilt, not reused
    info["relative_file_paths"] = ["other.mcap"]
    meta_path.write_text(yaml.safe_dump(doc))
    again = recover_bag(bag)
    assert not again.reused and "other.mcap" in again.reason
    assert recover_bag(bag).reused


def test_sqlite3_stale_metadata(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        conn = w.add_connection(topics.JOINT_STATES, JS, typestore=TYPESTORE)
        for k in range(30):
            w.write(conn, 5_000 + k, joint_cdr(k))
    meta_path = bag / "metadata.yaml"
    doc = yaml.safe_load(meta_path.read_text())
    doc["rosbag2_bagfile_information"]["starting_time"]["nanoseconds_since_epoch"] = 0
    meta_path.write_text(yaml.safe_dump(doc))
    reason = needs_recovery(bag)
    assert reason is not None and "starting_time 0 ns" in reason
    rec = recover_bag(bag)
    assert rec.storage == "sqlite3" and (rec.recovered / "bag.recovered.db3").exists()
    assert [t for t, _ in read_all(rec.recovered)[topics.JOINT_STATES]] == [5_000 + k for k in range(30)]


# --- a hand-made mcap file: the scanner without rosbags' writer --------------------------------


def _str(text: str) -> bytes:
    raw = text.encode()
    return struct.pack("<I", len(raw)) + raw


def _rec(op: int, body: bytes) -> bytes:
    return bytes([op]) + struct.pack("<Q", len(body)) + body


QOS_YAML = """- history: keep_last
  depth: 7
  reliability: reliable
  durability: transient_local
  deadline: {sec: 0, nsec: 0}
  lifespan: {sec: 0, nsec: 0}
  liveliness: automatic
  liveliness_lease_duration: {sec: 0, nsec: 0}
  avoid_ros_namespace_conventions: false
"""


def test_scan_of_a_hand_made_mcap_file(tmp_path: Path) -> None:
    msgdef, _ = TYPESTORE.generate_msgdef(JS, ros_version=2)
    schema = _rec(0x03, struct.pack("<H", 4) + _str(JS) + _str("ros2msg") + _str(msgdef))
    meta = _str("offered_qos_profiles") + _str(QOS_YAML)
    channel = _rec(0x04, struct.pack("<HH", 9, 4) + _str("/arm/states") + _str("cdr")
                   + struct.pack("<I", len(meta)) + meta)

    def message(k: int) -> bytes:
        return _rec(0x05, struct.pack("<HIQQ", 9, k, 1000 + k, 1000 + k) + joint_cdr(k))

    inner = b"".join(message(k) for k in range(2, 6))
    chunk = _rec(0x06, struct.pack("<QQQI", 1002, 1005, len(inner), 0) + _str("")
                 + struct.pack("<Q", len(inner)) + inner)
    cut_chunk_body = b"".join(message(k) for k in range(6, 9))
    cut_chunk = _rec(0x06, struct.pack("<QQQI", 1006, 1008, len(cut_chunk_body), 0) + _str("")
                     + struct.pack("<Q", len(cut_chunk_body)) + cut_chunk_body)
    header = _rec(0x01, _str("ros2") + _str("hand"))
    # header, schema and channel and two messages unchunked, a chunk, then a chunk cut in its 3rd message
    data = b"\x89MCAP0\r\n" + header + schema + channel + message(0) + message(1) + chunk
    data += cut_chunk[:len(cut_chunk) - 10]

    scan = scan_mcap(data, "hand.mcap")
    assert not scan.closed
    (t,) = scan.topics
    assert (t.id, t.topic, t.msgtype, t.msgdef, t.encoding, t.serialization_format, t.qos) == (
        9, "/arm/states", JS, msgdef, "ros2msg", "cdr", QOS_YAML)
    assert [(tid, stamp, raw) for tid, stamp, raw in scan.messages] == [(9, 1000 + k, joint_cdr(k)) for k in range(8)]
    assert any("cut short" in n for n in scan.notes) and any("no Footer" in n for n in scan.notes)
    with pytest.raises(BagError, match=r"hand\.mcap: not an mcap file"):
        scan_mcap(b"#!/bin/sh\n", "hand.mcap")

    bag = tmp_path / "hand"
    bag.mkdir()
    (bag / "hand.mcap").write_bytes(data)
    rec = recover_bag(bag)
    assert rec.per_topic == {"/arm/states": 8}
    with AnyReader([rec.recovered], default_typestore=TYPESTORE) as reader:
        (conn,) = reader.connections
        assert conn.msgtype == JS and conn.digest == TYPESTORE.hash_rihs01(JS)
        (qos,) = conn.ext.offered_qos_profiles  # type: ignore[union-attr]
        assert qos.depth == 7 and qos.durability.name == "TRANSIENT_LOCAL"
        got = [(t, list(reader.deserialize(raw, conn.msgtype).velocity))  # type: ignore[attr-defined]
               for _, t, raw in reader.messages()]
    assert got == [(1000 + k, [float(k), 2.0]) for k in range(8)]


# --- not bags ------------------------------------------------------------------------------------


def test_paths_that_are_not_bags_give_a_clear_error(tmp_path: Path) -> None:
    missing = tmp_path / "nope"
    with pytest.raises(BagError, match=re.escape(f"{missing}: no such bag")):
        recover_bag(missing)
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(BagError, match=re.escape(f"{text}: recovery works on a rosbag2 folder")):
        needs_recovery(text)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "readme.md").write_text("x")
    with pytest.raises(BagError, match=re.escape(f"{empty}: not a rosbag2 folder: no .mcap or .db3")):
        recover_bag(empty)
    fake = tmp_path / "fake"
    fake.mkdir()
    (fake / "fake.mcap").write_text("not really")
    with pytest.raises(BagError, match=re.escape(f"{fake / 'fake.mcap'}: not an mcap file")):
        recover_bag(fake)
    fake_db = tmp_path / "fakedb"
    fake_db.mkdir()
    (fake_db / "fakedb.db3").write_bytes(b"SQLite format 3\x00" + b"\x00" * 100)
    with pytest.raises(BagError, match=re.escape(str(fake_db / "fakedb.db3"))):
        recover_bag(fake_db)
    # something else already at <bag>.recovered is never overwritten
    bag = tmp_path / "bag"
    write_chunked(bag, 10, 5, close=False)
    (tmp_path / "bag.recovered").mkdir()
    with pytest.raises(BagError, match=re.escape(f"{tmp_path / 'bag.recovered'}: exists but is not a recovered copy")):
        recover_bag(bag)
