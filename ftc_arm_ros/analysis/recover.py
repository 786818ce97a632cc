"""Recovering a rosbag2 folder that its recorder never closed (no rclpy: works without ROS).

When. ``bag_recorder`` (rosbags) writes ``metadata.yaml``, and for mcap the summary and
footer, only on a clean close. After a SIGKILL the folder holds everything up to the last
periodic flush but no metadata (nodes/bag_recorder.py, "Durability"); a folder copied or
edited afterwards may hold a *stale* ``metadata.yaml`` whose counts, times or file list do not
match the storage. :func:`needs_recovery` tells which (the storage is the truth), and
:func:`recover_bag` makes a bag every reader accepts.

Strategy: copy, never repair in place. The original folder is only read. Every message that
is on disk is re-written, in storage order and with its original timestamp, through rosbags'
``Writer`` into ``<bag>.recovered/`` (metadata version 9, the same storage plugin, the same
topics, types, serialization formats, offered QoS and message definitions), which closes it
properly: mcap with summary and footer, sqlite3 with its metadata row, plus ``metadata.yaml``.
Why a copy: a wrong guess in a repair can never destroy data the recorder did write; the
result is a canonical bag rather than a patched one (appending a footer to a killed mcap
leaves it unindexed, which some readers refuse, and writing metadata.yaml into the original
changes the evidence); and re-running is safe. The cost is disk space and one pass over the
data. The recovered copy records a fingerprint of the source folder (names, sizes and mtimes
of its files) in ``custom_data``; a later call reuses an up-to-date copy and replaces an
out-of-date one (only a copy it made itself: anything else at that path is refused).

Reading what is on disk:
- mcap: a linear scan of the records after the magic, including those inside chunks (rosbags
  writes Schema and Channel records inside the first chunk that needs them). The scan stops
  at the Footer or at the first record that is cut short; inside a cut (uncompressed) chunk
  every complete Message record is kept. Bytes after that point are reported in the notes.
  Only ``log_time`` survives (rosbags' Writer stores one time per message); a message whose
  ``publish_time`` differed is counted in the notes.
- sqlite3: the database is copied (with any ``-journal`` / ``-wal`` file) to a private
  temporary folder and opened there, so SQLite rolls back a hot journal on the copy, never on
  the original. rosbags' reader opens databases as immutable, which would ignore the journal
  and could read half-written pages of the last, uncommitted transaction.
Each storage file is read into memory whole (a 10 s run at 1 kHz is a few MB).
Type hashes: sqlite3 keeps them; rosbags' mcap does not, so they are computed from the stored
definition (RIHS01), falling back to the ROS 2 Jazzy typestore.
"""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import struct
import tempfile
import zlib
from collections.abc import Mapping, Sequence
from contextlib import suppress
from dataclasses import dataclass, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import yaml
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import decompress
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

from .errors import BagError

MCAP_MAGIC = b"\x89MCAP0\r\n"
RECOVERED_SUFFIX = ".recovered"
SOURCE_KEY = "ftc_arm_ros.recovered_from"
"""custom_data key of a recovered bag: the source folder's fingerprint."""
REASON_KEY = "ftc_arm_ros.recovery_reason"
NOTES_KEY = "ftc_arm_ros.recovery_notes"

Storage = Literal["mcap", "sqlite3"]
MetadataState = Literal["missing", "stale", "ok"]
_PLUGINS = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
_SUFFIX: dict[Storage, str] = {"mcap": ".mcap", "sqlite3": ".db3"}
_NO_METADATA = "no metadata.yaml: the recorder did not close the bag (killed, e.g. by SIGKILL, or still running)"

# mcap opcodes (https://mcap.dev/spec)
_OP_NAMES = {
    0x01: "Header", 0x02: "Footer", 0x03: "Schema", 0x04: "Channel", 0x05: "Message",
    0x06: "Chunk", 0x07: "MessageIndex", 0x08: "ChunkIndex", 0x09: "Attachment",
    0x0A: "AttachmentIndex", 0x0B: "Statistics", 0x0C: "Metadata", 0x0D: "MetadataIndex",
    0x0E: "SummaryOffset", 0x0F: "DataEnd",
}
_RECORD_HEAD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")


@dataclass(frozen=True)
class TopicInfo:
    """One connection as the storage keeps it (``id`` is the storage's channel / topic id)."""

    id: int
    topic: str
    msgtype: str
    msgdef: str
    encoding: str
    """Definition format: ``ros2msg``, ``ros2idl``, or empty when the storage kept none."""
    digest: str
    """RIHS01 type hash; empty when the storage did not keep it."""
    serialization_format: str
    qos: str
    """offered_qos_profiles as stored (YAML text)."""


@dataclass(frozen=True)
class StorageScan:
    """Everything readable in one storage file, in storage order."""

    storage: Storage
    topics: tuple[TopicInfo, ...]
    messages: tuple[tuple[int, int, bytes], ...]
    """(topic id, timestamp ns, serialized bytes) per message."""
    closed: bool
    """The file was finished by its writer (mcap: Footer reached; sqlite3: no hot journal)."""
    notes: tuple[str, ...]

    def per_topic(self) -> dict[str, int]:
        """Messages per topic name; topics without messages count 0."""
        names = {t.id: t.topic for t in self.topics}
        counts = dict.fromkeys(names.values(), 0)
        for tid, _, _ in self.messages:
            counts[names[tid]] += 1
        return counts


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover_bag` did: where the readable bag is and what it holds."""

    source: Path
    recovered: Path
    """The readable bag: ``<source>.recovered`` or, if nothing needed recovery, ``source``."""
    storage: Storage
    messages: int
    per_topic: Mapping[str, int]
    metadata: MetadataState
    """The source's metadata.yaml: ``missing``, ``stale`` (not matching the storage), or ``ok``."""
    reason: str
    """Why recovery was needed (:func:`needs_recovery`); empty when it was not."""
    reused: bool
    """An up-to-date recovered copy existed already and was kept."""
    notes: tuple[str, ...]


# --- mcap -----------------------------------------------------------------------------------


class _McapScanner:
    """Collects schemas, channels and messages from mcap records; raises struct.error on garbage."""

    def __init__(self, where: str) -> None:
        self.where = where
        self.schemas: dict[int, tuple[str, str, str]] = {}
        self.topics: dict[int, TopicInfo] = {}
        self.messages: list[tuple[int, int, bytes]] = []
        self.notes: list[str] = []
        self.orphans = 0
        self.publish_time_differs = 0

    def record(self, op: int, body: memoryview) -> None:
        if op == 0x03:
            (sid,) = struct.unpack_from("<H", body, 0)
            name, p = _string(body, 2)
            encoding, p = _string(body, p)
            (n,) = struct.unpack_from("<I", body, p)
            self.schemas[sid] = (name, encoding, bytes(body[p + 4:p + 4 + n]).decode())
        elif op == 0x04:
            self._channel(body)
        elif op == 0x05:
            cid, _, log_time, publish_time = _MESSAGE_HEAD.unpack_from(body, 0)
            if cid not in self.topics:
                self.orphans += 1
                return
            if publish_time != log_time:
                self.publish_time_differs += 1
            self.messages.append((cid, log_time, bytes(body[_MESSAGE_HEAD.size:])))

    def _channel(self, body: memoryview) -> None:
        cid, sid = struct.unpack_from("<HH", body, 0)
        topic, p = _string(body, 4)
        encoding, p = _string(body, p)
        (size,) = struct.unpack_from("<I", body, p)
        meta: dict[str, str] = {}
        q, end = p + 4, p + 4 + size
        while q < end:
            key, q = _string(body, q)
            meta[key], q = _string(body, q)
        name, def_encoding, msgdef = self.schemas.get(sid, ("", "", ""))
        if sid not in self.schemas:
            self.notes.append(f"{self.where}: channel {cid} ({topic}) has no schema record; its type is unknown")
        self.topics[cid] = TopicInfo(
            id=cid, topic=topic, msgtype=name, msgdef=msgdef, encoding=def_encoding,
            digest=meta.get("topic_type_hash", meta.get("type_description_hash", "")),
            serialization_format=encoding, qos=meta.get("offered_qos_profiles", ""))

    def records(self, data: memoryview) -> int:
        """Handle every complete record inside a chunk; return where the complete ones end."""
        pos = 0
        while pos + _RECORD_HEAD.size <= len(data):
            op, length = _RECORD_HEAD.unpack_from(data, pos)
            end = pos + _RECORD_HEAD.size + length
            if end > len(data):
                break
            self.record(op, data[pos + _RECORD_HEAD.size:end])
            pos = end
        return pos

    def chunk(self, body: memoryview, offset: int, complete: bool) -> None:
        """The records of a Chunk; of a cut one, every complete record that is there."""
        _, _, usize, crc = _CHUNK_HEAD.unpack_from(body, 0)
        compression, p = _string(body, _CHUNK_HEAD.size)
        (rlen,) = struct.unpack_from("<Q", body, p)
        raw = body[p + 8:p + 8 + rlen]
        if complete:
            if compression:
                raw = memoryview(decompress(bytes(raw), compression, usize, crc))
            elif crc and zlib.crc32(raw) != crc:
                self.notes.append(f"{self.where}: the Chunk at offset {offset} fails its CRC; "
                                  "its records are kept as they are")
            self.records(raw)
            return
        if compression:
            self.notes.append(f"{self.where}: the {compression} Chunk at offset {offset} is cut short; "
                              "a compressed chunk cannot be read in part, its messages are lost")
            return
        before = len(self.messages)
        used = self.records(raw)
        self.notes.append(
            f"{self.where}: the Chunk at offset {offset} is cut short ({len(raw)} of {rlen} record bytes "
            f"on disk): kept its {len(self.messages) - before} complete messages, dropped "
            f"{len(raw) - used} bytes of an incomplete record")


def _string(buf: memoryview, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    end = pos + 4 + n
    if end > len(buf):
        raise struct.error("string runs past its record")
    return bytes(buf[pos + 4:end]).decode(), end


def scan_mcap(data: bytes, where: str = "mcap") -> StorageScan:
    """Every complete record of an mcap file, finished, cut after a chunk or in the middle of one.

    ``where`` names the file in errors and notes. Raises :class:`BagError` if ``data`` does not
    start with the mcap magic.
    """
    if data[:8] != MCAP_MAGIC:
        if len(data) < 8 and MCAP_MAGIC.startswith(data):
            return StorageScan("mcap", (), (), False, (f"{where}: {len(data)} bytes, not even the mcap "
                                                       "magic was written: no messages",))
        raise BagError(f"{where}: not an mcap file (it does not start with the mcap magic {MCAP_MAGIC!r})")
    view = memoryview(data)
    scan = _McapScanner(where)
    pos, closed = 8, False
    try:
        while pos < len(data):
            if pos + _RECORD_HEAD.size > len(data):
                scan.notes.append(f"{where}: the last {len(data) - pos} bytes (from offset {pos}) are a cut "
                                  "record header: dropped")
                break
            op, length = _RECORD_HEAD.unpack_from(view, pos)
            end = pos + _RECORD_HEAD.size + length
            if end > len(data):
                body = view[pos + _RECORD_HEAD.size:]
                if op == 0x06 and len(body) >= _CHUNK_HEAD.size + 12:
                    scan.chunk(body, pos, complete=False)
                else:
                    scan.notes.append(f"{where}: the file ends {len(body)} bytes into a "
                                      f"{_OP_NAMES.get(op, f'opcode {op:#x}')} record of {length} bytes at "
                                      f"offset {pos}: dropped")
                break
            if op == 0x02:
                closed = True
                break
            if op == 0x06:
                scan.chunk(view[pos + _RECORD_HEAD.size:end], pos, complete=True)
            else:
                scan.record(op, view[pos + _RECORD_HEAD.size:end])
            pos = end
    except (struct.error, UnicodeDecodeError, ValueError) as exc:  # rosbags' decompress raises ReaderError
        scan.notes.append(f"{where}: malformed data at or after offset {pos} ({exc}); the rest of the file "
                          "is not read")
    if not closed:
        scan.notes.append(f"{where}: no Footer (the writer did not finish the file)")
    if scan.orphans:
        scan.notes.append(f"{where}: {scan.orphans} messages name a channel with no Channel record: dropped")
    if scan.publish_time_differs:
        scan.notes.append(f"{where}: {scan.publish_time_differs} messages had a publish_time other than "
                          "their log_time; the recovered bag keeps log_time")
    return StorageScan("mcap", tuple(scan.topics.values()), tuple(scan.messages), closed, tuple(scan.notes))


# --- sqlite3 --------------------------------------------------------------------------------


def scan_sqlite3(db3: Path) -> StorageScan:
    """Every committed message of a rosbag2 sqlite3 file, read from a private copy.

    Raises :class:`BagError` naming the file if it is not a rosbag2 database.
    """
    notes: list[str] = []
    with tempfile.TemporaryDirectory(prefix="ftc_arm_recover_") as tmp:
        copy = Path(tmp) / db3.name
        shutil.copyfile(db3, copy)
        closed = True
        for suffix in ("-journal", "-wal"):
            side = db3.with_name(db3.name + suffix)
            if side.exists() and side.stat().st_size > 0:
                shutil.copyfile(side, copy.with_name(copy.name + suffix))
                closed = False
                notes.append(f"{db3}: a {suffix[1:]} file was left behind; SQLite applied it to a private copy "
                             "(a rollback journal drops the transaction that was never committed)")
        if copy.stat().st_size == 0:
            return StorageScan("sqlite3", (), (), False, (f"{db3}: empty file: nothing was committed",))
        try:
            con = sqlite3.connect(copy)
        except sqlite3.Error as exc:
            raise BagError(f"{db3}: cannot open the sqlite3 database ({exc})") from None
        try:
            return _read_sqlite3(con, db3, closed, notes)
        except sqlite3.DatabaseError as exc:
            raise BagError(f"{db3}: not a readable rosbag2 sqlite3 database ({exc})") from None
        finally:
            con.close()


def _read_sqlite3(con: sqlite3.Connection, db3: Path, closed: bool, notes: list[str]) -> StorageScan:
    tables = {name for (name,) in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    if not {"topics", "messages"} <= tables:
        raise BagError(f"{db3}: not a rosbag2 sqlite3 database: it has tables {sorted(tables)}, "
                       "a rosbag2 one has 'topics' and 'messages'")
    cols = {row[1] for row in con.execute("PRAGMA table_info(topics)")}
    qos = "offered_qos_profiles" if "offered_qos_profiles" in cols else "''"
    digest = "type_description_hash" if "type_description_hash" in cols else "''"
    defs: dict[str, tuple[str, str, str]] = {}
    if "message_definitions" in tables:
        for name, enc, text, h in con.execute(
                "SELECT topic_type, encoding, encoded_message_definition, type_description_hash "
                "FROM message_definitions ORDER BY id"):
            defs.setdefault(name, (enc, text, h))
    found = []
    for tid, topic, msgtype, fmt, q, h in con.execute(
            f"SELECT id, name, type, serialization_format, {qos}, {digest} FROM topics ORDER BY id"):
        enc, text, def_hash = defs.get(msgtype, ("", "", ""))
        found.append(TopicInfo(int(tid), topic, msgtype, text, enc, h or def_hash, fmt, q))
    ids = {t.id for t in found}
    messages: list[tuple[int, int, bytes]] = []
    orphans = 0
    for tid, stamp, blob in con.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY id"):
        if tid in ids:
            messages.append((int(tid), int(stamp), bytes(blob)))
        else:
            orphans += 1
    if orphans:
        notes.append(f"{db3}: {orphans} messages name a topic id that is not in the topics table: dropped")
    return StorageScan("sqlite3", tuple(found), tuple(messages), closed, tuple(notes))


# --- a bag folder ---------------------------------------------------------------------------


def recovered_path(bag: str | Path) -> Path:
    """Where :func:`recover_bag` writes the copy of ``bag``: ``<bag>.recovered`` beside it."""
    b = Path(bag)
    return b.with_name(b.name + RECOVERED_SUFFIX)


def storage_files(bag: str | Path) -> tuple[Storage, tuple[Path, ...]]:
    """The storage plugin and files of a rosbag2 folder; :class:`BagError` if it is none."""
    b = Path(bag)
    if not b.exists():
        raise BagError(f"{b}: no such bag (the path does not exist)")
    if not b.is_dir():
        raise BagError(f"{b}: recovery works on a rosbag2 folder (the directory holding the .mcap or .db3 "
                       "file and metadata.yaml), not on a single file")
    mcaps, dbs = sorted(b.glob("*.mcap")), sorted(b.glob("*.db3"))
    if mcaps and dbs:
        raise BagError(f"{b}: holds both .mcap and .db3 files; a rosbag2 folder uses one storage plugin")
    if not mcaps and not dbs:
        compressed = sorted(p.name for p in b.iterdir() if p.suffix in (".zstd", ".lz4"))
        hint = f" (compressed storage files {compressed} are not supported)" if compressed else ""
        raise BagError(f"{b}: not a rosbag2 folder: no .mcap or .db3 storage file in it{hint}")
    return ("mcap", tuple(mcaps)) if mcaps else ("sqlite3", tuple(dbs))


def scan_bag(bag: str | Path) -> StorageScan:
    """Every readable message of a rosbag2 folder's storage files, merged in file-name order."""
    storage, files = storage_files(bag)
    scans = [scan_mcap(f.read_bytes(), str(f)) if storage == "mcap" else scan_sqlite3(f) for f in files]
    if len(scans) == 1:
        return scans[0]
    # Split bags: the same connection gets the same new id in every file.
    keys: dict[tuple[str, str, str, str], TopicInfo] = {}
    messages: list[tuple[int, int, bytes]] = []
    for scan in scans:
        remap: dict[int, int] = {}
        for t in scan.topics:
            key = (t.topic, t.msgtype, t.serialization_format, t.qos)
            if key not in keys:
                keys[key] = replace(t, id=len(keys) + 1)
            remap[t.id] = keys[key].id
        messages.extend((remap[tid], stamp, raw) for tid, stamp, raw in scan.messages)
    notes = tuple(n for s in scans for n in s.notes)
    return StorageScan(storage, tuple(keys.values()), tuple(messages), all(s.closed for s in scans), notes)


def _metadata_problems(bag: Path, storage: Storage, files: Sequence[Path], scan: StorageScan) -> list[str]:
    """How metadata.yaml disagrees with the storage (empty: it agrees)."""
    try:
        doc = yaml.safe_load((bag / "metadata.yaml").read_text())
        info = doc["rosbag2_bagfile_information"]
        listed = [str(p) for p in info.get("relative_file_paths") or []]
        meta_counts: dict[str, int] = {}
        for entry in info.get("topics_with_message_count") or []:
            name = str(entry["topic_metadata"]["name"])
            meta_counts[name] = meta_counts.get(name, 0) + int(entry["message_count"])
        total = int(info["message_count"])
        start = int(info["starting_time"]["nanoseconds_since_epoch"])
        duration = int(info["duration"]["nanoseconds"])
        ident = str(info.get("storage_identifier"))
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        return [f"metadata.yaml is unreadable ({type(exc).__name__}: {exc})"]
    problems = []
    if ident != storage:
        problems.append(f"storage_identifier is {ident!r}, the files are {storage}")
    names = sorted(f.name for f in files)
    if sorted(listed) != names:
        problems.append(f"it lists files {sorted(listed)}, the folder has {names}")
    counts = scan.per_topic()
    for topic in sorted(set(counts) | set(meta_counts)):
        have, said = counts.get(topic), meta_counts.get(topic)
        if have != said:
            problems.append(f"{topic}: {'absent' if said is None else said} messages in metadata.yaml, "
                            f"{'absent' if have is None else have} in the storage")
    if total != len(scan.messages):
        problems.append(f"message_count {total}, the storage holds {len(scan.messages)}")
    if scan.messages:
        stamps = [s for _, s, _ in scan.messages]
        lo, hi = min(stamps), max(stamps)
        if (start, duration) != (lo, hi - lo):
            problems.append(f"starting_time {start} ns and duration {duration} ns, the messages span "
                            f"{lo} ns + {hi - lo} ns")
    if not scan.closed:
        problems.append("the storage file was not finished by its writer")
    return problems


def _reason(bag: Path, storage: Storage, files: Sequence[Path], scan: StorageScan | None) -> str | None:
    if not (bag / "metadata.yaml").exists():
        return _NO_METADATA
    problems = _metadata_problems(bag, storage, files, scan if scan is not None else scan_bag(bag))
    return "stale metadata.yaml: " + "; ".join(problems) if problems else None


def needs_recovery(bag: str | Path) -> str | None:
    """Why the rosbag2 folder ``bag`` needs :func:`recover_bag`, or None if it is consistent.

    Consistent means: metadata.yaml exists and its storage, file list, per-topic and total
    message counts, start and duration match what the storage holds, and the storage file
    was finished. Raises :class:`BagError` if ``bag`` is not a rosbag2 folder at all.
    """
    b = Path(bag)
    storage, files = storage_files(b)
    return _reason(b, storage, files, None)


def _fingerprint(bag: Path) -> str:
    """Names, sizes and mtimes of the folder's files: changes whenever the source does."""
    entries = sorted((p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in bag.iterdir() if p.is_file())
    return json.dumps(entries)


def _custom_data(bag: Path) -> dict[str, Any]:
    try:
        doc = yaml.safe_load((bag / "metadata.yaml").read_text())
        data = doc["rosbag2_bagfile_information"].get("custom_data") or {}
        return dict(data) if isinstance(data, dict) else {}
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return {}


def _with_definition(t: TopicInfo) -> tuple[TopicInfo, str | None]:
    """Fill a missing definition or type hash; a note when the Jazzy typestore had to supply it."""
    if t.msgdef and t.digest:
        return t, None
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    if t.msgdef:
        try:
            types = get_types_from_idl(t.msgdef) if t.encoding == "ros2idl" else get_types_from_msg(t.msgdef, t.msgtype)
            store = get_typestore(Stores.EMPTY)
            store.register(types)
            return replace(t, digest=store.hash_rihs01(t.msgtype)), None
        except Exception:  # an unparsable definition: fall back to the typestore below
            pass
    if t.msgtype in jazzy.fielddefs:
        msgdef, _ = jazzy.generate_msgdef(t.msgtype, ros_version=2)
        fixed = replace(t, msgdef=t.msgdef or msgdef, encoding=t.encoding or "ros2msg",
                        digest=jazzy.hash_rihs01(t.msgtype))
        return fixed, None if t.msgdef else (f"{t.topic}: the storage kept no definition of {t.msgtype}; "
                                             "the ROS 2 Jazzy one is written instead")
    return t, None


def _prepare(scan: StorageScan) -> tuple[list[TopicInfo], list[str]]:
    """The topics that can be written (definition and hash filled in), and notes on the rest."""
    out: list[TopicInfo] = []
    notes: list[str] = []
    for raw in scan.topics:
        t, note = _with_definition(raw)
        if note:
            notes.append(note)
        if t.msgtype and t.digest:
            out.append(t)
        else:
            lost = sum(1 for tid, _, _ in scan.messages if tid == t.id)
            notes.append(f"{t.topic}: type {t.msgtype or 'unknown'} has no usable definition; its {lost} "
                         "messages cannot be written to a rosbag2 and are left out")
    return out, notes


def _write(dst: Path, scan: StorageScan, topics: Sequence[TopicInfo], custom: Mapping[str, str]) -> dict[str, int]:
    """Write the messages of ``topics`` from ``scan`` as a closed rosbag2 at ``dst``; per-topic counts."""
    writer = Writer(dst, version=9, storage_plugin=_PLUGINS[scan.storage])
    for name, value in custom.items():
        writer.set_custom_data(name, value)
    writer.open()
    try:
        conns: dict[int, Any] = {}
        seen: dict[tuple[str, str, str, str], Any] = {}
        for t in topics:
            key = (t.topic, t.msgtype, t.serialization_format, t.qos)
            if key not in seen:
                seen[key] = writer.add_connection(
                    t.topic, t.msgtype, msgdef=t.msgdef, rihs01=t.digest,
                    serialization_format=t.serialization_format, offered_qos_profiles=parse_qos(t.qos))
            conns[t.id] = seen[key]
        counts = {c.topic: 0 for c in seen.values()}
        for tid, stamp, raw in scan.messages:
            conn = conns.get(tid)
            if conn is not None:
                writer.write(conn, stamp, raw)
                counts[conn.topic] += 1
        writer.close()
    except BaseException:
        writer.abort()
        raise
    return counts


def _install(tmp: Path, dst: Path) -> None:
    """Move the finished copy into place, replacing an out-of-date one of ours."""
    if dst.exists():
        old = tmp.with_name(f"{dst.name}.old")
        dst.rename(old)  # inside the private work folder, removed with it
        tmp.rename(dst)
    else:
        tmp.rename(dst)


def recover_bag(bag: str | Path) -> Recovery:
    """Make the rosbag2 folder ``bag`` readable without touching it (see the module docstring).

    Returns where the readable bag is: ``bag`` itself if its metadata already matches its
    storage, else ``<bag>.recovered``, written now or reused if it is up to date. Raises
    :class:`BagError` naming the path if ``bag`` is not a rosbag2 folder, or if
    ``<bag>.recovered`` exists but is not a copy this function made.
    """
    src = Path(bag)
    storage, files = storage_files(src)
    dst = recovered_path(src)
    fingerprint = _fingerprint(src)
    meta_state: MetadataState = "ok" if (src / "metadata.yaml").exists() else "missing"
    if dst.exists():
        custom = _custom_data(dst)
        if SOURCE_KEY not in custom:
            raise BagError(f"{dst}: exists but is not a recovered copy of {src} (its metadata.yaml has no "
                           f"{SOURCE_KEY}); move it away to recover {src}")
        up_to_date = False
        if custom[SOURCE_KEY] == fingerprint:
            with suppress(BagError):  # a damaged copy of ours is simply rebuilt
                kept_storage, kept_files = storage_files(dst)
                kept = scan_bag(dst)
                up_to_date = _reason(dst, kept_storage, kept_files, kept) is None
        if up_to_date:
            why = str(custom.get(REASON_KEY, ""))
            return Recovery(
                src, dst, storage, len(kept.messages), MappingProxyType(kept.per_topic()),
                "missing" if why == _NO_METADATA else "stale", why, True,
                tuple(json.loads(str(custom.get(NOTES_KEY, "[]")))))
    scan = scan_bag(src)
    reason = _reason(src, storage, files, scan)
    if reason is None:
        return Recovery(src, src, storage, len(scan.messages), MappingProxyType(scan.per_topic()), "ok", "",
                        False, ("metadata.yaml matches the storage: nothing to recover", *scan.notes))
    if meta_state == "ok":
        meta_state = "stale"
    notes = list(scan.notes)
    if not scan.messages:
        notes.append(f"{src}: no complete message was on disk")
    # Written under a private parent first, with the final name (rosbags names the storage
    # file after its folder), then moved into place: a crash never leaves a half copy at dst.
    work = dst.with_name(f".{dst.name}.partial-{os.getpid()}")
    if work.exists():
        shutil.rmtree(work)
    work.mkdir()
    tmp = work / dst.name
    topics, prep_notes = _prepare(scan)
    notes.extend(prep_notes)
    try:
        counts = _write(tmp, scan, topics, {SOURCE_KEY: fingerprint, REASON_KEY: reason, NOTES_KEY: json.dumps(notes)})
        _install(tmp, dst)
    except Exception as exc:
        if isinstance(exc, BagError):
            raise
        raise BagError(f"{src}: could not write the recovered copy {dst}: {type(exc).__name__}: {exc}") from None
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return Recovery(src, dst, storage, sum(counts.values()), MappingProxyType(counts), meta_state, reason,
                    False, tuple(notes))
