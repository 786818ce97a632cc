"""Reading a recorded run back as numpy arrays for the metrics (no rclpy: works without ROS).

Any rosbag2 that ``rosbags.highlevel.AnyReader`` opens will do: a folder from ``bag_recorder``
or ``ros2 bag record``, or a single ``.mcap`` / ``.db3`` file. Messages are decoded with the
bag's own definitions, falling back to the ROS 2 Jazzy typestore.

Times: /joint_states and /ftc_controller/reference use their header stamps (the step's sim
time, whatever recorded the bag); the Float64MultiArray topics have no stamp and use the bag
timestamp, which ``bag_recorder`` sets to the latest sim time it had seen. Every series keeps
the exact integer nanoseconds (``t_ns``) besides float seconds (``t``).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from .. import topics
from ..core.errors import BagError

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

JOINT_STATE = "sensor_msgs/msg/JointState"
FLOAT_ARRAY = "std_msgs/msg/Float64MultiArray"

REQUIRED: tuple[str, ...] = (
    topics.JOINT_STATES, topics.REFERENCE, topics.ALPHA_HAT, topics.ACTUATOR_EFFECTIVENESS,
    topics.COMMANDS,
)
"""Topics :func:`read_bag` insists on by default; the others may be missing (empty series)."""

_EXPECTED_TYPE = {
    topics.JOINT_STATES: JOINT_STATE,
    topics.REFERENCE: JOINT_STATE,
    topics.ALPHA_HAT: FLOAT_ARRAY,
    topics.ACTUATOR_EFFECTIVENESS: FLOAT_ARRAY,
    topics.COMMANDS: FLOAT_ARRAY,
}


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class JointStates:
    """/joint_states: per sample the header stamp, q, qdot and the applied torque tau.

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
class Reference:
    """/ftc_controller/reference: per control step the stamp, q_d, qdot_d and the command u."""

    t_ns: IntArray
    t: FloatArray
    q_d: FloatArray
    qdot_d: FloatArray
    u: FloatArray
    names: tuple[str, ...]


@dataclass(frozen=True)
class Series:
    """An unstamped Float64MultiArray topic: bag timestamp and one row of values per message."""

    t_ns: IntArray
    t: FloatArray
    values: FloatArray


@dataclass(frozen=True)
class BagData:
    """What the analysis needs from a bag; arrays are read-only."""

    path: Path
    counts: Mapping[str, int]
    """Messages per topic, for every topic in the bag (also those not decoded here)."""
    joint_states: JointStates
    reference: Reference
    alpha_hat: Series
    actuator_effectiveness: Series
    commands: Series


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
        self.t_ns.append(int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec))

    def arrays(self) -> tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray, tuple[str, ...]]:
        t_ns, t = _times(self.t_ns)
        w = self.width
        return t_ns, t, _rows(self.pos, w), _rows(self.vel, w), _rows(self.eff, w), self.names


class _ArrayCollector:
    """Accumulates Float64MultiArray data with the bag timestamps; all rows the same length."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.t_ns: list[int] = []
        self.rows: list[Any] = []

    def add(self, msg: Any, t_ns: int) -> None:
        data = msg.data
        if self.rows and len(data) != len(self.rows[0]):
            raise BagError(f"{self.where}: message {len(self.rows)} has {len(data)} values, "
                           f"the first had {len(self.rows[0])}")
        self.rows.append(data)
        self.t_ns.append(t_ns)

    def series(self) -> Series:
        t_ns, t = _times(self.t_ns)
        return Series(t_ns, t, _rows(self.rows, len(self.rows[0]) if self.rows else 0))


def read_bag(path: str | Path, required: Collection[str] = REQUIRED) -> BagData:
    """Read the analysis topics of the bag at ``path`` (a rosbag2 folder or storage file).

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
        return _read(reader, bag, required)
    except BagError:
        raise
    except Exception as exc:  # corrupt data, undecodable message
        raise BagError(f"{bag}: cannot read the bag: {type(exc).__name__}: {exc}") from None
    finally:
        reader.close()


def _read(reader: AnyReader, bag: Path, required: Collection[str]) -> BagData:
    counts: dict[str, int] = {}
    for conn in reader.connections:
        counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
    wanted = []
    for conn in reader.connections:
        expected = _EXPECTED_TYPE.get(conn.topic)
        if expected is None:
            continue
        if conn.msgtype != expected:
            raise BagError(f"{bag}: topic {conn.topic} has type {conn.msgtype}, expected {expected}")
        wanted.append(conn)
    present = {c.topic for c in wanted}
    for topic in required:
        if topic not in present:
            raise BagError(f"{bag}: topic {topic} is not in the bag (needed for the analysis); "
                           f"the bag has {sorted(counts) or 'no topics'}")
    joints = {t: _JointCollector(f"{bag}: topic {t}") for t in (topics.JOINT_STATES, topics.REFERENCE)}
    arrays = {t: _ArrayCollector(f"{bag}: topic {t}")
              for t in (topics.ALPHA_HAT, topics.ACTUATOR_EFFECTIVENESS, topics.COMMANDS)}
    deserialize = reader.deserialize
    for conn, t_ns, raw in reader.messages(connections=wanted):
        msg = deserialize(raw, conn.msgtype)
        if conn.topic in joints:
            joints[conn.topic].add(msg)
        else:
            arrays[conn.topic].add(msg, t_ns)
    for topic in required:
        col = joints.get(topic) or arrays.get(topic)
        if col is not None and not col.t_ns:
            raise BagError(f"{bag}: topic {topic} has no messages (needed for the analysis)")
    js = JointStates(*joints[topics.JOINT_STATES].arrays())
    ref = Reference(*joints[topics.REFERENCE].arrays())
    return BagData(
        path=bag,
        counts=MappingProxyType(counts),
        joint_states=js,
        reference=ref,
        alpha_hat=arrays[topics.ALPHA_HAT].series(),
        actuator_effectiveness=arrays[topics.ACTUATOR_EFFECTIVENESS].series(),
        commands=arrays[topics.COMMANDS].series(),
    )
