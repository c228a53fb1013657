"""IK tasks: each one a weighted least-squares residual ``|J dq - e|^2`` on the step dq.

A task returns ``(J, e)`` already multiplied by the square root of its cost,
so the QP objective is the plain sum of ``|J dq - e|^2`` over tasks.
"""
from __future__ import annotations

import numpy as np

from anyteleop_core.transforms import so3_log

from anyteleop_motion.configuration import Configuration


class FramePoseTask:
    """Drive a frame (the hand root) to a target pose given in the base frame.

    Residual: position error (m, base axes) weighted by ``position_cost`` and
    orientation error ``log(R_target R^T)`` (rad, base axes) weighted by
    ``orientation_cost``; linearised with the frame Jacobian.
    """

    def __init__(self, frame_id: int, position_cost: float, orientation_cost: float) -> None:
        self.frame_id = frame_id
        self.position_cost = position_cost
        self.orientation_cost = orientation_cost
        self.target: np.ndarray | None = None

    def set_target(self, T: np.ndarray | None) -> None:
        self.target = None if T is None else np.asarray(T, dtype=float).copy()

    def error(self, conf: Configuration) -> np.ndarray:
        """6-vector [position error; rotation vector error] in base axes (target minus current)."""
        T = conf.frame_pose(self.frame_id)
        e = np.empty(6)
        e[:3] = self.target[:3, 3] - T[:3, 3]
        e[3:] = so3_log(self.target[:3, :3] @ T[:3, :3].T)
        return e

    def compute(self, conf: Configuration) -> tuple[np.ndarray, np.ndarray]:
        J = conf.frame_jacobian(self.frame_id)
        e = self.error(conf)
        w = np.sqrt(np.array([self.position_cost] * 3 + [self.orientation_cost] * 3))
        return w[:, None] * J, w * e


class PostureTask:
    """Pull some joints towards target positions: ``dq_i -> target_i - q_i``.

    With ``nullspace_of`` (a 6 x nq Jacobian, usually the wrist task's), the
    residual is projected into that Jacobian's (damped) null space so the
    posture never competes with the wrist pose.
    """

    def __init__(self, indices: np.ndarray, nq: int, cost: float) -> None:
        self.indices = np.asarray(indices, dtype=int)
        self.nq = nq
        self.cost = cost
        self.target = np.zeros(len(self.indices))

    def set_target(self, target: np.ndarray) -> None:
        self.target = np.asarray(target, dtype=float).copy()

    def compute(self, conf: Configuration, nullspace_of: np.ndarray | None = None,
                damping: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
        S = np.zeros((len(self.indices), self.nq))
        S[np.arange(len(self.indices)), self.indices] = 1.0
        e = self.target - conf.q[self.indices]
        w = np.sqrt(self.cost)
        if nullspace_of is not None:
            Js = nullspace_of[:, self.indices]
            # N = I - J^T (J J^T + damping I)^-1 J on the selected joints
            N = np.eye(len(self.indices)) - Js.T @ np.linalg.solve(Js @ Js.T + damping * np.eye(Js.shape[0]), Js)
            return w * (N @ S), w * (N @ e)
        return w * S, w * e


class DampingTask:
    """Tikhonov regularisation ``cost * |dq|^2`` (keeps the QP strictly convex)."""

    def __init__(self, nq: int, cost: float) -> None:
        self.nq = nq
        self.cost = cost

    def compute(self, conf: Configuration) -> tuple[np.ndarray, np.ndarray]:
        return np.sqrt(self.cost) * np.eye(self.nq), np.zeros(self.nq)
