"""rosbag2 writing and reading with the ``rosbags`` library (pure Python, no rclpy).

The recorder node hands this module the exact CDR wire bytes of each message
(a raw subscription, as ``ros2 bag record`` stores them): nothing is
re-serialised, so the bag holds what travelled over DDS.

Message definitions: standard types come from rosbags' Jazzy typestore; any
other type (``anyteleop_msgs/msg/*``, or anything the Jazzy store lacks) is
loaded from the ``.msg`` files installed in the ament prefixes, so the full
definitions go into the bag (mcap schemas / sqlite3 ``message_definitions``)
and any tool can decode them.
"""
from __future__ import annotations

import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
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

    def __init__(self, path: str | Path, storage: str = 'mcap') -> None:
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

    def add_topic(self, topic: str, msgtype: str, qos: Qos | None = None) -> None:
        """Add a topic; ``msgtype`` like ``sensor_msgs/msg/JointState``."""
        if topic in self._connections:
            return
        ensure_type(self.typestore, msgtype)
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore,
            offered_qos_profiles=[qos] if qos is not None else [])
        self.stats[topic] = TopicStats(topic, msgtype)

    def type_hash(self, msgtype: str) -> str:
        ensure_type(self.typestore, msgtype)
        return self.typestore.hash_rihs01(msgtype)

    def write(self, topic: str, data: bytes, timestamp_ns: int) -> None:
        if self.closed:
            return
        self._writer.write(self._connections[topic], int(timestamp_ns), data)
        self.stats[topic].count += 1

    def close(self) -> None:
        """Finalise the bag (metadata.yaml written); idempotent."""
        if not self.closed:
            self.closed = True
            self._writer.close()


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
