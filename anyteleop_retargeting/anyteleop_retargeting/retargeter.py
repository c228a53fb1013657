"""The retargeting pipeline of one robot hand: config -> model -> optimiser -> filter (no rclpy).

    rt = Retargeter.from_file('config/retargeting/allegro_right.yaml')
    out = rt.retarget(keypoints_wrist, handedness='right')   # None when the input is rejected
    out.q, rt.joint_names                                  # every joint of the URDF, mimic joints included

The keypoints are in the wrist frame of ``anyteleop_core.hand``. An
operator hand of the other side than the robot hand (``hand.side``) is
mirrored (``mirror_keypoints``), then rotated into the robot root frame
(``hand.wrist_to_root_rpy``). The optimiser is warm-started from its own last
(unfiltered) solution; the low-pass filter acts on the output only.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from anyteleop_core.hand import check_handedness, mirror_keypoints
from anyteleop_retargeting.config import ConfigError, RetargetingConfig, load_config
from anyteleop_retargeting.filters import LowPassFilter
from anyteleop_retargeting.input_check import KeypointValidator
from anyteleop_retargeting.kinematics import HandModel, JointMap, KinematicsError
from anyteleop_retargeting.losses import make_loss
from anyteleop_retargeting.optimizers import (DexPilotOptimizer, DistanceOptimizer, Optimizer,
                                              OptimizerResult, PositionOptimizer, VectorOptimizer)
from anyteleop_retargeting.solver import SolverOptions


@dataclass
class RetargetOutput:
    q: np.ndarray              # filtered joint targets (URDF joint order), inside the limits
    q_raw: np.ndarray          # the optimiser's solution before the filter
    cost: float
    error_m: float             # mean residual norm (m)
    iterations: int
    solve_ms: float


def build_optimizer(cfg: RetargetingConfig, hand: HandModel, joint_map: JointMap) -> Optimizer:
    loss = make_loss(cfg.loss, cfg.huber_delta)
    solver = SolverOptions(**cfg.solver)
    if cfg.type == 'vector':
        return VectorOptimizer(hand, joint_map, cfg.origin_links, cfg.task_links, cfg.human_indices, loss,
                               cfg.smoothness, cfg.scaling, cfg.weights, solver)
    if cfg.type == 'position':
        return PositionOptimizer(hand, joint_map, cfg.links, cfg.human_indices, loss, cfg.smoothness,
                                 cfg.scaling, cfg.offset, cfg.weights, solver)
    if cfg.type == 'dexpilot':
        return DexPilotOptimizer(hand, joint_map, cfg.wrist_link, cfg.fingertip_links, loss, cfg.smoothness,
                                 cfg.scaling, cfg.human_fingertips, cfg.project_dist, cfg.escape_dist,
                                 cfg.eta1, cfg.eta2, solver=solver)
    if cfg.type == 'distance':
        return DistanceOptimizer(hand, joint_map, cfg.link_pairs, cfg.human_pairs, loss, cfg.smoothness,
                                 cfg.scaling, cfg.distance_offset, solver)
    raise ConfigError(f'{cfg.source}: optimizer.type: unknown {cfg.type!r}')


class Retargeter:
    def __init__(self, cfg: RetargetingConfig) -> None:
        self.config = cfg
        try:
            self.hand = HandModel(cfg.urdf, cfg.add_dummy_free_joint)
            for name, (parent, xyz) in cfg.extra_links.items():
                self.hand.add_link(name, parent, xyz)
            if cfg.root_link is not None:
                self.hand.frame_id(cfg.root_link)
            self.joint_map = JointMap(self.hand, cfg.target_joints, cfg.fixed_joints,
                                      use_mimic=not cfg.ignore_mimic_joint, has_joint_limits=cfg.has_joint_limits)
            self.optimizer = build_optimizer(cfg, self.hand, self.joint_map)
        except KinematicsError as e:
            raise ConfigError(f'{cfg.source}: {e}') from e
        self.filter = LowPassFilter(cfg.low_pass_alpha)
        self.validator = KeypointValidator(cfg.min_palm_length_m, cfg.max_palm_length_m, cfg.max_extent_m)
        self._R = np.asarray(cfg.wrist_to_root, dtype=float)   # root axes in wrist coordinates
        self.reset()

    @classmethod
    def from_file(cls, path: str | Path, urdf_dir: str | Path | None = None) -> 'Retargeter':
        return cls(load_config(path, urdf_dir))

    @property
    def joint_names(self) -> list[str]:
        return list(self.hand.joint_names)

    @property
    def side(self) -> str:
        return self.config.side

    def reset(self, q: np.ndarray | None = None) -> None:
        """Restart the sequence: warm start from ``q`` (default: the middle of the joint ranges)."""
        self.x_prev = self.joint_map.x_middle() if q is None else self.joint_map.x_of(q)
        self.filter.reset()
        self.optimizer.reset()

    def to_root_frame(self, keypoints_wrist: np.ndarray, handedness: str = 'right') -> np.ndarray:
        kp = np.asarray(keypoints_wrist, dtype=float).reshape(21, 3)
        if check_handedness(handedness) != self.config.side:
            kp = mirror_keypoints(kp)
        return kp @ self._R

    def retarget(self, keypoints_wrist: np.ndarray, handedness: str = 'right') -> RetargetOutput:
        """One frame. Raises ValueError naming the reason for an unusable hand (see :meth:`check`)."""
        reason = self.validator.check(keypoints_wrist)
        if reason is not None:
            raise ValueError(reason)
        kp = self.to_root_frame(keypoints_wrist, handedness)
        t0 = time.perf_counter()
        res: OptimizerResult = self.optimizer.solve(kp, self.x_prev)
        ms = (time.perf_counter() - t0) * 1e3
        if not np.all(np.isfinite(res.x)):           # never propagate a broken solve
            raise ValueError('solver_failed')
        self.x_prev = res.x
        q = np.clip(self.filter(res.q), self.joint_map.q_lower, self.joint_map.q_upper)
        return RetargetOutput(q, res.q, res.cost, res.error_m, res.iterations, ms)

    def check(self, keypoints_wrist) -> str | None:
        return self.validator.check(keypoints_wrist)
