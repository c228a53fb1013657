"""The ``motion:`` section of a robot config (``config/robots/<name>.yaml``), parsed and validated.

Every error names the file and the key (``RobotConfigError``). Unknown keys
are errors too, so a typo does not silently fall back to a default. The
schema, with the defaults:

.. code-block:: yaml

    motion:
      rate_hz: 120                 # command rate
      limits:
        velocity_scale: 0.6        # fraction of the URDF velocity limit used
        position_padding: 0.02     # rad (m) kept inside the URDF position limits
        arm:  {velocity: 1.5, acceleration: 6.0, jerk: 60.0}     # caps per arm joint
        hand: {velocity: 3.0, acceleration: 30.0, jerk: 600.0}   # caps per hand joint
        joints: {"wrist_*": {velocity: 2.0}}   # fnmatch overrides by joint name
      ik:
        position_cost: 1.0         # per m of wrist position error
        orientation_cost: 0.3      # per rad of wrist orientation error
        posture_cost: 0.02         # pull of the arm towards robot.home
        hand_cost: 1.0             # hand joints towards hand_target
        damping: 0.001             # Tikhonov term on the step
        lm_damping: 0.05           # Levenberg-Marquardt term times the squared task error
        horizon_s: 0.25            # step bound: |dq_j| <= v_max_j * horizon_s
        velocity_feedforward: true # stream towards the target with its estimated velocity (less lag)
        feedforward_scale: 0.9     # feed-forward velocity at most this fraction of the joint velocity limits
        prediction_s: 0.05         # the target is moved on by its velocity for at most this long
        lead_s: 0.1                # with feed-forward, stream towards the target's position lead_s ahead
      collision:
        margin: 0.01               # minimum distance of every checked pair (m)
        qp_buffer: 0.01            # the IK keeps margin + qp_buffer
        influence_distance: 0.08   # pairs closer than this constrain the IK
        damper_gain: 0.5           # velocity damper: the IK closes this fraction of the gap per step
        self_collision: true
        finger_collision: false    # also check pairs between links of two different fingers
        finger_margin: 0.003       # the margin of those finger-finger pairs
        auto_allow_home: true      # allow pairs closer than the margin at robot.home
        allowed_pairs: [[palm_link, "link_13.0"]]   # link-name fnmatch patterns (SRDF-like)
        ignore_links: []           # link-name patterns without collision checks
        scene: null                # optional file (config/scenes/<name>.yaml) with `obstacles:`
        obstacles:                 # in the robot base frame
          - {name: table, box: [1.6, 1.6, 0.1], xyz: [0.3, 0, -0.05], rpy: [0, 0, 0]}
          # also sphere: r, cylinder: [r, length], capsule: [r, length]
      workspace: {min: [-1, -1, 0], max: [1, 1, 1]}   # box the wrist target is clamped into (base frame, m)
      safety:
        target_timeout_s: 0.2      # no fresh wrist target for this long -> brake to a stop, hold
        max_target_age_s: 1.0      # targets whose stamp is older are rejected
        deviation_threshold: 0.25  # |measured - commanded| of an arm joint beyond -> hold and report
        hand_deviation_threshold: null   # same for hand joints (null: not checked; grasps block fingers)
"""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from anyteleop_core.robots import RobotConfig, RobotConfigError, project_root
from anyteleop_core.config import read_yaml


class _Reader:
    """Reads one mapping of the YAML, naming ``file: key.path`` in every error."""

    def __init__(self, data: Any, where: str, path: str) -> None:
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise RobotConfigError(f'{path}: {where}: expected a mapping, got {data!r}')
        self.data = data
        self.where = where
        self.path = path
        self._used: set[str] = set()

    def _name(self, key: str) -> str:
        return f'{self.path}: {self.where}.{key}'

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = None) -> Any:
        self._used.add(key)
        return self.data.get(key, default)

    def number(self, key: str, default: float | None, positive: bool = False, minimum: float | None = None,
               maximum: float | None = None, allow_none: bool = False) -> float | None:
        v = self.raw(key, default)
        if v is None and allow_none:
            return None
        try:
            x = float(v)
        except (TypeError, ValueError) as e:
            raise RobotConfigError(f'{self._name(key)}: expected a number, got {v!r}') from e
        if x != x or x in (float('inf'), float('-inf')):
            raise RobotConfigError(f'{self._name(key)}: expected a finite number, got {v!r}')
        if positive and x <= 0:
            raise RobotConfigError(f'{self._name(key)}: must be > 0, got {x}')
        if minimum is not None and x < minimum:
            raise RobotConfigError(f'{self._name(key)}: must be >= {minimum}, got {x}')
        if maximum is not None and x > maximum:
            raise RobotConfigError(f'{self._name(key)}: must be <= {maximum}, got {x}')
        return x

    def flag(self, key: str, default: bool) -> bool:
        v = self.raw(key, default)
        if not isinstance(v, bool):
            raise RobotConfigError(f'{self._name(key)}: expected true or false, got {v!r}')
        return v

    def vec(self, key: str, n: int, default: Any) -> tuple[float, ...]:
        v = self.raw(key, default)
        try:
            out = tuple(float(x) for x in v)
        except (TypeError, ValueError) as e:
            raise RobotConfigError(f'{self._name(key)}: expected {n} numbers, got {v!r}') from e
        if len(out) != n:
            raise RobotConfigError(f'{self._name(key)}: expected {n} numbers, got {v!r}')
        return out

    def sub(self, key: str) -> '_Reader':
        return _Reader(self.raw(key), f'{self.where}.{key}', self.path)

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self._used)
        if unknown:
            raise RobotConfigError(f'{self.path}: {self.where}: unknown key(s) {unknown}')


# --------------------------------------------------------------------------- dataclasses

@dataclass(frozen=True)
class KinematicLimits:
    """Velocity, acceleration and jerk caps of one joint (rad/s, rad/s^2, rad/s^3 or m/...)."""
    velocity: float | None = None
    acceleration: float | None = None
    jerk: float | None = None


@dataclass
class LimitsConfig:
    velocity_scale: float = 0.6
    position_padding: float = 0.02
    arm: KinematicLimits = KinematicLimits(1.5, 6.0, 60.0)
    hand: KinematicLimits = KinematicLimits(3.0, 30.0, 600.0)
    joints: dict[str, KinematicLimits] = field(default_factory=dict)

    def for_joint(self, name: str, is_hand: bool, urdf_velocity: float) -> tuple[float, float, float]:
        """(velocity, acceleration, jerk) of a joint: group caps, then the first matching override."""
        group = self.hand if is_hand else self.arm
        v, a, j = group.velocity, group.acceleration, group.jerk
        for pattern, lim in self.joints.items():
            if fnmatch.fnmatchcase(name, pattern):
                v = lim.velocity if lim.velocity is not None else v
                a = lim.acceleration if lim.acceleration is not None else a
                j = lim.jerk if lim.jerk is not None else j
                break
        if urdf_velocity > 0 and urdf_velocity == urdf_velocity:
            v = min(v, urdf_velocity * self.velocity_scale)
        return float(v), float(a), float(j)


@dataclass
class IKConfig:
    position_cost: float = 1.0
    orientation_cost: float = 0.3
    posture_cost: float = 0.02
    hand_cost: float = 1.0
    damping: float = 1e-3
    lm_damping: float = 0.05
    horizon_s: float = 0.25
    velocity_feedforward: bool = True
    feedforward_scale: float = 0.9
    prediction_s: float = 0.05
    lead_s: float = 0.1


@dataclass(frozen=True)
class Obstacle:
    """A scene primitive in the robot base frame. ``size``: box full extents, sphere (r,),
    cylinder/capsule (r, length along z)."""
    name: str
    shape: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class CollisionConfig:
    margin: float = 0.01
    qp_buffer: float = 0.01
    influence_distance: float = 0.08
    damper_gain: float = 0.5
    self_collision: bool = True
    finger_collision: bool = False
    finger_margin: float = 0.003
    auto_allow_home: bool = True
    allowed_pairs: list[tuple[str, str]] = field(default_factory=list)
    ignore_links: list[str] = field(default_factory=list)
    obstacles: list[Obstacle] = field(default_factory=list)

    def allowed(self, link1: str, link2: str) -> bool:
        for a, b in self.allowed_pairs:
            if (fnmatch.fnmatchcase(link1, a) and fnmatch.fnmatchcase(link2, b)) or \
                    (fnmatch.fnmatchcase(link1, b) and fnmatch.fnmatchcase(link2, a)):
                return True
        return False

    def ignored(self, link: str) -> bool:
        return any(fnmatch.fnmatchcase(link, p) for p in self.ignore_links)


@dataclass
class Workspace:
    """Axis-aligned box (robot base frame, m) the wrist target position is clamped into."""
    min: tuple[float, float, float] = (-1.0, -1.0, 0.0)
    max: tuple[float, float, float] = (1.0, 1.0, 1.0)


@dataclass
class SafetyConfig:
    target_timeout_s: float = 0.2
    max_target_age_s: float = 1.0
    deviation_threshold: float | None = 0.25
    hand_deviation_threshold: float | None = None


@dataclass
class MotionConfig:
    rate_hz: float = 120.0
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    ik: IKConfig = field(default_factory=IKConfig)
    collision: CollisionConfig = field(default_factory=CollisionConfig)
    workspace: Workspace = field(default_factory=Workspace)
    safety: SafetyConfig = field(default_factory=SafetyConfig)

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz


# --------------------------------------------------------------------------- parsing

_SHAPES = {'box': 3, 'sphere': 1, 'cylinder': 2, 'capsule': 2}


def _kin_limits(r: _Reader, default: KinematicLimits | None) -> KinematicLimits:
    d = default or KinematicLimits()
    out = KinematicLimits(
        r.number('velocity', d.velocity, positive=True, allow_none=default is None),
        r.number('acceleration', d.acceleration, positive=True, allow_none=default is None),
        r.number('jerk', d.jerk, positive=True, allow_none=default is None))
    r.finish()
    return out


def _obstacles(items: Any, where: str, path: str) -> list[Obstacle]:
    if items is None:
        return []
    if not isinstance(items, list):
        raise RobotConfigError(f'{path}: {where}: expected a list of obstacles, got {items!r}')
    out = []
    for i, item in enumerate(items):
        r = _Reader(item, f'{where}[{i}]', path)
        name = str(r.raw('name', f'obstacle{i}'))
        shapes = [s for s in _SHAPES if r.has(s)]
        if len(shapes) != 1:
            raise RobotConfigError(f'{path}: {where}[{i}] ({name}): needs exactly one of {sorted(_SHAPES)}')
        shape = shapes[0]
        n = _SHAPES[shape]
        value = r.raw(shape)
        size = r.vec(shape, n, None) if n > 1 or isinstance(value, (list, tuple)) else \
            (r.number(shape, None, positive=True),)
        if any(s <= 0 for s in size):
            raise RobotConfigError(f'{path}: {where}[{i}].{shape}: sizes must be > 0, got {size}')
        out.append(Obstacle(name, shape, size, r.vec('xyz', 3, (0, 0, 0)), r.vec('rpy', 3, (0, 0, 0))))
        r.finish()
    names = [o.name for o in out]
    if len(set(names)) != len(names):
        raise RobotConfigError(f'{path}: {where}: obstacle names must be unique, got {names}')
    return out


def _scene_file(value: Any, where: str, path: str) -> list[Obstacle]:
    p = Path(str(value))
    if p.suffix not in ('.yaml', '.yml'):
        p = project_root() / 'config' / 'scenes' / f'{value}.yaml'
    elif not p.is_absolute():
        p = project_root() / p
    data = read_yaml(p, RobotConfigError, f'{path}: {where}: scene file') or {}
    if not isinstance(data, dict) or 'obstacles' not in data:
        raise RobotConfigError(f'{p}: missing key \'obstacles\' (referenced by {path}: {where})')
    return _obstacles(data['obstacles'], 'obstacles', str(p))


def _pairs(items: Any, where: str, path: str) -> list[tuple[str, str]]:
    if items is None:
        return []
    if not isinstance(items, list):
        raise RobotConfigError(f'{path}: {where}: expected a list of [link, link] pairs, got {items!r}')
    out = []
    for i, pair in enumerate(items):
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise RobotConfigError(f'{path}: {where}[{i}]: expected [link, link], got {pair!r}')
        out.append((str(pair[0]), str(pair[1])))
    return out


def _names(items: Any, where: str, path: str) -> list[str]:
    if items is None:
        return []
    if not isinstance(items, list):
        raise RobotConfigError(f'{path}: {where}: expected a list of link names, got {items!r}')
    return [str(x) for x in items]


def parse_motion_config(section: dict | None, path: str | Path) -> MotionConfig:
    """Parse a ``motion:`` mapping (``path`` only names the file in errors)."""
    path = str(path)
    top = _Reader(section, 'motion', path)
    mc = MotionConfig()
    mc.rate_hz = top.number('rate_hz', mc.rate_hz, positive=True, maximum=2000.0)

    lr = top.sub('limits')
    lim = LimitsConfig()
    lim.velocity_scale = lr.number('velocity_scale', lim.velocity_scale, positive=True, maximum=1.0)
    lim.position_padding = lr.number('position_padding', lim.position_padding, minimum=0.0)
    lim.arm = _kin_limits(lr.sub('arm'), lim.arm)
    lim.hand = _kin_limits(lr.sub('hand'), lim.hand)
    jr = lr.sub('joints')
    for pattern in list(jr.data):
        lim.joints[str(pattern)] = _kin_limits(jr.sub(pattern), None)
    jr.finish()
    lr.finish()
    mc.limits = lim

    ir = top.sub('ik')
    ik = IKConfig()
    for key in ('position_cost', 'orientation_cost', 'posture_cost', 'hand_cost', 'damping', 'lm_damping'):
        setattr(ik, key, ir.number(key, getattr(ik, key), minimum=0.0))
    ik.horizon_s = ir.number('horizon_s', ik.horizon_s, positive=True)
    ik.velocity_feedforward = ir.flag('velocity_feedforward', ik.velocity_feedforward)
    ik.feedforward_scale = ir.number('feedforward_scale', ik.feedforward_scale, minimum=0.0, maximum=1.0)
    ik.prediction_s = ir.number('prediction_s', ik.prediction_s, minimum=0.0, maximum=1.0)
    ik.lead_s = ir.number('lead_s', ik.lead_s, minimum=0.0, maximum=1.0)
    ir.finish()
    mc.ik = ik

    cr = top.sub('collision')
    col = CollisionConfig()
    col.margin = cr.number('margin', col.margin, minimum=0.0)
    col.qp_buffer = cr.number('qp_buffer', col.qp_buffer, minimum=0.0)
    col.influence_distance = cr.number('influence_distance', col.influence_distance, positive=True)
    col.damper_gain = cr.number('damper_gain', col.damper_gain, positive=True, maximum=1.0)
    col.self_collision = cr.flag('self_collision', col.self_collision)
    col.finger_collision = cr.flag('finger_collision', col.finger_collision)
    col.finger_margin = cr.number('finger_margin', col.finger_margin, minimum=0.0)
    col.auto_allow_home = cr.flag('auto_allow_home', col.auto_allow_home)
    col.allowed_pairs = _pairs(cr.raw('allowed_pairs'), 'motion.collision.allowed_pairs', path)
    col.ignore_links = _names(cr.raw('ignore_links'), 'motion.collision.ignore_links', path)
    col.obstacles = _obstacles(cr.raw('obstacles'), 'motion.collision.obstacles', path)
    scene = cr.raw('scene')
    if scene:
        col.obstacles += _scene_file(scene, 'motion.collision.scene', path)
    if col.influence_distance <= col.margin + col.qp_buffer:
        raise RobotConfigError(f'{path}: motion.collision.influence_distance ({col.influence_distance}) must '
                               f'exceed margin + qp_buffer ({col.margin + col.qp_buffer})')
    cr.finish()
    mc.collision = col

    wr = top.sub('workspace')
    ws = Workspace(wr.vec('min', 3, Workspace.min), wr.vec('max', 3, Workspace.max))
    if any(lo >= hi for lo, hi in zip(ws.min, ws.max)):
        raise RobotConfigError(f'{path}: motion.workspace: min {ws.min} must be below max {ws.max}')
    wr.finish()
    mc.workspace = ws

    sr = top.sub('safety')
    sf = SafetyConfig()
    sf.target_timeout_s = sr.number('target_timeout_s', sf.target_timeout_s, positive=True)
    sf.max_target_age_s = sr.number('max_target_age_s', sf.max_target_age_s, positive=True)
    sf.deviation_threshold = sr.number('deviation_threshold', sf.deviation_threshold, positive=True,
                                       allow_none=True)
    sf.hand_deviation_threshold = sr.number('hand_deviation_threshold', sf.hand_deviation_threshold,
                                            positive=True, allow_none=True)
    sr.finish()
    mc.safety = sf
    top.finish()
    return mc


def load_motion_config(cfg: RobotConfig) -> MotionConfig:
    """The validated ``motion:`` section of a loaded robot config (defaults when absent)."""
    return parse_motion_config(cfg.sections.get('motion'), cfg.path)
