"""The pinocchio model of a composed arm + hand robot (pure Python, no rclpy).

``RobotModel`` holds what every other module needs: the kinematic model, the
joint order (pinocchio's q order, which is also the command order), the split
into arm joints (the chain from the base link to the hand root, i.e. the joints
that move the wrist) and hand joints (all others), the position and kinematic
limits, the home posture, mimic joints, and the base frame in which wrist
targets are expressed.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from anyteleop_core.robots import RobotConfig, RobotConfigError, composed_urdf_path

from anyteleop_motion.config import MotionConfig, load_motion_config


@dataclass(frozen=True)
class Mimic:
    """``q[follower] = multiplier * q[leader] + offset`` (URDF ``<mimic>``)."""
    follower: int
    leader: int
    multiplier: float
    offset: float


def _mimics(urdf_text: str) -> dict[str, tuple[str, float, float]]:
    root = ET.fromstring(urdf_text)
    out = {}
    for j in root.findall('joint'):
        m = j.find('mimic')
        if m is not None:
            out[j.get('name')] = (m.get('joint'), float(m.get('multiplier', 1.0)), float(m.get('offset', 0.0)))
    return out


class RobotModel:
    """Kinematics and limits of one robot config.

    Attributes (arrays are in ``joint_names`` order, length ``nq``):
    ``lower``/``upper`` (URDF position limits), ``lower_cmd``/``upper_cmd`` (with
    the configured padding), ``v_max``, ``a_max``, ``j_max``, ``home``,
    ``is_hand`` (bool mask), ``arm_idx``/``hand_idx``.
    """

    def __init__(self, cfg: RobotConfig, motion: MotionConfig | None = None,
                 urdf_path: str | Path | None = None) -> None:
        self.cfg = cfg
        self.motion = motion or load_motion_config(cfg)
        self.urdf_path = Path(urdf_path) if urdf_path else composed_urdf_path(cfg)
        self.urdf_text = self.urdf_path.read_text()
        self.model = pin.buildModelFromUrdf(str(self.urdf_path))
        self.data = self.model.createData()
        m = self.model
        if m.nq != m.nv:
            kinds = {m.names[i]: m.joints[i].shortname() for i in range(1, m.njoints) if m.joints[i].nq != 1}
            raise RobotConfigError(f'{cfg.path}: only 1-DOF revolute/prismatic joints are supported; '
                                   f'{self.urdf_path} has {kinds}')
        self.nq = m.nq
        self.joint_names: list[str] = [m.names[i] for i in range(1, m.njoints)]
        self.joint_index = {n: i for i, n in enumerate(self.joint_names)}
        self.is_prismatic = np.array([m.joints[i].shortname().startswith('JointModelP')
                                      for i in range(1, m.njoints)])

        for link in (cfg.base_link, cfg.ee_link):
            if not m.existFrame(link):
                raise RobotConfigError(f'{cfg.path}: link {link!r} is not in the composed URDF {self.urdf_path}')
        self.base_frame = m.getFrameId(cfg.base_link)
        self.ee_frame = m.getFrameId(cfg.ee_link)

        # arm joints: ancestors of the hand root; everything else moves only the hand
        ee_joint = m.frames[self.ee_frame].parentJoint
        base_joint = m.frames[self.base_frame].parentJoint
        chain = set()
        j = ee_joint
        while j > 0:
            chain.add(j)
            j = m.parents[j]
        j = base_joint
        while j > 0:            # joints above the base link move the base too: not arm joints
            chain.discard(j)
            j = m.parents[j]
        self.is_hand = np.array([(i + 1) not in chain for i in range(self.nq)])
        self.arm_idx = np.flatnonzero(~self.is_hand)
        self.hand_idx = np.flatnonzero(self.is_hand)
        self.arm_joints = [self.joint_names[i] for i in self.arm_idx]
        self.hand_joints = [self.joint_names[i] for i in self.hand_idx]
        if len(self.arm_idx) == 0:
            raise RobotConfigError(f'{cfg.path}: no joint moves {cfg.ee_link!r} relative to {cfg.base_link!r}')

        # position limits (URDF), padded command limits
        lo = np.array(m.lowerPositionLimit, dtype=float)
        hi = np.array(m.upperPositionLimit, dtype=float)
        bad = ~np.isfinite(lo) | ~np.isfinite(hi) | (lo >= hi)
        if bad.any():
            raise RobotConfigError(f'{cfg.path}: joints without finite position limits in {self.urdf_path}: '
                                   f'{[self.joint_names[i] for i in np.flatnonzero(bad)]}')
        self.lower, self.upper = lo, hi
        pad = np.minimum(self.motion.limits.position_padding, 0.1 * (hi - lo))
        self.lower_cmd, self.upper_cmd = lo + pad, hi - pad

        # kinematic limits
        urdf_v = np.array(m.velocityLimit, dtype=float)
        lims = [self.motion.limits.for_joint(n, bool(self.is_hand[i]), float(urdf_v[i]))
                for i, n in enumerate(self.joint_names)]
        self.v_max = np.array([x[0] for x in lims])
        self.a_max = np.array([x[1] for x in lims])
        self.j_max = np.array([x[2] for x in lims])

        # mimic joints (followers copy their leader in hand targets)
        self.mimics: list[Mimic] = []
        for follower, (leader, mult, off) in _mimics(self.urdf_text).items():
            if follower in self.joint_index and leader in self.joint_index:
                self.mimics.append(Mimic(self.joint_index[follower], self.joint_index[leader], mult, off))

        # home posture
        unknown = sorted(set(cfg.home) - set(self.joint_names))
        if unknown:
            raise RobotConfigError(f'{cfg.path}: robot.home names unknown joints {unknown}; '
                                   f'joints: {self.joint_names}')
        home = np.array([cfg.home.get(n, 0.0) for n in self.joint_names])
        outside = [n for i, n in enumerate(self.joint_names)
                   if n in cfg.home and not (self.lower_cmd[i] <= home[i] <= self.upper_cmd[i])]
        if outside:
            raise RobotConfigError(f'{cfg.path}: robot.home puts {outside} outside their (padded) position limits')
        self.home = np.clip(home, self.lower_cmd, self.upper_cmd)

        pin.framesForwardKinematics(m, self.data, self.home)
        self.T_world_base = self.data.oMf[self.base_frame].homogeneous.copy()
        self.T_base_world = np.linalg.inv(self.T_world_base)

    # ------------------------------------------------------------------ kinematics
    def ee_pose(self, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
        """4x4 pose of the hand root (``cfg.ee_link``) in the base frame."""
        data = data or self.data
        pin.framesForwardKinematics(self.model, data, np.asarray(q, dtype=float))
        return self.T_base_world @ data.oMf[self.ee_frame].homogeneous

    def apply_mimic(self, q: np.ndarray) -> np.ndarray:
        for mm in self.mimics:
            q[mm.follower] = mm.multiplier * q[mm.leader] + mm.offset
        return q

    def clip(self, q: np.ndarray) -> np.ndarray:
        return np.clip(q, self.lower_cmd, self.upper_cmd)

    def summary(self) -> str:
        return (f'{self.cfg.name}: {self.nq} joints ({len(self.arm_idx)} arm, {len(self.hand_idx)} hand), '
                f'base {self.cfg.base_link}, hand root {self.cfg.ee_link}')
