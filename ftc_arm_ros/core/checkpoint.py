"""Checkpoints: the little state a node needs to resume a run after its process was killed.

A node that owns run state (the plant's time and arm state, the controller's estimate, the
fault injector's active fault) rewrites one small file whenever that state changes. A node
restarted on the same file with an *open* checkpoint (one its predecessor did not close,
i.e. it crashed) carries on from there; a clean shutdown closes the checkpoint, so the next
start is a fresh run.

The record is one ``pwrite`` at offset 0: a header (magic, lengths, CRC-32), a JSON part
and a binary part. A killed process cannot leave half a write behind (a write to a regular
file completes before a signal is handled), and a shorter record leaves a stale tail that
the lengths in the header exclude; the CRC catches anything else. There is no fsync: this
survives the process dying, not the machine losing power.

What changes every step (the arm state, the last answer) goes in the binary part as
doubles; the rest is JSON, encoded again only when the key the node gives with it changes. JSON
for everything cost a quarter of the separate-process speed (docs/reliability.md, "Restart and resume").
Both keep floats exact; the JSON part stays readable with ``cat``.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import CheckpointError

MAGIC = b"FTCK"
_HEADER = struct.Struct("<4sIII")  # magic, JSON length, number of doubles, CRC-32 of what follows
VERSION = 2


@dataclass(frozen=True)
class Snapshot:
    """One checkpoint as read back."""

    node: str
    """The node that wrote it (a plant's file does not resume a controller)."""
    fingerprint: str
    """What the state depends on (e.g. dt and the arm); resuming under another one is refused."""
    closed: bool
    """True when written by a clean shutdown: the run it belongs to is over."""
    state: dict[str, Any]
    hot: tuple[float, ...] = ()
    """The values that change every step, in the node's own order."""


def flatten(state: Mapping[str, Any]) -> tuple[tuple[tuple[str, int], ...], list[float]]:
    """A state of numbers, lists of numbers and None as (shape, doubles), for the binary part.

    The shape (name and length; 0 for a number, -1 for None) changes seldom, the doubles every step.
    """
    shape: list[tuple[str, int]] = []
    numbers: list[float] = []
    for name, value in state.items():
        if value is None:
            shape.append((name, -1))
        elif isinstance(value, list | tuple):
            shape.append((name, len(value)))
            numbers.extend(float(v) for v in value)
        else:
            shape.append((name, 0))
            numbers.append(float(value))
    return tuple(shape), numbers


def unflatten(shape: list[tuple[str, int]], numbers: list[float]) -> tuple[dict[str, Any], list[float]]:
    """The state :func:`flatten` took apart, and the doubles after it."""
    state: dict[str, Any] = {}
    i = 0
    for name, n in shape:
        if n < 0:
            state[name] = None
        elif n == 0:
            state[name] = numbers[i]
            i += 1
        else:
            state[name] = list(numbers[i:i + n])
            i += n
    if i > len(numbers):
        raise CheckpointError(f"the checkpoint's shape needs {i} numbers, it holds {len(numbers)}")
    return state, numbers[i:]


def fingerprint(*parts: object) -> str:
    """A short digest of what a node's state depends on (reprs of frozen dataclasses, numbers)."""
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:16]


def _json(snapshot: Snapshot) -> bytes:
    return json.dumps({"version": VERSION, "node": snapshot.node, "fingerprint": snapshot.fingerprint,
                       "closed": snapshot.closed, "state": snapshot.state},
                      separators=(",", ":"), allow_nan=False).encode()


def _record(text: bytes, hot: tuple[float, ...] | list[float]) -> bytes:
    floats = struct.pack(f"<{len(hot)}d", *hot)
    return _HEADER.pack(MAGIC, len(text), len(hot), zlib.crc32(floats, zlib.crc32(text))) + text + floats


def encode(snapshot: Snapshot) -> bytes:
    """The bytes of one record."""
    return _record(_json(snapshot), snapshot.hot)


def decode(raw: bytes, where: str) -> Snapshot:
    """A record from its bytes; :class:`CheckpointError` naming ``where`` when it is not one."""
    if len(raw) < _HEADER.size:
        raise CheckpointError(f"{where}: {len(raw)} bytes is too short for a checkpoint")
    magic, length, count, crc = _HEADER.unpack_from(raw)
    if magic != MAGIC:
        raise CheckpointError(f"{where}: not a checkpoint (starts with {magic!r}, expected {MAGIC!r})")
    text = raw[_HEADER.size:_HEADER.size + length]
    floats = raw[_HEADER.size + length:_HEADER.size + length + 8 * count]
    if len(text) != length or len(floats) != 8 * count or zlib.crc32(floats, zlib.crc32(text)) != crc:
        raise CheckpointError(f"{where}: corrupt checkpoint (length or CRC-32 does not match)")
    try:
        doc = json.loads(text)
        if doc["version"] != VERSION:
            raise CheckpointError(f"{where}: checkpoint version {doc['version']}, this package reads {VERSION}")
        return Snapshot(node=str(doc["node"]), fingerprint=str(doc["fingerprint"]), closed=bool(doc["closed"]),
                        state=dict(doc["state"]), hot=struct.unpack(f"<{count}d", floats))
    except (ValueError, KeyError, TypeError) as exc:
        raise CheckpointError(f"{where}: unreadable checkpoint payload ({exc})") from exc


def load(path: str | Path) -> Snapshot | None:
    """The checkpoint at ``path``, or None when there is no file (or an empty one)."""
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise CheckpointError(f"{path}: cannot read the checkpoint ({exc.strerror})") from exc
    return None if not raw else decode(raw, str(path))


def resumable(path: str | Path, node: str, fingerprint: str) -> Snapshot | None:
    """The open checkpoint of ``node`` at ``path`` to resume from, or None for a fresh run.

    Raises :class:`CheckpointError` when an open checkpoint exists but belongs to another node
    or another configuration: resuming it would be wrong and starting afresh would silently
    throw a crashed run away, so the user decides.
    """
    snap = load(path)
    if snap is None or snap.closed:
        return None
    if snap.node != node:
        raise CheckpointError(f"{path}: the open checkpoint was written by {snap.node}, not {node}; "
                              "give each node its own checkpoint file")
    if snap.fingerprint != fingerprint:
        raise CheckpointError(
            f"{path}: the open checkpoint was written under another configuration "
            f"({snap.fingerprint}, now {fingerprint}); restart with the configuration of the crashed "
            "run to resume it, or with resume: 0 (or without the file) to start afresh")
    return snap


_ALWAYS = object()
"""The key of a save whose JSON part is encoded whatever came before."""


class CheckpointWriter:
    """Keeps the checkpoint file open and rewrites its record in place."""

    def __init__(self, path: str | Path, node: str, fingerprint: str) -> None:
        self.path = Path(path)
        self.node = node
        self.fingerprint = fingerprint
        self.writes = 0
        self._length = 0
        self._key: object = _ALWAYS
        self._json = b""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fd: int | None = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise CheckpointError(f"{self.path}: cannot open the checkpoint for writing ({exc.strerror})") from exc

    def save(self, state: Callable[[], Mapping[str, Any]], hot: tuple[float, ...] | list[float] = (),
             key: object = _ALWAYS, closed: bool = False) -> None:
        """Replace the record (one pwrite).

        ``state()`` gives the JSON part. It is called and encoded again only when ``key``
        differs from the previous save's (without a key: every time), so a node passes as key
        what the JSON part is made of, and the doubles change freely.
        """
        if self._fd is None:
            raise CheckpointError(f"{self.path}: checkpoint already closed")
        if key is _ALWAYS or key != self._key or closed:
            self._json = _json(Snapshot(self.node, self.fingerprint, closed, dict(state())))
            self._key = _ALWAYS if closed else key
        raw = _record(self._json, hot)
        written = os.pwrite(self._fd, raw, 0)
        if written != len(raw):
            raise CheckpointError(f"{self.path}: short write ({written} of {len(raw)} bytes); disk full?")
        self.writes += 1
        self._length = len(raw)

    def close(self, state: Callable[[], Mapping[str, Any]], hot: tuple[float, ...] | list[float] = ()) -> None:
        """Write the final, closed record: the next start on this file is a fresh run."""
        if self._fd is None:
            return
        self.save(state, hot, closed=True)
        os.ftruncate(self._fd, self._length)  # no stale tail in the file a user may read
        os.close(self._fd)
        self._fd = None
