"""IK tasks: Jacobians match finite differences, a QP step descends, the posture stays in the null space."""
from __future__ import annotations

import numpy as np
import pytest

from anyteleop_core.transforms import so3_exp
from anyteleop_motion.configuration import Configuration
from anyteleop_motion.solve_ik import solve_ik
from anyteleop_motion.tasks import DampingTask, FramePoseTask, PostureTask


@pytest.fixture(scope='module', params=['ur5_allegro', 'xarm7_allegro', 'floating_allegro'])
def gen(request, cached_generator):
    return cached_generator(request.param)


def test_frame_jacobian_matches_finite_differences(gen):
    m = gen.robot
    rng = np.random.default_rng(0)
    q = m.clip(m.home + rng.normal(0, 0.3, m.nq))
    conf = Configuration(m, q)
    J = conf.frame_jacobian(m.ee_frame)
    T = conf.frame_pose(m.ee_frame)
    h = 1e-6
    for i in range(m.nq):
        dq = np.zeros(m.nq)
        dq[i] = h
        T2 = Configuration(m, q + dq).frame_pose(m.ee_frame)
        v = (T2[:3, 3] - T[:3, 3]) / h
        w = (T2[:3, :3] @ T[:3, :3].T - np.eye(3)) / h
        assert np.allclose(J[:3, i], v, atol=1e-5)
        assert np.allclose(J[3:, i], [w[2, 1], w[0, 2], w[1, 0]], atol=1e-5)


def test_pose_error_and_one_step_descent(gen):
    m = gen.robot
    conf = Configuration(m, m.home)
    task = FramePoseTask(m.ee_frame, 1.0, 0.3)
    T = conf.frame_pose(m.ee_frame)
    target = T.copy()
    target[:3, 3] += [0.02, -0.03, 0.01]
    target[:3, :3] = so3_exp([0.05, 0.0, -0.05]) @ T[:3, :3]
    task.set_target(target)
    e0 = task.error(conf)
    assert np.allclose(e0[:3], [0.02, -0.03, 0.01])
    assert np.allclose(e0[3:], [0.05, 0.0, -0.05], atol=1e-9)
    tasks = [task.compute(conf), DampingTask(m.nq, 1e-6).compute(conf)]
    big = np.full(m.nq, 10.0)
    res = solve_ik(tasks, m.nq, 0.0, 0.0, [(-big, big)])
    assert res.solved
    conf1 = Configuration(m, m.home + res.dq)
    e1 = task.error(conf1)
    assert np.linalg.norm(e1) < 0.1 * np.linalg.norm(e0)
    res2 = solve_ik([task.compute(conf1), DampingTask(m.nq, 1e-6).compute(conf1)], m.nq, 0.0, 0.0, [(-big, big)])
    e2 = task.error(Configuration(m, conf1.q + res2.dq))
    assert np.linalg.norm(e2) < 0.1 * np.linalg.norm(e1) ** 2 / np.linalg.norm(e0) + 1e-6   # quadratic


def test_nullspace_posture_does_not_move_the_wrist(gen):
    m = gen.robot
    conf = Configuration(m, m.clip(m.home + 0.1))
    pose = FramePoseTask(m.ee_frame, 1.0, 0.3)
    pose.set_target(conf.frame_pose(m.ee_frame))
    Jw, _ = pose.compute(conf)
    post = PostureTask(m.arm_idx, m.nq, 1.0)
    post.set_target(m.home[m.arm_idx] + 0.3)
    Jp, ep = post.compute(conf, nullspace_of=Jw)
    step = Jp.T @ ep                        # the posture's steepest-descent direction
    assert np.linalg.norm(Jw @ step) < 1e-2 * np.linalg.norm(ep) + 1e-9
    if len(m.arm_idx) > 6:                  # a redundant arm: the posture still moves the elbow
        n = np.linalg.svd(Jw[:, m.arm_idx])[2][-1]         # the self-motion direction
        post.set_target(conf.q[m.arm_idx] + 0.3 * n)
        Jp, ep = post.compute(conf, nullspace_of=Jw)
        assert np.linalg.norm(Jp.T @ ep) > 0.25
