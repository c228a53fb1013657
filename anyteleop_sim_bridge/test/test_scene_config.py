"""Scene files: the provided ones load; mistakes give errors naming the key (pure)."""
import copy

import numpy as np
import pytest

from anyteleop_sim_bridge.scene_config import SceneConfigError, list_scenes, load_scene, parse_scene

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
        assert spec.robots and spec.task.get('type')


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
    (('physics',), {'rate_hz': 100}, 'rate_hz must be >= 240'),
    (('objects', 0, 'shape'), 'blob', "unknown shape 'blob'"),
    (('objects', 0, 'radius'), -1, 'objects[0].radius'),
    (('objects', 0, 'randomize'), {'q': [0, 1]}, "unknown key 'q'"),
    (('objects', 0, 'randomize'), {'x': [1, 0]}, 'is empty'),
    (('objects', 0, 'pose'), {'xyz': [0, 0]}, 'objects[0].pose.xyz'),
    (('robots', 0, 'robot'), KeyError, "robots[0]: missing key 'robot'"),
    (('table', 'size'), [1, 1], 'table.size'),
    (('colour',), 1, "unknown top-level keys ['colour']"),
    (('objects', 0, 'rgba'), 0.5, 'objects[0].rgba: expected [r, g, b] or [r, g, b, a]'),
    (('objects', 0, 'rgba'), [1, 0], 'objects[0].rgba'),
    (('objects', 0, 'rgba'), [1, 0, 'x'], 'objects[0].rgba'),
])
def test_errors_name_the_key(path, value, needle):
    with pytest.raises(SceneConfigError, match=None) as e:
        parse_scene(_broken(path, value), name='t')
    assert needle in str(e.value)


def test_duplicate_names_are_refused():
    d = copy.deepcopy(BASE)
    d['robots'].append(dict(d['robots'][0]))
    with pytest.raises(SceneConfigError, match='duplicate robot names'):
        parse_scene(d, name='t')


def test_missing_scene_lists_the_known_ones():
    with pytest.raises(SceneConfigError, match='known scenes'):
        load_scene('no_such_scene')


def test_robot_overrides_replace_the_robot_and_drop_the_scene_home():
    from anyteleop_sim_bridge.scene_config import SceneConfigError, load_scene, override_robots
    scene = load_scene('relocate')
    assert scene.robots[0].home is not None
    new = override_robots(scene, ['robot0:xarm7_allegro'])
    assert new.robots[0].robot == 'xarm7_allegro' and new.robots[0].home is None
    assert new.robots[0].base == scene.robots[0].base and scene.robots[0].robot == 'ur5_allegro'
    with pytest.raises(SceneConfigError, match="no robot 'robot7'"):
        override_robots(scene, ['robot7:xarm7_allegro'])
    with pytest.raises(SceneConfigError, match='expected'):
        override_robots(scene, ['xarm7_allegro'])


@pytest.mark.parametrize('robot', ['xarm7_allegro', 'ur10_allegro', 'iiwa_inspire', 'panda_gripper'])
def test_every_arm_hand_robot_loads_into_the_relocate_scene_and_holds_still(robot):
    from anyteleop_sim_bridge.scene_config import load_scene, override_robots
    from anyteleop_sim_bridge.simulation import Simulation
    sim = Simulation(override_robots(load_scene('relocate'), [f'robot0:{robot}']), seed=0)
    try:
        r = sim.robots['robot0']
        q0 = r.state()[0].copy()
        np.testing.assert_allclose(q0, r.home, atol=1e-3)          # starts at its config's home
        sim.step(240)                                               # 1 s of physics, holding the home
        assert np.all(np.isfinite(r.state()[0]))
        assert np.abs(r.state()[0] - q0).max() < 0.05
    finally:
        sim.close()
