"""Operator hand -> robot hand joint targets and wrist target, one frame at a time (no rclpy).

The one pipeline of ``retargeting_node`` (live) and ``anyteleop replay`` (offline)::

    pipe = HandPipeline.for_robot('ur5_allegro')          # config/robots/<name>.yaml
    out = pipe.process(HandInput.from_message(msg))        # an anyteleop_msgs/OperatorHand
    if isinstance(out, HandTargets):
        out.q        # joint targets, in pipe.joint_names order (every joint of the hand URDF)
        out.wrist    # 4x4 target of the hand root link in the robot base frame
    else:            # a Rejection: out.reason names it, out.detail says more
        ...          # LOST: hold (nothing to count); any other reason: a rejected frame

One frame, in this order; the first step that fails names the outcome:

0. the stamp (:class:`anyteleop_core.timing.StampOrder`): more than
   :data:`~anyteleop_core.timing.FUTURE_TOLERANCE_S` ahead of the caller's clock ``now`` ->
   ``stamp_in_future`` (offline, without ``now``, not checked); before the last accepted frame's ->
   ``out_of_order``. A rejected stamp is not remembered, so one bad stamp latches nothing;
1. ``state`` LOST -> ``lost``: the robot holds its last target and the next accepted frame re-anchors;
2. ``handedness`` other than right / left (empty means right) -> ``bad_handedness``;
3. the keypoints (:class:`~anyteleop_retargeting.input_check.KeypointValidator`) -> ``wrong_shape``,
   ``non_finite``, ``degenerate`` or ``implausible_size``;
4. a wrist pose that is not finite or whose quaternion norm is outside (0.5, 1.5) -> ``bad_wrist_pose``;
5. the retargeting solve -> ``solver_failed`` (``invalid_input`` for another ValueError);
6. the wrist mapping (:class:`~anyteleop_retargeting.wrist_mapping.WristMapper`), re-anchored when
   ``state`` is REACQUIRED or the previous frame was lost (a short gap with a small catch-up keeps
   the anchor);
7. a non-finite joint or wrist target -> ``solver_failed``.

A rejection (2-7) leaves the tracking state as it was. The wrist target is clamped into the robot
config's ``motion.workspace``, the box the motion generator clamps into; a hand on its own (``hand``,
no robot config) has no box.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from anyteleop_core.hand import check_handedness
from anyteleop_core.interfaces import STATE_LOST, STATE_REACQUIRED
from anyteleop_core.robots import load_robot_config, robot_frame, robot_workspace
from anyteleop_core.timing import StampOrder
from anyteleop_core.transforms import make_transform, quat_to_matrix
from anyteleop_retargeting.config import HandTarget, load_config, resolve_hand
from anyteleop_retargeting.retargeter import RetargetOutput, Retargeter
from anyteleop_retargeting.wrist_mapping import WristMapper, WristMappingConfig, config_kwargs

LOST = 'lost'
BAD_HANDEDNESS = 'bad_handedness'
BAD_WRIST_POSE = 'bad_wrist_pose'
SOLVER_FAILED = 'solver_failed'
INVALID_INPUT = 'invalid_input'


@dataclass
class HandInput:
    """One operator hand frame, as plain values."""
    stamp: float                          # capture time (s)
    state: int                            # anyteleop_core.interfaces.STATE_*
    handedness: str                       # 'right', 'left' or '' (right)
    keypoints_wrist: Sequence[float]      # 21 x 3 keypoints in the wrist frame (m), flat or (21, 3)
    wrist_position: Sequence[float]       # wrist in the operator frame (m)
    wrist_quaternion: Sequence[float]     # x, y, z, w

    @classmethod
    def from_message(cls, msg) -> 'HandInput':
        """From an anyteleop_msgs/OperatorHand, by attribute access only (an rclpy or a rosbags message)."""
        s, p, q = msg.header.stamp, msg.wrist_pose.position, msg.wrist_pose.orientation
        return cls(s.sec + s.nanosec * 1e-9, int(msg.state), msg.handedness, msg.keypoints_wrist,
                   (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))


@dataclass
class HandTargets:
    """The targets of one accepted frame."""
    stamp: float
    q: np.ndarray                 # joint targets (HandPipeline.joint_names)
    wrist: np.ndarray             # 4x4 hand root target in the base frame
    reanchor: bool                # the wrist mapping was asked to re-anchor with this frame
    output: RetargetOutput        # the solve (residual, iterations, solve time)


@dataclass
class Rejection:
    """No targets for this frame: ``reason`` (LOST, or the rejection's diagnostics key) and a detail."""
    reason: str
    detail: str = ''


def wrist_matrix(position: Sequence[float], quaternion: Sequence[float]) -> np.ndarray | None:
    """4x4 pose from a position and an x, y, z, w quaternion; None unless finite with norm in (0.5, 1.5)."""
    p = np.asarray(position, dtype=float).reshape(-1)
    q = np.asarray(quaternion, dtype=float).reshape(-1)
    if p.size != 3 or q.size != 4 or not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
        return None
    if not 0.5 < float(np.linalg.norm(q)) < 1.5:
        return None
    return make_transform(quat_to_matrix(q), p)


def workspace_kwargs(robot: str) -> dict:
    """The robot config's ``motion.workspace`` as WristMappingConfig keyword arguments."""
    ws = robot_workspace(load_robot_config(robot))
    return {'workspace_min': tuple(ws.min), 'workspace_max': tuple(ws.max)}


class HandPipeline:
    def __init__(self, retargeter: Retargeter, mapper: WristMapper, target: HandTarget | None = None) -> None:
        self.retargeter = retargeter
        self.mapper = mapper
        self.target = target
        self.tracking = False             # the last frame was accepted and the hand not lost since
        self.order = StampOrder()

    @classmethod
    def for_robot(cls, robot: str = '', hand: str = '', config: str = '', urdf_dir: str = '',
                  wrist: dict | None = None) -> 'HandPipeline':
        """The pipeline of a robot config (``robot``) or a registry hand (``hand``), as
        :func:`~anyteleop_retargeting.config.resolve_hand` chooses; ``wrist``: wrist-mapping parameter
        values (``wrist_mapping.PARAMETERS`` names; missing ones keep the defaults)."""
        target = resolve_hand(robot, hand, config)
        retargeter = Retargeter(load_config(target.config_path, urdf_dir or None))
        box = workspace_kwargs(robot) if robot else {}
        mapper = WristMapper(WristMappingConfig(wrist_to_root=retargeter.config.wrist_to_root,
                                                **config_kwargs(wrist or {}), **box))
        return cls(retargeter, mapper, target)

    @property
    def joint_names(self) -> list[str]:
        return self.retargeter.joint_names

    def base_frame(self, namespace: str) -> str:
        """``<namespace>/<link>``: the arm's base link (robot), else the hand root (a hand on its own)."""
        return robot_frame(namespace, self.target.base_link or self.target.spec.root_link)

    def process(self, hand: HandInput, now: float | None = None) -> HandTargets | Rejection:
        """One frame; ``now``: the caller's clock (s, the stamps' time base), None offline."""
        bad = self.order.reason(hand.stamp, hand.stamp if now is None else now)
        if bad is not None:
            return Rejection(*bad)
        self.order.accept(hand.stamp)
        if hand.state == STATE_LOST:
            self.tracking = False
            return Rejection(LOST, 'operator hand lost')
        try:
            handedness = check_handedness(hand.handedness or 'right')
        except (ValueError, AttributeError):
            return Rejection(BAD_HANDEDNESS, f'handedness {hand.handedness!r}')
        reason = self.retargeter.check(hand.keypoints_wrist)
        if reason is not None:
            return Rejection(reason, 'operator hand keypoints')
        T_op = wrist_matrix(hand.wrist_position, hand.wrist_quaternion)
        if T_op is None:
            return Rejection(BAD_WRIST_POSE, 'wrist pose not finite or quaternion not unit')
        try:
            out = self.retargeter.retarget(np.asarray(hand.keypoints_wrist, dtype=float), handedness)
        except ValueError as e:
            return Rejection(SOLVER_FAILED if str(e) == SOLVER_FAILED else INVALID_INPUT, str(e))
        except Exception as e:  # noqa: BLE001 - one bad frame must not stop the caller
            return Rejection(SOLVER_FAILED, f'{type(e).__name__}: {e}')
        reanchor = hand.state == STATE_REACQUIRED or not self.tracking
        T_base = self.mapper.map(T_op, reanchor=reanchor, stamp=hand.stamp)
        if not (np.all(np.isfinite(out.q)) and np.all(np.isfinite(T_base))):
            return Rejection(SOLVER_FAILED, 'non-finite output')
        self.tracking = True
        return HandTargets(hand.stamp, out.q, T_base, reanchor, out)
