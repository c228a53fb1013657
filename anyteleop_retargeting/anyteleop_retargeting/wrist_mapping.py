"""Operator wrist pose -> target pose of the robot hand's root link in the robot base frame (no rclpy).

    R_bo, s, offset, box          operator->base rotation, workspace scale, offset, workspace box
                                  (the box is the robot config's ``motion.workspace``, the one the motion
                                  generator clamps into; without a box, nothing is clamped)
    R_wr                          the hand root frame's rotation in the human wrist frame

absolute mode:  p = clamp(R_bo (s p_ow) + offset),   R = R_bo R_ow R_wr
relative mode:  at an anchor (the first frame, and whenever tracking resumes) remember the operator
                wrist (p0, R0) and the robot target at that moment (the last target, or the home pose);
                then p = clamp(p_r0 + s R_bo (p_ow - p0)),  R = (R_bo R_ow R0^T R_bo^T) R_r0,
                so the robot does not jump when tracking resumes.
                A short gap (under ``reanchor_after_s``, e.g. a detector starved of CPU for a moment)
                keeps the anchor when the catch-up it implies is small (``reanchor_max_jump_m`` /
                ``_deg``): re-anchoring there would shift the robot's hand against the operator's
                by however far the hand moved during the gap, and those shifts add up.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from anyteleop_core.transforms import make_transform, project_to_so3, rotation_angle_deg, rpy_to_matrix


@dataclass
class WristMappingConfig:
    mode: str = 'relative'
    operator_to_base_rpy: tuple = (-np.pi / 2, 0.0, np.pi / 2)   # base x = -cam z, y = cam x, z = -cam y
    offset: tuple = (0.4, 0.0, 0.4)
    scale: float = 1.0
    workspace_min: tuple | None = None            # the robot config's motion.workspace (both or neither)
    workspace_max: tuple | None = None
    home_position: tuple = (0.4, 0.0, 0.4)
    home_rpy: tuple = (0.0, np.pi / 2, 0.0)
    wrist_to_root: np.ndarray = field(default_factory=lambda: np.eye(3))
    reanchor_after_s: float = 2.0
    reanchor_max_jump_m: float = 0.15
    reanchor_max_jump_deg: float = 30.0

    def __post_init__(self) -> None:
        if self.mode not in ('relative', 'absolute'):
            raise ValueError(f"wrist mapping mode must be 'relative' or 'absolute', got {self.mode!r}")
        if not self.scale > 0:
            raise ValueError(f'workspace scale must be > 0, got {self.scale}')
        if (self.workspace_min is None) != (self.workspace_max is None):
            raise ValueError('set both workspace_min and workspace_max, or neither')
        for name in ('operator_to_base_rpy', 'offset', 'workspace_min', 'workspace_max', 'home_position', 'home_rpy'):
            v = getattr(self, name)
            if v is None and name.startswith('workspace_'):
                continue
            if len(v) != 3 or not np.all(np.isfinite(np.asarray(v, dtype=float))):
                raise ValueError(f'{name} must be 3 finite numbers, got {list(v)}')
        for name in ('reanchor_after_s', 'reanchor_max_jump_m', 'reanchor_max_jump_deg'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f'{name} must be a finite number >= 0, got {v}')
        if self.workspace_min is not None and np.any(np.asarray(self.workspace_min) > np.asarray(self.workspace_max)):
            raise ValueError(f'workspace_min {list(self.workspace_min)} exceeds workspace_max '
                             f'{list(self.workspace_max)}')


#: retargeting_node parameter name -> WristMappingConfig field (config/nodes/retargeting_node.yaml); the
#: workspace box is no parameter: it is the robot config's ``motion.workspace``
PARAMETERS = {'wrist_mode': 'mode', 'operator_to_base_rpy': 'operator_to_base_rpy', 'operator_offset': 'offset',
              'workspace_scale': 'scale', 'home_position': 'home_position', 'home_rpy': 'home_rpy',
              'reanchor_after_s': 'reanchor_after_s', 'reanchor_max_jump_m': 'reanchor_max_jump_m',
              'reanchor_max_jump_deg': 'reanchor_max_jump_deg'}


#: retargeting_node parameter name -> (description, constraints of its ``Param`` row)
DESCRIPTIONS = {
    'wrist_mode': ('`relative`: anchored at the first frame and re-anchored on `STATE_REACQUIRED` / after a loss '
                   '(no jump); `absolute`: `p = clamp(R (s p_op) + offset)`', {'choices': ('relative', 'absolute')}),
    'operator_to_base_rpy': ('rotation of the operator (camera optical) frame in the robot base frame (roll, pitch, '
                             'yaw; rad); the default: towards the camera -> base +x, image right -> +y, image up -> '
                             '+z', {}),
    'operator_offset': ('absolute mode: base position of the operator frame origin (m)', {}),
    'workspace_scale': ('operator motion (m) -> robot motion (m)', {'positive': True}),
    'home_position': ('relative mode: the target position before the first anchor (base frame, m)', {}),
    'home_rpy': ('relative mode: the target orientation before the first anchor (rad)', {}),
    'reanchor_after_s': ('relative mode: tracking that resumes after a gap shorter than this (s) keeps the anchor '
                         'when the catch-up it implies is within `reanchor_max_jump_m` and `reanchor_max_jump_deg` '
                         "(the robot's hand then moves, within the motion node's limits, to where the operator's "
                         'hand now maps); otherwise it is re-anchored (no jump)', {'minimum': 0.0}),
    'reanchor_max_jump_m': ('relative mode: the largest catch-up (m) that keeps the anchor', {'minimum': 0.0}),
    'reanchor_max_jump_deg': ('relative mode: the largest catch-up rotation (deg) that keeps the anchor',
                              {'minimum': 0.0}),
}


def parameter_defaults() -> dict:
    """The wrist-mapping parameters of retargeting_node with WristMappingConfig's defaults (ROS types)."""
    d = WristMappingConfig()
    out = {}
    for name, f in PARAMETERS.items():
        v = getattr(d, f)
        out[name] = v if isinstance(v, str) else [float(x) for x in v] if isinstance(v, tuple) else float(v)
    return out


def config_kwargs(parameters: dict) -> dict:
    """WristMappingConfig keyword arguments from parameter values (missing ones keep the defaults)."""
    out = {}
    for name, f in PARAMETERS.items():
        if name in parameters:
            v = parameters[name]
            out[f] = v if isinstance(v, str) else tuple(float(x) for x in v) if isinstance(v, (list, tuple)) \
                else float(v)
    return out


class WristMapper:
    def __init__(self, cfg: WristMappingConfig) -> None:
        self.cfg = cfg
        self.R_bo = rpy_to_matrix(*cfg.operator_to_base_rpy)
        self.R_wr = np.asarray(cfg.wrist_to_root, dtype=float)
        self.lo = None if cfg.workspace_min is None else np.asarray(cfg.workspace_min, dtype=float)
        self.hi = None if cfg.workspace_max is None else np.asarray(cfg.workspace_max, dtype=float)
        self.home = make_transform(rpy_to_matrix(*cfg.home_rpy), self.clamp(np.asarray(cfg.home_position, float)))
        self.last: np.ndarray | None = None
        self._anchor_op: np.ndarray | None = None
        self._anchor_robot: np.ndarray | None = None
        self.anchors = 0
        self.anchors_kept = 0          # resumptions that kept the anchor (short gap, small catch-up)
        self._last_stamp: float | None = None

    def clamp(self, p: np.ndarray) -> np.ndarray:
        return p if self.lo is None else np.minimum(np.maximum(p, self.lo), self.hi)

    def reset(self) -> None:
        self.last = None
        self._anchor_op = None
        self._last_stamp = None

    def anchor(self, T_op_wrist: np.ndarray, T_robot: np.ndarray | None = None) -> None:
        """Relative mode: ``T_op_wrist`` now maps to ``T_robot`` (default: the last target, else home)."""
        self._anchor_op = np.array(T_op_wrist, dtype=float)
        if T_robot is not None:
            self._anchor_robot = np.array(T_robot, dtype=float)
        else:
            self._anchor_robot = self.last.copy() if self.last is not None else self.home.copy()
        self.anchors += 1

    def inverse(self, T_base_root: np.ndarray) -> np.ndarray:
        """The operator wrist pose (4x4, operator frame) that :meth:`map` takes to ``T_base_root``.

        The inverse of the mapping as it stands (relative mode: of the current anchor, which must be
        set); the workspace box is not inverted (a target outside it has no exact preimage: the
        result is the preimage of the unclamped target)."""
        T = np.asarray(T_base_root, dtype=float)
        R, p = project_to_so3(T[:3, :3]), T[:3, 3]
        if self.cfg.mode == 'absolute':
            return make_transform(self.R_bo.T @ R @ self.R_wr.T,
                                  self.R_bo.T @ (p - np.asarray(self.cfg.offset)) / self.cfg.scale)
        if self._anchor_op is None:
            raise ValueError('relative wrist mapping without an anchor has no inverse')
        R0, p0 = self._anchor_op[:3, :3], self._anchor_op[:3, 3]
        Rr0, pr0 = self._anchor_robot[:3, :3], self._anchor_robot[:3, 3]
        return make_transform(project_to_so3(self.R_bo.T @ R @ Rr0.T @ self.R_bo @ R0),
                              p0 + self.R_bo.T @ (p - pr0) / self.cfg.scale)

    def map(self, T_op_wrist: np.ndarray, reanchor: bool = False, stamp: float | None = None) -> np.ndarray:
        """4x4 target pose of the hand root in the base frame; the position always inside the box (if any).

        ``reanchor``: tracking resumes with this frame (relative mode); ``stamp`` (s): its capture
        time, which lets a short gap keep the anchor (see the module doc); without it every
        ``reanchor`` re-anchors."""
        T = np.asarray(T_op_wrist, dtype=float)
        R_ow, p_ow = project_to_so3(T[:3, :3]), T[:3, 3]
        if self.cfg.mode == 'absolute':
            out = make_transform(self.R_bo @ R_ow @ self.R_wr, self.clamp(self.R_bo @ (self.cfg.scale * p_ow)
                                                                          + np.asarray(self.cfg.offset)))
        else:
            if self._anchor_op is None or (reanchor and not self._keep_anchor(self._relative(R_ow, p_ow), stamp)):
                self.anchor(T)
            out = self._relative(R_ow, p_ow)
        if stamp is not None:
            self._last_stamp = float(stamp)
        self.last = out
        return out.copy()

    def _relative(self, R_ow: np.ndarray, p_ow: np.ndarray) -> np.ndarray:
        R0, p0 = self._anchor_op[:3, :3], self._anchor_op[:3, 3]
        Rr0, pr0 = self._anchor_robot[:3, :3], self._anchor_robot[:3, 3]
        p = self.clamp(pr0 + self.cfg.scale * self.R_bo @ (p_ow - p0))
        R = project_to_so3(self.R_bo @ R_ow @ R0.T @ self.R_bo.T @ Rr0)
        return make_transform(R, p)

    def _keep_anchor(self, candidate: np.ndarray, stamp: float | None) -> bool:
        """After a gap: keep the anchor when the gap was short and the catch-up small."""
        if stamp is None or self._last_stamp is None or self.last is None:
            return False
        gap = float(stamp) - self._last_stamp
        if not 0.0 <= gap < self.cfg.reanchor_after_s:
            return False
        jump = float(np.linalg.norm(candidate[:3, 3] - self.last[:3, 3]))
        turn = rotation_angle_deg(candidate[:3, :3], self.last[:3, :3])
        if jump <= self.cfg.reanchor_max_jump_m and turn <= self.cfg.reanchor_max_jump_deg:
            self.anchors_kept += 1
            return True
        return False
