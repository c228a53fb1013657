"""The authored hand URDFs simulate stably in pybullet (real physics, position control)."""
import numpy as np
import pybullet as pb
import pytest

from anyteleop_core.robots import load_registry, project_root
from anyteleop_retargeting.kinematics import HandModel, JointMap

AUTHORED = ['inspire_right', 'inspire_left', 'leap_right', 'leap_left', 'dclaw', 'parallel_gripper']


@pytest.mark.parametrize('name', AUTHORED)
def test_hand_holds_a_pose_stably(name):
    path = project_root() / 'robots' / 'hands' / f'{name}.urdf'
    hand = HandModel(path)
    jm = JointMap(hand)
    target = jm.q_of(jm.x_lower + 0.6 * (jm.x_upper - jm.x_lower))   # mimic joints coupled
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -9.81, physicsClientId=cid)
        body = pb.loadURDF(str(path), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        index = {pb.getJointInfo(body, j, physicsClientId=cid)[1].decode(): j
                 for j in range(pb.getNumJoints(body, physicsClientId=cid))}
        joints = [index[n] for n in hand.joint_names]
        for j, q in zip(joints, target):
            pb.setJointMotorControl2(body, j, pb.POSITION_CONTROL, targetPosition=float(q), force=5.0,
                                     physicsClientId=cid)
        root0, _ = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        for _ in range(480):                                          # 2 s at 240 Hz
            pb.stepSimulation(physicsClientId=cid)
        states = pb.getJointStates(body, joints, physicsClientId=cid)
        pos = np.array([s[0] for s in states])
        vel = np.array([s[1] for s in states])
        assert np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))
        assert np.max(np.abs(vel)) < 0.05, f'{name} still moving: {vel}'
        assert np.max(np.abs(pos - target)) < 0.05, f'{name} did not reach the pose: {pos - target}'
        root_pos, _ = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        assert np.allclose(root_pos, root0, atol=1e-6)      # fixed base stays put
        for link in range(pb.getNumJoints(body, physicsClientId=cid)):   # (a fixed base reports 0)
            assert pb.getDynamicsInfo(body, link, physicsClientId=cid)[0] > 0     # every link has mass
    finally:
        pb.disconnect(cid)


def test_registry_lists_every_authored_hand_with_its_config():
    reg = load_registry()
    for name in AUTHORED:
        spec = reg.hand(name)
        assert spec.urdf.exists() and spec.retargeting is not None and spec.retargeting.exists()
        assert spec.root_link in HandModel(spec.urdf).link_names
