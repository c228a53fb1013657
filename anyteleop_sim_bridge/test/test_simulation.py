"""The pybullet scene: tracking, stability, reset, randomisation, two robots, task success tests."""
import math

import numpy as np
import pybullet as pb
import pytest

from anyteleop_core.transforms import matrix_to_quat, rpy_to_matrix
from anyteleop_sim_bridge.commands import JointCommand, Rejection, TrajectoryPoint
from anyteleop_core.scenes import load_scene, parse_scene
from anyteleop_sim_bridge.simulation import Simulation

#: Stated tracking bounds (rad / m), measured 2.6e-5 (arm) and 1.5e-4 (hand) with gravity, no contact.
ARM_TRACKING_BOUND = 1e-3
HAND_TRACKING_BOUND = 2e-3


def _single(robot, z=0.0):
    spec = parse_scene({'robots': [{'name': 'r', 'robot': robot, 'base': {'xyz': [0, 0, z]}}]}, name='t')
    return Simulation(spec)


def _stream(sim, name, ref, seconds, rate=120.0):
    """Command ref(t) as a stream of one-point trajectories (as the motion node does); return |q - ref|."""
    r = sim.robots[name]
    t0 = sim.time
    per = int(round(1 / (rate * sim.dt)))
    errors = []
    for _ in range(int(seconds * rate)):
        t = sim.time - t0
        res = sim.command(name, r.joint_names, [TrajectoryPoint(1 / rate, ref(t + 1 / rate).tolist())])
        assert isinstance(res, JointCommand)
        for _ in range(per):
            sim.step()
            q, _, _ = r.state()
            errors.append(np.abs(q - ref(sim.time - t0)))
    return np.array(errors)


@pytest.mark.parametrize('robot, z', [('ur5_allegro', 0.0), ('floating_allegro', 0.5)])
def test_commanded_trajectories_are_tracked(robot, z):
    sim = _single(robot, z)
    try:
        r = sim.robots['r']
        hand = r.groups == 'hand'
        mid = r.home.copy()
        mid[hand] = np.clip(mid[hand], r.lower[hand] + 0.45, r.upper[hand] - 0.45)
        amp = np.where(hand, 0.4, np.where(r.groups == 'float', 0.1, 0.3))
        freq = np.where(hand, 1.0, 0.5)

        def ref(t):
            return mid + amp * np.sin(2 * np.pi * freq * t)
        sim.command('r', r.joint_names, [TrajectoryPoint(0.5, ref(0.0).tolist())])
        sim.step(240)
        err = _stream(sim, 'r', ref, 3.0)[60:]
        assert np.all(np.isfinite(err))
        assert err[:, ~hand].max() < ARM_TRACKING_BOUND
        assert err[:, hand].max() < HAND_TRACKING_BOUND
    finally:
        sim.close()


def test_allegro_hand_is_stable_at_rest_and_under_full_closure():
    sim = _single('ur5_allegro')
    try:
        r = sim.robots['r']
        sim.step(480)
        q, dq, _ = r.state()
        assert np.all(np.isfinite(q)) and np.abs(dq).max() < 1e-2
        hand = [n for n, g in zip(r.joint_names, r.groups) if g == 'hand']
        upper = r.upper[r.groups == 'hand']
        sim.command('r', hand, [TrajectoryPoint(0.5, upper.tolist())])
        sim.step(480)
        q, dq, _ = r.state()
        assert np.all(np.isfinite(q)) and np.abs(dq).max() < 1e-2
        assert np.abs(q[r.groups == 'hand'] - upper).max() < 0.02
    finally:
        sim.close()


def test_bad_commands_are_rejected_and_leave_the_targets_alone():
    sim = _single('ur5_allegro')
    try:
        r = sim.robots['r']
        before = r.target
        for names, pts, reason in [
            (['nope'], [TrajectoryPoint(0, [0.0])], 'unknown_joint'),
            (r.joint_names, [TrajectoryPoint(0, [0.0] * 3)], 'wrong_length'),
            (r.joint_names[:2], [TrajectoryPoint(0, [0.0, math.nan])], 'non_finite'),
        ]:
            res = sim.command('r', names, pts)
            assert isinstance(res, Rejection) and res.reason == reason
        sim.step(10)
        assert np.allclose(r.target, before)
        res = sim.command('r', r.joint_names[:1], [TrajectoryPoint(0, [100.0])])
        assert isinstance(res, JointCommand) and res.clamped == 1
        sim.step(2)
        assert r.target[0] == pytest.approx(r.upper[0])
    finally:
        sim.close()


def _snapshot(sim):
    robots = {n: r.state()[0] for n, r in sim.robots.items()}
    return robots, sim.object_poses()


def test_reset_restores_the_initial_state():
    sim = Simulation(load_scene('relocate'), seed=3)
    try:
        robots0, poses0 = _snapshot(sim)
        r = sim.robots['robot0']
        sim.command('robot0', r.joint_names[:3], [TrajectoryPoint(0.3, (r.home[:3] + 0.3).tolist())])
        sim.set_object_pose('can', [0.3, 0.3, 0.3])
        sim.step(240)
        moved, _ = _snapshot(sim)
        assert np.abs(moved['robot0'] - robots0['robot0']).max() > 0.2
        sim.reset(seed=3)
        robots1, poses1 = _snapshot(sim)
        assert np.abs(robots1['robot0'] - robots0['robot0']).max() < 1e-4
        assert np.abs(robots1['robot0'] - r.home).max() < 1e-3
        for name in poses0:
            assert np.linalg.norm(poses1[name][0] - poses0[name][0]) < 1e-4, name
        assert not sim.evaluate().success
    finally:
        sim.close()


def test_initial_states_are_randomised_within_the_ranges():
    spec = load_scene('relocate')
    can = spec.object('can')
    positions, targets = [], []
    sim = Simulation(spec, seed=0)
    try:
        for seed in range(5):
            sim.reset(seed=seed)
            positions.append(sim.object_pose('can')[0])
            targets.append(sim.task.target.copy())
    finally:
        sim.close()
    positions, targets = np.array(positions), np.array(targets)
    assert np.ptp(positions[:, 0]) > 0.01 and np.ptp(positions[:, 1]) > 0.01
    assert np.ptp(targets, axis=0).min() > 0.01
    lo, hi = can.randomize.ranges['x']
    assert np.all(positions[:, 0] >= can.pose.xyz[0] + lo - 0.005)
    assert np.all(positions[:, 0] <= can.pose.xyz[0] + hi + 0.005)
    assert np.all(np.abs(positions[:, 2] - 0.06) < 0.005)       # resting on the table


def test_two_robots_in_one_scene_are_commanded_separately():
    sim = Simulation(load_scene('handover'), seed=0)
    try:
        r0, r1 = sim.robots['robot0'], sim.robots['robot1']
        assert r0.body != r1.body and r0.joint_names == r1.joint_names
        q0_before = r0.state()[0]
        goal = r1.home.copy()
        goal[0] += 0.3
        sim.command('robot1', r1.joint_names, [TrajectoryPoint(0.5, goal.tolist())])
        sim.step(240)
        assert abs(r1.state()[0][0] - goal[0]) < 1e-3
        assert np.abs(r0.state()[0] - q0_before).max() < 1e-3
        p0, _ = r0.link_pose('palm_link')
        p1, _ = r1.link_pose('palm_link')
        assert p1[1] - p0[1] > 0.5                      # robot1's base is 0.8 m along +y
    finally:
        sim.close()


def test_relocate_success_test():
    sim = Simulation(load_scene('relocate'), seed=1)
    try:
        assert not sim.evaluate().success
        sim.set_object_pose('can', sim.task.target + [0.0, 0.0, 0.02])
        assert sim.evaluate().success                   # 2 cm from the target, radius 3 cm
        sim.set_object_pose('can', sim.task.target + [0.0, 0.04, 0.0])
        st = sim.evaluate()
        assert not st.success and '4.0 cm' in st.detail
    finally:
        sim.close()


def test_flip_mug_success_needs_upright_and_on_the_table():
    sim = Simulation(load_scene('flip_mug'), seed=0)
    try:
        task = sim.task
        assert not sim.evaluate().success and task.tilt() > math.radians(80)
        sim.set_object_pose('mug', [0.5, 0.0, task.upright_z], rpy=[0, 0, 0.7])
        sim.step(120)
        assert sim.evaluate().success
        sim.set_object_pose('mug', [0.5, 0.0, 0.3], rpy=[0, 0, 0])    # upright but in the air
        assert not sim.evaluate().success
        q = matrix_to_quat(rpy_to_matrix(math.radians(30), 0, 0))
        sim.set_object_pose('mug', [0.5, 0.0, task.upright_z], quat=q)
        assert not sim.evaluate().success                                # tilted 30 deg
    finally:
        sim.close()


def _pull_door(sim, seconds=1.0, force=20.0):
    """Pull the door panel's free edge towards the robot (world -x) for a while."""
    task = sim.task
    g = task.geometry
    for _ in range(int(seconds / sim.dt)):
        p, R = task.link_frame('panel')
        edge = p + R @ np.array([g.width * 0.9, 0.0, g.height / 2])
        pb.applyExternalForce(task.body, task.hinge, [-force, 0, 0], edge.tolist(), pb.WORLD_FRAME,
                              physicsClientId=sim.client)
        sim.step()


def test_door_is_latched_until_the_lever_turns():
    sim = Simulation(load_scene('open_door'), seed=0)
    try:
        task = sim.task
        _pull_door(sim, 0.5)
        hinge, lever = task.angles()
        assert hinge < 0.02 and task.latched and not sim.evaluate().success
        # the lever's free end goes down for a positive angle
        lp, lR = task.link_frame('lever')
        end0 = (lp + lR @ np.array([-task.geometry.lever_length, 0, 0]))[2]
        spring, task.lever_spring = task.lever_spring, 0.0
        pb.resetJointState(task.body, task.lever, 0.8, physicsClientId=sim.client)
        sim.step()
        lp, lR = task.link_frame('lever')
        assert (lp + lR @ np.array([-task.geometry.lever_length, 0, 0]))[2] < end0 - 0.05
        _pull_door(sim, 0.5)
        hinge, _ = task.angles()
        assert hinge > 0.08 and not task.latched          # it swings (until it meets the robot's hand)
        assert not sim.evaluate().success
        pb.resetJointState(task.body, task.hinge, task.open_angle + 0.05, physicsClientId=sim.client)
        assert sim.evaluate().success
        task.lever_spring = spring
        sim.reset(seed=0)
        assert task.angles()[0] < 1e-3 and task.latched
    finally:
        sim.close()


def test_commands_far_outside_the_limits_never_take_a_joint_past_them():
    """Every joint commanded to +-10 rad (clamped to its limits) with huge velocities, alternating: the
    measured joint states stay within the URDF limits (finger contacts used to push hand joints up to
    0.41 rad past them, e.g. joint_12.0 above its 1.396 upper limit)."""
    sim = _single('ur5_allegro')
    try:
        r = sim.robots['r']
        rng = np.random.default_rng(0)
        worst = 0.0
        for _ in range(300):
            q = np.where(rng.random(len(r.joint_names)) < 0.5, 10.0, -10.0)
            res = sim.command('r', r.joint_names, [TrajectoryPoint(1 / 120, q.tolist(), (50 * q).tolist())])
            assert isinstance(res, JointCommand) and res.clamped == len(q)
            sim.step(2)
            qm, _, _ = r.state()
            worst = max(worst, float(np.max(np.maximum(qm - r.upper, r.lower - qm))))
        assert worst <= 1e-9, worst
        assert r.limit_resets > 0                       # the contacts did push joints against the limits
    finally:
        sim.close()
