"""Scripted operator motions: keyframed hand shape and wrist pose over time (pure numpy).

A motion is data (``motions.yaml`` next to this module, or a user file of the
same form): a list of segments, each moving from the previous segment's end
state to its own target with a minimum-jerk profile (smooth velocity and
acceleration, like human point-to-point movements), optionally holding at
the end. A segment's target:

* ``shape``: a hand preset name (``hand_model.PRESETS_DEG``) or
  ``{preset: name, joints: {joint_name: degrees, ...}}``;
* ``position``: wrist position in the world frame (metres); ``offset``
  instead adds to the previous position;
* ``orientation``: ``{pronation, flexion, deviation}`` in degrees relative to
  the *neutral* wrist orientation (palm facing the front camera along -y,
  fingers up +z): pronation about the hand's long axis (wrist rotation),
  flexion about its radio-ulnar axis (fingers tip towards the palm side),
  deviation about the palm normal;
* ``duration`` (s, the move), ``hold`` (s, still at the target, default 0),
  ``label`` (the ground truth's ``motion_segment``; default the segment name),
  ``stress`` (true for segments meant to make a single camera fail: a fast
  sweep, an edge-on view).

Motions are written for a right hand. A left hand performs the mirror image:
every wrist pose mirrored in the plane x = 0 (``mirror_pose``), same joint
angles.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from anyteleop_core.transforms import make_transform, matrix_to_quat, quat_to_matrix
from anyteleop_core.config import select_entry

from anyteleop_detection.synthetic import hand_model as hm

MOTIONS_FILE = Path(__file__).with_name('motions.yaml')
#: neutral wrist orientation in the world: palm normal (+x) towards -y, fingers (+z) up, y = z x x = +x world
R_NEUTRAL = np.column_stack([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
_MIRROR_X = np.diag([-1.0, 1.0, 1.0])


def hand_orientation(pronation: float = 0.0, flexion: float = 0.0, deviation: float = 0.0) -> np.ndarray:
    """World rotation of the wrist frame from angles in degrees relative to ``R_NEUTRAL``."""
    from anyteleop_detection.synthetic.hand_model import _rx, _ry, _rz
    return R_NEUTRAL @ _rz(np.radians(pronation)) @ _ry(np.radians(flexion)) @ _rx(np.radians(deviation))


def mirror_pose(T_world_wrist: np.ndarray) -> np.ndarray:
    """The wrist pose of the mirror-image hand (left <-> right) in the mirror plane x = 0.

    Axes x and z are mirrored, y = z x x flips so the frame stays right-handed
    (the left hand's y points to its little finger, as the wrist frame says).
    """
    T = np.eye(4)
    T[:3, :3] = _MIRROR_X @ T_world_wrist[:3, :3] @ np.diag([1.0, -1.0, 1.0])
    T[:3, 3] = _MIRROR_X @ T_world_wrist[:3, 3]
    return T


def min_jerk(tau: np.ndarray | float) -> np.ndarray | float:
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)


def _slerp(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    d = float(q0 @ q1)
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    th = np.arccos(d)
    return (np.sin((1 - s) * th) * q0 + np.sin(s * th) * q1) / np.sin(th)


@dataclass
class Keyframe:
    angles: np.ndarray        # (21,) rad
    position: np.ndarray      # (3,) world
    quat: np.ndarray          # [x, y, z, w] world


@dataclass
class Segment:
    name: str
    label: str
    start: float              # s, motion time
    duration: float
    hold: float
    target: Keyframe
    stress: bool = False

    @property
    def end(self) -> float:
        return self.start + self.duration + self.hold


@dataclass
class MotionSample:
    t: float
    segment: str
    stress: bool
    angles: np.ndarray
    T_world_wrist: np.ndarray   # right-hand pose as scripted (mirror for a left hand)


class Motion:
    """A timed sequence of segments; ``sample(t)`` gives the hand state at motion time t."""

    def __init__(self, name: str, initial: Keyframe, segments: list[Segment], loop_to_start: bool = False):
        if not segments:
            raise ValueError(f'motion {name!r} has no segments')
        self.name = name
        self.initial = initial
        self.segments = segments
        self.loop_to_start = loop_to_start

    @property
    def duration(self) -> float:
        return self.segments[-1].end

    def segment_names(self) -> list[str]:
        return [s.label for s in self.segments]

    def segment_at(self, t: float) -> tuple[int, Segment]:
        t = float(np.clip(t, 0.0, self.duration))
        for i, s in enumerate(self.segments):
            if t < s.end or i == len(self.segments) - 1:
                return i, s
        raise AssertionError('unreachable')

    def sample(self, t: float) -> MotionSample:
        """State at time t (clamped to [0, duration])."""
        t = float(np.clip(t, 0.0, self.duration))
        i, seg = self.segment_at(t)
        prev = self.initial if i == 0 else self.segments[i - 1].target
        s = float(min_jerk((t - seg.start) / seg.duration)) if seg.duration > 0 else 1.0
        angles = prev.angles + s * (seg.target.angles - prev.angles)
        pos = prev.position + s * (seg.target.position - prev.position)
        q = _slerp(prev.quat, seg.target.quat, s)
        return MotionSample(t, seg.label, seg.stress, angles, make_transform(quat_to_matrix(q), pos))

    def times(self, fps: float, start: float = 0.0, end: float | None = None) -> np.ndarray:
        end = self.duration if end is None else min(end, self.duration)
        return np.arange(start, end + 1e-9, 1.0 / fps)


# ---------------------------------------------------------------------- loading

def _err(src: str, key: str, msg: str) -> ValueError:
    return ValueError(f'{src}: {key}: {msg}')


def _shape(value, src: str, key: str, base: np.ndarray) -> np.ndarray:
    if isinstance(value, str):
        try:
            return hm.preset(value)
        except KeyError as e:
            raise _err(src, key, str(e.args[0])) from None
    if isinstance(value, dict):
        unknown = set(value) - {'preset', 'joints'}
        if unknown:
            raise _err(src, key, f'unknown keys {sorted(unknown)} (expected preset, joints)')
        q = base
        if 'preset' in value:
            q = _shape(value['preset'], src, f'{key}.preset', base)
        try:
            q = hm.angles_from_dict(value.get('joints', {}) or {}, q)
        except (KeyError, TypeError, ValueError) as e:
            raise _err(src, f'{key}.joints', str(e.args[0] if e.args else e)) from None
        return np.clip(q, hm.LOWER, hm.UPPER)
    raise _err(src, key, f'expected a preset name or a mapping, got {value!r}')


def _vec3(value, src: str, key: str) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise _err(src, key, f'expected [x, y, z] in metres, got {value!r}')
    return a


def _orientation(value, src: str, key: str) -> np.ndarray:
    if not isinstance(value, dict):
        raise _err(src, key, f'expected {{pronation, flexion, deviation}} in degrees, got {value!r}')
    unknown = set(value) - {'pronation', 'flexion', 'deviation'}
    if unknown:
        raise _err(src, key, f'unknown keys {sorted(unknown)}')
    try:
        return hand_orientation(float(value.get('pronation', 0)), float(value.get('flexion', 0)),
                                float(value.get('deviation', 0)))
    except (TypeError, ValueError):
        raise _err(src, key, f'angles must be numbers, got {value!r}') from None


_SEGMENT_KEYS = {'name', 'label', 'shape', 'position', 'offset', 'orientation', 'duration', 'hold', 'stress'}


def motion_from_dict(name: str, d: dict, src: str = '<dict>') -> Motion:
    key = f'motions.{name}'
    if not isinstance(d, dict):
        raise _err(src, key, 'expected a mapping with "start" and "segments"')
    start = d.get('start') or {}
    if not isinstance(start, dict):
        raise _err(src, f'{key}.start', 'expected a mapping')
    angles = _shape(start.get('shape', 'open'), src, f'{key}.start.shape', hm.preset('open'))
    pos = _vec3(start.get('position', (0.0, 0.0, 0.21)), src, f'{key}.start.position')
    R = _orientation(start.get('orientation', {}), src, f'{key}.start.orientation')
    current = Keyframe(angles, pos, matrix_to_quat(R))
    initial = current
    segs_data = d.get('segments')
    if not isinstance(segs_data, list) or not segs_data:
        raise _err(src, f'{key}.segments', 'expected a non-empty list')
    segments = []
    t = 0.0
    for i, sd in enumerate(segs_data):
        sk = f'{key}.segments[{i}]'
        if not isinstance(sd, dict):
            raise _err(src, sk, 'expected a mapping')
        unknown = set(sd) - _SEGMENT_KEYS
        if unknown:
            raise _err(src, sk, f'unknown keys {sorted(unknown)}; allowed: {sorted(_SEGMENT_KEYS)}')
        if 'name' not in sd:
            raise _err(src, sk, 'needs a name')
        try:
            duration = float(sd.get('duration', 1.0))
            hold = float(sd.get('hold', 0.0))
        except (TypeError, ValueError):
            raise _err(src, sk, 'duration and hold must be numbers') from None
        if duration < 0 or hold < 0 or duration + hold <= 0:
            raise _err(src, sk, f'duration {duration} and hold {hold} must be >= 0 with a positive sum')
        angles = _shape(sd['shape'], src, f'{sk}.shape', current.angles) if 'shape' in sd else current.angles
        if 'position' in sd and 'offset' in sd:
            raise _err(src, sk, 'give either position or offset')
        pos = current.position
        if 'position' in sd:
            pos = _vec3(sd['position'], src, f'{sk}.position')
        elif 'offset' in sd:
            pos = current.position + _vec3(sd['offset'], src, f'{sk}.offset')
        quat = matrix_to_quat(_orientation(sd['orientation'], src, f'{sk}.orientation')) \
            if 'orientation' in sd else current.quat
        target = Keyframe(angles, pos, quat)
        segments.append(Segment(str(sd['name']), str(sd.get('label', sd['name'])), t, duration, hold, target,
                                bool(sd.get('stress', False))))
        t += duration + hold
        current = target
    return Motion(name, initial, segments)


def load_motions(path: str | Path | None = None) -> dict[str, Motion]:
    path = Path(path) if path else MOTIONS_FILE
    if not path.exists():
        raise FileNotFoundError(f'motion file {path} does not exist')
    with open(path) as fh:
        data = yaml.safe_load(fh) or {}
    motions = data.get('motions')
    if not isinstance(motions, dict) or not motions:
        raise ValueError(f'{path}: motions: expected a mapping of motion names')
    return {name: motion_from_dict(name, d, str(path)) for name, d in motions.items()}


def motion(name_or_path: str = 'teleop_demo') -> Motion:
    """A motion by name (``motions.yaml``) or from a YAML file (``file.yaml`` or ``file.yaml:name``)."""
    return select_entry(name_or_path, load_motions, 'motion')
