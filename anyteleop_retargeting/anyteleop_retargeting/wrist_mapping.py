"""Operator wrist pose -> target pose of the robot hand's root link in the robot base frame (no rclpy).

    R_bo, s, offset, box          operator->base rotation, workspace scale, offset, workspace box
    R_wr                          the hand root frame's rotation in the human wrist frame

absolute mode:  p = clamp(R_bo (s p_ow) + offset),   R = R_bo R_ow R_wr
relative mode:  at an anchor (the first frame, and whenever tracking resumes) remember the operator
                wrist (p0, R0) and the robot target at that moment (the last target, or the home pose);
                then p = clamp(p_r0 + s R_bo (p_ow - p0)),  R = (R_bo R_ow R0^T R_bo^T) R_r0,
                so the robot does not jump when tracking resumes.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from anyteleop_bringup.transforms import make_transform, project_to_so3, rpy_to_matrix


@dataclass
class WristMappingConfig:
    mode: str = 'relative'
    operator_to_base_rpy: tuple = (-np.pi / 2, 0.0, np.pi / 2)   # base x = -cam z, y = cam x, z = -cam y
    offset: tuple = (0.4, 0.0, 0.4)
    scale: float = 1.0
    workspace_min: tuple = (0.15, -0.5, 0.05)
    workspace_max: tuple = (0.75, 0.5, 0.8)
    home_position: tuple = (0.4, 0.0, 0.4)
    home_rpy: tuple = (0.0, np.pi / 2, 0.0)
    wrist_to_root: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        if self.mode not in ('relative', 'absolute'):
            raise ValueError(f"wrist mapping mode must be 'relative' or 'absolute', got {self.mode!r}")
        if not self.scale > 0:
            raise ValueError(f'workspace scale must be > 0, got {self.scale}')
        for name in ('operator_to_base_rpy', 'offset', 'workspace_min', 'workspace_max', 'home_position', 'home_rpy'):
            v = getattr(self, name)
            if len(v) != 3 or not np.all(np.isfinite(np.asarray(v, dtype=float))):
                raise ValueError(f'{name} must be 3 finite numbers, got {list(v)}')
        if np.any(np.asarray(self.workspace_min) > np.asarray(self.workspace_max)):
            raise ValueError(f'workspace_min {list(self.workspace_min)} exceeds workspace_max '
                             f'{list(self.workspace_max)}')


class WristMapper:
    def __init__(self, cfg: WristMappingConfig) -> None:
        self.cfg = cfg
        self.R_bo = rpy_to_matrix(*cfg.operator_to_base_rpy)
        self.R_wr = np.asarray(cfg.wrist_to_root, dtype=float)
        self.lo = np.asarray(cfg.workspace_min, dtype=float)
        self.hi = np.asarray(cfg.workspace_max, dtype=float)
        self.home = make_transform(rpy_to_matrix(*cfg.home_rpy), self.clamp(np.asarray(cfg.home_position, float)))
        self.last: np.ndarray | None = None
        self._anchor_op: np.ndarray | None = None
        self._anchor_robot: np.ndarray | None = None
        self.anchors = 0

    def clamp(self, p: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(p, self.lo), self.hi)

    def reset(self) -> None:
        self.last = None
        self._anchor_op = None

    def anchor(self, T_op_wrist: np.ndarray) -> None:
        self._anchor_op = np.array(T_op_wrist, dtype=float)
        self._anchor_robot = self.last.copy() if self.last is not None else self.home.copy()
        self.anchors += 1

    def map(self, T_op_wrist: np.ndarray, reanchor: bool = False) -> np.ndarray:
        """4x4 target pose of the hand root in the base frame; the position always inside the box."""
        T = np.asarray(T_op_wrist, dtype=float)
        R_ow, p_ow = project_to_so3(T[:3, :3]), T[:3, 3]
        if self.cfg.mode == 'absolute':
            out = make_transform(self.R_bo @ R_ow @ self.R_wr, self.clamp(self.R_bo @ (self.cfg.scale * p_ow)
                                                                          + np.asarray(self.cfg.offset)))
        else:
            if reanchor or self._anchor_op is None:
                self.anchor(T)
            R0, p0 = self._anchor_op[:3, :3], self._anchor_op[:3, 3]
            Rr0, pr0 = self._anchor_robot[:3, :3], self._anchor_robot[:3, 3]
            p = self.clamp(pr0 + self.cfg.scale * self.R_bo @ (p_ow - p0))
            R = project_to_so3(self.R_bo @ R_ow @ R0.T @ self.R_bo.T @ Rr0)
            out = make_transform(R, p)
        self.last = out
        return out.copy()
