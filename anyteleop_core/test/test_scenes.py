"""Scene files: the provided ones load; mistakes give errors naming the key; static geometry (pure)."""
import copy

import numpy as np
import pytest

from anyteleop_core.config import Pose
from anyteleop_core.grasps import LATERAL, lateral_pick
from anyteleop_core.robots import list_robots, load_robot_config, robot_workspace
from anyteleop_core.scenes import (SceneConfigError, Shape, list_scenes, load_scene, override_robots, parse_scene,
                                   split_named, static_solids, static_solids_in_base)
from anyteleop_core.transforms import make_transform, rpy_to_matrix

BASE = {
    'table': {'size': [1, 1, 0.05], 'pose': {'xyz': [0.4, 0, -0.025]}},
    'robots': [{'name': 'robot0', 'robot': 'ur5_allegro', 'base': {'xyz': [0, 0, 0]}}],
    'objects': [{'name': 'can', 'shape': 'cylinder', 'radius': 0.03, 'length': 0.1,
                 'randomize': {'x': [-0.1, 0.1]}}],
    'task': {'type': 'relocate', 'object': 'can'},
}


def test_provided_scenes_load():
    names = list_scenes()
    assert {'relocate', 'relocate_floating', 'flip_mug', 'open_door', 'handover'} <= set(names)
    for n in names:
        spec = load_scene(n)
        assert spec.robots and spec.task.get('type') and spec.table is not None
        for r in spec.robots:
            assert r.robot in list_robots(), (n, r.robot)
        for o in spec.objects:
            assert o.shape is not None, f'{n}: object {o.name} has nothing a viewer can draw'


def test_handover_scene_has_two_robots_in_separate_namespaces():
    spec = load_scene('handover')
    assert [r.name for r in spec.robots] == ['robot0', 'robot1']
    assert spec.robots[0].base.xyz != spec.robots[1].base.xyz


def _broken(path, value):
    d = copy.deepcopy(BASE)
    target = d
    for k in path[:-1]:
        target = target[k]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return d


@pytest.mark.parametrize('path, value, needle', [
    (('physics',), {'rate_hz': 100}, 'physics.rate_hz: must be >= 240'),
    (('physics',), {'rate': 240}, "physics: unknown key(s) ['rate']"),
    (('objects', 0, 'shape'), 'blob', "objects[0].shape: expected one of box, cylinder, sphere, got 'blob'"),
    (('objects', 0, 'model'), 'blob', "objects[0].model: expected one of mug, door, got 'blob'"),
    (('objects', 0, 'shape'), KeyError, "objects[0]: missing key 'shape'"),
    (('objects', 0, 'radius'), -1, 'objects[0].radius'),
    (('objects', 0, 'size'), [1, 1, 1], "objects[0]: unknown key(s) ['size']"),     # not a cylinder's key
    (('objects', 0, 'color'), [1, 0, 0], "objects[0]: unknown key(s) ['color']"),   # rgba is the one colour key
    (('objects', 0, 'randomize'), {'q': [0, 1]}, "objects[0].randomize: unknown key 'q'"),
    (('objects', 0, 'randomize'), {'x': [1, 0]}, 'is empty'),
    (('objects', 0, 'fixed'), True, 'objects[0].randomize: a fixed object is static geometry'),
    (('objects', 0, 'pose'), {'xyz': [0, 0]}, 'objects[0].pose.xyz'),
    (('objects', 0, 'pose'), [0, 0, 0], 'objects[0].pose: expected a mapping'),       # no list shorthand
    (('robots', 0, 'robot'), KeyError, "robots[0]: missing key 'robot'"),
    (('robots', 0, 'base_pose'), {'xyz': [0, 1, 0]}, "robots[0]: unknown key(s) ['base_pose']"),
    (('robots', 0, 'home'), {'elbow_joint': 'up'}, 'robots[0].home.elbow_joint: expected a number'),
    (('robots', 0, 'name'), 'robot 0', "robot name 'robot 0' is not a valid namespace name"),
    (('robots',), {'robot0': {'robot': 'ur5_allegro'}}, 'robots: expected a list'),   # no mapping shorthand
    (('table', 'size'), [1, 1], 'table.size'),
    (('table', 'size'), [1, 0, 1], 'table.size: must be > 0'),
    (('table', 'shape'), 'cylinder', 'table.shape: expected one of box'),
    (('colour',), 1, "t: unknown key(s) ['colour']"),
    (('scene',), {}, "t: unknown key(s) ['scene']"),
    (('objects', 0, 'rgba'), 0.5, 'objects[0].rgba: expected [r, g, b] or [r, g, b, a]'),
    (('objects', 0, 'rgba'), [1, 0], 'objects[0].rgba'),
    (('objects', 0, 'rgba'), [1, 0, 'x'], 'objects[0].rgba'),
    (('objects', 0, 'rgba'), [2, 0, 0], 'objects[0].rgba: colour components must be in 0..1'),
])
def test_errors_name_the_key(path, value, needle):
    with pytest.raises(SceneConfigError) as e:
        parse_scene(_broken(path, value), name='t')
    assert needle in str(e.value)


def test_the_base_scene_parses_into_typed_fields():
    s = parse_scene(_broken(('table', 'rgba'), [0.5, 0.4, 0.3]), name='t')
    assert s.table.rgba == (0.5, 0.4, 0.3, 1.0) and s.table.shape == Shape('box', (1.0, 1.0, 0.05))
    can = s.object('can')
    assert can.shape == Shape('cylinder', (0.03, 0.1)) and can.params == {'radius': 0.03, 'length': 0.1}
    assert can.randomize.ranges == {'x': (-0.1, 0.1)} and can.mass == 0.1 and not can.fixed
    assert s.robots[0].base == Pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) and s.robots[0].home is None


def test_duplicate_names_are_refused():
    d = copy.deepcopy(BASE)
    d['robots'].append(dict(d['robots'][0]))
    with pytest.raises(SceneConfigError, match='duplicate robot names'):
        parse_scene(d, name='t')


def test_missing_scene_lists_the_known_ones():
    with pytest.raises(SceneConfigError, match='known scenes'):
        load_scene('no_such_scene')


def test_robot_overrides_replace_the_robot_and_drop_the_scene_home():
    scene = load_scene('relocate')
    assert scene.robots[0].home is not None
    new = override_robots(scene, ['robot0:xarm7_allegro'])
    assert new.robots[0].robot == 'xarm7_allegro' and new.robots[0].home is None
    assert new.robots[0].base == scene.robots[0].base and scene.robots[0].robot == 'ur5_allegro'
    assert override_robots(scene, ['/robot0: xarm7_allegro']).robots[0].robot == 'xarm7_allegro'
    with pytest.raises(SceneConfigError, match="no robot 'robot7'"):
        override_robots(scene, ['robot7:xarm7_allegro'])
    with pytest.raises(SceneConfigError, match='expected'):
        override_robots(scene, ['xarm7_allegro'])


def test_named_entries():
    assert split_named('robot0:ur5_allegro', 'p') == ('robot0', 'ur5_allegro')
    assert split_named('/robot1: 0 0.8 0', 'p') == ('robot1', '0 0.8 0')
    assert split_named('robot0', 'p', value_required=False) == ('robot0', '')
    for bad in ('robot0', 'robot0:', ':x', 'a b:c', 'robot0=ur5_allegro'):
        with pytest.raises(SceneConfigError, match='parameter robots'):
            split_named(bad, 'parameter robots')


def _pose_matrix(xyz, rpy):
    return make_transform(rpy_to_matrix(*rpy), xyz)


def test_static_geometry_is_the_table_and_fixed_primitives_in_the_base_frame():
    d = copy.deepcopy(BASE)
    d['robots'][0]['base'] = {'xyz': [0.1, 0.8, 0.02], 'rpy': [0.0, 0.0, -1.2]}
    d['objects'] += [{'name': 'wall', 'shape': 'box', 'size': [0.1, 2, 1], 'fixed': True,
                      'pose': {'xyz': [1.0, 0, 0.5], 'rpy': [0.1, 0.2, 0.3]}},
                     {'name': 'marker', 'shape': 'sphere', 'radius': 0.02, 'fixed': True, 'visual_only': True},
                     {'name': 'mug', 'model': 'mug', 'shape': 'cylinder', 'radius': 0.04, 'length': 0.1,
                      'fixed': True}]
    s = parse_scene(d, name='t')
    world = static_solids(s)
    assert [x.name for x in world] == ['table', 'wall']    # not the can (movable), marker (visual), mug (a model)
    assert world[1].shape == Shape('box', (0.1, 2.0, 1.0))
    T_world_base = _pose_matrix([0.1, 0.8, 0.02], [0.0, 0.0, -1.2])
    for w, b in zip(world, static_solids_in_base(s, 'robot0')):
        assert b.name == w.name and b.shape == w.shape
        np.testing.assert_allclose(T_world_base @ b.matrix(), _pose_matrix(w.pose.xyz, w.pose.rpy), atol=1e-12)
    table = static_solids_in_base(s, 'robot0')[0]
    # the table centre (0.4, 0, -0.025) seen from a base at (0.1, 0.8, 0.02) turned by -1.2 rad about z:
    # the offset (0.3, -0.8, -0.045) turned back by +1.2 rad
    c, sn = np.cos(1.2), np.sin(1.2)
    np.testing.assert_allclose(table.pose.xyz, [c * 0.3 + sn * 0.8, sn * 0.3 - c * 0.8, -0.045], atol=1e-12)
    np.testing.assert_allclose(table.pose.rpy, [0, 0, 1.2], atol=1e-12)
    with pytest.raises(SceneConfigError, match="no robot named 'robot9'"):
        static_solids_in_base(s, 'robot9')


@pytest.mark.parametrize('scene', [s for s in list_scenes() if load_scene(s).task.get('type') == 'relocate'])
def test_the_relocate_grasps_lie_in_the_robots_workspace(scene):
    """The lateral pick (grasps.lateral_pick, the scripted solver's and the synthetic operator's) of the object at
    every corner of its randomisation, at its centre height, lies inside the robot's workspace box, into which the
    wrist target is clamped (robot base frame): a box that cut the palm off at x = 0.5 left the floating hand
    short of every relocate_floating grasp, so the operator never got past ``above``."""
    spec = load_scene(scene)
    obj = next(o for o in spec.objects if o.name == spec.task['object'])
    for rs in spec.robots:
        ws = robot_workspace(load_robot_config(rs.robot))
        T_base_inv = np.linalg.inv(rs.base.matrix())
        ranges = [obj.randomize.ranges.get(k, (0.0, 0.0)) for k in ('x', 'y')]
        for dx in ranges[0]:
            for dy in ranges[1]:
                centre = np.asarray(obj.pose.xyz, dtype=float) + [dx, dy, 0.0]
                for w in lateral_pick(centre, float(obj.params['radius']), LATERAL, np.array([0.0, 1.0, 0.0])):
                    p = (T_base_inv @ np.append(w.position, 1.0))[:3]
                    assert np.all(p >= np.asarray(ws.min) - 1e-9) and np.all(p <= np.asarray(ws.max) + 1e-9), \
                        (scene, rs.name, w.name, p.round(3), ws)
