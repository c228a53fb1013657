"""Inverse kinematics of a scene robot on its own kinematic pybullet client (no rclpy).

Used by the scripted task solvers (and nothing on the teleop path): a copy of
the robot's composed URDF at the same base pose in a separate DIRECT client,
so IK never disturbs the simulated state. Damped least squares on pybullet's
Jacobians over the arm (or floating-base) joints, with joint-limit clamping.
"""
from __future__ import annotations

import numpy as np
import pybullet as pb

from anyteleop_core.robots import composed_urdf_path
from anyteleop_core.transforms import quat_to_matrix, so3_log

from anyteleop_sim_bridge.sim_robot import SimRobot, quiet_stdout


class ArmIK:
    """Position + orientation IK of one link over the non-hand joints of a SimRobot."""

    def __init__(self, robot: SimRobot, damping: float = 0.05) -> None:
        self.robot = robot
        self.client = pb.connect(pb.DIRECT)
        with quiet_stdout():
            self.body = pb.loadURDF(str(composed_urdf_path(robot.cfg)), robot.base_xyz.tolist(),
                                    robot.base_quat.tolist(), useFixedBase=True, physicsClientId=self.client)
        self.joint_indices = robot.joint_indices.tolist()
        self.active = np.flatnonzero(robot.groups != 'hand')
        self.damping = damping
        self._set_q: np.ndarray | None = None

    def close(self) -> None:
        if self.client >= 0:
            pb.disconnect(self.client)
            self.client = -1

    def _set(self, q: np.ndarray) -> None:
        """Put the kinematic copy at ``q``, touching only the joints that changed."""
        q = np.asarray(q, dtype=float)
        changed = range(len(q)) if self._set_q is None else np.flatnonzero(q != self._set_q)
        for i in changed:
            pb.resetJointState(self.body, self.joint_indices[i], float(q[i]), physicsClientId=self.client)
        self._set_q = q.copy()

    def fk(self, q: np.ndarray, link: str) -> tuple[np.ndarray, np.ndarray]:
        """World position and rotation matrix of ``link`` at joint positions ``q`` (all robot joints)."""
        self._set(q)
        s = pb.getLinkState(self.body, self.robot.link_index(link), computeForwardKinematics=True,
                            physicsClientId=self.client)
        return np.array(s[4]), quat_to_matrix(np.array(s[5]))

    def solve(self, link: str, position, rotation: np.ndarray | None, q_init: np.ndarray,
              iterations: int = 60, tol_pos: float = 5e-4, tol_rot: float = 2e-3,
              max_step: float = 0.2, rest: np.ndarray | None = None,
              rest_gain: float = 0.1) -> tuple[np.ndarray, float, float]:
        """Joint positions reaching ``position`` (and ``rotation``, a 3x3, if given) from ``q_init``.

        Returns (q, position error m, rotation error rad) of the best iterate.
        Only the arm / floating joints move; hand joints keep ``q_init``. With
        ``rest`` (all robot joints), the null space pulls towards that posture.
        """
        q = np.array(q_init, dtype=float)
        lo, hi = self.robot.lower, self.robot.upper
        target = np.asarray(position, dtype=float)
        link_idx = self.robot.link_index(link)
        best = (q.copy(), np.inf, np.inf)
        for _ in range(iterations):
            p, R = self.fk(q, link)
            e_pos = target - p
            e_rot = so3_log(rotation @ R.T) if rotation is not None else np.zeros(3)
            ep, er = float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))
            if ep + 0.1 * er < best[1] + 0.1 * best[2]:
                best = (q.copy(), ep, er)
            if ep < tol_pos and er < tol_rot:
                break
            zeros = [0.0] * len(q)
            jl, ja = pb.calculateJacobian(self.body, link_idx, [0.0, 0.0, 0.0], q.tolist(), zeros, zeros,
                                          physicsClientId=self.client)
            J = np.vstack([np.array(jl), np.array(ja)])[:, self.active] if rotation is not None \
                else np.array(jl)[:, self.active]
            err = np.concatenate([e_pos, e_rot]) if rotation is not None else e_pos
            JJt = J @ J.T + self.damping ** 2 * np.eye(J.shape[0])
            dq = J.T @ np.linalg.solve(JJt, err)
            if rest is not None:
                # an exact null-space projector (the damped one would leak into the task)
                null = np.eye(len(self.active)) - np.linalg.pinv(J, rcond=1e-3) @ J
                dq += null @ (rest_gain * (np.asarray(rest)[self.active] - q[self.active]))
            n = np.abs(dq).max()
            if n > max_step:
                dq *= max_step / n
            q[self.active] = np.clip(q[self.active] + dq, lo[self.active], hi[self.active])
        return best
