"""Task sections of the scenes: every shipped scene's task builds; errors name the scene file and the task key."""
import pytest

from anyteleop_core.scenes import SceneConfigError, list_scenes, load_scene
from anyteleop_sim_bridge.simulation import Simulation
from anyteleop_sim_bridge.tasks import TASKS, make_task


@pytest.fixture(scope='module')
def handover():
    sim = Simulation(load_scene('handover'), seed=0)
    yield sim
    sim.close()


@pytest.mark.parametrize('name', list_scenes())
def test_every_shipped_scene_task_builds(name):
    spec = load_scene(name)
    sim = Simulation(spec, seed=0)
    try:
        assert sim.task.name == spec.task.get('type', 'none') and sim.task.name in TASKS
        assert 0.0 <= sim.evaluate().progress <= 1.0
    finally:
        sim.close()


GOOD = {'type': 'handover', 'object': 'baton', 'giver': 'robot0', 'receiver': 'robot1',
        'target': {'xyz': [0.45, 0.62, 0.3], 'randomize': {'x': [-0.05, 0.05]}}, 'success_radius': 0.05}


@pytest.mark.parametrize('change, key, message', [
    # unknown keys
    ({'success_radius': None, 'sucess_radius': 0.05}, 'task', "unknown key(s) ['sucess_radius']"),
    ({'target': {'xyz': [0, 0, 0.3], 'jitter': 0.1}}, 'task.target', "unknown key(s) ['jitter']"),
    ({'target': {'randomize': {'w': [0, 1]}}}, 'task.target.randomize', "unknown key 'w'"),
    ({'type': 'none'}, 'task', 'unknown key(s) '),                     # the none task has no keys
    # wrong types and values
    ({'success_radius': 'small'}, 'task.success_radius', 'expected a number'),
    ({'min_height': float('nan')}, 'task.min_height', 'expected a finite number'),
    ({'success_radius': -0.01}, 'task.success_radius', 'must be > 0'),
    ({'target': {'xyz': [0, 0]}}, 'task.target.xyz', 'expected 3 numbers'),
    ({'type': 'juggle'}, 'task.type', 'expected one of'),
    ({'object': 'nothing'}, 'task.object', "no object 'nothing' in the scene"),
    ({'receiver': 'robot0'}, 'task.receiver', 'must be different robots'),
    ({'giver': 'robot9'}, 'task.giver', "'robot9' is not a robot of the scene"),
    # missing required keys
    ({'object': None}, 'task', "missing key 'object'"),
    ({'receiver': None}, 'task', "missing key 'receiver'"),
])
def test_task_errors_start_with_file_and_key(handover, change, key, message):
    params = {k: v for k, v in {**GOOD, **change}.items() if v is not None}
    with pytest.raises(SceneConfigError) as e:
        make_task(params, handover)
    path = handover.spec.path
    assert str(e.value).startswith(f'{path}: {key}: ') and message in str(e.value), str(e.value)


def test_task_defaults(handover):
    task = make_task({k: v for k, v in GOOD.items() if k != 'success_radius'}, handover)
    assert task.radius == 0.05 and task.min_height == 0.05 and task.giver == 'robot0'
