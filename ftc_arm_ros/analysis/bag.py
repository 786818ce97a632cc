"""Reading a recorded run back as numpy arrays for the metrics (no rclpy: works without ROS).

Any rosbag2 that ``rosbags.highlevel.AnyReader`` opens will do: a folder from ``bag_recorder``
or ``ros2 bag record``, or a single ``.mcap`` / ``.db3`` file. Messages are decoded with the
bag's own definitions, falling back to the ROS 2 Jazzy typestore.

Times: /joint_states, /arm_plant/ground_truth and /ftc_controller/reference use their header
stamps (the step's sim time, whatever recorded the bag). The Float64MultiArray topics
(alpha_hat, commands, actuator_effectiveness, schedule) have no stamp. ``bag_recorder`` sets
their bag timestamp to the latest sim time it had seen, and then the bag timestamp is used.
``ros2 bag record`` stores wall-clock receive times instead (unless run with --use-sim-time),
so the time of such a message is derived with the recorder's own rule, offline: the largest
/clock value or JointState header stamp (/joint_states, /arm_plant/ground_truth,
/ftc_controller/reference) among the messages before it in bag order (0 before the first).
Which rule applies is decided from /joint_states: if every one of its messages has a bag
timestamp equal to its header stamp, the bag timestamps are sim time; otherwise they are not
and the times are derived (``BagData.derived_times``). Every series keeps the exact integer
nanoseconds (``t_ns``) besides float seconds (``t``).

Each /fault_injector/schedule message is read as the
:class:`~ftc_arm_ros.core.faults.FaultTimeline` it carries (the profile in
``layout.dim[0].label``, empty or absent: step; as many values as the profile has). The fault
topics keep each message's position in bag order (``seq``), so that
:func:`ftc_arm_ros.analysis.runs.true_alpha` replays them in the order recorded.
"""

from __future__ import annotations

import struct
from collections.abc import Collection, Mapping
from contextlib import suppress
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from .. import topics
from ..core import NS_PER_S, FloatArray, stamp_ns
from ..core.errors import ConfigError
from ..core.faults import FaultTimeline
from ..core.types import IntArray
from .errors import BagError

JOINT_STATE = "sensor_msgs/msg/JointState"
FLOAT_ARRAY = "std_msgs/msg/Float64MultiArray"
CLOCK = "rosgraph_msgs/msg/Clock"

REQUIRED: tuple[str, ...] = (
    topics.JOINT_STATES, topics.REFERENCE, topics.ALPHA_HAT, topics.COMMANDS, topics.FAULT_SCHEDULE,
)
"""Topics :func:`read_bag` insists on by default; the others may be missing (empty series).

The schedule is the fault truth (the injector always publishes its timeline, latched);
actuator_effectiveness is not required: nothing goes out on it for a run without a step
fault or a service call."""

_EXPECTED_TYPE = {
    topics.JOINT_STATES: JOINT_STATE,
    topics.GROUND_TRUTH: JOINT_STATE,
    topics.REFERENCE: JOINT_STATE,
    topics.ALPHA_HAT: FLOAT_ARRAY,
    topics.ACTUATOR_EFFECTIVENESS: FLOAT_ARRAY,
    topics.COMMANDS: FLOAT_ARRAY,
    topics.FAULT_SCHEDULE: FLOAT_ARRAY,
    topics.DETECTOR_STATUS: "diagnostic_msgs/msg/DiagnosticArray",
}
_JOINT_TOPICS = (topics.JOINT_STATES, topics.GROUND_TRUTH, topics.REFERENCE)
_UNSTAMPED = (topics.ALPHA_HAT, topics.ACTUATOR_EFFECTIVENESS, topics.COMMANDS)
_STAMP_LE = struct.Struct("<iI").unpack_from
_STAMP_BE = struct.Struct(">iI").unpack_from


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class JointStates:
    """/joint_states (or /arm_plant/ground_truth): per sample the header stamp, q, qdot and the applied torque tau.

    Columns follow ``names`` (the first message's joint order; later messages are reordered
    to it). A message without velocities or efforts gives a row of NaN there.
    """

    t_ns: IntArray
    t: FloatArray
    q: FloatArray
    qdot: FloatArray
    effort: FloatArray
    names: tuple[str, ...]


@dataclass(frozen=True)
class ReferenceSeries:
    """/ftc_controller/reference: per control step the stamp, q_d, qdot_d and the command u."""

    t_ns: IntArray
    t: FloatArray
    q_d: FloatArray
    qdot_d: FloatArray
    u: FloatArray
    names: tuple[str, ...]
    answered_ns: IntArray | None = None
    """Every message's stamp in bag order, a step answered twice (restart) twice: the controller
    publishes one alpha_hat per answer, so this is what alpha_hat lines up with. None: as t_ns."""


@dataclass(frozen=True)
class Series:
    """An unstamped Float64MultiArray topic: bag timestamp and one row of values per message."""

    t_ns: IntArray
    t: FloatArray
    values: FloatArray
    seq: IntArray | None = None
    """Each message's position in the order the bag was read (over all topics read); None:
    unknown (a series built by hand)."""


@dataclass(frozen=True)
class Schedules:
    """/fault_injector/schedule: per message its time, the timeline it carries and its position in bag order."""

    t_ns: IntArray
    t: FloatArray
    timelines: tuple[FaultTimeline, ...]
    seq: IntArray | None = None
    """As :attr:`Series.seq`."""

    def __len__(self) -> int:
        return len(self.timelines)

    def items(self) -> list[tuple[int, FaultTimeline]]:
        """(time in ns, timeline) per message, in bag order."""
        return [(int(t), tl) for t, tl in zip(self.t_ns.tolist(), self.timelines, strict=True)]


NO_SCHEDULES = Schedules(np.zeros(0, dtype=np.int64), np.zeros(0), ())
"""A bag without /fault_injector/schedule messages."""


@dataclass(frozen=True)
class BagData:
    """What the analysis needs from a bag; arrays are read-only."""

    path: Path
    counts: Mapping[str, int]
    """Messages per topic, for every topic in the bag (also those not decoded here)."""
    joint_states: JointStates
    reference: ReferenceSeries
    alpha_hat: Series
    actuator_effectiveness: Series
    commands: Series
    schedules: Schedules
    """/fault_injector/schedule: the whole timeline of each message (t_f < 0: no fault from then on)."""
    derived_times: bool
    """The bag timestamps are not sim time, so the unstamped topics' times were derived."""
    ground_truth: JointStates | None = None
    """/arm_plant/ground_truth, the true state while sensor noise was on (then /joint_states is
    what was measured); None if the bag has no message on it."""
    detections: tuple[float | None, float | None] | None = None
    """What fault_detector declared, per actuator (its ``detected_at`` in sim s, None: not
    detected), from its last status in the bag; None if the bag has no fault_detector status."""
    detector_missed_intervals: int | None = None
    """The run's intervals fault_detector says it did not take (``missed_intervals`` of its last
    status); None without a count: no status, or the node had not taken a state pair yet."""

    @property
    def schedule(self) -> Series:
        """The head ``[t_f, alpha1, alpha2]`` of each schedule message (the whole timelines: :attr:`schedules`)."""
        heads = [tl.to_message()[1][:3] for tl in self.schedules.timelines]
        return Series(self.schedules.t_ns, self.schedules.t, _rows(heads, 3), self.schedules.seq)


def first_per_stamp(t_ns: ArrayLike) -> IntArray:
    """Indices of the first sample of each stamp, in the order they came (repeats left out)."""
    _, first = np.unique(np.asarray(t_ns, dtype=np.int64), return_index=True)
    return np.sort(first)


def _times(t_ns: list[int]) -> tuple[IntArray, FloatArray]:
    ns = np.array(t_ns, dtype=np.int64)
    return _frozen(ns), _frozen(ns / 1e9)


def _rows(rows: list[Any], width: int) -> FloatArray:
    return _frozen(np.array(rows, dtype=np.float64).reshape(len(rows), width))


class _JointCollector:
    """Accumulates JointState messages into aligned columns; raises on inconsistent messages."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.names: tuple[str, ...] = ()
        self.width = 0
        self.order: dict[tuple[str, ...], list[int] | None] = {}
        self.t_ns: list[int] = []
        self.pos: list[Any] = []
        self.vel: list[Any] = []
        self.eff: list[Any] = []

    def _field(self, values: Any, what: str, order: list[int] | None, optional: bool = True) -> Any:
        if optional and len(values) == 0:
            return [np.nan] * self.width
        if len(values) != self.width:
            raise BagError(f"{self.where}: message {len(self.t_ns)} has {len(values)} {what} values, "
                           f"expected {self.width}")
        return values if order is None else [values[i] for i in order]

    def add(self, msg: Any) -> None:
        names = tuple(msg.name)
        if not self.t_ns:
            self.names = names
            self.width = len(names) if names else len(msg.position)
            self.order[names] = None
        if names not in self.order:
            if sorted(names) != sorted(self.names):
                raise BagError(f"{self.where}: message {len(self.t_ns)} names joints {list(names)}, "
                               f"the first named {list(self.names)}")
            self.order[names] = [names.index(x) for x in self.names]
        order = self.order[names]
        self.pos.append(self._field(msg.position, "position", order, optional=False))
        self.vel.append(self._field(msg.velocity, "velocity", order))
        self.eff.append(self._field(msg.effort, "effort", order))
        self.t_ns.append(stamp_ns(msg.header.stamp))

    def arrays(self) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray, tuple[str, ...]]:
        """The columns, one row per stamp.

        A sample sent again with its stamp (a state resent to a restarted controller, a step
        answered again) is kept once, where it first appeared.
        """
        keep = first_per_stamp(self.t_ns).tolist()

        def pick(rows: list[Any]) -> list[Any]:
            return rows if len(keep) == len(rows) else [rows[i] for i in keep]

        t_ns, t = _times(pick(self.t_ns))
        w = self.width
        return t_ns, t, _rows(pick(self.pos), w), _rows(pick(self.vel), w), _rows(pick(self.eff), w), self.names


class _ArrayCollector:
    """Accumulates Float64MultiArray data with the bag timestamps; all rows the same length."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.t_ns: list[int] = []
        self.derived_ns: list[int] = []
        self.seq: list[int] = []
        self.rows: list[Any] = []

    def add(self, msg: Any, t_ns: int, derived_ns: int, seq: int) -> None:
        data = msg.data
        if self.rows and len(data) != len(self.rows[0]):
            raise BagError(f"{self.where}: message {len(self.rows)} has {len(data)} values, "
                           f"the first had {len(self.rows[0])}")
        self.rows.append(data)
        self.t_ns.append(t_ns)
        self.derived_ns.append(derived_ns)
        self.seq.append(seq)

    def series(self, derived: bool) -> Series:
        t_ns, t = _times(self.derived_ns if derived else self.t_ns)
        return Series(t_ns, t, _rows(self.rows, len(self.rows[0]) if self.rows else 0),
                      _frozen(np.array(self.seq, dtype=np.int64)))


class _ScheduleCollector:
    """Accumulates /fault_injector/schedule messages: the label and all values of each, any length."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.t_ns: list[int] = []
        self.derived_ns: list[int] = []
        self.seq: list[int] = []
        self.raw: list[tuple[str, list[float]]] = []

    def add(self, msg: Any, t_ns: int, derived_ns: int, seq: int) -> None:
        dims = msg.layout.dim
        label = str(dims[0].label) if len(dims) else ""
        self.raw.append((label, [float(v) for v in msg.data]))
        self.t_ns.append(t_ns)
        self.derived_ns.append(derived_ns)
        self.seq.append(seq)

    def schedules(self, derived: bool) -> Schedules:
        """The timelines; :class:`BagError` naming the message (index and time) that is not one."""
        t_ns, t = _times(self.derived_ns if derived else self.t_ns)
        timelines = []
        for i, (label, data) in enumerate(self.raw):
            try:
                timelines.append(FaultTimeline.from_message(label, data))
            except (ConfigError, ValueError, TypeError) as exc:
                raise BagError(f"{self.where}: message {i} at t = {int(t_ns[i]) * 1e-9:.3f} s (label {label!r}, "
                               f"data {data}) is not a fault timeline: {exc}") from None
        return Schedules(t_ns, t, tuple(timelines), _frozen(np.array(self.seq, dtype=np.int64)))


def _clock_ns(raw: bytes) -> int:
    """A rosgraph_msgs/Clock value from its CDR bytes (sec, nanosec after the 4-byte header)."""
    sec, nsec = (_STAMP_LE if raw[1] & 1 else _STAMP_BE)(raw, 4)
    return int(sec) * NS_PER_S + int(nsec)


def read_bag(path: str | Path, required: Collection[str] = REQUIRED, namespace: str | None = None) -> BagData:
    """Read the analysis topics of the bag at ``path`` (a rosbag2 folder or storage file).

    ``namespace``: the arm to read (its topics under it); None finds the one the bag holds.
    ``required`` names topics relative to it, as in :mod:`ftc_arm_ros.topics`, or absolute.

    Raises :class:`BagError` naming the path if it is missing or not a readable bag, and
    naming the topic too if one of ``required`` has no messages, has an unexpected type or
    holds inconsistent messages (e.g. a changing number of values).
    """
    bag = Path(path)
    if not bag.exists():
        raise BagError(f"{bag}: no such bag (the path does not exist)")
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except Exception as exc:  # rosbags raises FileNotFoundError, AnyReaderError, ... for non-bags
        hint = ""
        if bag.is_dir() and not (bag / "metadata.yaml").exists():
            hint = " (a folder without metadata.yaml: not a rosbag2, or its recorder was killed before closing it)"
        raise BagError(f"{bag}: not a readable rosbag2{hint}: {exc}") from None
    try:
        return _read(reader, bag, required, namespace)
    except BagError:
        raise
    except Exception as exc:  # corrupt data, undecodable message
        raise BagError(f"{bag}: cannot read the bag: {type(exc).__name__}: {exc}") from None
    finally:
        reader.close()


def arm_namespace(bag_topics: Collection[str], namespace: str | None = None) -> str:
    """The namespace of the arm a bag holds: ``namespace`` if given, else the one it finds.

    An arm in ``/arm1`` records ``/arm1/ftc_controller/reference``; a bag of two arms must be
    told which one to read (:class:`BagError` lists them).
    """
    if namespace is not None:
        return topics.normalize_namespace(namespace)
    found = set()
    for marker in (topics.REFERENCE, topics.JOINT_STATES):
        suffix = topics.qualify(marker)
        found = {t[: -len(suffix)] or "/" for t in bag_topics if t.endswith(suffix)}
        if found:
            break
    if len(found) > 1:
        raise BagError(f"the bag holds the topics of several arms ({', '.join(sorted(found))}); "
                       "choose one with --namespace")
    return found.pop() if found else "/"


def _read(reader: AnyReader, bag: Path, required: Collection[str], namespace: str | None) -> BagData:
    counts: dict[str, int] = {}
    for conn in reader.connections:
        counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
    try:
        ns = arm_namespace(counts, namespace)
    except (BagError, topics.NamespaceError) as exc:
        raise BagError(f"{bag}: {exc}") from None
    relative = {topics.qualify(name, ns): name for name in _EXPECTED_TYPE}
    clock = topics.clock_topic(ns)
    wanted = []
    names: dict[int, str] = {}
    """Connection id -> the topic's name relative to the arm's namespace."""
    for conn in reader.connections:
        if conn.topic == clock and conn.msgtype == CLOCK:
            wanted.append(conn)  # only for the derived times
            names[conn.id] = topics.CLOCK
            continue
        name = relative.get(conn.topic)
        if name is None:
            continue
        expected = _EXPECTED_TYPE[name]
        if conn.msgtype != expected:
            raise BagError(f"{bag}: topic {conn.topic} has type {conn.msgtype}, expected {expected}")
        wanted.append(conn)
        names[conn.id] = name
    present = {c.topic for c in wanted}
    needed = [topics.qualify(t, ns) for t in required]  # relative to the arm, or absolute
    for topic in needed:
        if topic not in present:
            raise BagError(f"{bag}: topic {topic} is not in the bag (needed for the analysis); "
                           f"the bag has {sorted(counts) or 'no topics'}")
    joints = {t: _JointCollector(f"{bag}: topic {topics.qualify(t, ns)}") for t in _JOINT_TOPICS}
    arrays = {t: _ArrayCollector(f"{bag}: topic {topics.qualify(t, ns)}") for t in _UNSTAMPED}
    schedules = _ScheduleCollector(f"{bag}: topic {topics.qualify(topics.FAULT_SCHEDULE, ns)}")
    detections: tuple[float | None, float | None] | None = None
    missed: int | None = None
    deserialize = reader.deserialize
    latest = 0  # the recorder's rule: the largest sim time seen so far in bag order
    bag_is_sim_time = True
    js = joints[topics.JOINT_STATES]
    for seq, (conn, t_ns, raw) in enumerate(reader.messages(connections=wanted)):
        topic = names[conn.id]
        if topic == topics.CLOCK:
            with suppress(struct.error, IndexError):  # a malformed /clock only loses one time hint
                latest = max(latest, _clock_ns(raw))
            continue
        msg = deserialize(raw, conn.msgtype)
        col = joints.get(topic)
        if col is not None:
            col.add(msg)
            latest = max(latest, col.t_ns[-1])
            if col is js and t_ns != col.t_ns[-1]:
                bag_is_sim_time = False
        elif topic == topics.FAULT_SCHEDULE:
            schedules.add(msg, t_ns, latest, seq)
        elif topic == topics.DETECTOR_STATUS:
            detections = _detections(msg, detections)
            missed = _missed_intervals(msg)
        else:
            arrays[topic].add(msg, t_ns, latest, seq)
    for topic in needed:
        name = relative.get(topic, "")
        found = joints.get(name) or arrays.get(name) or (schedules if name == topics.FAULT_SCHEDULE else None)
        if found is not None and not found.t_ns:
            raise BagError(f"{bag}: topic {topic} has no messages (needed for the analysis)")
    derived = bool(js.t_ns) and not bag_is_sim_time
    truth = joints[topics.GROUND_TRUTH]
    return BagData(
        path=bag,
        counts=MappingProxyType(counts),
        joint_states=JointStates(*js.arrays()),
        reference=ReferenceSeries(*joints[topics.REFERENCE].arrays(),
                            answered_ns=_frozen(np.array(joints[topics.REFERENCE].t_ns, dtype=np.int64))),
        alpha_hat=arrays[topics.ALPHA_HAT].series(derived),
        actuator_effectiveness=arrays[topics.ACTUATOR_EFFECTIVENESS].series(derived),
        commands=arrays[topics.COMMANDS].series(derived),
        schedules=schedules.schedules(derived),
        derived_times=derived,
        ground_truth=JointStates(*truth.arrays()) if truth.t_ns else None,
        detections=detections,
        detector_missed_intervals=missed,
    )


def _missed_intervals(msg: Any) -> int | None:
    """The ``missed_intervals`` of a fault_detector status (None: none given, or unreadable)."""
    for status in msg.status:
        for kv in status.values:
            if kv.key == "missed_intervals":
                with suppress(ValueError):
                    return int(kv.value)
    return None


def _detections(msg: Any, before: tuple[float | None, float | None] | None) -> tuple[float | None, float | None]:
    """The per-actuator ``detected_at`` of a fault_detector status (an unreadable value reads as before)."""
    out: list[float | None] = list(before) if before is not None else [None, None]
    for status in msg.status:
        values = {kv.key: kv.value for kv in status.values}
        actuator = values.get("actuator")
        if actuator not in topics.JOINT_NAMES:
            continue
        i = topics.JOINT_NAMES.index(actuator)
        text = values.get("detected_at", "")
        with suppress(ValueError):
            out[i] = float(text) if text else None
    return out[0], out[1]
