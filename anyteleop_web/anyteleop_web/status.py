"""What the status page shows: modules from /diagnostics, operators, robots, previews (pure, no rclpy).

The node feeds plain values in (it converts the messages); the web server
reads JSON-able snapshots out. Every store is thread-safe (the ROS thread
writes, the web thread reads).

* :class:`ModuleBoard` -- one row per node that publishes ``/diagnostics``
  (keys of docs/interfaces.md: ``rate_hz``, ``proc_ms_*``, ``input_age_ms_*``,
  ``rejected_total``), stale after ``stale_s`` without a report, with a short
  latency history per node for the page's plot.
* :class:`OperatorBoard` -- tracking state, calibration progress and
  confidence per operator (from ``OperatorHand``), and its cameras.
* :class:`PreviewStore` -- the latest JPEG per (operator, camera) with a
  sequence number, for the MJPEG streams.
* :class:`RobotBoard` -- per robot: joint-state rate, age, staleness, rejections.
"""
from __future__ import annotations

import collections
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from anyteleop_core.interfaces import CALIBRATION_NAMES as CALIBRATION_STATES
from anyteleop_core.interfaces import STATE_NAMES as TRACKING_STATES
from anyteleop_core.stats import RateMeter

LEVELS = {0: 'ok', 1: 'warn', 2: 'error', 3: 'stale'}
#: diagnostics keys shown per module, in table order
MODULE_KEYS = ('rate_hz', 'proc_ms_median', 'proc_ms_p99', 'input_age_ms_median', 'input_age_ms_p99',
               'rejected_total', 'count')
#: the value plotted as "latency": the input age when a module reports one, else its processing time
LATENCY_KEYS = ('input_age_ms_median', 'proc_ms_median')


def _finite(v: Any) -> Any:
    """NaN/inf -> None (JSON has no NaN)."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def parse_value(text: str) -> float | str:
    try:
        v = float(text)
    except (TypeError, ValueError):
        return text
    return v if math.isfinite(v) else text


def operator_of(node_name: str, operators: set[str] | list[str]) -> str | None:
    """The operator whose namespace holds a node (``/operator0/cam0_detector`` -> ``operator0``)."""
    parts = [p for p in node_name.split('/') if p]
    if len(parts) >= 2 and parts[0] in operators:
        return parts[0]
    return None


@dataclass
class ModuleRow:
    name: str
    module: str
    level: int = 0
    message: str = ''
    values: dict[str, float | str] = field(default_factory=dict)
    last_seen: float = 0.0
    history: collections.deque = field(default_factory=lambda: collections.deque(maxlen=180))


class ModuleBoard:
    """Latest diagnostics per node, with a latency history."""

    def __init__(self, stale_s: float = 3.0, clock: Callable[[], float] = time.monotonic,
                 history_len: int = 180) -> None:
        self.stale_s = stale_s
        self._clock = clock
        self._rows: dict[str, ModuleRow] = {}
        self._lock = threading.Lock()
        self._history_len = history_len

    def update(self, name: str, module: str, level: int, message: str, values: dict[str, Any]) -> None:
        now = self._clock()
        vals = {k: parse_value(v) if isinstance(v, str) else v for k, v in values.items()}
        with self._lock:
            row = self._rows.get(name)
            if row is None:
                row = self._rows[name] = ModuleRow(name, module)
                row.history = collections.deque(maxlen=self._history_len)
            row.module, row.level, row.message, row.values, row.last_seen = module, int(level), message, vals, now
            for k in LATENCY_KEYS:
                v = vals.get(k)
                if isinstance(v, float):
                    row.history.append((now, v))
                    break

    def names(self) -> list[str]:
        with self._lock:
            return sorted(self._rows)

    def snapshot(self, t0: float | None = None) -> list[dict]:
        """Rows as dicts; ``history`` times relative to ``t0`` (default: now), seconds."""
        now = self._clock()
        ref = now if t0 is None else t0
        out = []
        with self._lock:
            for name in sorted(self._rows):
                r = self._rows[name]
                age = now - r.last_seen
                stale = age > self.stale_s
                out.append({
                    'name': r.name, 'module': r.module, 'message': r.message,
                    'level': 'stale' if stale else LEVELS.get(r.level, str(r.level)),
                    'age_s': round(age, 2), 'stale': stale,
                    'values': {k: _finite(r.values[k]) for k in MODULE_KEYS if k in r.values},
                    'extra': {k: _finite(v) for k, v in r.values.items()
                              if k not in MODULE_KEYS and not k.startswith('rejected.')},
                    'rejected': {k[len('rejected.'):]: v for k, v in r.values.items() if k.startswith('rejected.')},
                    'latency_key': next((k for k in LATENCY_KEYS if isinstance(r.values.get(k), float)), None),
                    'history': [[round(t - ref, 2), round(v, 3)] for t, v in r.history],
                })
        return out


@dataclass
class OperatorState:
    operator: str
    tracking: str = 'no_data'
    handedness: str = ''
    camera_id: str = ''
    confidence: float = 0.0
    calibration: str = 'no_data'
    calibration_progress: float = 0.0
    calibration_residual_deg: float = 0.0
    last_seen: float | None = None
    rate: RateMeter = field(default_factory=RateMeter)
    cameras: set[str] = field(default_factory=set)


class OperatorBoard:
    """Per operator: tracking state, calibration progress, confidence, cameras."""

    def __init__(self, stale_s: float = 1.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.stale_s = stale_s
        self._clock = clock
        self._ops: dict[str, OperatorState] = {}
        self._lock = threading.Lock()

    def ensure(self, operator: str) -> None:
        with self._lock:
            self._ops.setdefault(operator, OperatorState(operator))

    def add_camera(self, operator: str, camera: str) -> None:
        with self._lock:
            self._ops.setdefault(operator, OperatorState(operator)).cameras.add(camera)

    def update_hand(self, operator: str, state: int, handedness: str, camera_id: str, confidence: float,
                    calibration_state: int, calibration_progress: float, calibration_residual_deg: float) -> None:
        now = self._clock()
        with self._lock:
            op = self._ops.setdefault(operator, OperatorState(operator))
            op.tracking = TRACKING_STATES.get(int(state), f'unknown({state})')
            op.handedness = handedness
            op.camera_id = camera_id
            op.confidence = float(confidence) if math.isfinite(confidence) else 0.0
            op.calibration = CALIBRATION_STATES.get(int(calibration_state), f'unknown({calibration_state})')
            p = float(calibration_progress)
            op.calibration_progress = min(max(p, 0.0), 1.0) if math.isfinite(p) else 0.0
            r = float(calibration_residual_deg)
            op.calibration_residual_deg = r if math.isfinite(r) else 0.0
            op.last_seen = now
            op.rate.tick()

    def operators(self) -> list[str]:
        with self._lock:
            return sorted(self._ops)

    def snapshot(self) -> list[dict]:
        now = self._clock()
        out = []
        with self._lock:
            for name in sorted(self._ops):
                op = self._ops[name]
                age = None if op.last_seen is None else now - op.last_seen
                stale = age is None or age > self.stale_s
                out.append({
                    'operator': name,
                    'tracking': 'no_data' if op.last_seen is None else ('stale' if stale else op.tracking),
                    'handedness': op.handedness, 'camera_id': op.camera_id,
                    'confidence': round(op.confidence, 3),
                    'calibration': op.calibration,
                    'calibration_progress': round(op.calibration_progress, 3),
                    'calibration_residual_deg': round(op.calibration_residual_deg, 3),
                    'hand_rate_hz': round(op.rate.rate(), 2),
                    'age_s': None if age is None else round(age, 2),
                    'cameras': sorted(op.cameras),
                })
        return out


class PreviewStore:
    """Latest JPEG per key (``operator/camera``), with a sequence number and listeners."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Lock()
        self._frames: dict[str, tuple[int, bytes, float]] = {}
        self._rates: dict[str, RateMeter] = {}
        self._listeners: list[Callable[[str], None]] = []

    def add_listener(self, fn: Callable[[str], None]) -> None:
        with self._lock:
            self._listeners.append(fn)

    def put(self, key: str, jpeg: bytes) -> int:
        if not jpeg.startswith(b'\xff\xd8'):
            raise ValueError('not a JPEG (no SOI marker)')
        with self._lock:
            seq = self._frames.get(key, (0, b'', 0.0))[0] + 1
            self._frames[key] = (seq, bytes(jpeg), self._clock())
            self._rates.setdefault(key, RateMeter()).tick()
            listeners = list(self._listeners)
        for fn in listeners:
            fn(key)
        return seq

    def get(self, key: str) -> tuple[int, bytes] | None:
        with self._lock:
            f = self._frames.get(key)
            return None if f is None else (f[0], f[1])

    def keys(self) -> list[str]:
        with self._lock:
            return sorted(self._frames)

    def snapshot(self) -> dict[str, dict]:
        now = self._clock()
        with self._lock:
            return {k: {'seq': s, 'bytes': len(b), 'age_s': round(now - t, 2),
                        'rate_hz': round(self._rates[k].rate(), 2)}
                    for k, (s, b, t) in sorted(self._frames.items())}


@dataclass
class RobotState:
    robot: str
    config: str
    rate: RateMeter = field(default_factory=RateMeter)
    last_seen: float | None = None
    unknown_joints: set[str] = field(default_factory=set)
    rejected: collections.Counter = field(default_factory=collections.Counter)
    stale_reported: bool = True          # stale until the first joint state (the scene starts so too)


class RobotBoard:
    """Per robot: joint-state rate and age, staleness, rejected inputs."""

    def __init__(self, stale_s: float = 2.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.stale_s = stale_s
        self._clock = clock
        self._robots: dict[str, RobotState] = {}
        self._lock = threading.Lock()

    def add(self, robot: str, config: str) -> None:
        with self._lock:
            self._robots[robot] = RobotState(robot, config)

    def joint_state(self, robot: str) -> None:
        with self._lock:
            r = self._robots[robot]
            r.rate.tick()
            r.last_seen = self._clock()

    def reject(self, robot: str, reason: str, joints: list[str] | None = None) -> None:
        with self._lock:
            r = self._robots[robot]
            r.rejected[reason] += 1
            if joints:
                r.unknown_joints.update(joints[:50])

    def transitions(self) -> list[tuple[str, bool, bool]]:
        """Robots whose staleness changed since the last call: (robot, now_stale, ever_seen)."""
        now = self._clock()
        out = []
        with self._lock:
            for r in self._robots.values():
                stale = r.last_seen is None or now - r.last_seen > self.stale_s
                if stale != r.stale_reported:
                    r.stale_reported = stale
                    out.append((r.robot, stale, r.last_seen is not None))
        return out

    def snapshot(self) -> list[dict]:
        now = self._clock()
        out = []
        with self._lock:
            for name in sorted(self._robots):
                r = self._robots[name]
                age = None if r.last_seen is None else now - r.last_seen
                out.append({'robot': name, 'config': r.config, 'joint_states_hz': round(r.rate.rate(), 2),
                            'age_s': None if age is None else round(age, 2),
                            'stale': age is None or age > self.stale_s,
                            'unknown_joints': sorted(r.unknown_joints), 'rejected': dict(r.rejected)})
        return out
