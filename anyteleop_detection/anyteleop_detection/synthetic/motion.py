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

Files are read with :class:`anyteleop_core.config.Reader`: an unknown key is an
error, and every error names the file and the key.

Motions are written for a right hand. A left hand performs the mirror image:
every wrist pose mirrored in the plane x = 0 (``mirror_pose``), same joint
angles.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from anyteleop_core.config import REQUIRED, ConfigError, Reader, read_config, select_entry
from anyteleop_core.transforms import make_transform, matrix_to_quat, quat_to_matrix

from anyteleop_detection.synthetic import hand_model as hm

MOTIONS_FILE = Path(__file__).with_name('motions.yaml')
#: neutral wrist orientation in the world: palm normal (+x) towards -y, fingers (+z) up, y = z x x = +x world
R_NEUTRAL = np.column_stack([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
_MIRROR_X = np.diag([-1.0, 1.0, 1.0])


def hand_orientation(pronation: float = 0.0, flexion: float = 0.0, deviation: float = 0.0) -> np.ndarray:
    """World rotation of the wrist frame from angles in degrees relative to ``R_NEUTRAL``."""
    return R_NEUTRAL @ hm._rz(np.radians(pronation)) @ hm._ry(np.radians(flexion)) @ hm._rx(np.radians(deviation))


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

class MotionConfigError(ConfigError):
    """A motion file is wrong; the message names the file and the key."""


def _shape(r: Reader, key: str, base: np.ndarray, default: Any = REQUIRED) -> np.ndarray:
    """``key``: a preset name, or ``{preset, joints: {name: degrees}}`` applied to ``base``."""
    value = r.raw(key, default)
    if isinstance(value, str):
        try:
            return hm.preset(value)
        except KeyError as e:
            raise r.fail(key, str(e.args[0])) from None
    if not isinstance(value, dict):
        raise r.fail(key, f'expected a preset name or a mapping, got {value!r}')
    shape = r.sub(key)
    q = _shape(shape, 'preset', base) if shape.has('preset') else base
    joints = shape.sub('joints')
    try:
        q = hm.angles_from_dict({name: joints.number(name) for name in joints.keys()}, q)
    except KeyError as e:
        raise shape.fail('joints', str(e.args[0])) from None
    shape.finish()
    return np.clip(q, hm.LOWER, hm.UPPER)


def _orientation(r: Reader, key: str) -> np.ndarray:
    """``key``: ``{pronation, flexion, deviation}`` in degrees (each default 0)."""
    o = r.sub(key)
    R = hand_orientation(o.number('pronation', 0.0), o.number('flexion', 0.0), o.number('deviation', 0.0))
    o.finish()
    return R


def motion_from_reader(name: str, r: Reader) -> Motion:
    """One motion: ``start`` {shape, position, orientation} and a non-empty list of ``segments``."""
    start = r.sub('start')
    angles = _shape(start, 'shape', hm.preset('open'), 'open')
    pos = np.array(start.vec('position', 3, (0.0, 0.0, 0.21)))
    current = Keyframe(angles, pos, matrix_to_quat(_orientation(start, 'orientation')))
    start.finish()
    initial = current
    segs = list(r.items('segments', REQUIRED))
    if not segs:
        raise r.fail('segments', 'expected a non-empty list')
    segments = []
    t = 0.0
    for sd in segs:
        seg_name = sd.string('name')
        duration, hold = sd.number('duration', 1.0, minimum=0.0), sd.number('hold', 0.0, minimum=0.0)
        if duration + hold <= 0:
            raise sd.fail(None, f'duration {duration} and hold {hold} must have a positive sum')
        angles = _shape(sd, 'shape', current.angles) if sd.has('shape') else current.angles
        if sd.has('position') and sd.has('offset'):
            raise sd.fail(None, 'give either position or offset')
        pos = current.position
        if sd.has('position'):
            pos = np.array(sd.vec('position', 3))
        elif sd.has('offset'):
            pos = current.position + np.array(sd.vec('offset', 3))
        quat = matrix_to_quat(_orientation(sd, 'orientation')) if sd.has('orientation') else current.quat
        target = Keyframe(angles, pos, quat)
        segments.append(Segment(seg_name, sd.string('label', seg_name), t, duration, hold, target,
                                sd.flag('stress', False)))
        sd.finish()
        t += duration + hold
        current = target
    r.finish()
    return Motion(name, initial, segments)


def load_motions(path: str | Path | None = None) -> dict[str, Motion]:
    """All motions of a motion file: ``{name: Motion}``."""
    path = Path(path) if path else MOTIONS_FILE
    r = read_config(path, MotionConfigError, 'motion file')
    entries = r.sub('motions', REQUIRED)
    motions = {name: motion_from_reader(name, m) for name, m in entries.entries()}
    if not motions:
        raise r.fail('motions', 'expected a mapping of motion names')
    r.finish()
    return motions


def motion(name_or_path: str = 'teleop_demo') -> Motion:
    """A motion by name (``motions.yaml``) or from a YAML file (``file.yaml`` or ``file.yaml:name``)."""
    return select_entry(name_or_path, load_motions, 'motion')
