"""bag_recorder: records the package's topics into a rosbag2 folder with the ``rosbags`` library.

What is stored. Every topic is subscribed with ``raw=True``, so the bag holds the CDR bytes
exactly as they came off the wire (``rclpy.serialization.serialize_message`` can append junk
that rosbags refuses). Each connection carries its type, the Jazzy
typestore's message definition and the QoS its publishers offered (rosbag2 metadata version 9).
A listed topic without a publisher yet is looked up again on a steady-clock timer, since with
``use_sim_time`` a ROS-time timer would not tick before /clock runs.

Timestamp rule (bag time = sim time, ns). The stamp is read straight from the CDR bytes, with
no deserialization: after the 4-byte encapsulation header come int32 sec and uint32 nanosec.

- ``rosgraph_msgs/msg/Clock`` (/clock): the clock value.
- types that start with a ``std_msgs/Header`` (JointState on /joint_states and
  /ftc_controller/reference): the header stamp. Trajectory types are excluded: their stamp is
  the trajectory's start time (0 = now), not the time of the message.
- everything else (Float64MultiArray, JointTrajectory, ...): the latest sim time seen so far,
  i.e. the maximum over all /clock and header stamps received; 0 before the first one.

A stamp that cannot be read (message too short, negative time) falls back to the latest sim
time; the message is still recorded and the problem logged (throttled).

Durability. rosbags only finalises a bag on ``close()``: the mcap writer keeps its current
chunk in memory until it passes 1 MiB, the sqlite3 writer keeps one transaction open. Every
``FLUSH_PERIOD_S`` of steady time the recorder therefore closes the pending mcap chunk and
flushes the file, or commits the sqlite3 transaction. After a SIGKILL the folder then holds
everything up to the last flush but no ``metadata.yaml``: for mcap the file header and
complete Chunk and MessageIndex records (no DataEnd, summary or footer, so readers refuse the
file until a recovery step appends them); for sqlite3 a database whose tables hold every
committed message (the ``metadata`` table is empty; AnyReader reads the bare .db3 file).
Recovery is not done here. SIGINT/SIGTERM close the bag properly. Flushing hands the data to
the OS, which keeps it through a killed process; sqlite3 runs with ``synchronous=OFF`` so the
periodic commit does not fsync on the 1 kHz path (a power loss may lose more).

Failure. A write or flush that fails (no space left, an I/O error) ends the recording at
once: the recorder logs the cause and how far the bag is good (its last flush), publishes
that as an ERROR on ``bag_recorder/status``, stops its subscriptions and, as a process of
its own, exits with status 3 (:data:`~ftc_arm_ros.nodes.errors.RECORDING_FAILED_EXIT`);
``ftc_arm run`` stops the run on the status. The reason is said once, by that log line.
What was flushed stays in the file for the analysis to recover.
"""

from __future__ import annotations

import functools
import importlib
import struct
import sys
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import QoSMessageLostInfo, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription
from rclpy.task import Future
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rosbags.interfaces import (
    Connection,
    Nodetype,
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import McapWriter
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys import Stores, get_typestore

from .. import topics
from ..core.errors import ConfigError
from ..core.params import RECORDER_PARAMS, ParamValue
from ..core.stamps import split_ns
from .diagnostics import diagnostic
from .lifecycle import closing_logger, run_node
from .parameters import SchemaParameters
from .qos import STATUS_QOS, STEP_DEPTH

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
FLUSH_PERIOD_S = 0.5
"""Steady seconds between flushes: a SIGKILL loses at most about this much data."""
STATUS_PERIOD_S = 0.1
"""Steady seconds between checks whether the counts on bag_recorder/status changed."""
DISCOVERY_PERIOD_S = 0.2
"""Steady seconds between look-ups of topics that have no publisher yet."""

# Published latched (LATCHED_QOS): a late subscriber must still get the current value.
LATCHED_TOPICS = frozenset({topics.ACTUATOR_EFFECTIVENESS, topics.FAULT_SCHEDULE, topics.JOINT_TRAJECTORY,
                            topics.DETECTOR_STATUS})
_STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
# A Header starts with its stamp; Clock's only field is a Time: both put sec, nanosec first.
_STAMP_FIRST = frozenset({"std_msgs/msg/Header", "builtin_interfaces/msg/Time"})
_STAMP_IS_START_TIME = frozenset({
    "trajectory_msgs/msg/JointTrajectory", "trajectory_msgs/msg/MultiDOFJointTrajectory",
})
_STAMP_LE = struct.Struct("<iI").unpack_from
_STAMP_BE = struct.Struct(">iI").unpack_from
_FIXED = ("output", "storage", "topics")


def stamped(msgtype: str) -> bool:
    """True if the message's CDR bytes start with a time stamp that is the message's time."""
    if msgtype in _STAMP_IS_START_TIME or msgtype not in TYPESTORE.fielddefs:
        return False
    fields = TYPESTORE.fielddefs[msgtype][1]
    if not fields:
        return False
    kind, name = fields[0][1]  # a nested message field is (Nodetype.NAME, its type)
    return kind == Nodetype.NAME and name in _STAMP_FIRST


def _qos_time(d: Duration) -> QosTime:
    sec, nsec = split_ns(d.nanoseconds)
    return QosTime(sec, nsec)


def _enum(cls: Any, value: int) -> Any:
    try:
        return cls(int(value))
    except ValueError:
        return cls.UNKNOWN


def offered_qos(infos: Sequence[TopicEndpointInfo]) -> list[Qos]:
    """The publishers' QoS as rosbags writes it to metadata v9 (enum values agree with rmw)."""
    out = []
    for info in infos:
        p = info.qos_profile
        out.append(Qos(
            history=_enum(QosHistory, p.history),
            depth=int(p.depth),
            reliability=_enum(QosReliability, p.reliability),
            durability=_enum(QosDurability, p.durability),
            deadline=_qos_time(p.deadline),
            lifespan=_qos_time(p.lifespan),
            liveliness=_enum(QosLiveliness, p.liveliness),
            liveliness_lease_duration=_qos_time(p.liveliness_lease_duration),
            avoid_ros_namespace_conventions=bool(p.avoid_ros_namespace_conventions),
        ))
    return out


def subscription_qos(latched_topic: bool, infos: Sequence[TopicEndpointInfo]) -> QoSProfile:
    """Reliable, depth STEP_DEPTH; transient_local for latched topics and where every writer offers it.

    A transient_local reader fetches from the writers' history what it missed while it was
    still matching (a respawned plant's first states). A best-effort publisher would never
    match a reliable subscription, nor a volatile one a transient_local subscription, so those
    are relaxed as rosbag2 does instead of recording nothing.
    """
    offered = [i.qos_profile for i in infos]
    latched = latched_topic or (
        bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered))
    if any(q.durability == DurabilityPolicy.VOLATILE for q in offered):
        latched = False
    durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    reliability = ReliabilityPolicy.RELIABLE
    if any(q.reliability == ReliabilityPolicy.BEST_EFFORT for q in offered):
        reliability = ReliabilityPolicy.BEST_EFFORT
    return QoSProfile(reliability=reliability, durability=durability, history=HistoryPolicy.KEEP_LAST,
                      depth=STEP_DEPTH)


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Name`` (raw subscriptions still need it)."""
    pkg, sub, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{sub}"), name)


class BagRecorder(Node):
    """Records topics to a rosbag2 folder; see the module docstring for times and durability."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("bag_recorder", **kwargs)
        self._recording = False
        self.params = SchemaParameters(self, RECORDER_PARAMS, check=self._check_fixed)
        values = self.params.values
        self.path = Path(str(values["output"])).absolute()
        self.storage = str(values["storage"])
        self.wanted = self._resolve_topics(values["topics"])
        self._known_types = {self.resolve_topic_name(name): t for name, t in topics.RECORDED.items()}
        """The package's topics as this recorder resolves them (namespace, remapping), with types."""
        self._latched = {self.resolve_topic_name(name) for name in LATCHED_TOPICS}
        self._schedule = self.resolve_topic_name(topics.FAULT_SCHEDULE)
        self._held_back = {self.resolve_topic_name(name) for name in (topics.JOINT_STATES, topics.CLOCK)}
        """What is read only once the schedule is recorded, with wait_for_fault_injector."""
        self._heard_schedule = not values["wait_for_fault_injector"]
        if not self._heard_schedule and self._schedule not in self.wanted:
            raise ConfigError(f"{self.get_name()}.wait_for_fault_injector: 1 waits for {self._schedule}, which "
                              f"{self.get_name()}.topics does not record; add it or set 0")
        self._latest_ns = 0
        self._conns: dict[str, Connection] = {}
        self._subs: list[Subscription] = []
        self._pending = list(self.wanted)
        self._given_up: dict[str, str] = {}
        self._warned: set[str] = set()
        self.unreadable_stamps = 0
        self.write_errors = 0
        self.failure: str | None = None
        """Why the recording stopped early (a write or flush failed); None while it works."""
        self.ended: Future = Future()
        """Done once the recording failed: a process of its own then ends (run_node spins until it)."""
        self._good_until_ns = -1
        self.lost: Counter[str] = Counter()
        """Messages DDS reports lost per topic (the writer dropped them before we read them)."""
        self._flushed_total = 0
        self._closed = False
        self._writer = self._open_writer()
        self._recording = True
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._flush_timer = self.create_timer(FLUSH_PERIOD_S, self.flush, clock=steady)
        self._status_pub = self.create_publisher(DiagnosticArray, topics.RECORDER_STATUS, STATUS_QOS)
        self._reported_counts: dict[str, int] = {}
        self._status_timer = self.create_timer(STATUS_PERIOD_S, self._report_counts, clock=steady)
        self._discovery_timer = self.create_timer(DISCOVERY_PERIOD_S, self._discover, clock=steady)
        self.get_logger().info(f"recording to {self.path} ({self.storage}): {', '.join(self.wanted)}")
        self._discover()

    # --- set-up ---------------------------------------------------------------------------

    def _check_fixed(self, proposed: dict[str, ParamValue]) -> None:
        """Refuse changes to what is being recorded: an open bag cannot change file or topics."""
        if not self._recording:
            return
        changed = [k for k in _FIXED if proposed.get(k) != self.params.values.get(k)]
        if changed:
            raise ConfigError(
                f"{self.get_name()}.{changed[0]}: cannot change while recording to {self.path} "
                f"(got {proposed[changed[0]]!r}); restart the recorder with the new value")

    def _resolve_topics(self, listed: ParamValue) -> list[str]:
        names = list(listed) if isinstance(listed, tuple) and listed else list(topics.RECORDED)
        out: list[str] = []
        for name in names:
            try:
                resolved = self.resolve_topic_name(str(name))
            except Exception as exc:  # rclpy raises several types for invalid names
                raise ConfigError(f"{self.get_name()}.topics: invalid topic name {name!r} ({exc})") from None
            if resolved not in out:
                out.append(resolved)
        return out

    def _open_writer(self) -> Writer:
        key = f"{self.get_name()}.output"
        if self.path.exists():
            raise ConfigError(f"{key}: {self.path} exists already; the recorder only creates new bags")
        writer = Writer(self.path, version=9, storage_plugin=_STORAGES[self.storage])
        try:
            writer.open()
        except OSError as exc:
            raise ConfigError(f"{key}: cannot create {self.path}: {exc.strerror or exc}") from None
        if isinstance(writer.storage, McapWriter):
            writer.storage.bio.flush()  # the file header: even an empty killed bag is an mcap file
        elif isinstance(writer.storage, Sqlite3Writer):
            # A SIGKILL keeps what the OS already has; only a power loss needs fsync. Without
            # this every periodic commit would fsync on the 1 kHz critical path.
            writer.storage.conn.execute("PRAGMA synchronous=OFF")
        return writer

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def _discover(self) -> None:
        """Subscribe to every pending topic that has publishers now; stop polling when none is left."""
        if self._closed:
            return
        for topic in list(self._pending):
            if topic in self._held_back and not self._heard_schedule:
                continue
            try:
                infos = self.get_publishers_info_by_topic(topic)
            except Exception as exc:  # a graph query failing must not end the recording
                self._warn_once(f"graph:{topic}", f"cannot query publishers of {topic}: {exc}")
                continue
            if infos:
                self._start(topic, infos)
        if not self._pending:
            self._discovery_timer.cancel()

    def _start(self, topic: str, infos: list[TopicEndpointInfo]) -> None:
        offered_types = sorted({i.topic_type for i in infos})
        msgtype = self._known_types.get(topic)
        if msgtype is None:
            msgtype = offered_types[0]
            if len(offered_types) > 1:
                self._warn_once(f"types:{topic}", f"{topic} is published with several types "
                                f"{offered_types}; recording {msgtype}")
        elif msgtype not in offered_types:
            self._warn_once(f"types:{topic}", f"{topic} is published as {offered_types}, expected "
                            f"{msgtype}; not recording it until a {msgtype} publisher appears")
            return
        self._pending.remove(topic)
        try:
            cls = message_class(msgtype)
            conn = self._writer.add_connection(topic, msgtype, typestore=TYPESTORE,
                                               offered_qos_profiles=offered_qos(infos))
            qos = subscription_qos(topic in self._latched, infos)
            callback = self._stamped_callback(topic, conn) if stamped(msgtype) else self._plain_callback(topic, conn)
            events = SubscriptionEventCallbacks(message_lost=functools.partial(self._on_lost, topic))
            self._subs.append(self.create_subscription(cls, topic, callback, qos, raw=True,
                                                       event_callbacks=events))
        except Exception as exc:  # unknown type, bad definition: skip this topic, keep the rest
            self._given_up[topic] = f"{type(exc).__name__}: {exc}"
            self.get_logger().error(f"cannot record {topic} ({msgtype}): {exc}")
            return
        self._conns[topic] = conn
        self.get_logger().info(
            f"recording {topic} ({msgtype}, {len(infos)} publisher(s), "
            f"{qos.reliability.name.lower()}/{qos.durability.name.lower()})")

    # --- per message (the 1 kHz path: unpack a stamp, append bytes, nothing else) --------------

    def _stamped_callback(self, topic: str, conn: Connection) -> Callable[[bytes], None]:
        write = self._writer.write

        def on_message(data: bytes) -> None:
            try:
                sec, nsec = (_STAMP_LE if data[1] & 1 else _STAMP_BE)(data, 4)
                t = sec * 1_000_000_000 + nsec
            except (struct.error, IndexError, TypeError):
                t = -1
            if t > self._latest_ns:
                self._latest_ns = t
            elif t < 0:
                t = self._unreadable(topic)
            try:
                write(conn, t, data)
            except Exception as exc:  # e.g. disk full: count, log, keep running
                self._write_failed(topic, exc)

        return on_message

    def _plain_callback(self, topic: str, conn: Connection) -> Callable[[bytes], None]:
        write = self._writer.write
        schedule = topic == self._schedule

        def on_message(data: bytes) -> None:
            try:
                write(conn, self._latest_ns, data)
            except Exception as exc:
                self._write_failed(topic, exc)
                return
            if schedule and not self._heard_schedule:  # the states and the clock may come now
                self._heard_schedule = True
                self._discover()

        return on_message

    def _unreadable(self, topic: str) -> int:
        self.unreadable_stamps += 1
        self.get_logger().warning(
            f"{topic}: no readable stamp in a message ({self.unreadable_stamps} so far); "
            "recorded at the latest sim time", throttle_duration_sec=1.0)
        return self._latest_ns

    def _write_failed(self, topic: str, exc: Exception) -> None:
        self.write_errors += 1
        self._fail(f"could not write a message on {topic}: {_why(exc)}")

    def _fail(self, reason: str) -> None:
        """End the recording: say so at once, on the console and on bag_recorder/status, and raise.

        A recorder that cannot write can record nothing more, and a run going on without its
        bag would be lost work presented as a run. What was flushed stays in the file (the
        analysis recovers it); the status says up to which sim time that is.
        """
        if self.failure is None:
            good = (f"the bag holds every message up to sim t = {self._good_until_ns * 1e-9:.3f} s (its last flush)"
                    if self._good_until_ns >= 0 else "nothing was flushed to it")
            self.failure = f"recording to {self.path} failed: {reason}; {good}; nothing more is recorded"
            self._stop_recording()
            self.get_logger().error(self.failure)
            if self.context.ok():
                self._status_pub.publish(DiagnosticArray(status=[diagnostic(
                    self, "recorded", "ERROR", self.failure,
                    {"good_until_s": f"{max(self._good_until_ns, 0) * 1e-9:.9f}"}
                    | dict(self.counts))]))
            # no exception out of a callback (the executor would log it again, with a traceback): the
            # process's spin ends on this future, and a composed run on the ERROR status above
            self.ended.set_result(self.failure)

    def _stop_recording(self) -> None:
        for timer in (self._flush_timer, self._discovery_timer, self._status_timer):
            timer.cancel()
        for sub in self._subs:
            self.destroy_subscription(sub)
        self._subs.clear()

    # --- durability and shutdown ---------------------------------------------------------------

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per recorded topic."""
        return {topic: self._writer.counts[conn.id] for topic, conn in self._conns.items()}

    @property
    def latest_sim_ns(self) -> int:
        """The latest sim time seen (the stamp of unstamped messages)."""
        return self._latest_ns

    def flush(self) -> None:
        """Push everything written so far to the OS, so a SIGKILL loses at most one period."""
        storage = self._writer.storage
        if self._closed or storage is None:
            return
        if self.failure is not None:
            return
        total = sum(self._writer.counts.values())
        if total == self._flushed_total:
            return
        latest = self._latest_ns
        try:
            if isinstance(storage, McapWriter):
                if storage.chunk.msgs:  # rosbags would hold up to 1 MiB in memory otherwise
                    storage.close_chunk()
                storage.bio.flush()
            elif isinstance(storage, Sqlite3Writer):
                storage.conn.commit()
        except Exception as exc:  # disk full, I/O error: the recording cannot go on
            self._fail(f"flush failed: {_why(exc)}")
        self._flushed_total = total
        self._good_until_ns = latest

    def _report_counts(self) -> None:
        """Publish the counts written per topic when they changed (latched: the latest is what counts)."""
        counts = self.counts
        if self._closed or counts == self._reported_counts or not self.context.ok():
            return
        self._reported_counts = counts
        self._status_pub.publish(DiagnosticArray(status=[diagnostic(
            self, "recorded", "OK", f"{sum(counts.values())} messages written to {self.path}",
            {topic: n for topic, n in counts.items()})]))

    def _on_lost(self, topic: str, info: QoSMessageLostInfo) -> None:
        self.lost[topic] += int(info.total_count_change)
        self.get_logger().error(
            f"{topic}: {self.lost[topic]} message(s) lost before they could be recorded "
            "(the recorder fell behind the writers' history)", throttle_duration_sec=1.0)

    def close(self) -> None:
        """Stop recording, write the index and metadata.yaml, log what was recorded. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._stop_recording()
        counts = self.counts
        try:
            self._writer.close()
        except Exception as exc:
            finish = f"could not finish {self.path}: {_why(exc)}"
            self.failure = f"{self.failure}; {finish}" if self.failure else finish
            closing_logger(self).error(finish)
            return
        parts = [f"{t} {n}" for t, n in counts.items()]
        parts += [f"{t} (no publisher)" for t in self._pending]
        parts += [f"{t} (not recorded: {why})" for t, why in self._given_up.items()]
        extra = ""
        if self.unreadable_stamps or self.write_errors:
            extra = f"; {self.unreadable_stamps} unreadable stamps, {self.write_errors} write errors"
        if self.lost:
            extra += f"; LOST before recording: {dict(self.lost)}"
        closing_logger(self).info(
            f"wrote {sum(counts.values())} messages to {self.path}: {', '.join(parts)}{extra}")


def _why(exc: BaseException) -> str:
    """An OSError as its reason ("No space left on device"), anything else as type and text."""
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.strerror} (errno {exc.errno})"
    return f"{type(exc).__name__}: {exc}"


def main(args: list[str] | None = None) -> int:
    """Entry point of the ``bag_recorder`` executable."""
    return run_node(BagRecorder, args)


if __name__ == "__main__":
    sys.exit(main())
