"""The robot state one IK step linearises around (pure Python, no rclpy).

``Configuration(robot, q)`` runs forward kinematics and the joint Jacobians
once; tasks and limits read frame poses and Jacobians from it, expressed in
the robot base frame (the frame of the wrist targets).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from anyteleop_motion.model import RobotModel


class Configuration:
    def __init__(self, robot: RobotModel, q: np.ndarray, data: pin.Data | None = None) -> None:
        self.robot = robot
        self.q = np.asarray(q, dtype=float).copy()
        self.data = data or robot.model.createData()
        pin.computeJointJacobians(robot.model, self.data, self.q)   # also forward kinematics
        pin.updateFramePlacements(robot.model, self.data)
        self._R_bw = robot.T_base_world[:3, :3]
        self._jacobians: dict[int, np.ndarray] = {}

    def frame_pose(self, frame_id: int) -> np.ndarray:
        """4x4 pose of a frame in the base frame."""
        return self.robot.T_base_world @ self.data.oMf[frame_id].homogeneous

    def frame_jacobian(self, frame_id: int) -> np.ndarray:
        """6 x nq Jacobian of the frame: [linear velocity of its origin; angular velocity], base axes.

        Computed once per frame and configuration; the array is shared, do not modify it."""
        J6 = self._jacobians.get(frame_id)
        if J6 is None:
            J = pin.getFrameJacobian(self.robot.model, self.data, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            R = self._R_bw
            J6 = np.empty_like(J)
            J6[:3] = R @ J[:3]
            J6[3:] = R @ J[3:]
            self._jacobians[frame_id] = J6
        return J6
