"""Recorder node: writes chosen topics to a rosbag2 (mcap or sqlite3) with their exact wire bytes.

Parameters: :data:`PARAMETERS`.

Subscriptions are raw (``raw=True``), so the bag stores the bytes DDS
delivered, as ``ros2 bag record`` does. The subscription QoS follows the
publishers (reliable only if every publisher is reliable, transient local only
if every publisher is), and the publishers' QoS goes into the metadata.

Crash safety: every ``flush_interval`` the bag is flushed (mcap: the pending
chunk is closed and written; sqlite3: a commit), so a SIGKILL loses at most
the last ``flush_interval`` of messages, and ``anyteleop bag recover BAG``
makes the rest a finalised bag. When the process that started the recorder
dies (a launcher killed by SIGKILL), the recorder gets SIGTERM
(``PR_SET_PDEATHSIG``) and finalises its bag as on Ctrl-C.
"""
from __future__ import annotations

import datetime
import importlib
import re
import signal
import sys
import threading
import time

import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from anyteleop_core import process
from anyteleop_core.bag import FLUSH_INTERVAL_S, BagError, BagWriter, qos_to_rosbags
from anyteleop_core.parameters import Param, ParameterTable
from anyteleop_ros.node_common import AnyteleopNode, DiagnosticsReporter


def message_class(typename: str):
    """``pkg/msg/Name`` -> the rclpy message class."""
    pkg, kind, name = typename.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


PARAMETERS = ParameterTable('recorder', [
    Param('output', 'bags/anyteleop_{stamp}', 'bag directory (relative to the working directory), `{stamp}` '
          'replaced by the start date and time'),
    Param('storage', 'mcap', 'bag storage', choices=('mcap', 'sqlite3')),
    Param('topics', [''], 'topics to record (relative names resolve in the node\'s namespace); [""] = none'),
    Param('all_topics', False, 'record every topic seen (`exclude_regex` filters)'),
    Param('exclude_regex', '', 'with `all_topics`: topics matching it are not recorded'),
    Param('discovery_period', 0.5, 's between scans of the graph for the topics', positive=True),
    Param('drain_timeout', 1.0, 'on Ctrl-C / SIGTERM keep receiving until the topics are quiet for 0.1 s or this '
          'long (s), then finalise the bag', minimum=0.0),
    Param('flush_interval', FLUSH_INTERVAL_S, 'at most this long (s) between flushes of the bag to the file: '
          'what a SIGKILL of the recorder can lose', positive=True),
])


class RecorderNode(AnyteleopNode):
    def __init__(self) -> None:
        super().__init__('recorder')
        stamp = datetime.datetime.now().strftime('%Y%m%d_%H%M%S')
        p = self.declare_table(PARAMETERS)
        self.output = p['output'].replace('{stamp}', stamp)
        storage = p['storage']
        self.all_topics = p['all_topics']
        self.exclude = p['exclude_regex']
        topics = [t for t in p['topics'] if t]
        period = p['discovery_period']
        self.drain_timeout = p['drain_timeout']
        if not topics and not self.all_topics:
            raise ValueError('recorder: set parameter "topics" (a list of topic names) or all_topics:=true')
        self.wanted = {self.resolve_topic_name(t) for t in topics}
        self._exclude_re = re.compile(self.exclude) if self.exclude else None
        try:
            self.writer = BagWriter(self.output, storage, flush_interval=p['flush_interval'])
        except BagError as e:
            raise ValueError(str(e)) from e
        self.lock = threading.Lock()
        self.subs = {}
        self.last_rx = time.monotonic()
        self.diag = DiagnosticsReporter(self, 'recorder')
        self.diag.set('output', str(self.output))
        self.create_timer(period, self.discover)
        self.create_timer(p['flush_interval'], self.flush)
        self.discover()
        self.get_logger().info(f'recording {sorted(self.wanted) if not self.all_topics else "all topics"} '
                               f'to {self.output} ({storage})')

    def _want(self, topic: str) -> bool:
        if topic in self.wanted:
            return True
        if not self.all_topics or topic.startswith('/rosout') or topic == '/parameter_events':
            return False
        return not (self._exclude_re and self._exclude_re.search(topic))

    def discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or not self._want(topic):
                continue
            if len(types) != 1:
                self.diag.reject('ambiguous_type', f'{topic} has types {types}; not recorded')
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue
            reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
            latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
            qos = QoSProfile(depth=1000,
                             reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
            typename = types[0]
            try:
                cls = message_class(typename)
                with self.lock:
                    self.writer.add_topic(topic, typename, qos_to_rosbags(reliable, latched))
                ours = self.writer.type_hash(typename)
                wire = str(infos[0].topic_type_hash)
                if wire and 'RIHS01_' in wire and wire != ours:
                    self.get_logger().warning(f'{topic}: type hash in the bag {ours} differs from the '
                                              f'publisher\'s {wire}')
            except (BagError, ImportError, AttributeError, ValueError) as e:
                self.diag.reject('unknown_type', f'{topic} ({typename}): {e}')
                self.subs[topic] = None
                continue
            self.subs[topic] = self.create_subscription(
                cls, topic, lambda data, t=topic: self.on_message(t, data), qos, raw=True)
            self.get_logger().info(f'recording {topic} [{typename}]')

    def on_message(self, topic: str, data: bytes) -> None:
        now = self.get_clock().now().nanoseconds
        with self.lock:
            self.writer.write(topic, data, now)
        self.last_rx = time.monotonic()
        self.diag.tick()

    def flush(self) -> None:
        with self.lock:
            self.writer.flush()

    def finish(self) -> None:
        with self.lock:
            self.writer.close()
        counts = ', '.join(f'{s.topic}: {s.count}' for s in self.writer.stats.values()) or 'no messages'
        self.get_logger().info(f'bag {self.output} finalised ({counts})')


def main(args=None) -> int:
    # Own signal handling: on SIGINT/SIGTERM the node keeps receiving what is
    # already in flight (drain), then finalises the bag, then shuts down.
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    process.tie_to_parent(signal.SIGTERM)     # a parent's death finalises the bag instead of killing us
    try:
        node = RecorderNode()
    except (ValueError, RuntimeError) as e:
        print(f'[FATAL] recorder: {e}', file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 2
    # the EventsExecutor: rclpy's default executor rebuilds its wait set in Python for every message
    # (about half of this node's CPU at the demo graph's message rates; docs/launcher.md "CPU per node")
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + node.drain_timeout
        while time.monotonic() < end and time.monotonic() - node.last_rx < 0.1:
            executor.spin_once(timeout_sec=0.02)
    finally:
        node.finish()
        executor.remove_node(node)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
