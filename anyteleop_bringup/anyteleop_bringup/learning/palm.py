"""The robot hand's palm from measured joints, for observations relative to it.

The palm is the motion generator's hand root (the robot config's ``ee_link``, the frame of the wrist
target), by forward kinematics of the measured joint positions, in the robot's base frame. Training
(:mod:`.train`, from the exported joint positions) and evaluation (:mod:`.evaluate`, from the sim's)
compute it with the same :class:`PalmKinematics`:

* ``palm_pose``: the palm's pose (x y z qx qy qz qw, base frame);
* ``objects_from_palm``: every object's position minus the palm's (base frame), 3 per object: where the
  can and the target are seen from the hand.
"""
from __future__ import annotations

import numpy as np

from anyteleop_core.robots import load_robot_config
from anyteleop_core.scenes import load_scene
from anyteleop_core.transforms import canonical_quat, matrix_to_quat
from anyteleop_motion.model import RobotModel

#: observations computed from the joint positions and the object poses (not streams of the export)
DERIVED_OBS = ('palm_pose', 'objects_from_palm')


class PalmKinematics:
    """Forward kinematics of one scene robot, its joints given in ``joint_names`` order (joint_states')."""

    def __init__(self, scene: str, joint_names, robot_ns: str = 'robot0') -> None:
        spec = load_scene(scene).robot(robot_ns.strip('/'))
        self.model = RobotModel(load_robot_config(spec.robot))
        names = list(joint_names)
        self.index = [names.index(n) for n in self.model.joint_names]
        self.T_base_world = np.linalg.inv(spec.base.matrix())

    def palm(self, q) -> np.ndarray:
        """4x4 pose of the palm in the base frame for joint positions ``q`` (``joint_names`` order)."""
        return self.model.ee_pose(np.asarray(q, float)[self.index])

    def observation(self, key: str, q, object_poses) -> np.ndarray:
        """A :data:`DERIVED_OBS` value for one frame (``object_poses``: 7 per object, world frame)."""
        T = self.palm(q)
        if key == 'palm_pose':
            return np.r_[T[:3, 3], canonical_quat(matrix_to_quat(T[:3, :3]))]
        if key == 'objects_from_palm':
            p = np.asarray(object_poses, float).reshape(-1, 7)[:, :3]
            p_base = p @ self.T_base_world[:3, :3].T + self.T_base_world[:3, 3]
            return (p_base - T[:3, 3]).reshape(-1)
        raise KeyError(f'no derived observation {key!r} (have: {", ".join(DERIVED_OBS)})')

    def observations(self, key: str, joint_positions, object_poses) -> np.ndarray:
        """:meth:`observation` for every frame (rows of ``joint_positions`` and ``object_poses``)."""
        return np.array([self.observation(key, q, o) for q, o in zip(joint_positions, object_poses)])
