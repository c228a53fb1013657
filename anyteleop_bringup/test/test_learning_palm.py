"""learning.palm: the palm seen by training (exported joint positions) and by evaluation (the sim's) is the
motion generator's hand root, whatever the order the joints are given in; objects_from_palm is where the
objects are seen from it, in the robot's base frame."""
import numpy as np

from anyteleop_bringup.learning.palm import PalmKinematics
from anyteleop_core.scenes import load_scene
from anyteleop_motion.generator import MotionGenerator
from anyteleop_sim_bridge.simulation import Simulation


def test_the_palm_is_the_motion_generators_hand_root_in_any_joint_order():
    sim = Simulation(load_scene('relocate'), seed=3)
    try:
        robot = next(iter(sim.robots))
        sr = sim.robots[robot]
        gen = MotionGenerator(sr.cfg, scene=sim.spec, scene_robot=robot)
        q_sim = np.asarray(sr.state()[0], float)
        names = list(sr.joint_names)
        q_gen = q_sim[[names.index(n) for n in gen.joint_names]]
        want = gen.robot.ee_pose(q_gen)
        perm = np.random.default_rng(0).permutation(len(names))
        kin = PalmKinematics('relocate', [names[i] for i in perm], robot)
        np.testing.assert_allclose(kin.palm(q_sim[perm]), want, atol=1e-12)
        poses = sim.object_poses()
        rows = np.concatenate([np.r_[poses[n][0], poses[n][1]] for n in poses])
        seen = kin.observation('objects_from_palm', q_sim[perm], rows).reshape(-1, 3)
        T_base_world = np.linalg.inv(load_scene('relocate').robot(robot).base.matrix())
        for i, n in enumerate(poses):
            np.testing.assert_allclose(seen[i], (T_base_world @ np.r_[poses[n][0], 1.0])[:3] - want[:3, 3],
                                       atol=1e-12)
        pose = kin.observation('palm_pose', q_sim[perm], rows)
        assert pose.shape == (7,) and pose[6] >= 0 and np.allclose(pose[:3], want[:3, 3])
        many = kin.observations('objects_from_palm', np.stack([q_sim[perm]] * 3), np.stack([rows] * 3))
        assert many.shape == (3, 3 * len(poses)) and np.allclose(many[0], seen.reshape(-1))
    finally:
        sim.close()
