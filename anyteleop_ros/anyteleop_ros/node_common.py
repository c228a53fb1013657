"""Shared rclpy helpers for every AnyTeleop node: QoS, diagnostics, conversions, main().

The conventions here are the ones ``docs/interfaces.md`` documents; change them
there and here together.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import time
import traceback
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose
from rclpy.executors import ExternalShutdownException
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

from anyteleop_core.parameters import Param, ParameterTable, value_type
from anyteleop_core.stats import RateMeter, RejectionCounter, RollingStats

# ----------------------------------------------------------------------------- QoS
#: Hand detections, operator hands, targets, commands, joint states: reliable,
#: a short queue (a late sample is better than none, a long queue adds latency).
QOS_STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Latest-value state a late subscriber must see (task state, calibration).
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Previews for humans (annotated JPEGs): losing one is fine.
QOS_PREVIEW = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
#: Camera images and their camera_info (docs/interfaces.md "Image transport"):
#: reliable (no frame lost on the way) with a 2-deep queue, so a consumer that
#: falls behind gets the newest frames instead of an ever older backlog.
QOS_IMAGE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: Diagnostics (``/diagnostics``), as diagnostic_updater publishes them.
QOS_DIAGNOSTICS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)


# ----------------------------------------------------------------------------- conversions

def stamp_to_sec(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_to_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_time(ns: int) -> Time:
    """Nanoseconds (since the epoch, or on the sim clock) -> ``builtin_interfaces/Time``."""
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def ns_to_duration(ns: int) -> Duration:
    """Nanoseconds -> ``builtin_interfaces/Duration`` (negative is clamped to 0)."""
    sec, nanosec = divmod(max(int(ns), 0), 1_000_000_000)
    return Duration(sec=sec, nanosec=nanosec)


def pose_to_matrix(pose: Pose) -> np.ndarray:
    """geometry_msgs/Pose -> 4x4 homogeneous matrix."""
    from anyteleop_core.transforms import quat_to_matrix
    T = np.eye(4)
    q = pose.orientation
    T[:3, :3] = quat_to_matrix(np.array([q.x, q.y, q.z, q.w]))
    T[:3, 3] = (pose.position.x, pose.position.y, pose.position.z)
    return T


def matrix_to_pose(T: np.ndarray, pose: Pose | None = None) -> Pose:
    """4x4 homogeneous matrix -> geometry_msgs/Pose (quaternion normalised, w >= 0)."""
    from anyteleop_core.transforms import matrix_to_quat
    pose = pose or Pose()
    x, y, z, w = matrix_to_quat(np.asarray(T)[:3, :3])
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = \
        float(x), float(y), float(z), float(w)
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in np.asarray(T)[:3, 3])
    return pose


class AnyteleopNode(Node):
    """``rclpy.node.Node`` with the project's parameter pattern; every AnyTeleop node derives from it.

    A node declares all its parameters at once, from its
    :class:`~anyteleop_core.parameters.ParameterTable`, with :meth:`declare_table`,
    which returns their values. Each gets a ``ParameterDescriptor`` (description,
    ``FloatingPointRange`` / ``IntegerRange`` when the table gives a range, the
    choices as ``additional_constraints``, ``read_only``). The values given to the
    node (params files, ``-p name:=value``) are checked by the table first
    (``anyteleop_core.parameters``): a float parameter takes an integer
    (``duration:=20`` on a command line or ``rate_hz: 30`` in a params file are
    INTEGERs to ROS) and stores it as DOUBLE; a wrong type, a value out of range
    and a name the table does not declare (a typo) are a ValueError naming the
    node and the parameter, which :func:`run_node` turns into one line and exit
    code 2.

    :meth:`declare_parameter` on its own keeps rclpy's behaviour, except that a
    parameter whose default is a float (or a non-empty list of floats) also takes
    integers, stored as DOUBLE (DOUBLE_ARRAY), and a non-number there is a
    ValueError naming the parameter. A node with a table declares nothing else.
    """

    _table: ParameterTable | None = None

    def __init__(self, node_name: str, **kwargs) -> None:
        if _composed_args is not None:      # built by a container: its own command line, not the process's
            kwargs.setdefault('cli_args', list(_composed_args))
            kwargs.setdefault('use_global_arguments', False)
        super().__init__(node_name, **kwargs)

    def declare_table(self, table: ParameterTable) -> dict:
        """Declare every parameter of ``table``; their values (checked, converted) by name."""
        where = self.get_fully_qualified_name()
        given = {name: p.value for name, p in self._parameter_overrides.items()}
        err = table.unknown(given, where, also_known=self._parameters)
        if err is not None:
            raise err
        values = table.read({k: v for k, v in given.items() if k in table}, where)
        for p in table:
            if p.name in given:    # the checked value, with the declared type, replaces the raw override
                self._parameter_overrides[p.name] = Parameter(p.name, _ROS_TYPES[p.type], values[p.name])
        self._table = table
        for p in table:
            d = ParameterDescriptor(description=p.description, read_only=p.read_only,
                                    additional_constraints=p.constraint())
            if p.type == 'double' and (p.minimum is not None or p.maximum is not None or p.positive):
                d.floating_point_range = [FloatingPointRange(
                    from_value=float(p.minimum if p.minimum is not None else 0.0 if p.positive else -math.inf),
                    to_value=float(p.maximum if p.maximum is not None else math.inf), step=0.0)]
            elif p.type == 'integer' and (p.minimum is not None or p.maximum is not None or p.positive):
                d.integer_range = [IntegerRange(
                    from_value=int(p.minimum if p.minimum is not None else 1 if p.positive else -2 ** 63),
                    to_value=int(p.maximum if p.maximum is not None else 2 ** 63 - 1), step=0)]
            Node.declare_parameter(self, p.name, p.default, d)
        return values

    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False):
        if self._table is not None:
            raise RuntimeError(f'{self.get_name()}: parameter {name!r} is not in the node\'s parameter table '
                               '(declare every parameter there)')
        is_float = isinstance(value, float)
        is_float_list = (isinstance(value, (list, tuple)) and len(value) > 0
                         and all(isinstance(v, float) for v in value))
        given = self._parameter_overrides.get(name)
        if (is_float or is_float_list) and given is not None and not ignore_override \
                and not (descriptor is not None and descriptor.dynamic_typing):
            one = ParameterTable(self.get_fully_qualified_name(), [Param(name, value, '')])
            v = one.read({name: given.value})[name]
            self._parameter_overrides[name] = Parameter(name, _ROS_TYPES[value_type(value)], v)
        return super().declare_parameter(name, value, descriptor, ignore_override)


_ROS_TYPES = {'bool': Parameter.Type.BOOL, 'integer': Parameter.Type.INTEGER, 'double': Parameter.Type.DOUBLE,
              'string': Parameter.Type.STRING, 'double_array': Parameter.Type.DOUBLE_ARRAY,
              'string_array': Parameter.Type.STRING_ARRAY}


def all_finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


# ----------------------------------------------------------------------------- diagnostics

class DiagnosticsReporter:
    """Per-node timing and health on ``/diagnostics`` (DiagnosticArray, 1 Hz by default).

    Keys (documented in docs/interfaces.md): ``rate_hz``, ``proc_ms_mean``,
    ``proc_ms_std``, ``proc_ms_median``, ``proc_ms_p99``, ``input_age_ms_median``,
    ``input_age_ms_p99``, ``rejected_total``, ``rejected.<reason>``, plus any
    ``extra`` values the node sets with :meth:`set`.
    """

    def __init__(self, node: Node, module: str, period_s: float = 1.0,
                 topic: str = '/diagnostics') -> None:
        self.node = node
        self.module = module
        self.proc = RollingStats()
        self.input_age = RollingStats()
        self.rate = RateMeter()
        self.rejections = RejectionCounter()
        self.extra: dict[str, str] = {}
        self._level = DiagnosticStatus.OK
        self._message = 'ok'
        self._pub = node.create_publisher(DiagnosticArray, topic, QOS_DIAGNOSTICS)
        self._timer = node.create_timer(period_s, self.publish)
        self._throttle: dict[str, float] = {}

    # ---- recording
    def tick(self, proc_ms: float | None = None, input_stamp=None) -> None:
        """One unit of work done (one frame, one cycle): its time and its input's age."""
        self.rate.tick()
        if proc_ms is not None:
            self.proc.add(proc_ms)
        if input_stamp is not None:
            now = self.node.get_clock().now().nanoseconds
            self.input_age.add((now - stamp_to_ns(input_stamp)) * 1e-6)

    def reject(self, reason: str, detail: str = '', throttle_s: float = 2.0) -> None:
        """Count a rejected input and log it (throttled per reason)."""
        self.rejections.reject(reason)
        now = time.monotonic()
        if now - self._throttle.get(reason, -1e9) >= throttle_s:
            self._throttle[reason] = now
            self.node.get_logger().warning(
                f'rejected input ({reason}): {detail} [{self.rejections[reason]} so far]')

    def set(self, key: str, value) -> None:
        self.extra[key] = value if isinstance(value, str) else repr(value) \
            if not isinstance(value, float) else f'{value:.6g}'

    def set_level(self, level, message: str) -> None:
        """``level``: DiagnosticStatus.OK/WARN/ERROR/STALE (bytes in rclpy) or 0-3."""
        self._level, self._message = level, message

    # ---- publishing
    def status(self) -> DiagnosticStatus:
        st = DiagnosticStatus()
        st.level = self._level if isinstance(self._level, bytes) else bytes([int(self._level)])
        st.name = self.node.get_fully_qualified_name()
        st.hardware_id = self.module
        st.message = self._message
        values = {'rate_hz': f'{self.rate.rate():.3f}', 'count': str(self.rate.count)}
        p = self.proc.summary()
        if p['n']:
            values.update({'proc_ms_mean': f"{p['mean']:.4f}", 'proc_ms_std': f"{p['std']:.4f}",
                           'proc_ms_median': f"{p['median']:.4f}", 'proc_ms_p99': f"{p['p99']:.4f}"})
        a = self.input_age.summary()
        if a['n']:
            values.update({'input_age_ms_median': f"{a['median']:.3f}",
                           'input_age_ms_p99': f"{a['p99']:.3f}"})
        values['rejected_total'] = str(self.rejections.total)
        for reason, n in sorted(self.rejections.by_reason.items()):
            values[f'rejected.{reason}'] = str(n)
        values.update(self.extra)
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        return st

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [self.status()]
        self._pub.publish(msg)


def parse_diagnostic_values(status: DiagnosticStatus) -> dict[str, float | str]:
    """KeyValue list -> dict, numbers converted to float."""
    out: dict[str, float | str] = {}
    for kv in status.values:
        try:
            out[kv.key] = float(kv.value)
        except ValueError:
            out[kv.key] = kv.value
    return out


class Timer:
    """``with Timer() as t: ...`` then ``t.ms``."""

    def __enter__(self) -> 'Timer':
        self._t0 = time.perf_counter()
        self.ms = math.nan
        return self

    def __exit__(self, *exc) -> None:
        self.ms = (time.perf_counter() - self._t0) * 1e3


# ----------------------------------------------------------------------------- main()

def make_executor():
    """The EventsExecutor: lower dispatch latency and less CPU per message than the
    SingleThreadedExecutor (docs/detection.md, docs/motion.md). For ``run_node(executor_factory=...)``.

    ``ANYTELEOP_EXECUTOR=single`` selects the SingleThreadedExecutor instead.
    """
    if os.environ.get('ANYTELEOP_EXECUTOR', 'events') == 'single':
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


class _StopSignals:
    """SIGINT / SIGTERM while a node spins: finish the callback that runs, then stop.

    rclpy's own handlers shut the context down at once (callbacks still running
    then fail to publish: "publisher's context is invalid") and Python's SIGINT
    handler raises KeyboardInterrupt wherever the main thread is (inside a callback,
    which the EventsExecutor reports as a FATAL exception). These handlers only ask
    the spin loop to stop; ``run_node`` then stops the node's threads
    (``on_shutdown``), destroys the node and shuts rclpy down, in that order. Before
    spinning (a long constructor) a signal interrupts as usual.
    """

    def __init__(self) -> None:
        self.requested = False
        self.spinning = False
        self.installed = False
        try:
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, self._handle)
            self.installed = True
        except ValueError:          # not the main thread: rclpy's default handling
            pass

    def _handle(self, signum, frame) -> None:
        if not self.spinning:
            raise KeyboardInterrupt
        self.requested = True


@dataclass
class ComposedNode:
    """One node of a container process: what its main passed to :func:`run_node`, and its own
    command line (``--ros-args`` remappings, params files) in place of the process's."""
    factory: Callable[[], Node]
    args: list[str]
    executor_factory: Callable | None = None


#: set by :func:`collect_composed` while a container calls the nodes' mains: run_node then records
#: the node instead of running it
_collecting: list[ComposedNode] | None = None
#: the command line of the node being built in a container (read by AnyteleopNode.__init__)
_composed_args: list[str] | None = None


def collect_composed(main: Callable[..., object], args: Sequence[str]) -> ComposedNode:
    """What ``main(args)`` would run, without running it: the node main's environment set-up runs (e.g. its
    Fast DDS profile), its :func:`run_node` call is recorded and returned."""
    global _collecting
    _collecting = []
    try:
        main(list(args))
        if len(_collecting) != 1:
            raise RuntimeError(f'{getattr(main, "__module__", main)}: its main does not run one node with '
                               'run_node, so it cannot be composed')
        return _collecting[0]
    finally:
        _collecting = None


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None,
             executor_factory: Callable | None = None) -> int:
    """The standard node main: init, build, spin, clean shutdown on Ctrl-C/SIGTERM.

    A constructor error (bad parameter, missing file) is printed as one clear
    line and the process exits with code 2, without a traceback flood.
    ``executor_factory``: e.g. :func:`make_executor`; default rclpy's SingleThreadedExecutor.
    Inside :func:`collect_composed` the node is recorded, not run.
    """
    argv = list(args) if args is not None else list(sys.argv)
    if _collecting is not None:
        _collecting.append(ComposedNode(factory, argv, executor_factory))
        return 0
    return run_nodes([ComposedNode(factory, argv, executor_factory)], composed=False)


def run_nodes(nodes: Sequence[ComposedNode], composed: bool = True) -> int:
    """Init, build every node, spin them on one executor, clean shutdown (:func:`run_node` for one).

    ``composed``: each node is built with its own ``args`` (a container process: rclpy is initialised
    without arguments); else the one node's args are the process's. The executor is the first node's
    choice (the EventsExecutor when any node asks for it). A constructor error is one ``[FATAL]`` line and
    exit code 2 (the nodes built before it are destroyed); a node's exception while spinning stops them all
    with exit code 1; Ctrl-C / SIGTERM stops them all cleanly, each node's ``on_shutdown`` in order.
    """
    global _composed_args
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions
    stop = _StopSignals()
    rclpy.init(args=[sys.argv[0]] if composed else nodes[0].args,
               signal_handler_options=SignalHandlerOptions.NO if stop.installed else SignalHandlerOptions.ALL)
    built: list[Node] = []
    executor = None
    code = 0
    try:
        try:
            for entry in nodes:
                _composed_args = _ros_part(entry.args) if composed else None
                try:
                    built.append(entry.factory())
                finally:
                    _composed_args = None
        except (ValueError, FileNotFoundError, KeyError, RuntimeError) as e:
            print(f'[FATAL] {type(e).__name__}: {e}', file=sys.stderr, flush=True)
            code = 2
            return code
        choice = next((n.executor_factory for n in nodes if n.executor_factory is make_executor),
                      nodes[0].executor_factory)
        executor = choice() if choice is not None else SingleThreadedExecutor()
        for node in built:
            executor.add_node(node)
        stop.spinning = True
        # short waits: a Python signal handler runs only when the wait returns to the interpreter;
        # and the EventsExecutor's own spin() would not return when the context is shut down
        while built[0].context.ok() and not stop.requested:
            executor.spin_once(timeout_sec=0.2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001 - report, then exit non-zero
        traceback.print_exc()
        code = 1
    finally:
        stop.spinning = False
        for node in built:
            shutdown = getattr(node, 'on_shutdown', None)
            if callable(shutdown):
                try:
                    shutdown()
                except Exception:  # noqa: BLE001
                    traceback.print_exc()
                    code = code or 1
        if executor is not None:
            try:
                executor.shutdown()
            except Exception:  # noqa: BLE001 - already shutting down
                pass
        for node in built:
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
    return code


def _ros_part(argv: Sequence[str]) -> list[str]:
    """The ``--ros-args ...`` part of a node's command line (what rclpy reads as a node's cli_args)."""
    argv = list(argv)
    return argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
