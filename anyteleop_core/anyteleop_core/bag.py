"""rosbag2 writing and reading with the ``rosbags`` library (pure Python, no rclpy).

The recorder node hands this module the exact CDR wire bytes of each message
(a raw subscription, as ``ros2 bag record`` stores them): nothing is
re-serialised, so the bag holds what travelled over DDS.

Message definitions: standard types come from rosbags' Jazzy typestore; any
other type (``anyteleop_msgs/msg/*``, or anything the Jazzy store lacks) is
loaded from the ``.msg`` files installed in the ament prefixes, so the full
definitions go into the bag (mcap schemas / sqlite3 ``message_definitions``)
and any tool can decode them.

Crash safety: :meth:`BagWriter.flush` (called by every write once
``flush_interval`` has passed since the last flush, and by the recorder's
timer) makes what was written so far survive a SIGKILL of the writing
process: mcap closes the pending chunk (a complete chunk record with its
message indexes) and flushes the file; sqlite3 commits. A bag left without
``metadata.yaml`` (the writer was killed) is made whole again by
:func:`recover_bag` (``anyteleop bag recover BAG``): every complete chunk
(mcap) or committed row (sqlite3) is copied into a new, finalised bag.
"""
from __future__ import annotations

import os
import re
import sqlite3
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Iterator

import numpy as np

from rosbags.interfaces import Nodetype, Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import McapWriter, decompress
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
#: the longest a written message stays only in the writer's memory (s) while messages keep coming
FLUSH_INTERVAL_S = 0.25
_FIELD_TYPE = re.compile(r'^\s*([A-Za-z][A-Za-z0-9_]*(?:/[A-Za-z][A-Za-z0-9_]*)?)(?:\[[^\]]*\])?\s+\w')
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
               'uint32', 'int64', 'uint64', 'string', 'wstring'}


class BagError(RuntimeError):
    pass


def _share_dirs() -> list[Path]:
    dirs = [Path(p) / 'share' for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    dirs.append(Path(sys.prefix) / 'share')
    return dirs


def find_msg_file(typename: str) -> Path:
    """``pkg/msg/Name`` -> the installed ``share/pkg/msg/Name.msg``."""
    pkg, kind, name = typename.split('/')
    for share in _share_dirs():
        cand = share / pkg / kind / f'{name}.msg'
        if cand.exists():
            return cand
    raise BagError(f'no installed definition for {typename} (looked for share/{pkg}/{kind}/{name}.msg in '
                   f'{", ".join(str(d) for d in _share_dirs())})')


def _dependencies(text: str, pkg: str) -> set[str]:
    deps = set()
    for line in text.splitlines():
        line = line.split('#', 1)[0]
        m = _FIELD_TYPE.match(line)
        if not m or '=' in line.split()[1 if len(line.split()) > 1 else 0]:
            continue
        t = m.group(1)
        base = t.split('<')[0]
        if base in _PRIMITIVES or base.startswith('string') or base.startswith('wstring'):
            continue
        if base == 'Header':
            deps.add('std_msgs/msg/Header')
        elif '/' in base:
            p, n = base.split('/')
            deps.add(f'{p}/msg/{n}')
        else:
            deps.add(f'{pkg}/msg/{base}')
    return deps


def make_typestore():
    """The Jazzy typestore (rosbags)."""
    return get_typestore(Stores.ROS2_JAZZY)


def ensure_type(typestore, typename: str) -> None:
    """Register ``typename`` (and its dependencies) from the installed .msg files if unknown."""
    if typename in typestore.fielddefs:
        return
    pending = [typename]
    found: dict[str, str] = {}
    while pending:
        t = pending.pop()
        if t in found or t in typestore.fielddefs:
            continue
        text = find_msg_file(t).read_text()
        found[t] = text
        pending.extend(_dependencies(text, t.split('/')[0]))
    types = {}
    for t, text in found.items():
        types.update(get_types_from_msg(text, t))
    typestore.register(types)


def qos_to_rosbags(reliable: bool, transient_local: bool, depth: int = 10) -> Qos:
    zero = QosTime(sec=0, nsec=0)
    return Qos(history=QosHistory.KEEP_LAST, depth=depth,
               reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               deadline=zero, lifespan=zero, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=zero, avoid_ros_namespace_conventions=False)


@dataclass
class TopicStats:
    topic: str
    msgtype: str
    count: int = 0


class BagWriter:
    """Writes raw CDR messages to a rosbag2 directory (version 9)."""

    def __init__(self, path: str | Path, storage: str = 'mcap', flush_interval: float = FLUSH_INTERVAL_S) -> None:
        if storage not in STORAGES:
            raise BagError(f'storage must be one of {sorted(STORAGES)}, got {storage!r}')
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'bag output {self.path} already exists')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.typestore = make_typestore()
        self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
        self._writer.open()
        self._connections: dict[str, object] = {}
        self.stats: dict[str, TopicStats] = {}
        self.closed = False
        self.flush_interval = float(flush_interval)
        self._last_flush = time.monotonic()
        self.flush()                    # the file header is on disk from the start

    def add_topic(self, topic: str, msgtype: str, qos: Qos | list[Qos] | None = None,
                  msgdef: str | None = None, rihs01: str | None = None) -> None:
        """Add a topic; ``msgtype`` like ``sensor_msgs/msg/JointState``. The definition comes from the
        installed .msg files unless ``msgdef`` and ``rihs01`` are given (a definition read from a bag)."""
        if topic in self._connections:
            return
        if msgdef is None or rihs01 is None:
            ensure_type(self.typestore, msgtype)
        profiles = qos if isinstance(qos, list) else [qos] if qos is not None else []
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore, msgdef=msgdef, rihs01=rihs01,
            offered_qos_profiles=profiles)
        self.stats[topic] = TopicStats(topic, msgtype)

    def type_hash(self, msgtype: str) -> str:
        ensure_type(self.typestore, msgtype)
        return self.typestore.hash_rihs01(msgtype)

    def write(self, topic: str, data: bytes, timestamp_ns: int) -> None:
        if self.closed:
            return
        self._writer.write(self._connections[topic], int(timestamp_ns), data)
        self.stats[topic].count += 1
        if time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def write_message(self, topic: str, msg, timestamp_ns: int) -> None:
        """Write a message object (an rclpy message, or anything with its fields as attributes), CDR-serialised
        by the bag's typestore (see :func:`to_typestore`)."""
        typename = self.stats[topic].msgtype
        self.write(topic, self.typestore.serialize_cdr(to_typestore(self.typestore, typename, msg), typename),
                   timestamp_ns)

    def flush(self) -> None:
        """Put every message written so far where a SIGKILL of this process cannot lose it (the OS's
        file cache): mcap closes the pending chunk and flushes the file, sqlite3 commits."""
        if self.closed:
            return
        storage = self._writer.storage
        if isinstance(storage, McapWriter):
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()
        elif isinstance(storage, Sqlite3Writer):
            storage.conn.commit()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Finalise the bag (metadata.yaml written); idempotent."""
        if not self.closed:
            self.closed = True
            self._writer.close()


_DTYPES = {'bool': np.bool_, 'byte': np.uint8, 'char': np.uint8}


def to_typestore(typestore, typename: str, msg):
    """A message object (attributes named as the fields: an rclpy message) -> the typestore's message of
    ``typename``, field by field. (rclpy's own ``serialize_message`` gives a buffer 8 bytes too long
    after an empty float64 sequence, which rosbags refuses as a size mismatch.)"""
    _, fields = typestore.fielddefs[typename]
    return typestore.types[typename](**{name: _field(typestore, kind, spec, getattr(msg, name))
                                        for name, (kind, spec) in fields})


def _field(typestore, kind, spec, value):
    if kind == Nodetype.NAME:
        return to_typestore(typestore, spec, value)
    if kind == Nodetype.BASE:
        return value
    (sub_kind, sub_spec), _ = spec
    if sub_kind == Nodetype.BASE and sub_spec[0] not in ('string', 'wstring'):
        return np.asarray(value, dtype=_DTYPES.get(sub_spec[0], sub_spec[0]))
    return [_field(typestore, sub_kind, sub_spec, v) for v in value]


def read_bag(path: str | Path, deserialize: bool = True) -> dict[str, list]:
    """All messages of a bag, per topic: ``[(timestamp_ns, msg_or_bytes), ...]``.

    Uses rosbags' AnyReader, which decodes custom types from the definitions
    stored in the bag itself (not from this workspace).
    """
    from rosbags.highlevel import AnyReader
    out: dict[str, list] = {}
    with AnyReader([Path(path)], default_typestore=make_typestore()) as reader:
        for conn, ts, raw in reader.messages():
            value = reader.deserialize(raw, conn.msgtype) if deserialize else bytes(raw)
            out.setdefault(conn.topic, []).append((ts, value))
    return out


# --------------------------------------------------------------------------- recovery

MCAP_MAGIC = b'\x89MCAP0\r\n'


@dataclass
class RecoveredTopic:
    topic: str
    msgtype: str
    msgdef: str
    qos: list[Qos]
    messages: list[tuple[int, bytes]] = field(default_factory=list)


@dataclass
class RecoverResult:
    bag: Path
    damaged: Path             # the untouched original, moved aside
    storage: str
    topics: dict[str, int]    # topic -> messages recovered
    start_ns: int
    end_ns: int


def _string(b: memoryview, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from('<I', b, at)
    return bytes(b[at + 4:at + 4 + n]).decode(), at + 4 + n


def _mcap_records(f: BinaryIO) -> Iterator[tuple[int, memoryview]]:
    """(opcode, body) of every complete record of an mcap file, chunks opened; stops at the first record
    the file ends inside (the one a killed writer left unfinished)."""
    if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
        raise BagError('not an mcap file (no magic bytes)')
    while True:
        head = f.read(9)
        if len(head) < 9:
            return
        op, size = struct.unpack('<BQ', head)
        body = f.read(size)
        if len(body) < size:
            return
        body = memoryview(body)
        if op == 0x0F:                                   # data end: the summary follows
            return
        if op != 0x06:
            yield op, body
            continue
        uncompressed_size, crc = struct.unpack_from('<QI', body, 16)
        compression, at = _string(body, 28)
        (length,) = struct.unpack_from('<Q', body, at)
        inner = memoryview(decompress(bytes(body[at + 8:at + 8 + length]), compression, uncompressed_size, crc))
        pos = 0
        while pos + 9 <= len(inner):
            iop, isize = struct.unpack_from('<BQ', inner, pos)
            yield iop, inner[pos + 9:pos + 9 + isize]
            pos += 9 + isize


def _read_damaged_mcap(file: Path) -> list[RecoveredTopic]:
    schemas: dict[int, tuple[str, str]] = {}
    channels: dict[int, RecoveredTopic] = {}
    with open(file, 'rb') as f:
        for op, b in _mcap_records(f):
            if op == 0x03:
                (sid,) = struct.unpack_from('<H', b, 0)
                name, at = _string(b, 2)
                _encoding, at = _string(b, at)
                (n,) = struct.unpack_from('<I', b, at)
                schemas[sid] = (name, bytes(b[at + 4:at + 4 + n]).decode())
            elif op == 0x04:
                cid, sid = struct.unpack_from('<HH', b, 0)
                topic, at = _string(b, 4)
                _encoding, at = _string(b, at)
                (n,) = struct.unpack_from('<I', b, at)
                meta, end, qos = at + 4, at + 4 + n, []
                while meta < end:
                    key, meta = _string(b, meta)
                    value, meta = _string(b, meta)
                    if key == 'offered_qos_profiles':
                        qos = parse_qos(value)
                msgtype, msgdef = schemas[sid]
                channels[cid] = RecoveredTopic(topic, msgtype, msgdef, qos)
            elif op == 0x05:
                cid, _seq, log_time, _pub = struct.unpack_from('<HIQQ', b, 0)
                channels[cid].messages.append((log_time, bytes(b[22:])))
    return list(channels.values())


def _read_damaged_sqlite3(file: Path) -> list[RecoveredTopic]:
    con = sqlite3.connect(f'file:{file}?mode=ro', uri=True)
    try:
        defs = {t: d for t, d in con.execute('SELECT topic_type, encoded_message_definition FROM message_definitions')}
        out = {}
        for tid, name, msgtype, qos in con.execute('SELECT id, name, type, offered_qos_profiles FROM topics'):
            out[tid] = RecoveredTopic(name, msgtype, defs[msgtype], parse_qos(qos) if qos else [])
        for tid, ts, data in con.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id'):
            out[tid].messages.append((ts, bytes(data)))
    except sqlite3.DatabaseError as e:
        raise BagError(f'{file}: {e}') from e
    finally:
        con.close()
    return list(out.values())


def _rihs01(msgtype: str, msgdef: str) -> str:
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(msgdef, msgtype))
    return store.hash_rihs01(msgtype)


def recover_bag(path: str | Path) -> RecoverResult:
    """Make a bag whose writer was killed (no ``metadata.yaml``; an mcap cut short, or an sqlite3 database
    with uncommitted rows) into a finalised bag at the same path, with every message the writer had flushed.
    The damaged original is moved to ``<path>.damaged`` and left untouched."""
    path = Path(path)
    if not path.is_dir():
        raise BagError(f'{path} is not a bag directory')
    if (path / 'metadata.yaml').exists():
        raise BagError(f'{path} has a metadata.yaml: it was finalised, there is nothing to recover')
    files = sorted(path.glob('*.mcap')) + sorted(path.glob('*.db3'))
    if len(files) != 1:
        raise BagError(f'{path}: expected one .mcap or .db3 file, found {[f.name for f in files] or "none"}')
    storage = 'mcap' if files[0].suffix == '.mcap' else 'sqlite3'
    topics = _read_damaged_mcap(files[0]) if storage == 'mcap' else _read_damaged_sqlite3(files[0])
    damaged = path.with_name(path.name + '.damaged')
    if damaged.exists():
        raise BagError(f'{damaged} exists: move it away first')
    path.rename(damaged)
    writer = BagWriter(path, storage, flush_interval=float('inf'))
    stamps = []
    for t in topics:
        writer.add_topic(t.topic, t.msgtype, t.qos, msgdef=t.msgdef, rihs01=_rihs01(t.msgtype, t.msgdef))
    merged = sorted(((ts, i, t.topic, data) for t in topics for i, (ts, data) in enumerate(t.messages)),
                    key=lambda m: (m[0], m[1]))
    for ts, _i, topic, data in merged:
        writer.write(topic, data, ts)
        stamps.append(ts)
    writer.close()
    return RecoverResult(path, damaged, storage, {t.topic: len(t.messages) for t in topics},
                         min(stamps, default=0), max(stamps, default=0))
