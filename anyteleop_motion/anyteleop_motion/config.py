"""The ``motion:`` section of a robot config (``config/robots/<name>.yaml``), parsed and validated.

Robot facts only: the environment (the table, walls) is not here; the motion
node takes it from the scene the robot is placed in
(:func:`anyteleop_core.scenes.static_solids_in_base`).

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
        hand_obstacle_margin: null # the margin of the hand's links against scene obstacles (null: margin)
        auto_allow_home: true      # allow pairs closer than the margin at robot.home
        allowed_pairs: [[palm_link, "link_13.0"]]   # link-name fnmatch patterns (SRDF-like)
        ignore_links: []           # link-name patterns without collision checks
      workspace: {min: [-1, -1, 0], max: [1, 1, 1]}   # box the wrist target is clamped into (base frame, m)
      safety:
        target_timeout_s: 0.2      # no fresh wrist target for this long -> brake to a stop, hold
        max_target_age_s: 1.0      # targets whose stamp is older are rejected
        state_timeout_s: 0.1       # no joint state for this long -> brake to a hold on the last command
        deviation_threshold: 0.25  # |measured - commanded| of an arm joint beyond -> hold and report
        hand_deviation_threshold: null   # same for hand joints (null: not checked; grasps block fingers)
"""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field
from pathlib import Path

from anyteleop_core.config import Reader
from anyteleop_core.robots import RobotConfig, RobotConfigError, Workspace, read_workspace  # noqa: F401 (Workspace: part of the motion config)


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


@dataclass
class CollisionConfig:
    margin: float = 0.01
    qp_buffer: float = 0.01
    influence_distance: float = 0.08
    damper_gain: float = 0.5
    self_collision: bool = True
    finger_collision: bool = False
    finger_margin: float = 0.003
    #: the margin of pairs between a hand link and a scene obstacle (None: ``margin``): a hand that picks an
    #: object from a table comes closer to the table than the arm should
    hand_obstacle_margin: float | None = None
    auto_allow_home: bool = True
    allowed_pairs: list[tuple[str, str]] = field(default_factory=list)
    ignore_links: list[str] = field(default_factory=list)

    def allowed(self, link1: str, link2: str) -> bool:
        for a, b in self.allowed_pairs:
            if (fnmatch.fnmatchcase(link1, a) and fnmatch.fnmatchcase(link2, b)) or \
                    (fnmatch.fnmatchcase(link1, b) and fnmatch.fnmatchcase(link2, a)):
                return True
        return False

    def ignored(self, link: str) -> bool:
        return any(fnmatch.fnmatchcase(link, p) for p in self.ignore_links)


@dataclass
class SafetyConfig:
    target_timeout_s: float = 0.2
    max_target_age_s: float = 1.0
    state_timeout_s: float = 0.1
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

def _kin_limits(r: Reader, default: KinematicLimits | None) -> KinematicLimits:
    d = default or KinematicLimits()
    out = KinematicLimits(
        r.number('velocity', d.velocity, positive=True, allow_none=default is None),
        r.number('acceleration', d.acceleration, positive=True, allow_none=default is None),
        r.number('jerk', d.jerk, positive=True, allow_none=default is None))
    r.finish()
    return out


def _pairs(r: Reader, key: str) -> list[tuple[str, str]]:
    items = r.raw(key, [])
    if not isinstance(items, list):
        raise r.fail(key, f'expected a list of [link, link] pairs, got {items!r}')
    for i, pair in enumerate(items):
        if not isinstance(pair, (list, tuple)) or len(pair) != 2 or not all(isinstance(x, str) for x in pair):
            raise r.fail(f'{key}[{i}]', f'expected [link, link], got {pair!r}')
    return [(a, b) for a, b in items]


def parse_motion_config(section: dict | None, path: str | Path) -> MotionConfig:
    """Parse a ``motion:`` mapping (``path`` only names the file in errors)."""
    path = str(path)
    top = Reader(section, 'motion', path, RobotConfigError)
    mc = MotionConfig()
    mc.rate_hz = top.number('rate_hz', mc.rate_hz, positive=True, maximum=2000.0)

    lr = top.sub('limits')
    lim = LimitsConfig()
    lim.velocity_scale = lr.number('velocity_scale', lim.velocity_scale, positive=True, maximum=1.0)
    lim.position_padding = lr.number('position_padding', lim.position_padding, minimum=0.0)
    lim.arm = _kin_limits(lr.sub('arm'), lim.arm)
    lim.hand = _kin_limits(lr.sub('hand'), lim.hand)
    jr = lr.sub('joints')
    for pattern, r in jr.entries():
        lim.joints[pattern] = _kin_limits(r, None)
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
    col.hand_obstacle_margin = cr.number('hand_obstacle_margin', None, minimum=0.0, allow_none=True)
    col.auto_allow_home = cr.flag('auto_allow_home', col.auto_allow_home)
    col.allowed_pairs = _pairs(cr, 'allowed_pairs')
    col.ignore_links = cr.strings('ignore_links', [])
    if col.influence_distance <= col.margin + col.qp_buffer:
        raise cr.fail('influence_distance', f'{col.influence_distance} must exceed margin + qp_buffer '
                                            f'({col.margin + col.qp_buffer})')
    cr.finish()
    mc.collision = col

    mc.workspace = read_workspace(top.sub('workspace'))

    sr = top.sub('safety')
    sf = SafetyConfig()
    sf.target_timeout_s = sr.number('target_timeout_s', sf.target_timeout_s, positive=True)
    sf.max_target_age_s = sr.number('max_target_age_s', sf.max_target_age_s, positive=True)
    sf.state_timeout_s = sr.number('state_timeout_s', sf.state_timeout_s, positive=True)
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
