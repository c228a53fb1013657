"""Adding a robot is data (docs/adding_a_robot.md): files written to a directory outside the tree,
named by ANYTELEOP_PATH, add an arm, a hand and an arm-hand robot that retargeting, motion, the
simulator, the real bridge and the demo graph use by name, with no code changed.

The new robot is ur5_allegro under another name, built from a new registry arm (the UR5 entry
copied) and a new registry hand (the right Allegro entry, with its own copy of the retargeting
config), its hand mounted rotated and offset on the flange: the hand root pose differs from
ur5_allegro's by exactly the change of mount, in the motion model and in the simulator.
"""
from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
import yaml

from anyteleop_bringup.graph import load_graph
from anyteleop_core import paths
from anyteleop_core.config import Pose
from anyteleop_core.robots import RobotConfigError, list_robots, load_registry, load_robot_config
from anyteleop_core.scenes import parse_scene
from anyteleop_core.transforms import matrix_to_quat, quat_to_matrix
from anyteleop_motion.generator import MotionGenerator
from anyteleop_retargeting.config import resolve_hand
from anyteleop_retargeting.retargeter import Retargeter
from anyteleop_ros.testing import SHARED_DATA
from anyteleop_sim_bridge.commands import JointCommand, TrajectoryPoint
from anyteleop_sim_bridge.real_bridge import load_real_config
from anyteleop_sim_bridge.simulation import Simulation

ORIGINAL = 'ur5_allegro'
NEW = 'ur5_allegro_tilted'
#: the new mount: the hand turned 90 degrees about the flange axis and moved 2 cm sideways, 2.5 cm further out
MOUNT = {'xyz': [0.02, 0.0, 0.12], 'rpy': [0.0, 0.0, math.pi / 2]}
#: the graphs config/graphs/arm_<robot>.yaml used to spell out; demo.yaml robot:=<name> covers them
FORMER_ARM_GRAPHS = ['iiwa_inspire', 'panda_gripper', 'ur10_allegro', 'xarm6_allegro', 'xarm7_allegro']


def _write(path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(data, sort_keys=False))


@pytest.fixture
def extra_root(tmp_path, monkeypatch):
    """A data root with a registry arm and hand, a retargeting config, a robot config and a real-bridge map."""
    root = tmp_path / 'my_robots'
    project = paths.project_root()
    registry = yaml.safe_load((project / 'robots' / 'registry.yaml').read_text())
    arm = dict(registry['arms']['ur5'])
    hand = dict(registry['hands']['allegro_right'], retargeting='../config/retargeting/allegro_tilted.yaml')
    _write(root / 'robots' / 'registry.yaml', {'arms': {'ur5_copy': arm}, 'hands': {'allegro_copy': hand}})
    (root / 'config' / 'retargeting').mkdir(parents=True)
    shutil.copy(project / 'config' / 'retargeting' / 'allegro_right.yaml',
                root / 'config' / 'retargeting' / 'allegro_tilted.yaml')
    robot = yaml.safe_load((project / 'config' / 'robots' / f'{ORIGINAL}.yaml').read_text())
    robot['robot'].update(arm='ur5_copy', hand='allegro_copy', mount=MOUNT)
    _write(root / 'config' / 'robots' / f'{NEW}.yaml', robot)
    real = yaml.safe_load((project / 'config' / 'real' / f'{ORIGINAL}.yaml').read_text())
    real['robot'] = NEW
    _write(root / 'config' / 'real' / f'{NEW}.yaml', real)
    monkeypatch.setenv(paths.PATH_ENV, str(root))
    monkeypatch.setenv('ANYTELEOP_CACHE', str(tmp_path / 'cache'))
    return root


def _mount_change() -> np.ndarray:
    """ur5_allegro's hand root -> the new robot's hand root (at any arm posture): M_orig^-1 M_new."""
    orig = load_robot_config(ORIGINAL).mount.matrix()
    new = Pose(tuple(MOUNT['xyz']), tuple(MOUNT['rpy'])).matrix()
    return np.linalg.inv(orig) @ new


def test_the_files_add_an_arm_a_hand_and_a_robot(extra_root):
    reg = load_registry()
    assert reg.arm('ur5_copy').urdf == reg.arm('ur5').urdf
    assert reg.hand('allegro_copy').retargeting == extra_root / 'config' / 'retargeting' / 'allegro_tilted.yaml'
    assert NEW in list_robots() and ORIGINAL in list_robots()
    cfg = load_robot_config(NEW)
    assert cfg.path == extra_root / 'config' / 'robots' / f'{NEW}.yaml'
    assert (cfg.arm.name, cfg.hand.name) == ('ur5_copy', 'allegro_copy')
    np.testing.assert_allclose(cfg.mount.xyz, MOUNT['xyz'])
    np.testing.assert_allclose(cfg.mount.rpy, MOUNT['rpy'])
    real = load_real_config(NEW)
    assert real.path == extra_root / 'config' / 'real' / f'{NEW}.yaml'
    assert sorted(real.joint_names) == sorted(MotionGenerator(cfg).joint_names)


def test_a_registry_name_defined_twice_is_an_error(extra_root):
    registry = yaml.safe_load((extra_root / 'robots' / 'registry.yaml').read_text())
    registry['hands']['allegro_right'] = registry['hands']['allegro_copy']
    _write(extra_root / 'robots' / 'registry.yaml', registry)
    with pytest.raises(RobotConfigError, match=r"hand 'allegro_right' is already defined in .*robots/registry.yaml"):
        load_registry()


def test_retargeting_runs_on_the_new_hand(extra_root):
    path = SHARED_DATA / 'human_joint_right.npz'
    if not path.exists():
        pytest.skip(f'recorded keypoints {path} are absent (set ANYTELEOP_SHARED_DATA)')
    keypoints = np.load(path)['keypoints'][:40]
    target = resolve_hand(robot=NEW)
    assert target.spec.name == 'allegro_copy' and target.config_path == extra_root / 'config' / 'retargeting' / \
        'allegro_tilted.yaml'
    new = Retargeter.from_file(target.config_path)
    orig = Retargeter.from_file(resolve_hand(robot=ORIGINAL).config_path)
    assert new.joint_names == orig.joint_names
    for kp in keypoints:
        a, b = new.retarget(kp), orig.retarget(kp)
        assert np.all(np.isfinite(a.q))
        assert np.all(a.q >= new.joint_map.q_lower) and np.all(a.q <= new.joint_map.q_upper)
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)      # the same hand and config: the same joints
    assert np.ptp([new.retarget(kp).q for kp in keypoints[::10]], axis=0).max() > 0.05   # the fingers move


def test_motion_reaches_a_wrist_target_and_sees_the_mount(extra_root):
    gen = MotionGenerator(NEW)
    orig = MotionGenerator(ORIGINAL)
    assert gen.joint_names == orig.joint_names
    home = gen.robot.home
    for q in (home, home + np.where(np.arange(len(home)) < 6, 0.3, 0.0)):
        np.testing.assert_allclose(np.linalg.inv(orig.robot.ee_pose(q)) @ gen.robot.ee_pose(q), _mount_change(),
                                   atol=1e-9)
    assert np.linalg.norm(gen.robot.ee_pose(home)[:3, 3] - orig.robot.ee_pose(home)[:3, 3]) > 0.02
    T = gen.robot.ee_pose(home).copy()
    T[:3, 3] += [0.04, 0.05, -0.05]
    now = 1000.0
    gen.start(home)
    for _ in range(int(3.0 * gen.motion.rate_hz)):
        now += gen.dt
        gen.set_wrist_target(T[:3, 3], matrix_to_quat(T[:3, :3]), now, now)
        c = gen.step(now)
        assert np.all(np.isfinite(c.state.q))
    reached = gen.robot.ee_pose(c.state.q)
    assert np.linalg.norm(reached[:3, 3] - T[:3, 3]) < 0.005, reached[:3, 3] - T[:3, 3]


def _link_matrix(sim_robot, link: str) -> np.ndarray:
    p, q = sim_robot.link_pose(link)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = quat_to_matrix(q), p
    return T


def test_the_simulator_drives_the_new_robot_and_mounts_the_hand_as_configured(extra_root):
    spec = parse_scene({'robots': [{'name': 'new', 'robot': NEW},
                                   {'name': 'orig', 'robot': ORIGINAL, 'base': {'xyz': [0.0, 1.5, 0.0]}}]},
                       name='add_robot')
    sim = Simulation(spec)
    try:
        new, orig = sim.robots['new'], sim.robots['orig']
        assert new.joint_names == orig.joint_names
        goal = new.home + np.where(new.groups == 'arm', 0.2, 0.0)
        goal[new.groups == 'hand'] = np.clip(0.5, new.lower, new.upper)[new.groups == 'hand']
        for name in ('new', 'orig'):
            assert isinstance(sim.command(name, new.joint_names, [TrajectoryPoint(0.5, goal.tolist())]),
                              JointCommand)
        sim.step(int(1.0 / sim.dt))
        q, _, _ = new.state()
        assert np.abs(q - goal)[new.groups == 'arm'].max() < 2e-3
        assert np.abs(q - goal)[new.groups == 'hand'].max() < 2e-2
        for r, mount in ((new, Pose(tuple(MOUNT['xyz']), tuple(MOUNT['rpy']))),
                         (orig, load_robot_config(ORIGINAL).mount)):
            flange_to_hand = np.linalg.inv(_link_matrix(r, 'tool0')) @ _link_matrix(r, 'palm_link')
            np.testing.assert_allclose(flange_to_hand, mount.matrix(), atol=1e-4)
        base_to_new = _link_matrix(new, 'palm_link')
        base_to_orig = _link_matrix(orig, 'palm_link')
        base_to_orig[1, 3] -= 1.5
        np.testing.assert_allclose(np.linalg.inv(base_to_orig) @ base_to_new, _mount_change(), atol=2e-3)
    finally:
        sim.close()


@pytest.mark.parametrize('robot', FORMER_ARM_GRAPHS + [NEW])
def test_the_demo_graph_takes_any_robot(robot, extra_root):
    graph = load_graph(paths.config_path('graphs', 'demo'), {'robot': robot})
    by_name = {n.name: n for n in graph.nodes}
    assert by_name['retargeting'].parameters['robot'] == robot
    assert by_name['motion'].parameters['robot'] == robot
    robots = [str(v) for n in graph.nodes for k, v in n.parameters.items() if k == 'robots']
    assert any(f'robot0:{robot}' in v for v in robots), robots
    load_robot_config(robot)
