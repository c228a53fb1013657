"""RobotModel: joint split, limits, home, mimic joints, base-frame kinematics."""
from __future__ import annotations

import numpy as np
import pytest

from anyteleop_core.robots import load_robot_config
from anyteleop_motion.model import RobotModel

ROBOTS = ['ur5_allegro', 'ur10_allegro', 'xarm7_allegro', 'panda_gripper', 'iiwa_inspire', 'floating_allegro']


@pytest.fixture(scope='module', params=ROBOTS)
def model(request):
    return RobotModel(load_robot_config(request.param))


def test_arm_joints_are_exactly_the_joints_that_move_the_hand_root(model):
    q = model.home
    T = model.ee_pose(q)
    for i in range(model.nq):
        dq = np.zeros(model.nq)
        dq[i] = 1e-3
        moved = np.abs(model.ee_pose(q + dq) - T).max() > 1e-9
        assert moved == (not model.is_hand[i]), model.joint_names[i]


def test_limits_and_home(model):
    assert np.all(model.lower < model.lower_cmd) and np.all(model.upper_cmd < model.upper)
    assert np.all(model.lower_cmd <= model.home) and np.all(model.home <= model.upper_cmd)
    for arr in (model.v_max, model.a_max, model.j_max):
        assert np.all(np.isfinite(arr)) and np.all(arr > 0)


def test_panda_finger_mimic():
    m = RobotModel(load_robot_config('panda_gripper'))
    assert m.hand_joints == ['panda_finger_joint1', 'panda_finger_joint2']
    (mm,) = m.mimics
    assert m.joint_names[mm.follower] == 'panda_finger_joint2' and m.joint_names[mm.leader] == 'panda_finger_joint1'
    q = m.home.copy()
    q[mm.leader] = 0.02
    assert m.apply_mimic(q)[mm.follower] == pytest.approx(0.02)


def test_floating_hand_base_frame():
    m = RobotModel(load_robot_config('floating_allegro'))
    assert m.arm_joints == ['float_x', 'float_y', 'float_z', 'float_roll', 'float_pitch', 'float_yaw']
    q = m.home.copy()
    q[:3] = [0.1, -0.2, 0.3]
    T = m.ee_pose(q)
    assert np.allclose(T[:3, 3], [0.1, -0.2, 0.3])
    assert np.allclose(T[:3, 2], [1, 0, 0], atol=1e-9)   # mounted with the fingers forward at zero angles
