"""motion: section parsing: defaults, every robot config valid, errors naming file and key."""
from __future__ import annotations

import textwrap

import pytest

from anyteleop_core.robots import RobotConfigError, list_robots, load_robot_config
from anyteleop_motion.config import load_motion_config, parse_motion_config
from anyteleop_motion.model import RobotModel

REQUIRED = {'ur5_allegro', 'ur10_allegro', 'xarm7_allegro', 'panda_gripper', 'iiwa_inspire', 'floating_allegro'}


def test_required_robots_exist():
    assert REQUIRED <= set(list_robots())


@pytest.mark.parametrize('name', sorted(REQUIRED))
def test_every_robot_config_is_valid_with_a_workspace_and_home(name):
    cfg = load_robot_config(name)
    mc = load_motion_config(cfg)
    assert mc.workspace.min != (-1.0, -1.0, 0.0) or mc.workspace.max != (1.0, 1.0, 1.0), 'workspace not set'
    assert cfg.home, 'robot.home missing'
    model = RobotModel(cfg, mc)
    assert set(cfg.home) <= set(model.joint_names)


def test_defaults():
    mc = parse_motion_config(None, 'x.yaml')
    assert mc.rate_hz == 120 and mc.collision.margin == 0.01 and mc.safety.target_timeout_s == 0.2
    assert mc.collision.hand_obstacle_margin is None                     # the hand keeps ``margin`` too
    assert parse_motion_config({'collision': {'hand_obstacle_margin': 0.004}}, 'x.yaml').collision \
        .hand_obstacle_margin == 0.004
    assert mc.limits.for_joint('j', False, 3.0) == (1.5, 6.0, 60.0)
    assert mc.limits.for_joint('j', False, 1.0) == (0.6, 6.0, 60.0)      # URDF velocity * velocity_scale


def test_joint_overrides_by_pattern():
    mc = parse_motion_config({'limits': {'joints': {'wrist_*': {'velocity': 0.5}}}}, 'x.yaml')
    assert mc.limits.for_joint('wrist_1_joint', False, 10.0)[0] == 0.5
    assert mc.limits.for_joint('elbow_joint', False, 10.0)[0] == 1.5


@pytest.mark.parametrize('section, key', [
    ({'rate_hz': -5}, 'motion.rate_hz'),
    ({'limits': {'arm': {'velocity': 'fast'}}}, 'motion.limits.arm.velocity'),
    ({'limits': {'arm': {'speed': 1.0}}}, "unknown key(s) ['speed']"),
    ({'collision': {'margin': 0.01, 'qp_buffer': 0.01, 'influence_distance': 0.015}},
     'motion.collision.influence_distance'),
    # the environment is the scene's, not the robot config's
    ({'collision': {'obstacles': [{'name': 'table', 'box': [1, 1, 0.1]}]}},
     "motion.collision: unknown key(s) ['obstacles']"),
    ({'collision': {'scene': 'relocate'}}, "motion.collision: unknown key(s) ['scene']"),
    ({'collision': {'allowed_pairs': [['a']]}}, 'motion.collision.allowed_pairs[0]'),
    ({'collision': {'allowed_pairs': 'a'}}, 'motion.collision.allowed_pairs'),
    ({'collision': {'ignore_links': [1]}}, 'motion.collision.ignore_links'),
    ({'collision': {'hand_obstacle_margin': -0.001}}, 'motion.collision.hand_obstacle_margin'),
    ({'workspace': {'min': [0, 0, 1], 'max': [1, 1, 0]}}, 'motion.workspace'),
    ({'safety': {'target_timeout_s': 0}}, 'motion.safety.target_timeout_s'),
    ({'ik': {'horizon': 1}}, "unknown key(s) ['horizon']"),
    ({'typo': 1}, "unknown key(s) ['typo']"),
])
def test_errors_name_file_and_key(section, key):
    with pytest.raises(RobotConfigError) as e:
        parse_motion_config(section, '/some/robot.yaml')
    assert '/some/robot.yaml' in str(e.value)
    assert key in str(e.value)


def _write(tmp_path, text):
    p = tmp_path / 'robot.yaml'
    p.write_text(textwrap.dedent(text))
    return p


def test_home_errors_name_file_and_joint(tmp_path):
    p = _write(tmp_path, """
        robot: {arm: ur5, hand: allegro_right, home: {no_such_joint: 0.1}}
    """)
    with pytest.raises(RobotConfigError, match=r'robot\.yaml: robot\.home names unknown joints \[.no_such_joint.\]'):
        RobotModel(load_robot_config(p))
    p = _write(tmp_path, """
        robot: {arm: ur5, home: {elbow_joint: 9.0}}
    """)
    with pytest.raises(RobotConfigError, match='elbow_joint.*outside'):
        RobotModel(load_robot_config(p))
    p = _write(tmp_path, """
        robot: {arm: ur5, home: {elbow_joint: fast}}
    """)
    with pytest.raises(RobotConfigError, match=r'robot\.home\.elbow_joint: expected a number'):
        load_robot_config(p)


def test_collision_link_typos_are_errors(tmp_path):
    from anyteleop_motion.generator import MotionGenerator
    p = _write(tmp_path, """
        robot: {arm: ur5}
        motion: {collision: {allowed_pairs: [[forarm_link, base_link]]}}
    """)
    with pytest.raises(RobotConfigError, match='forarm_link'):
        MotionGenerator(load_robot_config(p))
