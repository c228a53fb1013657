"""Robot registry and arm + hand composition: every registered robot loads in pinocchio with
absolute, existing mesh paths; bad configs fail with messages naming file and key."""
import xml.etree.ElementTree as ET
from pathlib import Path

import pinocchio as pin
import pytest
import yaml

from anyteleop_core import robots
from anyteleop_core.config import ConfigError, Pose


def test_every_registered_model_resolves_and_parses():
    reg = robots.load_registry()
    assert {'ur5', 'allegro_right', 'allegro_left'} <= set(reg.arms) | set(reg.hands)
    for spec in list(reg.arms.values()) + list(reg.hands.values()):
        root = robots.load_urdf_tree(spec.urdf)
        for mesh in root.iter('mesh'):
            assert Path(mesh.get('filename')).is_absolute() and Path(mesh.get('filename')).exists()


@pytest.mark.parametrize('name', robots.list_robots())
def test_every_robot_config_composes_into_one_pinocchio_model(name, tmp_path):
    cfg = robots.load_robot_config(name)
    path = robots.composed_urdf_path(cfg, cache_dir=tmp_path)
    model = pin.buildModelFromUrdf(str(path))
    assert model.existFrame(cfg.ee_link), f'{name}: end-effector link {cfg.ee_link} missing'
    assert model.existFrame(cfg.base_link) or cfg.floating
    pin.buildGeomFromUrdf(model, str(path), pin.COLLISION)        # meshes load
    names = [model.names[i] for i in range(1, model.njoints)]
    assert len(names) == len(set(names))


def test_composition_mounts_the_hand_on_the_tip_with_the_configured_transform(tmp_path):
    cfg = robots.load_robot_config('ur5_allegro')
    model = pin.buildModelFromUrdf(str(robots.composed_urdf_path(cfg, cache_dir=tmp_path)))
    data = model.createData()
    q = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q)
    tip = data.oMf[model.getFrameId(cfg.arm.tip_link)]
    palm = data.oMf[model.getFrameId(cfg.hand.root_link)]
    rel = tip.inverse() * palm
    assert rel.translation == pytest.approx(list(cfg.mount.xyz), abs=1e-9)


def test_floating_hand_has_six_free_wrist_joints():
    reg = robots.load_registry()
    cfg = robots.RobotConfig('float_test', Path('/tmp/x.yaml'), None, reg.hand('allegro_right'), Pose())
    root = ET.fromstring(robots.compose_urdf(cfg))
    joints = [j.get('name') for j in root.findall('joint')]
    assert joints[:6] == list(robots.FLOATING_JOINTS)
    model = pin.buildModelFromXML(robots.compose_urdf(cfg))
    assert model.nq == 6 + 16


def write(tmp_path, data, name='r.yaml'):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


@pytest.mark.parametrize('data, expected', [
    ({'robot': {'arm': 'no_such_arm', 'hand': 'allegro_right'}}, "unknown arm 'no_such_arm'"),
    ({'robot': {'arm': 'ur5', 'hand': 'no_such_hand'}}, "unknown hand 'no_such_hand'"),
    ({'robot': {'arm': 'ur5', 'mount': {'xyz': [0, 1]}}}, 'robot.mount.xyz: expected 3 numbers'),
    ({'robot': {'arm': 'floating'}}, 'needs an arm, a hand, or both'),
    ({'robbot': {}}, "missing key 'robot'"),
])
def test_bad_robot_configs(tmp_path, data, expected):
    path = write(tmp_path, data)
    with pytest.raises(robots.RobotConfigError) as e:
        robots.load_robot_config(path)
    assert expected in str(e.value) and (str(path) in str(e.value) or 'registry' in str(e.value))


def test_missing_robot_and_uri_errors(tmp_path):
    with pytest.raises(robots.RobotConfigError, match='known robots'):
        robots.load_robot_config('no_such_robot')
    with pytest.raises(robots.RobotConfigError, match='does not exist'):
        robots.resolve_uri('erd://nothing/here.urdf')


@pytest.mark.parametrize('data, key, message', [
    ({'robot': {'arm': 'ur5', 'colour': 'red'}}, 'robot', "unknown key(s) ['colour']"),
    ({'robot': {'arm': 'ur5'}, 'motoin': {}}, '', "unknown key(s) ['motoin']"),
    ({'robot': {'arm': 'ur5', 'mount': {'xyz': [0, 0, 0], 'rot': [0, 0, 0]}}}, 'robot.mount', "unknown key(s) ['rot']"),
    ({'robot': {'arm': 'ur5', 'home': {'elbow_joint': 'bent'}}}, 'robot.home.elbow_joint', 'expected a number'),
    ({'robot': {'arm': 'ur5', 'mount': {'rpy': [0, 0, float('nan')]}}}, 'robot.mount.rpy', 'expected finite'),
    ({'robot': {'arm': 5}}, 'robot.arm', 'expected a string'),
    ({'robot': {'hand': 'allegro_right', 'mount': 'up'}}, 'robot.mount', 'expected a mapping'),
    ({'robot': [1, 2]}, 'robot', 'expected a mapping'),
])
def test_robot_config_errors_name_file_and_key(tmp_path, data, key, message):
    """Unknown keys, wrong types and bad values fail with ``<file>: <key>: <message>`` (a ConfigError)."""
    path = write(tmp_path, data)
    with pytest.raises(robots.RobotConfigError) as e:
        robots.load_robot_config(path)
    assert isinstance(e.value, ConfigError)
    assert str(e.value).startswith(f'{path}: {key}: ' if key else f'{path}: ') and message in str(e.value)


def test_robot_config_unknown_arm_names_the_key(tmp_path):
    path = write(tmp_path, {'robot': {'arm': 'ur5', 'hand': 'no_such_hand'}})
    with pytest.raises(robots.RobotConfigError, match=rf"^{path}: robot\.hand: .*registry\.yaml: unknown hand"):
        robots.load_robot_config(path)


@pytest.mark.parametrize('data, key, message', [
    ({'arms': {'a': {'urdf': 'r.yaml', 'base_link': 'b', 'tip_link': 't', 'tip': 'x'}}}, 'arms.a',
     "unknown key(s) ['tip']"),
    ({'arms': {'a': {'urdf': 'r.yaml', 'base_link': 'b'}}}, 'arms.a', "missing key 'tip_link'"),
    ({'hands': {'h': {'urdf': 'r.yaml', 'root_link': ['palm']}}}, 'hands.h.root_link', 'expected a non-empty string'),
    ({'hands': {'h': {'urdf': 'nope.urdf', 'root_link': 'palm'}}}, 'hands.h.urdf', 'does not exist'),
    ({'arms': {}, 'grippers': {}}, '', "unknown key(s) ['grippers']"),
])
def test_registry_errors_name_file_and_key(tmp_path, data, key, message):
    write(tmp_path, {}, 'r.yaml')       # an existing file for the urdf fields
    path = write(tmp_path, data, 'registry.yaml')
    with pytest.raises(robots.RobotConfigError) as e:
        robots.load_registry(path)
    assert str(e.value).startswith(f'{path}: {key}: ' if key else f'{path}: ') and message in str(e.value)


@pytest.mark.parametrize('frame, ok', [
    ('', True), ('base_link', True), ('robot0/base_link', True),
    ('robot1/base_link', False), ('xrobot0/base_link', False), ('/robot0/base_link', False),
    ('world', False), ('robot0/base_link_inertia', False)])
def test_a_frame_is_this_robots_only_when_it_matches_exactly(frame, ok):
    assert robots.is_robot_frame(frame, '/robot0', 'base_link') is ok
    assert robots.robot_frame('/robot0', 'base_link') == 'robot0/base_link'
    assert robots.robot_frame('/', 'base_link') == 'base_link'
